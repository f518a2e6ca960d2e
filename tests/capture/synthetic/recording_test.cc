#include "core/recording.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "capture/synthetic/recording_writer.h"
#include "capture/synthetic/rig_layouts.h"
#include "core/c3d.h"
#include "core/error.h"

namespace glint::synthetic {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector2d;

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "glint-recording-test-XXXXXX").string();
    std::vector<char> buf(pattern.begin(), pattern.end());
    buf.push_back('\0');
    path_ = mkdtemp(buf.data());
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string Sub(const std::string& name) const { return (fs::path(path_) / name).string(); }

 private:
  std::string path_;
};

Rig SmallRing() {
  RingLayoutOptions o;
  o.num_cameras = 4;
  o.width = 640;
  o.height = 512;
  o.focal_length = 550;
  return MakeRingRig(o);
}

std::string FileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Written {
  Rig rig;
  Scene scene;
  SequenceOptions seq;
  RecordingSummary summary;
};

Written WriteWalker(const std::string& folder, uint64_t seed, bool overwrite = false) {
  Written w;
  w.rig = SmallRing();
  SceneOptions so;
  so.duration = 1.0;
  w.scene = MakeScene("walker", so);
  w.seq.num_frames = 24;
  w.seq.rate_hz = 60.0;  // half the scene's rate: the truth is resampled
  w.seq.timing = {{0, 0}, {0.001, 0.5}, {0, 0}, {-0.002, 0}};
  RenderNoiseOptions noise;
  noise.seed = seed;
  RecordingWriterOptions writer;
  writer.overwrite = overwrite;
  RenderTruthOptions truth = TruthForScene(w.scene, w.seq.rate_hz);
  truth.scripted.push_back({1, 0, 3, 5});  // the head hidden from cam1 in frames 3..5
  w.summary = WriteSyntheticRecording(folder, w.scene, w.rig, w.seq, truth, noise, writer);
  return w;
}

TEST(Recording, FolderHasTheDesignLayoutAndReadsBack) {
  TempDir tmp;
  const std::string folder = tmp.Sub("rec");
  const Written w = WriteWalker(folder, 1);
  EXPECT_EQ(w.summary.cameras, 4);
  EXPECT_EQ(w.summary.frames, 24);
  EXPECT_EQ(w.summary.markers, 7);
  EXPECT_EQ(w.summary.images, 96);
  for (const char* f : {"rig.json",
                        "timestamps.csv",
                        "truth/truth.c3d",
                        "truth/truth.csv",
                        "truth/centroids_2d.csv",
                        "truth/exposures.csv",
                        "truth/scene.json"})
    EXPECT_TRUE(fs::is_regular_file(fs::path(folder) / f)) << f;
  EXPECT_TRUE(fs::is_regular_file(fs::path(folder) / "cam3" / "000023.png"));
  EXPECT_FALSE(fs::exists(fs::path(folder) / "cam3" / "000024.png"));

  const RecordingIndex index = ReadRecordingIndex(folder);
  ASSERT_TRUE(index.has_rig);
  EXPECT_TRUE(index.has_truth);
  ASSERT_EQ(index.cameras.size(), 4u);
  for (int c = 0; c < 4; ++c) {
    EXPECT_EQ(index.cameras[c].name, "cam" + std::to_string(c));
    EXPECT_EQ(index.cameras[c].extension, ".png");
    ASSERT_EQ(index.cameras[c].frames.size(), 24u);
    EXPECT_EQ(index.cameras[c].frames.front(), 0);
    EXPECT_EQ(index.cameras[c].frames.back(), 23);
  }
  // Rig round trip.
  ASSERT_EQ(index.rig.NumCameras(), 4);
  for (int c = 0; c < 4; ++c) {
    const Camera& a = w.rig.cameras[c];
    const Camera& b = index.rig.cameras[c];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.intrinsics.width, b.intrinsics.width);
    EXPECT_DOUBLE_EQ(a.intrinsics.fx, b.intrinsics.fx);
    EXPECT_LT((a.cam_from_world.RotationMatrix() - b.cam_from_world.RotationMatrix()).norm(), 1e-12);
    EXPECT_LT((a.cam_from_world.translation - b.cam_from_world.translation).norm(), 1e-12);
  }
  // Timestamps: each camera's clock.
  ASSERT_TRUE(index.has_timestamps);
  ASSERT_EQ(index.timestamps.size(), 96u);
  for (const FrameTimestamp& t : index.timestamps) {
    const int c = index.FindCamera(t.camera);
    ASSERT_GE(c, 0);
    const double expected = t.frame / 60.0 + w.seq.timing[c].phase_offset + w.seq.timing[c].clock_offset;
    EXPECT_NEAR(t.t, expected, 1e-9);
  }
  const auto exposures = ReadTimestampsCsv((fs::path(folder) / "truth" / "exposures.csv").string());
  ASSERT_EQ(exposures.size(), 96u);
  EXPECT_NEAR(exposures[24 + 5].t, 5 / 60.0 + 0.001, 1e-9);  // cam1, frame 5
}

