#include "live/live_pipeline.h"

#include <csignal>
#include <filesystem>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include "capture/image_io.h"
#include "capture/playback_source.h"
#include "capture/synthetic/recording_writer.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/scenes.h"
#include "capture/synthetic/sequence.h"
#include "core/recording.h"
#include "reconstruct/pipeline.h"
#include "tests/live/fake_camera.h"
#include "tests/reconstruct/test_scene.h"

namespace glint::live {
namespace {

namespace fs = std::filesystem;
using testing::FakeCamera;
using testing::FakeCameraScript;

std::string TempFolder(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("glint_live_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

// Collects the pipeline's one-line messages.
struct Messages {
  std::mutex mutex;
  std::vector<std::string> lines;
  int Count(const std::string& a, const std::string& b = "") {
    std::lock_guard<std::mutex> lock(mutex);
    int n = 0;
    for (const auto& l : lines) n += l.find(a) != std::string::npos && l.find(b) != std::string::npos ? 1 : 0;
    return n;
  }
  void Attach(LivePipeline& p) {
    p.SetMessageHandler([this](const std::string& l) {
      std::lock_guard<std::mutex> lock(mutex);
      lines.push_back(l);
    });
  }
};

// ---- Replays of a rendered recording ------------------------------------------------------------

class LiveReplay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = TempFolder("replay");
    rig_ = reconstruct::testing::SmallImageRig();  // 4 x 640x512
    synthetic::SceneOptions so;
    so.duration = 1.0;
    const synthetic::Scene scene = synthetic::MakeScene("walker", so);  // the left ankle is hidden from 0.8 s
    synthetic::SequenceOptions seq;
    seq.rate_hz = 120;
    seq.threads = 2;
    synthetic::RenderNoiseOptions noise;
    noise.seed = 11;
    synthetic::RecordingWriterOptions writer;
    writer.write_truth = false;
    synthetic::WriteSyntheticRecording(
        folder_, scene, rig_, seq, synthetic::TruthForScene(scene, seq.rate_hz), noise, writer);
  }
  static void TearDownTestSuite() { fs::remove_all(folder_); }

  static std::vector<std::unique_ptr<capture::CameraSource>> Sources(bool realtime) {
    const RecordingIndex index = ReadRecordingIndex(folder_);
    std::vector<std::unique_ptr<capture::CameraSource>> sources;
    for (int c = 0; c < rig_.NumCameras(); ++c) {
      capture::PlaybackSourceOptions po;
      po.folder = folder_;
      po.camera = rig_.cameras[c].name;
      po.camera_index = c;
      po.realtime = realtime;
      po.preload = realtime;
      sources.push_back(std::make_unique<capture::PlaybackSource>(po, index));
    }
    return sources;
  }

  static LivePipelineOptions Lossless(predict::FillMethod fill) {
    LivePipelineOptions o;
    o.lossless = true;
    o.grouper.mode = capture::FrameGrouperOptions::Mode::kFrameId;  // recorded frame indices, as the offline grouping
    o.fill.method = fill;
    return o;
  }

  static Trajectories Offline() {
    reconstruct::PipelineOptions po;
    po.blobs.use_recorded = false;
    po.rate_hz = 120.0;
    return reconstruct::ReconstructRecording(po, rig_, folder_, nullptr);
  }

  static std::string folder_;
  static Rig rig_;
};
std::string LiveReplay::folder_;
Rig LiveReplay::rig_;

TEST_F(LiveReplay, AsFastAsPossibleWithoutDropsGivesTheOfflineResult) {
  const Trajectories offline = Offline();
  ASSERT_GE(offline.NumMarkers(), 7);
  LivePipeline pipeline(Lossless(predict::FillMethod::kNone), rig_, Sources(false));
  int64_t sunk = 0;
  pipeline.AddSink([&](const LiveFrame& f) {
    ++sunk;
    EXPECT_GE(f.capture_host_time, 0.0);
  });
  const LiveStats stats = pipeline.Run();
  const Trajectories live = pipeline.Collected();
  EXPECT_EQ(stats.sets_dropped, 0);
  EXPECT_EQ(stats.frames_skipped, 0);
  for (const auto& c : stats.cameras) EXPECT_EQ(c.queue_dropped, 0) << c.name;
  EXPECT_EQ(stats.frames_output, offline.NumFrames());
  EXPECT_EQ(sunk, offline.NumFrames());
  EXPECT_EQ(stats.grouper.complete_sets, offline.NumFrames());
  ASSERT_EQ(live.NumFrames(), offline.NumFrames());
  ASSERT_EQ(live.Labels(), offline.Labels());
  EXPECT_TRUE(live == offline);  // every sample, positions compared exactly
  EXPECT_EQ(stats.end_to_end.count(), offline.NumFrames());
  EXPECT_GT(stats.end_to_end.Quantile(0.5), 0.0);
}

TEST_F(LiveReplay, CausalFillingOnlyAddsPredictedSamplesWhereTheOfflineResultIsMissing) {
  const Trajectories offline = Offline();
  LivePipeline pipeline(Lossless(predict::kBestCausal), rig_, Sources(false));
  int predicted_in_sink = 0;
  pipeline.AddSink([&](const LiveFrame& f) {
    for (const LiveMarker& m : f.markers) predicted_in_sink += m.predicted ? 1 : 0;
  });
  pipeline.Run();
  const Trajectories live = pipeline.Collected();
  ASSERT_EQ(live.Labels(), offline.Labels());
  ASSERT_EQ(live.NumFrames(), offline.NumFrames());
  int64_t predicted = 0;
  for (int f = 0; f < live.NumFrames(); ++f) {
    for (int m = 0; m < live.NumMarkers(); ++m) {
      const Sample& a = live.At(f, m);
      const Sample& b = offline.At(f, m);
      if (b.Valid()) {
        EXPECT_EQ(a.provenance, Provenance::kMeasured);
        EXPECT_EQ(a.position, b.position);
      } else if (a.Valid()) {
        EXPECT_EQ(a.provenance, Provenance::kPredicted);
        EXPECT_EQ(a.method, static_cast<uint8_t>(predict::kBestCausal));
        EXPECT_TRUE(a.position.allFinite());
        ++predicted;
      }
    }
  }
  EXPECT_GT(predicted, 12);  // the walker's hidden ankle (0.2 s of it) at least
  EXPECT_GE(predicted_in_sink, predicted);
}

TEST_F(LiveReplay, RealTimeReplayKeepsUpAndRecordsWhatItSaw) {
  const std::string rec = TempFolder("record");
  LivePipelineOptions o = Lossless(predict::kBestCausal);
  o.lossless = false;
  o.record_folder = rec;
  o.status_interval = 0.25;
  LivePipeline pipeline(o, rig_, Sources(true));
  int statuses = 0;
  pipeline.SetStatusHandler([&](const LiveStats& s) {
    ++statuses;
    EXPECT_FALSE(FormatStatusLine(s).empty());
  });
  int64_t first = -1, last = -1;
  pipeline.AddSink([&](const LiveFrame& f) {
    if (first < 0) first = f.frame_index;
    last = f.frame_index;
  });
  const LiveStats stats = pipeline.Run();
  const int64_t frames = 120;
  // Every instant from the first output to the last is output or skipped (a set dropped there is
  // skipped too, and counted in sets_dropped as well: under load their sum passed 120, 138 once).
  ASSERT_GE(first, 0);
  EXPECT_EQ(stats.frames_output + stats.frames_skipped, last - first + 1);
  EXPECT_LE(last - first + 1, frames);
  EXPECT_GT(stats.frames_output, frames / 2);
  EXPECT_GE(statuses, 2);  // 1 s of footage
  EXPECT_TRUE(stats.recording);
  // The first output is reported: when it came and its latency, one of the run's.
  EXPECT_GE(stats.first_output_after, 0.0);
  EXPECT_LT(stats.first_output_after, 1.0);
  EXPECT_GT(stats.first_latency, 0.0);
  EXPECT_LE(stats.first_latency, stats.end_to_end.max());
  EXPECT_GT(stats.end_to_end_first_second.count(), 0);
  EXPECT_LE(stats.end_to_end_first_second.count(), stats.end_to_end.count());
  EXPECT_NE(FormatRunSummary(stats).find("first output "), std::string::npos);
  // And the first sets once every camera's clock model had settled, a few frames later.
  EXPECT_GE(stats.settled_after, stats.first_output_after);
  EXPECT_LT(stats.settled_after, 1.0);
  EXPECT_GT(stats.first_settled_latency, 0.0);
  EXPECT_GT(stats.end_to_end_settled_second.count(), 0);
  EXPECT_NEAR(stats.frame_period, 1.0 / 120.0, 1e-12);
  EXPECT_NE(FormatRunSummary(stats).find("clock models settled (10 frames per camera)"), std::string::npos);
  // The recording reads back with every frame and its blobs.
  const RecordingIndex index = ReadRecordingIndex(rec);
  ASSERT_EQ(index.cameras.size(), 4u);
  for (const auto& c : index.cameras) EXPECT_EQ(static_cast<int64_t>(c.frames.size()), frames) << c.name;
  EXPECT_TRUE(index.has_blobs);
  fs::remove_all(rec);
}

// ---- Scripted cameras: drops and faults ---------------------------------------------------------

Rig SmallRig(int cameras) {
  synthetic::RingLayoutOptions ring;
  ring.num_cameras = cameras;
  ring.width = 64;
  ring.height = 64;
  ring.focal_length = 50;
  return synthetic::MakeRingRig(ring);
}

std::vector<std::unique_ptr<capture::CameraSource>> Fakes(const std::vector<FakeCameraScript>& scripts) {
  std::vector<std::unique_ptr<capture::CameraSource>> out;
  for (const auto& s : scripts) out.push_back(std::make_unique<FakeCamera>(s));
  return out;
}

LivePipelineOptions FakeOptions() {
  LivePipelineOptions o;
  o.grouper.mode = capture::FrameGrouperOptions::Mode::kFrameId;
  o.fill.method = predict::FillMethod::kNone;
  o.detector.threshold = 100;
  o.lossless = true;  // deterministic counts; the tests of drops and stalls switch it off
  return o;
}

TEST(LivePipeline, SlowOutputDropsWholeSetsAndTheQueuesStayBounded) {
  FakeCameraScript s;
  s.frames = 400;
  s.rate_hz = 1000;  // 0.4 s
  LivePipelineOptions o = FakeOptions();
  o.lossless = false;
  o.set_queue_capacity = 3;
  o.camera_queue_capacity = 2;
  LivePipeline pipeline(o, SmallRig(3), Fakes({s, s, s}));
  std::vector<int64_t> indices;
  pipeline.AddSink([&](const LiveFrame& f) {
    indices.push_back(f.frame_index);
    std::this_thread::sleep_for(std::chrono::milliseconds(3));  // an output far slower than the cameras
  });
  const LiveStats stats = pipeline.Run();
  EXPECT_GT(stats.sets_dropped, 100);
  EXPECT_EQ(stats.frames_output, static_cast<int64_t>(indices.size()));
  // Every set is either output or dropped whole; sets come out in order.
  EXPECT_EQ(stats.frames_output + stats.sets_dropped, stats.grouper.sets);
  for (size_t i = 1; i < indices.size(); ++i) EXPECT_GT(indices[i], indices[i - 1]);
  // Instants that never came out (sets dropped, or no camera frame got through) are counted as skipped.
  EXPECT_EQ(stats.frames_output + stats.frames_skipped, indices.back() - indices.front() + 1);
  // Bounded memory: the queues never held more than their capacity.
  EXPECT_LE(stats.sets_waiting_max, 3);
  EXPECT_GE(stats.sets_waiting_max, 1);
  EXPECT_LE(stats.frames_waiting_max, 2 * 3);
  int64_t grabbed = 0, queue_dropped = 0;
  for (const auto& c : stats.cameras) grabbed += c.frames, queue_dropped += c.queue_dropped;
  EXPECT_EQ(grabbed, 3 * 400);
  EXPECT_EQ(stats.grouper.frames + queue_dropped, grabbed);
  // The file has a row per instant from the first to the last output; dropped instants are missing.
  const Trajectories t = pipeline.Collected();
  EXPECT_EQ(t.NumFrames(), indices.back() - indices.front() + 1);
}

TEST(LivePipeline, ACameraThatDisconnectsIsReportedAndTheOthersGoOn) {
  FakeCameraScript s;
  s.frames = 80;
  FakeCameraScript gone = s;
  gone.disconnect_after = 20;
  LivePipeline pipeline(FakeOptions(), SmallRig(3), Fakes({s, gone, s}));
  Messages messages;
  messages.Attach(pipeline);
  std::vector<int> cameras_after;
  pipeline.AddSink([&](const LiveFrame& f) {
    if (f.frame_index >= 30) cameras_after.push_back(f.cameras);
  });
  const LiveStats stats = pipeline.Run();
  EXPECT_EQ(messages.Count("camera cam1", "disconnected: device unplugged"), 1);
  EXPECT_EQ(stats.cameras[1].state, capture::SourceState::kDisconnected);
  EXPECT_EQ(stats.cameras[1].frames, 20);
  ASSERT_EQ(cameras_after.size(), 50u);
  for (int n : cameras_after) EXPECT_EQ(n, 2);
}

// Issue 17: an exception escaping a camera's source (an OpenCV error on an image whose header declares
// 100000x100000) took the whole process down; now that camera fails in one line and the rest go on.
TEST(LivePipeline, ACameraWhoseSourceThrowsFailsInOneLineAndTheOthersGoOn) {
  FakeCameraScript s;
  s.frames = 80;
  FakeCameraScript throws = s;
  throws.throw_at = 20;
  LivePipeline pipeline(FakeOptions(), SmallRig(3), Fakes({s, throws, s}));
  Messages messages;
  messages.Attach(pipeline);
  int frames_after = 0;
  pipeline.AddSink([&](const LiveFrame& f) {
    if (f.frame_index >= 30) {
      ++frames_after;
      EXPECT_EQ(f.cameras, 2);
    }
  });
  const LiveStats stats = pipeline.Run();
  EXPECT_EQ(messages.Count("camera cam1: failed: scripted exception from the source"), 1);
  EXPECT_EQ(stats.cameras[1].state, capture::SourceState::kFailed);
  EXPECT_EQ(stats.cameras[1].frames, 20);
  EXPECT_EQ(frames_after, 50);
}

TEST(LivePipeline, FramesOfTheWrongSizeAreRejectedAndCountedInOneLine) {
  FakeCameraScript s;
  s.frames = 50;
  FakeCameraScript odd = s;
  odd.wrong_size_from = 10;
  odd.wrong_size_to = 25;
  LivePipeline pipeline(FakeOptions(), SmallRig(3), Fakes({s, s, odd}));
  Messages messages;
  messages.Attach(pipeline);
  const LiveStats stats = pipeline.Run();
  EXPECT_EQ(stats.cameras[2].wrong_size, 15);
  EXPECT_EQ(stats.cameras[0].wrong_size, 0);
  EXPECT_EQ(messages.Count("camera cam2: frame 10 is 32x32 but the rig says 64x64"), 1);
  EXPECT_EQ(messages.Count("wrong size"), 1);
  EXPECT_EQ(stats.frames_output, 50);
  EXPECT_EQ(stats.grouper.missing, 15);
}

// A lossless replay loses nothing to scheduling: one camera held up (here 0.3 s after its 10th frame,
// below the stall timeout) while the others replay their whole take ahead of it. With sets waiting at
// most 600 periods for it, its frames 10 to ~900 came late and were lost (as a camera thread
// descheduled on a loaded machine lost up to 1305 of 1320 in LivePipelineRefinedRig).
TEST(LivePipeline, ALosslessReplayWaitsForACameraThatFellBehind) {
  FakeCameraScript s;
  s.frames = 1500;
  FakeCameraScript held = s;
  held.stall_after = 10;
  held.stall_for = 0.3;
  LivePipeline pipeline(FakeOptions(), SmallRig(3), Fakes({s, held, s}));
  const LiveStats stats = pipeline.Run();
  EXPECT_EQ(stats.cameras[1].frames, 1500);
  EXPECT_EQ(stats.grouper.late, 0);
  EXPECT_EQ(stats.grouper.missing, 0);
  EXPECT_EQ(stats.grouper.complete_sets, 1500);
  EXPECT_EQ(stats.frames_output, 1500);
}

TEST(LivePipeline, AStalledCameraIsReportedAndTheGrouperGoesOn) {
  FakeCameraScript s;
  s.frames = 100;
  s.rate_hz = 200;  // 0.5 s
  FakeCameraScript stall = s;
  stall.stall_after = 10;
  LivePipelineOptions o = FakeOptions();
  o.lossless = false;
  o.grouper.max_delay_frames = 20;  // 0.1 s: scheduling delays on a busy machine do not split sets
  o.grouper.lag_window = 0;         // (every set waits that long: the wait is not adapted)
  o.stall_timeout = 0.1;
  o.duration = 3.0;  // a stalled camera keeps streaming: the run ends at the duration
  LivePipeline pipeline(o, SmallRig(3), Fakes({s, stall, s}));
  Messages messages;
  messages.Attach(pipeline);
  std::atomic<bool> stop{false};
  int64_t outputs = 0;
  pipeline.AddSink([&](const LiveFrame& f) {
    ++outputs;
    if (f.frame_index >= 75) stop = true;  // sets go on coming out without camera 1
  });
  const LiveStats stats = pipeline.Run(&stop);
  EXPECT_EQ(messages.Count("camera cam1: no frame for", "stalled"), 1);
  EXPECT_TRUE(stats.cameras[1].stalled);
  EXPECT_EQ(stats.cameras[1].frames, 10);
  EXPECT_GE(outputs, 76);
  EXPECT_GE(stats.grouper.after_last, 66);  // it never delivered again
  EXPECT_LT(stats.elapsed, 2.5);
}

// A stalled camera adds no latency to the sets without it, and rejoins when it delivers again.
// `grouper.inactive_after_frames` 0: only the stall report (stall_timeout) stops the waiting.
void ExpectNoWaitingForAStalledCamera(double inactive_after_frames) {
  FakeCameraScript s;
  s.frames = 200;
  s.rate_hz = 200;  // 1 s
  FakeCameraScript stall = s;
  stall.stall_after = 20;  // from 0.1 s
  stall.stall_for = 0.45;  // to 0.55 s, then its backlog comes at once (late) and it catches up
  LivePipelineOptions o = FakeOptions();
  o.lossless = false;
  o.grouper.max_delay_frames = 20;  // 0.1 s: a set that waited for the missing camera would show it
  o.grouper.lag_window = 0;         // and scheduling delays on a busy machine do not split sets
  o.stall_timeout = 0.1;
  o.grouper.inactive_after_frames = inactive_after_frames;
  // Room for the sets released at once when the camera is given up and for a starved output thread
  // (CI runs two test processes on two cores): this test is about not waiting, not about dropping.
  o.set_queue_capacity = 64;
  LivePipeline pipeline(o, SmallRig(3), Fakes({s, stall, s}));
  Messages messages;
  messages.Attach(pipeline);
  std::vector<std::pair<int64_t, double>> latency;  // frame index, s
  std::vector<int> cameras(s.frames, 0);
  pipeline.AddSink([&](const LiveFrame& f) {
    latency.emplace_back(f.frame_index, capture::MonotonicNow() - f.capture_host_time);
    if (f.frame_index >= 0 && f.frame_index < s.frames) cameras[f.frame_index] = f.cameras;
  });
  const LiveStats stats = pipeline.Run();
  // Without the camera: instants from 0.3 s (well after the stall report at 0.2 s) to 0.5 s.
  std::vector<double> without;
  for (const auto& [index, l] : latency)
    if (index >= 60 && index < 100) without.push_back(l);
  ASSERT_GE(without.size(), 30u);
  std::sort(without.begin(), without.end());
  // Waiting for it would be >= 0.1 s each (max_delay_frames); the median is far below that.
  EXPECT_LT(without[without.size() / 2], 0.03);
  EXPECT_EQ(cameras[80], 2);
  // Back: from 0.7 s on, it is in the sets again.
  int with_it = 0;
  for (int k = 140; k < 190; ++k) with_it += cameras[k] == 3 ? 1 : 0;
  EXPECT_GE(with_it, 45);
  EXPECT_EQ(messages.Count("camera cam1: frames again"), 1);
  EXPECT_EQ(stats.cameras[1].frames, 200);
  EXPECT_LE(stats.sets_dropped, 3);
}

TEST(LivePipeline, SetsDoNotWaitForAStalledCameraOnceReportedAndItRejoins) { ExpectNoWaitingForAStalledCamera(0.0); }

TEST(LivePipeline, SetsDoNotWaitForASilentCameraAndItRejoins) { ExpectNoWaitingForAStalledCamera(8.0); }

TEST(LivePipeline, ACameraThatFailsToStartIsReported) {
  FakeCameraScript s;
  s.frames = 30;
  FakeCameraScript bad = s;
  bad.fail_start = true;
  LivePipeline pipeline(FakeOptions(), SmallRig(3), Fakes({bad, s, s}));
  Messages messages;
  messages.Attach(pipeline);
  const LiveStats stats = pipeline.Run();
  EXPECT_EQ(messages.Count("camera cam0 (fake): failed: no such device"), 1);
  EXPECT_EQ(stats.cameras[0].state, capture::SourceState::kFailed);
  EXPECT_EQ(stats.frames_output, 30);
}

// A live camera may begin sending well after its acquisition started (Aravis's fake camera: up to
// 100 ms). The run begins once every camera has sent its first frame: no set goes out before a
// camera's first frame (each would have waited for it), and the frames of the cameras that were
// sending meanwhile are set aside, counted as before the run.
TEST(LivePipeline, TheRunBeginsWhenEveryLiveCameraHasSentItsFirstFrame) {
  FakeCameraScript s;
  s.frames = 80;
  s.rate_hz = 200;
  s.free_running = true;
  FakeCameraScript late = s;
  late.first_after = 0.1;  // 20 periods
  LivePipelineOptions o = FakeOptions();
  o.lossless = false;
  o.frame_rate = 200;
  o.grouper.mode = capture::FrameGrouperOptions::Mode::kTimestamp;
  LivePipeline pipeline(o, SmallRig(2), Fakes({s, late}));
  const LiveStats stats = pipeline.Run();
  // (A frame of the other camera may come just before the late one's first, less than a period apart.)
  EXPECT_LE(stats.grouper.before_first, 1);
  EXPECT_GE(stats.cameras[0].before_run, 10);
  EXPECT_LE(stats.cameras[1].before_run, 1);
  for (const LiveCameraStats& c : stats.cameras) EXPECT_EQ(c.frames + c.before_run, 80) << c.name;
}

TEST(LivePipeline, ARecorderThatThrowsStopsRecordingAndKeepsWhatWasRecorded) {
  const std::string rec = TempFolder("full");
  FakeCameraScript s;
  s.frames = 120;
  LivePipelineOptions o = FakeOptions();
  o.record_folder = rec;
  LivePipeline pipeline(o, SmallRig(2), Fakes({s, s}));
  Messages messages;
  messages.Attach(pipeline);
  // A full disk: files may not grow beyond 8 kB (an image is 4 kB, blobs.csv outgrows it after some
  // 25 frames). The write fails with EFBIG instead of a signal.
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 8192;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  const LiveStats stats = pipeline.Run();
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);

