#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <sched.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include "capture/playback_source.h"
#include "capture/recorder.h"
#include "core/error.h"
#include "core/recording.h"
#include "core/rig.h"

namespace glint::capture {
namespace {

namespace fs = std::filesystem;

std::string TempFolder(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("glint_live_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

// Options of a recording of one camera, cam0, into `folder`.
RecorderOptions OneCamera(const std::string& folder) {
  RecorderOptions ro;
  ro.folder = folder;
  ro.camera_names = {"cam0"};
  return ro;
}

Frame MakeFrame(int camera, int64_t id, double t, uint64_t seed, bool sixteen = false) {
  std::mt19937 rng(static_cast<uint32_t>(seed * 1000 + id * 10 + camera));
  Frame f;
  f.camera = camera;
  f.frame_id = id;
  f.device_timestamp = t;
  if (sixteen) {
    Image16 img(64, 48);
    for (auto& p : img.pixels) p = static_cast<uint16_t>(rng() & 0x0fff);
    f.image = img;
    f.bit_depth = 12;
  } else {
    Image8 img(64, 48);
    for (auto& p : img.pixels) p = static_cast<uint8_t>(rng());
    f.image = img;
  }
  return f;
}

TEST(Recorder, WritesPgmAndPngThatPlaybackReadsBackExactly) {
  for (auto format : {RecordingImageFormat::kPgm, RecordingImageFormat::kPng}) {
    const std::string folder = TempFolder(format == RecordingImageFormat::kPgm ? "pgm" : "png");
    {
      RecorderOptions ro;
      ro.folder = folder;
      ro.camera_names = {"cam0", "cam1"};
      ro.format = format;
      ro.record_blobs = true;
      Recorder rec(ro);
      for (int k = 0; k < 6; ++k) {
        BlobList blobs;
        Blob2D b;
        b.x = 10.25 + k;
        b.y = 20.5;
        b.area = 9;
        b.peak = 200;
        blobs.blobs.push_back(b);
        rec.Write(MakeFrame(0, k, 1.0 + k / 100.0, 1), &blobs);
        rec.Write(MakeFrame(1, k, 7.0 + k / 100.0, 1, /*sixteen=*/true));
      }
      EXPECT_EQ(rec.frames_written(), 12);
    }
    const RecordingIndex index = ReadRecordingIndex(folder);
    ASSERT_EQ(index.cameras.size(), 2u);
    EXPECT_EQ(index.cameras[0].frames.size(), 6u);
    ASSERT_TRUE(index.has_timestamps);
    EXPECT_EQ(index.timestamps.size(), 12u);
    std::ifstream blobs(fs::path(folder) / kRecordingBlobsFile);
    std::string header, row;
    std::getline(blobs, header);
    std::getline(blobs, row);
    EXPECT_EQ(header, "camera,frame,x,y,area,peak");
    EXPECT_EQ(row, "cam0,0,10.2500,20.5000,9.0,200.0");

    for (int cam = 0; cam < 2; ++cam) {
      PlaybackSourceOptions po;
      po.folder = folder;
      po.camera = cam == 0 ? "cam0" : "cam1";
      po.camera_index = cam;
      PlaybackSource source(po, index);
      ASSERT_TRUE(source.Start()) << source.last_error();
      for (int k = 0; k < 6; ++k) {
        auto f = source.Grab(1.0);
        ASSERT_TRUE(f) << source.last_error();
        const Frame want = MakeFrame(cam, k, 0.0, 1, cam == 1);
        EXPECT_EQ(f->frame_id, k);
        EXPECT_NEAR(f->device_timestamp, (cam == 0 ? 1.0 : 7.0) + k / 100.0, 1e-9);
        if (cam == 0) {
          EXPECT_TRUE(f->image8().pixels == want.image8().pixels);
        } else {
          ASSERT_TRUE(f->Is16Bit());
          EXPECT_TRUE(f->image16().pixels == want.image16().pixels);
        }
      }
      EXPECT_FALSE(source.Grab(0.1));
      EXPECT_EQ(source.state(), SourceState::kEnded);
    }
    fs::remove_all(folder);
  }
}

TEST(Recorder, RefusesAnExistingRecordingAndBadOptions) {
  const std::string folder = TempFolder("exists");
  RecorderOptions ro;
  ro.folder = folder;
  ro.camera_names = {"cam0"};
  { Recorder rec(ro); }
  EXPECT_THROW(Recorder{ro}, Error);
  ro.camera_names = {"a/b"};
  EXPECT_NE(ro.Check().find("camera_names"), std::string::npos);
  fs::remove_all(folder);
}

TEST(Recorder, RecordingKilledWithSigkillIsReadableUpToItsLastCompleteFrame) {
  const std::string folder = TempFolder("kill");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // Child: records 640x480 frames of two cameras as fast as it can until it is killed.
    RecorderOptions ro;
    ro.folder = folder;
    ro.camera_names = {"cam0", "cam1"};
    ro.format = RecordingImageFormat::kPng;
    Recorder rec(ro);
    Image8 img(640, 480);
    for (int64_t k = 0;; ++k) {
      for (int c = 0; c < 2; ++c) {
        for (size_t i = 0; i < img.pixels.size(); ++i)
          img.pixels[i] = static_cast<uint8_t>((i * 7 + k * 13 + c) & 0xff);
        Frame f;
        f.camera = c;
        f.frame_id = k;
        f.device_timestamp = k / 120.0;
        f.image = img;
        rec.Write(f);
      }
    }
  }
  // Parent: wait until some frames are listed, then kill -9 mid-write.
  const std::string ts = (fs::path(folder) / kRecordingTimestampsFile).string();
  const double t0 = MonotonicNow();
  while (MonotonicNow() - t0 < 10.0) {
    std::error_code ec;
    if (fs::exists(ts, ec) && fs::file_size(ts, ec) > 400) break;
    ::usleep(5000);
  }
  ::usleep(37000);
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status));