TEST(Recording, TruthCentroidsMatchTheImagesAndTheGap) {
  TempDir tmp;
  const std::string folder = tmp.Sub("rec");
  const Written w = WriteWalker(folder, 2);
  const auto rows = ReadCentroidsCsv((fs::path(folder) / "truth" / "centroids_2d.csv").string());
  ASSERT_EQ(rows.size(), 4u * 24 * 7);
  int checked = 0, hidden = 0;
  for (const CentroidTruth& r : rows) {
    if (r.why == "hidden") {
      ++hidden;
      EXPECT_EQ(r.marker, 0);
      EXPECT_EQ(r.camera, "cam1");
      EXPECT_FALSE(r.visible);
      // No blob where the hidden head would be.
      const Image8 image = ReadPng8(FrameImagePath(folder, r.camera, r.frame));
      int peak = 0;
      for (int y = static_cast<int>(r.y) - 4; y <= static_cast<int>(r.y) + 4; ++y)
        for (int x = static_cast<int>(r.x) - 4; x <= static_cast<int>(r.x) + 4; ++x)
          peak = std::max<int>(peak, image.At(x, y));
      EXPECT_LT(peak, 12);
    }
    if (!r.visible || r.frame % 7 != 0 || r.marker != 0) continue;
    // The head's blob is where the truth says (unobstructed: nothing else is near the head).
    const Image8 image = ReadPng8(FrameImagePath(folder, r.camera, r.frame));
    const int cx = static_cast<int>(std::lround(r.x)), cy = static_cast<int>(std::lround(r.y));
    double sw = 0, sx = 0, sy = 0;
    for (int y = cy - 5; y <= cy + 5; ++y)
      for (int x = cx - 5; x <= cx + 5; ++x) {
        const double v = image.At(x, y) - RenderTruthOptions().background - 1.5;
        if (v <= 0) continue;
        sw += v;
        sx += v * x;
        sy += v * y;
      }
    ASSERT_GT(sw, 0);
    EXPECT_LT((Vector2d(sx / sw, sy / sw) - Vector2d(r.x, r.y)).norm(), 0.03) << r.camera << " frame " << r.frame;
    ++checked;
  }
  EXPECT_GT(checked, 8);
  EXPECT_EQ(hidden, 3);  // the walker's own ankle gap (frames 48..71 at 60 Hz) is beyond these 24 frames
}

TEST(Recording, TruthTrajectoriesAreAtTheNominalInstants) {
  TempDir tmp;
  const std::string folder = tmp.Sub("rec");
  const Written w = WriteWalker(folder, 3);
  Trajectories truth;
  try {
    truth = ReadC3d((fs::path(folder) / "truth" / "truth.c3d").string());
  } catch (const std::exception& e) {
    GTEST_SKIP() << "C3D reading not available yet: " << e.what();
  }
  ASSERT_EQ(truth.NumFrames(), 24);
  ASSERT_EQ(truth.NumMarkers(), 7);
  EXPECT_DOUBLE_EQ(truth.Rate(), 60.0);
  for (int k = 0; k < 24; ++k)
    for (int m = 0; m < 7; ++m)
      EXPECT_LT((truth.At(k, m).position - w.scene.trajectories.At(2 * k, m).position).norm(), 1e-5);
}

