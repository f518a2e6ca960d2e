// The calibration workflow's scale sources with a one-marker wand alone (issue 16): the 8-camera ring
// of `glint bench calibrate` (calibration/wand_scenario.h: projected centroids with 0.1 px noise,
// 2000 one-marker frames, focal lengths 5 % off, k1 and k2 unknown) with the scale from a projected
// L-frame, from a known camera distance, or arbitrary. The principal points are at the image centres
// and held: a one-marker wand pins them down poorly (with them moved up to 6 px and refined, 2000
// frames leave the centres 4.5 mm off the truth, 6000 frames 0.6 mm; issue-16 note).

#include "calibration/calibration_session.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <unistd.h>

#include "calibration/floor.h"
#include "calibration/rig_comparison.h"
#include "calibration/wand_scenario.h"
#include "calibration/wand_simulation.h"
#include "capture/recording_blobs.h"
#include "core/error.h"
#include "core/point_import.h"
#include "core/recording.h"
#include "core/trc.h"
#include "projected_frames.h"
#include "ring_rigs.h"

namespace glint::calibration {
namespace {

constexpr double kNoisePx = 0.1;

struct OneMarkerSession {
  WandScenario scenario;
  std::vector<WandSequence> one_marker;  // the scenario's one-marker recording alone
};

const OneMarkerSession& Session() {
  static const OneMarkerSession session = [] {
    WandScenarioOptions so;
    so.one_marker_frames = 2000;
    so.three_marker_frames = 1;  // the scenario needs one; not used here
    so.noise_px = kNoisePx;
    so.principal_point_offset_px = 0.0;
    so.seed = 5;
    OneMarkerSession s;
    s.scenario = MakeWandScenario(so, testing::RingRig(8, -0.05, 0.02));
    s.one_marker = {s.scenario.sequences.back()};
    return s;
  }();
  return session;
}

// Glint's L-frame lying at the world origin, projected into every camera for `frames` frames with
// Gaussian centroid noise.
std::vector<FrameSet> ProjectedLFrame(const Rig& rig, int frames, unsigned seed) {
  return testing::ProjectedFrames(
      rig, std::vector<std::vector<Eigen::Vector3d>>(frames, GlintLFrameMarkers()), kNoisePx, seed);
}

RigCalibrationOptions Options() { return RigCalibrationOptions(); }  // focal, k1, k2 refined

void ExpectAccurate(const RigCalibration& r, const char* name) {
  const Rig& truth = Session().scenario.truth;
  const RigComparison similar = CompareRigs(truth, r.rig, true);
  const double rms_axis = r.wand.rms_px / std::sqrt(2.0);
  const double expected = ExpectedRmsPerAxis(r.wand, kNoisePx);
  std::printf("%s: centres %.3f mm max after a similarity, scale %.5f (1 = right), RMS %.4f px/axis (expected %.4f)\n",
              name,
              1000.0 * similar.max_centre_error_m,
              similar.reference_from_estimate.scale,
              rms_axis,
              expected);
  EXPECT_LT(1000.0 * similar.max_centre_error_m, 1.0);
  EXPECT_NEAR(rms_axis / expected, 1.0, 0.1);
  EXPECT_GT(expected, 0.08);
}

// The true markers of the session's one-marker recording: simulated again as MakeWandScenario does
// (checked against its blobs).
WandTruth OneMarkerTruth() {
  WandSimulationOptions sim;
  sim.offsets = {0.0};
  sim.frames = 2000;
  sim.noise_px = kNoisePx;
  sim.seed = 6;
  WandTruth markers;
  const WandSequence again = SimulateWand(sim, Session().scenario.truth, &markers);
  const WandSequence& used = Session().one_marker.front();
  EXPECT_EQ(again.frames.size(), used.frames.size());
  EXPECT_EQ(again.frames[7].cameras[2].blobs.blobs.size(), used.frames[7].cameras[2].blobs.blobs.size());
  if (!used.frames[7].cameras[2].blobs.blobs.empty())
    EXPECT_EQ(again.frames[7].cameras[2].blobs.blobs[0].x, used.frames[7].cameras[2].blobs.blobs[0].x);
  return markers;
}

// The wand path of a calibrated rig is in its frame: on the true path once the rig is aligned to the
// truth (`with_scale`: a similarity), within tol_mm; and the file WriteWandPath saves reads back. (A
// one-marker wand alone leaves a depth-dependent error of a few mm here: 3-8 mm, largest far below
// the cameras, the rig's own error; a path left in the wand calibration's frame or scale would be
// metres off.)
void ExpectWandPathInRigFrame(const RigCalibration& r, bool with_scale, double tol_mm, const char* name) {
  static const WandTruth markers = OneMarkerTruth();
  const geometry::Similarity3 to_truth =
      CompareRigs(Session().scenario.truth, r.rig, with_scale).reference_from_estimate;
  ASSERT_EQ(r.wand_path.NumFrames(), static_cast<int>(markers.size()));
  double worst_mm = 0.0, sum2 = 0.0;
  int valid = 0;
  for (int f = 0; f < r.wand_path.NumFrames(); ++f) {
    if (!r.wand_path.Valid(f, 0)) continue;
    ++valid;
    const double e = 1000.0 * (to_truth * r.wand_path.At(f, 0).position - markers[f][0]).norm();
    worst_mm = std::max(worst_mm, e);
    sum2 += e * e;
  }
  std::printf("  %s: wand path %d samples, %.3f mm RMS, worst %.3f mm from the true path\n",
              name,
              valid,
              std::sqrt(sum2 / valid),
              worst_mm);
  EXPECT_GT(valid, 1800);
  EXPECT_LT(worst_mm, tol_mm);

  const std::string dir = ::testing::TempDir() + "/wand_path_" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const std::string file = WriteWandPath(dir + "/rig.json", r.wand_path);
  EXPECT_EQ(file, dir + "/rig.wand.trc");
  const Trajectories back = ReadTrajectories(file);
  ASSERT_EQ(back.NumFrames(), r.wand_path.NumFrames());
  ASSERT_EQ(back.NumMarkers(), r.wand_path.NumMarkers());
  for (int f = 0; f < back.NumFrames(); ++f) {
    ASSERT_EQ(back.Valid(f, 0), r.wand_path.Valid(f, 0)) << f;
    if (back.Valid(f, 0)) EXPECT_LT((back.At(f, 0).position - r.wand_path.At(f, 0).position).norm(), 1e-12) << f;
  }
  std::filesystem::remove_all(dir);
}

TEST(OneMarkerWand, ScaleFromTheLFrame) {
  const Rig& truth = Session().scenario.truth;
  const RigCalibration r = CalibrateRig(
      Options(), Session().scenario.rough, Session().one_marker, ProjectedLFrame(truth, 30, 7), GlintLFrameMarkers());
  ExpectWandPathInRigFrame(r, false, 15.0, "one-marker wand + L-frame");
  EXPECT_FALSE(r.wand.scale_known);
  EXPECT_EQ(r.scale, ScaleSource::kLFrame);
  EXPECT_TRUE(r.has_floor);
  ExpectAccurate(r, "one-marker wand + L-frame");
  // 2000 frames over 8 cameras pin the focal lengths down (unlike 300 over a small 4-camera ring,
  // one_marker_focal_test.cc).
  std::printf("  focal sd cam0 %.3f px of %.1f\n", r.wand.cameras[0].focal_sigma_px, r.rig.cameras[0].intrinsics.fx);
  EXPECT_GT(r.wand.cameras[0].focal_sigma_px, 0.0);
  EXPECT_FALSE(r.wand.focal_weak);
  // The L-frame's 0.4 m arm sets the scale to 0.2 % (measured: 1.0016), and the floor frame is the
  // truth's world frame: every camera within 2 cm of where it is, in metres.
  EXPECT_NEAR(CompareRigs(truth, r.rig, true).reference_from_estimate.scale, 1.0, 0.003);
  const RigComparison rigid = CompareRigs(truth, r.rig, false);
  std::printf("  rigid alignment only: centres %.3f mm max\n", 1000.0 * rigid.max_centre_error_m);
  EXPECT_LT(1000.0 * rigid.max_centre_error_m, 12.0);
  for (int c = 0; c < truth.NumCameras(); ++c)
    EXPECT_LT((truth.cameras[c].CentreInWorld() - r.rig.cameras[c].CentreInWorld()).norm(), 0.02);
}

TEST(OneMarkerWand, ScaleFromACameraDistanceOrArbitrary) {
  const Rig& truth = Session().scenario.truth;
  RigCalibrationOptions options = Options();
  options.scale_distance.camera_a = "cam1";
  options.scale_distance.camera_b = "cam5";
  options.scale_distance.metres = (truth.cameras[1].CentreInWorld() - truth.cameras[5].CentreInWorld()).norm();
  const RigCalibration r = CalibrateRig(options, Session().scenario.rough, Session().one_marker, {}, {});
  EXPECT_EQ(r.scale, ScaleSource::kDistance);
  EXPECT_TRUE(r.scale_unit.empty());
  ExpectAccurate(r, "one-marker wand + camera distance");
  ExpectWandPathInRigFrame(r, false, 12.0, "one-marker wand + camera distance");
  EXPECT_NEAR(CompareRigs(truth, r.rig, true).reference_from_estimate.scale, 1.0, 1e-3);

  options = Options();
  options.arbitrary_scale = true;
  const RigCalibration a = CalibrateRig(options, Session().scenario.rough, Session().one_marker, {}, {});
  EXPECT_EQ(a.scale, ScaleSource::kArbitrary);
  EXPECT_NE(a.scale_unit.find("the distance between the centres of"), std::string::npos) << a.scale_unit;
  ExpectAccurate(a, "one-marker wand, arbitrary scale");
}

TEST(OneMarkerWand, RefusesWithoutAScaleSayingWhereToGetOne) {
  try {
    CalibrateRig(Options(), Session().scenario.rough, Session().one_marker, {}, {});
    FAIL() << "expected a refusal";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("--lframe"), std::string::npos) << what;
    EXPECT_NE(what.find("--scale-distance"), std::string::npos) << what;
    EXPECT_NE(what.find("--arbitrary-scale"), std::string::npos) << what;
  }
  RigCalibrationOptions options = Options();
  options.scale_distance = {"cam1", "camX", 2.0};
  try {
    CalibrateRig(options, Session().scenario.rough, Session().one_marker, {}, {});
    FAIL() << "expected a refusal";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("\"camX\" is not in the rig"), std::string::npos) << what;
    EXPECT_NE(what.find("cam7"), std::string::npos) << what;  // the cameras it has
  }
}