  EXPECT_EQ(stats.frames_output, 120);  // live processing went on
  EXPECT_FALSE(stats.recording);
  EXPECT_FALSE(stats.recording_error.empty());
  EXPECT_EQ(messages.Count("recording stopped:", "stay readable"), 1);
  int64_t recorded = 0;
  for (const auto& c : stats.cameras) recorded += c.recorded;
  EXPECT_GT(recorded, 10);
  EXPECT_LT(recorded, 2 * 120);
  // Every frame listed in the recording reads back complete.
  const RecordingIndex index = ReadRecordingIndex(rec);
  int64_t listed = 0;
  for (const auto& cam : index.cameras) {
    for (int64_t f : cam.frames) {
      const std::string path = FrameImagePath(rec, cam.name, f, cam.extension);
      const capture::GrayImage img = capture::ReadGrayImage(path);  // throws for an unreadable image
      EXPECT_EQ(img.Width(), 64) << path;
      EXPECT_EQ(img.Height(), 64) << path;
      ++listed;
    }
  }
  EXPECT_GE(listed, recorded);
  fs::remove_all(rec);
}

TEST(LivePipeline, ASinkThatThrowsIsSwitchedOffAndTheOthersGoOn) {
  FakeCameraScript s;
  s.frames = 20;
  LivePipeline pipeline(FakeOptions(), SmallRig(2), Fakes({s, s}));
  Messages messages;
  messages.Attach(pipeline);
  int bad_calls = 0, good_calls = 0;
  pipeline.AddSink([&](const LiveFrame&) {
    ++bad_calls;
    throw Error("network is unreachable");
  });
  pipeline.AddSink([&](const LiveFrame&) { ++good_calls; });
  pipeline.Run();
  EXPECT_EQ(bad_calls, 1);
  EXPECT_EQ(good_calls, 20);
  EXPECT_EQ(messages.Count("output 0 failed", "network is unreachable"), 1);
}

TEST(LivePipeline, BadConfigurationIsAClearError) {
  FakeCameraScript s;
  EXPECT_THROW(LivePipeline(FakeOptions(), SmallRig(3), Fakes({s, s})), Error);
  LivePipelineOptions o = FakeOptions();
  o.set_queue_capacity = 0;
  try {
    LivePipeline p(o, SmallRig(2), Fakes({s, s}));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("set_queue_capacity"), std::string::npos);
  }
}

}  // namespace
}  // namespace glint::live