  const RecordingIndex index = ReadRecordingIndex(folder);
  ASSERT_TRUE(index.has_timestamps);
  ASSERT_GT(index.timestamps.size(), 10u);
  for (const FrameTimestamp& row : index.timestamps) {
    const std::string path = FrameImagePath(folder, row.camera, row.frame, ".png");
    const cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(m.empty()) << path;
    ASSERT_EQ(m.cols, 640);
    const int c = row.camera == "cam0" ? 0 : 1;
    EXPECT_EQ(m.at<uint8_t>(479, 639), static_cast<uint8_t>(((479 * 640 + 639) * 7 + row.frame * 13 + c) & 0xff));
  }
  // Every listed frame's image decodes; at most the frame in flight per camera lacks its row.
  for (const auto& cam : index.cameras) {
    int listed = 0;
    for (const auto& row : index.timestamps) listed += row.camera == cam.name ? 1 : 0;
    EXPECT_LE(static_cast<int>(cam.frames.size()) - listed, 1) << cam.name;
  }
  fs::remove_all(folder);
}

// Runs `body` in a child process inside a private mount namespace where `folder` is a fresh tmpfs of
// `bytes` (a disk that really fills: ENOSPC from the kernel, at page granularity, for the images and
// the CSV appends alike). The child is single-threaded after fork, so a non-root user can enter a user
// namespace first. Returns "" if the body returned "", else what went wrong.
std::string RunOnSmallTmpfs(const std::string& folder, size_t bytes, const std::function<std::string()>& body) {
  fs::create_directories(folder);
  int out[2];
  if (::pipe(out) != 0) return "pipe failed";
  const pid_t pid = ::fork();
  if (pid < 0) return "fork failed";
  if (pid == 0) {
    ::close(out[0]);
    auto report = [&](const std::string& text) {
      if (::write(out[1], text.data(), text.size()) < 0) {
      }
      ::_exit(text.empty() ? 0 : 1);
    };
    const uid_t uid = ::geteuid();
    const gid_t gid = ::getegid();
    if (uid != 0 || ::unshare(CLONE_NEWNS) != 0) {
      if (::unshare(CLONE_NEWUSER | CLONE_NEWNS) != 0) report(std::string("SKIP unshare: ") + std::strerror(errno));
      std::ofstream("/proc/self/setgroups") << "deny";
      std::ofstream("/proc/self/uid_map") << uid << " " << uid << " 1\n";
      std::ofstream("/proc/self/gid_map") << gid << " " << gid << " 1\n";
    }
    // Keep the mount to this namespace, then put the small file system on the folder.
    if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0)
      report("SKIP mount private: " + std::string(std::strerror(errno)));
    const std::string size = "size=" + std::to_string(bytes);
    if (::mount("glint-test", folder.c_str(), "tmpfs", 0, size.c_str()) != 0)
      report("SKIP mount tmpfs: " + std::string(std::strerror(errno)));
    std::string result;
    try {
      result = body();
    } catch (const std::exception& e) {
      result = std::string("unexpected exception: ") + e.what();
    }
    report(result);
  }
  ::close(out[1]);
  std::string text;
  char buf[512];
  for (ssize_t n; (n = ::read(out[0], buf, sizeof(buf))) > 0;) text.append(buf, static_cast<size_t>(n));
  ::close(out[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  fs::remove_all(folder);
  if (!WIFEXITED(status)) return "child did not exit normally: " + text;
  return text;
}

// The end of a RunOnSmallTmpfs body: prints what happened, returns the failures.
std::string Finish(const std::ostringstream& fail, const char* what, int64_t frames, const std::string& error) {
  std::printf("%s after %lld frames: %s\n", what, static_cast<long long>(frames), error.c_str());
  std::fflush(stdout);
  return fail.str();
}

// The test's verdict on a RunOnSmallTmpfs result.
void ExpectChildPassed(const std::string& result) {
  if (result.rfind("SKIP", 0) == 0) GTEST_SKIP() << result;
  EXPECT_EQ(result, "");
}

TEST(Recorder, FullDiskThrowsNamingTheFileAndKeepsEveryEarlierFrameReadable) {
  const std::string mount_point = TempFolder("full");
  const std::string folder = mount_point + "/take";
  const std::string result = RunOnSmallTmpfs(mount_point, 1 << 20, [&]() -> std::string {
    std::ostringstream fail;
    RecorderOptions ro;
    ro.folder = folder;
    ro.camera_names = {"cam0", "cam1"};
    Recorder rec(ro);
    std::string error;
    int64_t k = 0;
    for (; k < 100000 && error.empty(); ++k) {
      for (int c = 0; c < 2 && error.empty(); ++c) {
        try {
          rec.Write(MakeFrame(c, k, 0.01 * k, 7));
        } catch (const Error& e) {
          error = e.what();
        }
      }
    }
    if (error.empty()) return "the 1 MiB disk never filled";
    if (error.find(folder) == std::string::npos || error.find("No space left") == std::string::npos)
      fail << "the error does not name the file and the cause: " << error << "\n";
    // Still full: the next frames fail too, and say so.
    bool threw = false;
    try {
      rec.Write(MakeFrame(0, k + 1, 0.01 * (k + 1), 7));
    } catch (const Error&) {
      threw = true;
    }
    if (!threw) fail << "a write on the full disk did not throw\n";
    // Everything recorded before reads back exactly; nothing of a failed frame is listed.
    const RecordingIndex index = ReadRecordingIndex(folder);
    if (static_cast<int64_t>(index.timestamps.size()) != rec.frames_written())
      fail << index.timestamps.size() << " rows listed, " << rec.frames_written() << " frames written\n";
    for (const FrameTimestamp& row : index.timestamps) {
      const int c = row.camera == "cam0" ? 0 : 1;
      const cv::Mat m = cv::imread(FrameImagePath(folder, row.camera, row.frame, ".pgm"), cv::IMREAD_UNCHANGED);
      const Frame want = MakeFrame(c, row.frame, 0.01 * row.frame, 7);
      if (m.empty() || m.cols != 64 || m.rows != 48 ||
          std::memcmp(m.ptr(0), want.image8().pixels.data(), want.image8().pixels.size()) != 0)
        fail << row.camera << " frame " << row.frame << " does not read back\n";
      if (std::fabs(row.t - want.device_timestamp) > 1e-9) fail << row.camera << " frame " << row.frame << ": t\n";
    }
    return Finish(fail, "full disk", rec.frames_written(), error);
  });
  ExpectChildPassed(result);
}

// The disk fills while a row is appended (the image got the last free page): no partial row stays in
// timestamps.csv or blobs.csv, the frame's image is removed, and the recording reads back whole.
TEST(Recorder, FullDiskWhileAppendingRowsLeavesNoPartialRow) {
  const std::string mount_point = TempFolder("fullcsv");
  const std::string folder = mount_point + "/take";
  const std::string result = RunOnSmallTmpfs(mount_point, 2 << 20, [&]() -> std::string {
    RecorderOptions ro = OneCamera(folder);
    ro.record_blobs = true;
    Recorder rec(ro);
    BlobList blobs;
    Blob2D b;
    b.x = 12.5;
    b.y = 7.25;
    blobs.blobs.assign(3, b);
    // Fill the disk with one-page files, then free one page per frame: each image takes the freed
    // page, until a CSV needs a page of its own and finds none.
    std::vector<std::string> fillers;
    const std::string page(4096, 'x');
    for (int i = 0;; ++i) {
      const std::string path = mount_point + "/filler" + std::to_string(i);
      std::ofstream f(path, std::ios::binary);
      f << page;
      f.flush();
      if (!f) break;  // the disk is full (this one is partial and stays)
      fillers.push_back(path);
    }
    std::string error;
    int64_t k = 0;
    for (; error.empty() && !fillers.empty(); ++k) {
      fs::remove(fillers.back());
      fillers.pop_back();
      try {
        rec.Write(MakeFrame(0, k, 0.01 * k, 9), &blobs);
      } catch (const Error& e) {
        error = e.what();
      }
    }
    std::ostringstream fail;
    if (error.find(".csv") == std::string::npos) fail << "expected a CSV append to fail, got: '" << error << "'\n";
    if (fs::exists(FrameImagePath(folder, "cam0", k - 1, ".pgm"))) fail << "the failed frame's image is still there\n";
    const RecordingIndex index = ReadRecordingIndex(folder);
    if (static_cast<int64_t>(index.timestamps.size()) != rec.frames_written())
      fail << index.timestamps.size() << " rows listed, " << rec.frames_written() << " frames written\n";
    if (static_cast<int64_t>(index.cameras[0].frames.size()) != rec.frames_written())
      fail << index.cameras[0].frames.size() << " images, " << rec.frames_written() << " frames written\n";
    for (const FrameTimestamp& row : index.timestamps)
      if (std::fabs(row.t - 0.01 * row.frame) > 1e-9) fail << "frame " << row.frame << ": t " << row.t << "\n";
    for (const char* csv : {kRecordingTimestampsFile, kRecordingBlobsFile}) {
      std::ifstream in((fs::path(folder) / csv).string(), std::ios::binary);
      const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (text.empty() || text.back() != '\n') fail << csv << " ends with a partial row\n";
      const auto rows = std::count(text.begin(), text.end(), '\n') - 1;
      const int64_t per_frame = std::string(csv) == kRecordingBlobsFile ? 3 : 1;
      if (rows != per_frame * rec.frames_written()) fail << csv << ": " << rows << " rows\n";
    }
    return Finish(fail, "rows full", rec.frames_written(), error);
  });
  ExpectChildPassed(result);
}

TEST(Playback, FramesOfTheWrongSizeAreSkippedCountedAndReported) {
  const std::string folder = TempFolder("size");
  {
    Recorder rec(OneCamera(folder));
    for (int k = 0; k < 6; ++k) {
      Frame f = MakeFrame(0, k, 0.01 * k, 3);
      if (k == 2 || k == 4) f.image = Image8(32, 24, 9);  // a camera that changed its size mid-take
      rec.Write(f);
    }
  }
  for (bool preload : {false, true}) {
    PlaybackSourceOptions po;
    po.folder = folder;
    po.camera = "cam0";
    po.preload = preload;
    PlaybackSource source(po);
    ASSERT_TRUE(source.Start()) << source.last_error();
    std::vector<int64_t> ids;
    while (auto f = source.Grab(1.0)) {
      EXPECT_EQ(f->width(), 64);
      EXPECT_EQ(f->height(), 48);
      ids.push_back(f->frame_id);
    }
    EXPECT_EQ(ids, (std::vector<int64_t>{0, 1, 3, 5}));
    EXPECT_EQ(source.state(), SourceState::kEnded);
    EXPECT_EQ(source.wrong_size_frames(), 2);
    EXPECT_EQ(source.Stats().incomplete, 2);
    EXPECT_EQ(source.Stats().frames, 4);
    EXPECT_NE(source.last_error().find("000004.pgm: 32x24, expected 64x48"), std::string::npos) << source.last_error();
  }
  // The size the rig gives wins over the first frame's.
  PlaybackSourceOptions po;
  po.folder = folder;
  po.camera = "cam0";
  po.width = 32;
  po.height = 24;
  PlaybackSource source(po);
  ASSERT_TRUE(source.Start());
  std::vector<int64_t> ids;
  while (auto f = source.Grab(1.0)) ids.push_back(f->frame_id);
  EXPECT_EQ(ids, (std::vector<int64_t>{2, 4}));
  po.width = 0;
  EXPECT_NE(po.Check().find("width/height"), std::string::npos);
  fs::remove_all(folder);
}

// A blob-only recording (rig.json, timestamps.csv, blobs.csv; no images): every frame of the camera
// is delivered with its recorded blobs as detected upstream and no image, also a frame without blobs
// (its timestamps.csv row), and the rig's image size does not reject the image-less frames.
TEST(Playback, ABlobOnlyRecordingDeliversItsRecordedBlobs) {
  const fs::path folder = TempFolder("blob_only");
  fs::create_directories(folder);
  Rig rig;
  for (const char* name : {"cam0", "cam1"}) {
    Camera cam;
    cam.name = name;
    cam.intrinsics.width = 640;
    cam.intrinsics.height = 480;
    rig.cameras.push_back(cam);
  }
  WriteRig((folder / "rig.json").string(), rig);
  std::ofstream(folder / "timestamps.csv") << "camera,frame,t\ncam0,0,0.0\ncam0,1,0.01\ncam0,2,0.02\ncam1,0,0.0\n";
  std::ofstream(folder / "blobs.csv") << "camera,frame,x,y,area,peak\ncam0,0,10.5,20.25,7,200\ncam0,0,30,40,9,180\n"
                                         "cam1,0,1,2,3,4\ncam0,2,50,60,5,150\n";
  PlaybackSourceOptions po;
  po.folder = folder.string();
  po.camera = "cam0";
  po.width = 640;
  po.height = 480;
  PlaybackSource source(po);
  ASSERT_TRUE(source.Start()) << source.last_error();
  std::vector<int64_t> ids;
  std::vector<size_t> counts;
  while (auto f = source.Grab(1.0)) {
    ids.push_back(f->frame_id);
    ASSERT_TRUE(f->blobs) << "frame " << f->frame_id;
    EXPECT_EQ(f->width(), 0);  // no image
    counts.push_back(f->blobs->blobs.size());
    if (f->frame_id == 0) {
      EXPECT_DOUBLE_EQ(f->blobs->blobs[0].x, 10.5);
      EXPECT_DOUBLE_EQ(f->blobs->blobs[0].y, 20.25);
      EXPECT_DOUBLE_EQ(f->device_timestamp, 0.0);
    }
    if (f->frame_id == 2) EXPECT_DOUBLE_EQ(f->device_timestamp, 0.02);
  }
  EXPECT_EQ(ids, (std::vector<int64_t>{0, 1, 2}));
  EXPECT_EQ(counts, (std::vector<size_t>{2, 0, 1}));
  EXPECT_EQ(source.state(), SourceState::kEnded);
  EXPECT_EQ(source.Stats().incomplete, 0);
  fs::remove_all(folder);
}

TEST(Playback, RealtimePacingFollowsTheRecordedTimestampsAndReplaysAreIdentical) {
  const std::string folder = TempFolder("pace");
  {
    Recorder rec(OneCamera(folder));
    for (int k = 0; k < 10; ++k) rec.Write(MakeFrame(0, k, 3.0 + k * 0.02, 2));  // 50 fps
  }
  PlaybackSourceOptions po;
  po.folder = folder;
  po.camera = "cam0";
  po.realtime = true;
  std::vector<Frame> first;
  for (int replay = 0; replay < 2; ++replay) {
    po.preload = replay == 1;
    PlaybackSource source(po);
    ASSERT_TRUE(source.Start()) << source.last_error();
    const double t0 = MonotonicNow();
    std::vector<Frame> got;
    while (auto f = source.Grab(1.0)) got.push_back(*f);
    const double elapsed = MonotonicNow() - t0;
    // 9 periods of 20 ms: never early; late only by what the shared machine's scheduler adds.
    EXPECT_GT(elapsed, 0.175);
    EXPECT_LT(elapsed, 0.18 + 0.15);
    ASSERT_EQ(got.size(), 10u);
    for (size_t i = 1; i < got.size(); ++i) {
      const double since_first = got[i].host_timestamp - got[0].host_timestamp;
      EXPECT_GT(since_first, 0.02 * i - 0.002) << "frame " << i << " early";
      EXPECT_LT(since_first, 0.02 * i + 0.15) << "frame " << i << " late";
    }
    if (replay == 0) {
      first = got;
    } else {
      for (size_t i = 0; i < got.size(); ++i) {
        EXPECT_EQ(got[i].frame_id, first[i].frame_id);
        EXPECT_EQ(got[i].device_timestamp, first[i].device_timestamp);
        EXPECT_TRUE(got[i].image8().pixels == first[i].image8().pixels);
      }
    }
  }
  po.camera = "cam9";
  PlaybackSource missing(po);
  EXPECT_FALSE(missing.Start());
  EXPECT_NE(missing.last_error().find("cam9"), std::string::npos);
  fs::remove_all(folder);
}

}  // namespace
}  // namespace glint::capture