TEST(ScaleDistance, ParsesAndRefusesBadText) {
  const ScaleDistance d = ParseScaleDistance("cam0,cam3,2.45");
  EXPECT_EQ(d.camera_a, "cam0");
  EXPECT_EQ(d.camera_b, "cam3");
  EXPECT_DOUBLE_EQ(d.metres, 2.45);
  for (const char* bad : {"cam0,cam3",
                          "cam0,cam3,x",
                          "cam0,cam3,-1",
                          "cam0,cam0,1",
                          "cam0,cam3,1,2",
                          ",cam3,1",
                          "cam0,cam3,inf",
                          "cam0,cam3,2m"})
    EXPECT_THROW(ParseScaleDistance(bad), Error) << bad;
}

}  // namespace
}  // namespace glint::calibration

namespace glint::calibration {
namespace {

// Another tool's points (MultiCamSelfCal's points.dat, MATLAB's 1-based pixels) through the importer
// into a blob-only recording (rig.json + blobs.csv + timestamps.csv, no images), read back by the
// recording reader and calibrated: the one-marker wand's rig up to scale, as from the points directly.
TEST(BlobOnlyRecording, ImportedMultiCamSelfCalPointsCalibrateTheRig) {
  namespace fs = std::filesystem;
  const Rig truth = testing::RingRig(4);
  WandSimulationOptions sim;
  sim.offsets = {0.0};
  sim.frames = 400;
  sim.seed = 21;
  const WandSequence seq = SimulateWand(sim, truth);
  const fs::path dir = fs::temp_directory_path() / ("glint_blob_only_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "mcsc");
  {
    std::ofstream points(dir / "mcsc" / "points.dat");
    points.precision(10);
    for (int c = 0; c < truth.NumCameras(); ++c)
      for (int row = 0; row < 3; ++row) {
        for (const FrameSet& fs : seq.frames) {
          const auto& blobs = fs.cameras[c].blobs.blobs;
          if (blobs.empty()) {
            points << " NaN";
            continue;
          }
          points << " " << (row == 0 ? blobs[0].x + 1.0 : row == 1 ? blobs[0].y + 1.0 : 1.0);
        }
        points << "\n";
      }
  }
  const ImportedPoints imported = ReadMultiCamSelfCalPoints((dir / "mcsc").string());
  ASSERT_EQ(imported.cameras.size(), 4u);
  // The recording: the rig's names (cam1.. in MultiCamSelfCal, cam0.. here) and sizes.
  const fs::path rec = dir / "take";
  fs::create_directories(rec);
  WriteRig((rec / kRecordingRigFile).string(), truth);
  {
    BlobsCsvWriter writer((rec / kRecordingBlobsFile).string());
    for (size_t f = 0; f < seq.frames.size(); ++f)
      for (int c = 0; c < truth.NumCameras(); ++c) {
        BlobList list;
        for (const BlobRow& r : imported.rows)
          if (r.frame == static_cast<int64_t>(f) && r.camera == imported.cameras[c]) list.blobs.push_back(r.blob);
        if (!list.blobs.empty()) writer.Write(truth.cameras[c].name, static_cast<int64_t>(f), list);
      }
  }
  std::vector<FrameTimestamp> times;
  for (size_t f = 0; f < seq.frames.size(); ++f)
    for (const Camera& cam : truth.cameras) times.push_back({cam.name, static_cast<int64_t>(f), f / 100.0});
  WriteTimestampsCsv((rec / kRecordingTimestampsFile).string(), times);

  const RecordingIndex index = ReadRecordingIndex(rec.string());
  EXPECT_TRUE(index.blobs_only);
  bool from_csv = false;
  WandSequence read;
  read.frames = capture::RecordingBlobs(capture::RecordingBlobsOptions(), truth, rec.string(), &from_csv);
  EXPECT_TRUE(from_csv);
  ASSERT_EQ(read.frames.size(), seq.frames.size());
  for (size_t f = 0; f < seq.frames.size(); ++f)
    for (int c = 0; c < truth.NumCameras(); ++c) {
      const auto& a = seq.frames[f].cameras[c].blobs.blobs;
      const auto& b = read.frames[f].cameras[c].blobs.blobs;
      ASSERT_EQ(a.size(), b.size());
      if (!a.empty()) {
        EXPECT_NEAR(a[0].x, b[0].x, 1e-6);
      }
    }
  capture::RecordingBlobsOptions detect;
  detect.use_recorded = false;
  try {
    capture::RecordingBlobs(detect, truth, rec.string());
    ADD_FAILURE() << "detecting in a blob-only recording must be refused";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no images to detect blobs in"), std::string::npos) << e.what();
  }

  RigCalibrationOptions options;
  options.arbitrary_scale = true;
  const Rig rough = NominalRig(truth, 1.03 * truth.cameras[0].intrinsics.fx);
  const RigCalibration r = CalibrateRig(options, rough, {read}, {}, {});
  const RigComparison cmp = CompareRigs(truth, r.rig, true);
  std::printf("blob-only MultiCamSelfCal import, 4 cameras, 400 one-marker frames: centres %.3f mm, RMS %.3f px\n",
              1000.0 * cmp.max_centre_error_m,
              r.wand.rms_px);
  EXPECT_LT(1000.0 * cmp.max_centre_error_m, 5.0);
  EXPECT_LT(r.wand.rms_px, 0.2);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace glint::calibration