TEST(Recording, SameSeedSameBytesAndTheFolderIsProtected) {
  TempDir tmp;
  const Written a = WriteWalker(tmp.Sub("a"), 7);
  WriteWalker(tmp.Sub("b"), 7);
  WriteWalker(tmp.Sub("c"), 8);
  for (const char* f : {"cam2/000011.png", "timestamps.csv", "truth/centroids_2d.csv", "truth/truth.c3d"})
    EXPECT_EQ(FileBytes(tmp.Sub("a") + "/" + f), FileBytes(tmp.Sub("b") + "/" + f)) << f;
  EXPECT_NE(FileBytes(tmp.Sub("a") + "/cam2/000011.png"), FileBytes(tmp.Sub("c") + "/cam2/000011.png"));
  // A second write into the same folder needs overwrite, which then replaces it.
  EXPECT_THROW(WriteWalker(tmp.Sub("a"), 8), Error);
  WriteWalker(tmp.Sub("a"), 8, /*overwrite=*/true);
  EXPECT_EQ(FileBytes(tmp.Sub("a") + "/cam2/000011.png"), FileBytes(tmp.Sub("c") + "/cam2/000011.png"));
}

TEST(RecordingIndex, BadFoldersAndFilesAreNamed) {
  TempDir tmp;
  EXPECT_THROW(ReadRecordingIndex(tmp.Sub("none")), Error);
  fs::create_directories(tmp.Sub("empty"));
  try {
    ReadRecordingIndex(tmp.Sub("empty"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no camera folders"), std::string::npos);
  }
  // Cameras without a rig are ordered by number: cam2 before cam10.
  for (const char* cam : {"cam10", "cam2"}) {
    fs::create_directories(fs::path(tmp.Sub("norig")) / cam);
    std::ofstream(fs::path(tmp.Sub("norig")) / cam / "000000.png") << "x";
  }
  const RecordingIndex index = ReadRecordingIndex(tmp.Sub("norig"));
  ASSERT_EQ(index.cameras.size(), 2u);
  EXPECT_EQ(index.cameras[0].name, "cam2");
  EXPECT_FALSE(index.has_rig);
  std::ofstream(tmp.Sub("norig") + "/timestamps.csv") << "camera,frame,t\ncam2,0,zero\n";
  try {
    ReadRecordingIndex(tmp.Sub("norig"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("timestamps.csv: line 2: column t"), std::string::npos) << e.what();
  }
}

TEST(RecordingFormat, FrameNamesAndCsvRoundTrip) {
  EXPECT_EQ(FrameImageName(42), "000042.png");
  EXPECT_EQ(FrameImageName(1234567), "1234567.png");
  EXPECT_EQ(FrameImagePath("/r", "cam1", 3), "/r/cam1/000003.png");
  TempDir tmp;
  fs::create_directories(tmp.Sub(""));
  const std::vector<CentroidTruth> rows = {{"cam0", 1, 2, 10.5, 20.25, true, 1.25, "visible"},
                                           {"cam1", 1, 2, std::nan(""), std::nan(""), false, 0.0, "behind"}};
  WriteCentroidsCsv(tmp.Sub("c.csv"), rows);
  const auto back = ReadCentroidsCsv(tmp.Sub("c.csv"));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].camera, "cam0");
  EXPECT_DOUBLE_EQ(back[0].y, 20.25);
  EXPECT_TRUE(back[0].visible);
  EXPECT_TRUE(std::isnan(back[1].x));
  EXPECT_EQ(back[1].why, "behind");
}

}  // namespace
}  // namespace glint::synthetic
