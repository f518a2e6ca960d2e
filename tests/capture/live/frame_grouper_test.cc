#include "capture/frame_grouper.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"

namespace glint::capture {
namespace {

struct TimedFrame {
  int camera;
  int64_t k;  // true instant index (also used as the frame id)
  double device_t, host_t;
};

// Cameras exposing at k / rate (true time), camera c's clock reads offset_c + (1 + drift_c) t, and
// frames reach the host after latency + uniform jitter. Drops: (camera, k) pairs for which `drop`
// is true. Returned in host arrival order.
std::vector<TimedFrame> Streams(int cameras,
                                int frames,
                                double rate,
                                const std::vector<double>& offset,
                                const std::vector<double>& drift,
                                double latency,
                                double jitter,
                                uint32_t seed,
                                const std::function<bool(int, int64_t)>& drop) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, jitter);
  std::vector<TimedFrame> out;
  for (int64_t k = 0; k < frames; ++k) {
    const double t = 100.0 + k / rate;
    for (int c = 0; c < cameras; ++c) {
      const double host = t + latency + u(rng);
      if (drop(c, k)) continue;
      out.push_back({c, k, offset[c] + (1.0 + drift[c]) * t, host});
    }
  }
  std::stable_sort(
      out.begin(), out.end(), [](const TimedFrame& a, const TimedFrame& b) { return a.host_t < b.host_t; });
  return out;
}

BlobList OneBlob(double x) {
  BlobList b;
  b.blobs.push_back(Blob2D{});
  b.blobs[0].x = x;
  return b;
}

TEST(FrameGrouper, GroupsByTimestampWithClockOffsetsDriftJitterAndDrops) {
  const int kCameras = 3, kFrames = 1200;
  const double kRate = 120.0;
  // Offsets of seconds and a 0.1 % drift: after 10 s camera 1's clock is 10 ms (more than a frame) off.
  const std::vector<double> offset = {0.0, 12.5, -3.2};
  const std::vector<double> drift = {0.0, 1e-3, -4e-4};
  auto drop = [](int c, int64_t k) { return (c == 1 && k % 50 == 7) || (c == 2 && k >= 300 && k < 311); };
  const auto frames = Streams(kCameras, kFrames, kRate, offset, drift, 0.002, 0.0015, 7, drop);

  FrameGrouperOptions o;
  o.mode = FrameGrouperOptions::Mode::kTimestamp;
  o.num_cameras = kCameras;
  o.frame_rate = kRate;
  o.inactive_after_frames = 0.0;  // grouping alone, no camera inferred inactive
  FrameGrouper grouper(o);
  std::vector<FrameSet> sets;
  for (const auto& f : frames) {
    grouper.Push(f.camera, f.k, f.device_t, f.host_t, OneBlob(static_cast<double>(f.k)));
    for (auto& s : grouper.Pop()) sets.push_back(std::move(s));
  }
  for (auto& s : grouper.Flush()) sets.push_back(std::move(s));

  ASSERT_EQ(sets.size(), static_cast<size_t>(kFrames));
  int64_t expected_missing = 0;
  for (int64_t k = 0; k < kFrames; ++k)
    for (int c = 0; c < kCameras; ++c) expected_missing += drop(c, k) ? 1 : 0;
  for (size_t i = 0; i < sets.size(); ++i) {
    const FrameSet& s = sets[i];
    EXPECT_EQ(s.index, static_cast<int64_t>(i));
    for (int c = 0; c < kCameras; ++c) {
      const auto& obs = s.cameras[c];
      EXPECT_EQ(obs.present, !drop(c, static_cast<int64_t>(i))) << "set " << i << " camera " << c;
      if (!obs.present) continue;
      EXPECT_EQ(obs.frame_id, static_cast<int64_t>(i)) << "camera " << c << " frame in the wrong set";
      ASSERT_EQ(obs.blobs.blobs.size(), 1u);
      // On the reference clock the instants agree to well within a frame (after the fit settles).
      if (i > 200) {
        EXPECT_NEAR(obs.timestamp, s.timestamp, 1e-3) << "set " << i << " camera " << c;
      }
    }
    if (i > 0) {
      EXPECT_NEAR(s.timestamp - sets[i - 1].timestamp, 1.0 / kRate, 1.5e-3);
    }
  }
  const auto st = grouper.stats();
  EXPECT_EQ(st.sets, kFrames);
  EXPECT_EQ(st.missing, expected_missing);
  EXPECT_EQ(st.late, 0);
  EXPECT_EQ(st.duplicates, 0);
  // Clock estimates against the reference camera: t_ref = -offset/(1+drift) + t_c / (1 + drift).
  for (int c = 1; c < kCameras; ++c) {
    const ClockEstimate e = grouper.Clock(c);
    const double want_drift = 1.0 / (1.0 + drift[c]) - 1.0;
    // Limited by the arrival jitter over the 5 s fit window (about 1.5e-5 standard deviation here).
    EXPECT_NEAR(e.drift, want_drift, 6e-5) << "camera " << c;
    const double t_c = offset[c] + (1.0 + drift[c]) * 105.0;  // camera c's reading at true time 105 s
    EXPECT_NEAR(e.offset + (1.0 + e.drift) * t_c, 105.0, 5e-4) << "camera " << c;
  }
}

TEST(FrameGrouper, LateFramesAreCountedAndDiscarded) {
  FrameGrouperOptions o;
  o.num_cameras = 2;
  o.frame_rate = 100.0;
  o.max_delay_frames = 2.0;
  o.inactive_after_frames = 0.0;  // grouping alone, no camera inferred inactive
  o.lag_window = 0;               // and the fixed wait
  FrameGrouper grouper(o);
  // Both cameras run normally for 20 frames; then camera 1's frame 20 is held back in a queue until
  // camera 0 is 3 frames ahead (its set has been emitted by then: max_delay_frames = 2).
  for (int k = 0; k < 20; ++k) {
    grouper.Push(0, k, k * 0.01, k * 0.01 + 0.001, {});
    grouper.Push(1, k, 3.0 + k * 0.01, k * 0.01 + 0.0012, {});
  }
  for (int k = 20; k < 24; ++k) grouper.Push(0, k, k * 0.01, k * 0.01 + 0.001, {});
  grouper.Push(1, 20, 3.0 + 0.20, 0.2401, {});  // late on the host, its device clock says t = 0.20
  for (int k = 21; k < 24; ++k) grouper.Push(1, k, 3.0 + k * 0.01, k * 0.01 + 0.0012, {});
  for (int k = 24; k < 26; ++k) {
    grouper.Push(0, k, k * 0.01, k * 0.01 + 0.001, {});
    grouper.Push(1, k, 3.0 + k * 0.01, k * 0.01 + 0.0012, {});
  }
  auto sets = grouper.Pop();
  for (auto& s : grouper.Flush()) sets.push_back(std::move(s));
  EXPECT_EQ(grouper.stats().late, 1);
  ASSERT_EQ(sets.size(), 26u);
  EXPECT_FALSE(sets[20].cameras[1].present);
  EXPECT_EQ(sets[20].NumPresent(), 1);
  EXPECT_TRUE(sets[21].cameras[1].present);  // the outlier did not spoil camera 1's clock fit
  EXPECT_EQ(sets[21].cameras[1].frame_id, 21);
  EXPECT_EQ(grouper.stats().missing, 1);
}

TEST(FrameGrouper, TheClocksHaveSettledOnceEveryCameraThatDeliveredHasTenFrames) {
  FrameGrouperOptions o;
  o.num_cameras = 3;  // camera 2 never delivers
  o.frame_rate = 100.0;
  FrameGrouper grouper(o);
  EXPECT_FALSE(grouper.ClockSettled());  // nothing yet
  for (int k = 0; k < kClockSettledFrames; ++k) {
    grouper.Push(0, k, k * 0.01, k * 0.01 + 0.001, {});
    EXPECT_EQ(grouper.ClockSettled(), k + 1 == kClockSettledFrames) << k;
  }
  grouper.Push(1, 0, 5.0, 0.1002, {});  // camera 1 begins: its clock has one frame
  EXPECT_FALSE(grouper.ClockSettled());
  for (int k = 1; k < kClockSettledFrames; ++k) grouper.Push(1, k, 5.0 + k * 0.01, 0.1002 + k * 0.01, {});
  EXPECT_TRUE(grouper.ClockSettled());
}

TEST(FrameGrouper, GroupsByFrameIdForHardwareSyncedCameras) {
  FrameGrouperOptions o;
  o.mode = FrameGrouperOptions::Mode::kFrameId;
  o.num_cameras = 3;
  o.frame_rate = 240.0;
  o.frame_id_offsets = {0, -1000, 0};  // camera 1 started counting earlier
  o.inactive_after_frames = 0.0;       // grouping alone, no camera inferred inactive
  FrameGrouper grouper(o);
  std::vector<FrameSet> sets;
  for (int64_t k = 0; k < 100; ++k) {
    for (int c = 0; c < 3; ++c) {
      if (c == 2 && k >= 40 && k < 45) continue;  // camera 2 stalls
      const int64_t id = c == 1 ? k + 1000 : k;
      // Timestamps are nonsense on purpose (unsynchronised clocks): ids decide.
      grouper.Push(c, id, 5.0 * c + k / 240.0, k / 240.0 + 0.003 * c, OneBlob(static_cast<double>(k)));
    }
    for (auto& s : grouper.Pop()) sets.push_back(std::move(s));
  }
  for (auto& s : grouper.Flush()) sets.push_back(std::move(s));
  ASSERT_EQ(sets.size(), 100u);
  for (size_t i = 0; i < sets.size(); ++i) {
    EXPECT_EQ(sets[i].index, static_cast<int64_t>(i));
    for (int c = 0; c < 3; ++c) {
      if (!sets[i].cameras[c].present) continue;
      EXPECT_EQ(sets[i].cameras[c].blobs.blobs[0].x, static_cast<double>(i));
    }
  }
  EXPECT_EQ(grouper.stats().missing, 5);
  EXPECT_EQ(grouper.stats().complete_sets, 95);
}

// Regression: camera 1 delivers before the reference camera's first frame, and the cameras' clocks
// are far apart (the reference's reads 50 s behind the host's). Grouping used to key camera 1's first
// frames on the host clock and every later frame on the reference clock, so all of them were late.
TEST(FrameGrouper, NonReferenceCameraFirstWithDistantClocks) {
  const int kCameras = 3, kFrames = 240;
  const double kRate = 120.0;
  const std::vector<double> offset = {-50.0, 12.5, -3.2}, drift = {0.0, 0.0, 0.0};
  auto drop = [](int c, int64_t k) { return c == 0 && k < 3; };  // the reference starts 3 frames late
  const auto frames = Streams(kCameras, kFrames, kRate, offset, drift, 0.002, 0.0015, 11, drop);
  ASSERT_NE(frames.front().camera, 0);
  FrameGrouperOptions o;
  o.num_cameras = kCameras;
  o.frame_rate = kRate;
  o.inactive_after_frames = 0.0;  // grouping alone, no camera inferred inactive
  FrameGrouper grouper(o);
  std::vector<FrameSet> sets;
  for (const auto& f : frames) {
    grouper.Push(f.camera, f.k, f.device_t, f.host_t, {});
    for (auto& s : grouper.Pop()) sets.push_back(std::move(s));
  }
  for (auto& s : grouper.Flush()) sets.push_back(std::move(s));
  const auto st = grouper.stats();
  EXPECT_EQ(st.late, 0);
  EXPECT_EQ(st.complete_sets, kFrames - 3);
  ASSERT_EQ(sets.size(), static_cast<size_t>(kFrames));
  for (size_t i = 0; i < sets.size(); ++i) {
    EXPECT_EQ(sets[i].index, static_cast<int64_t>(i));
    for (int c = 0; c < kCameras; ++c) {
      if (sets[i].cameras[c].present) {
        EXPECT_EQ(sets[i].cameras[c].frame_id, static_cast<int64_t>(i));
      }
    }
    // From the reference's first frame on, timestamps are on its clock (true time - 50 s).
    if (i >= 3) {
      EXPECT_NEAR(sets[i].timestamp, 100.0 - 50.0 + static_cast<double>(i) / kRate, 1e-3) << i;
    }
  }
}

// Camera 2 is gone for instants [gone_from, back_at). Returns, per set index, how long after the
// instant's last arrival (s, host clock) the set came out, and the sets.
struct GoneRun {
  std::vector<double> wait;
  std::vector<FrameSet> sets;
  FrameGrouperStats stats;
};
GoneRun RunWithCameraGone(const FrameGrouperOptions& o, int64_t gone_from, int64_t back_at, bool tell) {
  const double kRate = o.frame_rate;
  auto drop = [&](int c, int64_t k) { return c == 2 && k >= gone_from && k < back_at; };
  const auto frames = Streams(3, 900, kRate, {0.0, 4.0, -7.0}, {0.0, 0.0, 0.0}, 0.002, 0.0015, 5, drop);
  FrameGrouper grouper(o);
  GoneRun run;
  run.wait.assign(900, -1.0);
  std::vector<double> last_arrival(900, 0.0);
  for (const auto& f : frames) {
    if (tell && f.k == gone_from && f.camera == 0) grouper.SetActive(2, false);  // the source said so
    last_arrival[f.k] = std::max(last_arrival[f.k], f.host_t);
    grouper.Push(f.camera, f.k, f.device_t, f.host_t, {});
    for (auto& s : grouper.Pop()) {
      if (s.index >= 0 && s.index < 900) run.wait[s.index] = f.host_t - last_arrival[s.index];
      run.sets.push_back(std::move(s));
    }
  }
  for (auto& s : grouper.Flush()) run.sets.push_back(std::move(s));
  run.stats = grouper.stats();
  return run;
}

FrameGrouperOptions ThreeCameras() {
  FrameGrouperOptions o;
  o.num_cameras = 3;
  o.frame_rate = 120.0;
  o.inactive_after_frames = 0.0;  // no camera inferred inactive unless a test says so
  o.lag_window = 0;               // and every set waits max_delay_frames (the wait is not adapted)
  return o;
}

TEST(FrameGrouper, WithoutActivityEverySetWaitsForAGoneCamera) {
  const GoneRun run = RunWithCameraGone(ThreeCameras(), 300, 600, false);
  // The baseline the next tests improve on: each set waits max_delay_frames (3 periods, 25 ms).
  for (int64_t k = 320; k < 590; ++k) EXPECT_GT(run.wait[k], 2.0 / 120.0) << k;
}

TEST(FrameGrouper, SetsDoNotWaitForACameraMarkedInactiveAndItRejoins) {
  const GoneRun run = RunWithCameraGone(ThreeCameras(), 300, 600, true);
  ASSERT_EQ(run.sets.size(), 900u);
  for (int64_t k = 301; k < 600; ++k) {
    EXPECT_GE(run.wait[k], 0.0) << k;
    EXPECT_LT(run.wait[k], 0.5 / 120.0) << k;  // out with the last camera that delivers
    EXPECT_EQ(run.sets[k].NumPresent(), 2);
  }
  for (int64_t k = 600; k < 900; ++k) EXPECT_TRUE(run.sets[k].cameras[2].present) << "rejoined, set " << k;
  EXPECT_EQ(run.stats.late, 0);
  EXPECT_EQ(run.stats.complete_sets, 900 - 300);
  EXPECT_GE(run.stats.inactive_sets, 299);
}

TEST(FrameGrouper, InfersASilentCameraAsInactiveAndItRejoins) {
  FrameGrouperOptions o = ThreeCameras();
  o.inactive_after_frames = 2.0;
  const GoneRun run = RunWithCameraGone(o, 300, 600, false);
  ASSERT_EQ(run.sets.size(), 900u);
  // The first sets without it wait max_delay_frames; from a few periods on none waits.
  for (int64_t k = 305; k < 600; ++k) EXPECT_LT(run.wait[k], 0.5 / 120.0) << k;
  for (int64_t k = 600; k < 900; ++k) EXPECT_TRUE(run.sets[k].cameras[2].present) << "rejoined, set " << k;
  // Before it was gone, and after it rejoined, every set waited for all three (none is inferred away).
  EXPECT_EQ(run.stats.complete_sets, 900 - 300);
  EXPECT_EQ(run.stats.late, 0);
  // A camera that has never delivered is silent from the first frame on too: not waited for forever.
  FrameGrouper grouper(o);
  for (int k = 0; k < 10; ++k) {
    grouper.Push(0, k, k / 120.0, 1.0 + k / 120.0, {});
    grouper.Push(1, k, k / 120.0, 1.0 + k / 120.0, {});
  }
  EXPECT_FALSE(grouper.IsActive(2));
  EXPECT_GE(grouper.Pop().size(), 8u);
  grouper.SetActive(2, true);
  EXPECT_TRUE(grouper.IsActive(2));
}

// Silence inferred late (8 periods, as the live pipeline does) against a 3-period wait: once one set
// has waited for the gone camera in vain, the sets opened after that go out at once rather than each
// waiting (before, every set of the first 8 periods waited the whole 3).
TEST(FrameGrouper, SetsOpenedAfterAWaitInVainDoNotWaitForTheSilentCamera) {
  FrameGrouperOptions o = ThreeCameras();
  o.inactive_after_frames = 8.0;
  const GoneRun run = RunWithCameraGone(o, 300, 600, false);
  ASSERT_EQ(run.sets.size(), 900u);
  EXPECT_GT(run.wait[300], 2.0 / 120.0);  // the first set of the gap waits max_delay_frames
  // The sets already open then keep their wait (and hold back the ones after them, which go out in
  // order); from about a wait later on, none waits.
  for (int64_t k = 301; k < 308; ++k) EXPECT_LT(run.wait[k], (o.max_delay_frames + 1.5) / 120.0) << k;
  for (int64_t k = 308; k < 600; ++k) EXPECT_LT(run.wait[k], 0.5 / 120.0) << k;
  for (int64_t k = 600; k < 900; ++k) EXPECT_TRUE(run.sets[k].cameras[2].present) << "rejoined, set " << k;
  EXPECT_EQ(run.stats.complete_sets, 900 - 300);
  EXPECT_EQ(run.stats.late, 0);
}

// The wait adapted to the cameras (lag_window, the default): camera 2's frames have come with the
// others', so the first set of its silence waits one period for it, not max_delay_frames (the Aravis
// bench's 30-40 ms tails: a fake camera's 100 ms silences cost each 3 periods).
TEST(FrameGrouper, AMissingFrameOfACameraThatKeepsUpCostsOnePeriod) {
  FrameGrouperOptions o = ThreeCameras();
  o.inactive_after_frames = 8.0;
  o.lag_window = FrameGrouperOptions().lag_window;
  const GoneRun run = RunWithCameraGone(o, 300, 600, false);
  ASSERT_EQ(run.sets.size(), 900u);
  // Frames come up to 2 + 1.5 ms after their instant: the next instant's first frame releases the set.
  for (int64_t k = 0; k < 899; ++k) EXPECT_LT(run.wait[k], 1.0 / 120.0 + 3.5e-3) << k;
  EXPECT_GT(run.wait[300], 0.5 / 120.0);  // it did wait (for the next instant's frames)
  for (int64_t k = 600; k < 900; ++k) EXPECT_TRUE(run.sets[k].cameras[2].present) << "rejoined, set " << k;
  EXPECT_EQ(run.stats.complete_sets, 900 - 300);
  EXPECT_EQ(run.stats.late, 0);
  // The same run with the fixed wait: the first set of the gap waits max_delay_frames.
  o.lag_window = 0;
  EXPECT_GT(RunWithCameraGone(o, 300, 600, false).wait[300], 2.0 / 120.0);
}

// Camera 2 starts 6 frames after the others (the Aravis bench's symptom: 30-40 ms grouping tails at
// 100 fps, where every set of its first 8 periods waited the whole 3 for it) and camera 1 stops 20 frames before them,
// its source saying so after its last frame (as the live camera worker does when a stream ends). Neither may cost any
// set more than one period: the sets before camera 2's first frame wait for it at most one period, and the sets after
// camera 1's last do not wait for it. Those slots are counted as before the first / after the last frame, not as
// missing.
TEST(FrameGrouper, ACameraStartingLateOrStoppingEarlyCostsAtMostOnePeriod) {
  const double kRate = 100.0;
  const int kFrames = 300, kStart = 6, kStop = 280;
  auto drop = [&](int c, int64_t k) { return (c == 2 && k < kStart) || (c == 1 && k >= kStop); };
  const auto frames = Streams(3, kFrames, kRate, {0.0, 4.0, -7.0}, {0.0, 0.0, 0.0}, 0.002, 0.0015, 9, drop);
  for (const bool by_frame_id : {false, true}) {
    FrameGrouperOptions o;
    o.mode = by_frame_id ? FrameGrouperOptions::Mode::kFrameId : FrameGrouperOptions::Mode::kTimestamp;
    o.num_cameras = 3;
    o.frame_rate = kRate;  // max_delay_frames 3, inactive_after_frames 8: the live pipeline's defaults
    FrameGrouper grouper(o);
    std::vector<double> wait(kFrames, -1.0), last_arrival(kFrames, 0.0);
    int64_t sets = 0;
    for (const auto& f : frames) {
      last_arrival[f.k] = std::max(last_arrival[f.k], f.host_t);
      grouper.Push(f.camera, f.k, f.device_t, f.host_t, {});
      if (f.camera == 1 && f.k == kStop - 1) grouper.SetActive(1, false);  // its stream ended
      for (const FrameSet& s : grouper.Pop()) {
        ASSERT_GE(s.index, 0);
        ASSERT_LT(s.index, kFrames);
        wait[s.index] = f.host_t - last_arrival[s.index];
        ++sets;
      }
    }
    const std::vector<FrameSet> rest = grouper.Flush();
    EXPECT_LE(rest.size(), 1u);
    sets += static_cast<int64_t>(rest.size());
    EXPECT_EQ(sets, kFrames);
    // Frames arrive up to 1.5 ms after their instant plus 2 ms: one period of newer data is 10 ms.
    int worst = 0;
    for (int k = 0; k + 1 < kFrames; ++k) worst = wait[k] > wait[worst] ? k : worst;
    EXPECT_LE(wait[worst], 1.0 / kRate + 1.5e-3) << (by_frame_id ? "frame id" : "timestamp") << ", set " << worst;
    const FrameGrouperStats st = grouper.stats();
    EXPECT_EQ(st.late, 0);
    EXPECT_EQ(st.complete_sets, kStop - kStart);
    EXPECT_EQ(st.missing, 0);
    EXPECT_EQ(st.before_first, kStart);
    EXPECT_EQ(st.after_last, kFrames - kStop);
  }
}

// A camera that drops frames in the middle of its stream: missing. Its slots after its newest frame
// are after the last until it delivers again.
TEST(FrameGrouper, SlotsAfterTheNewestFrameBecomeMissingWhenTheCameraDeliversAgain) {
  FrameGrouperOptions o;
  o.mode = FrameGrouperOptions::Mode::kFrameId;
  o.num_cameras = 2;
  o.frame_rate = 100.0;
  FrameGrouper grouper(o);
  grouper.Push(0, 0, 0.0, 0.0, {});
  grouper.Push(1, 0, 0.0, 0.0, {});
  for (int64_t k = 1; k < 10; ++k) grouper.Push(0, k, k / 100.0, k / 100.0, {});
  (void)grouper.Pop();
  EXPECT_GT(grouper.stats().after_last, 0);
  EXPECT_EQ(grouper.stats().missing, 0);
  grouper.Push(1, 10, 0.1, 0.1, {});
  EXPECT_EQ(grouper.stats().after_last, 0);
  EXPECT_GT(grouper.stats().missing, 0);
}

// A camera whose frames 100-103 come in a burst 4 periods late loses only frame 100 (its set waited
// max_delay_frames and went); the sets already open keep waiting and get the other three.
TEST(FrameGrouper, ACameraThatIsOnlyLateLosesOneFrame) {
  FrameGrouperOptions o = ThreeCameras();
  o.mode = FrameGrouperOptions::Mode::kFrameId;
  o.inactive_after_frames = 8.0;
  FrameGrouper grouper(o);
  std::vector<FrameSet> sets;
  const auto push = [&](int c, int64_t k) {
    grouper.Push(c, k, k / 120.0, 1.0 + k / 120.0, {});
    for (auto& s : grouper.Pop()) sets.push_back(std::move(s));
  };
  for (int64_t k = 0; k < 200; ++k) {
    push(0, k);
    push(1, k);
    if (k == 104)
      for (int64_t late = 100; late <= 103; ++late) push(2, late);
    if (k < 100 || k > 103) push(2, k);
  }
  for (auto& s : grouper.Flush()) sets.push_back(std::move(s));
  ASSERT_EQ(sets.size(), 200u);
  EXPECT_EQ(grouper.stats().missing, 1);
  EXPECT_EQ(grouper.stats().late, 1);
  EXPECT_FALSE(sets[100].cameras[2].present);
  for (int k = 101; k <= 103; ++k) EXPECT_TRUE(sets[k].cameras[2].present) << k;
}

// With the wait adapted (lag_window), a camera that has kept up is waited for one period: its first
// late burst (frames 100-103, 4 periods late, before its frame 104) loses all five (the sets opened
// after a wait in vain do not wait for it), and raises its wait; the next burst (300-303, within
// lag_window frames) loses one, as with the fixed wait.
TEST(FrameGrouper, ALateBurstRaisesTheAdaptedWait) {
  FrameGrouperOptions o = ThreeCameras();
  o.mode = FrameGrouperOptions::Mode::kFrameId;
  o.inactive_after_frames = 8.0;
  o.lag_window = 240;
  FrameGrouper grouper(o);
  std::vector<FrameSet> sets;
  const auto push = [&](int c, int64_t k) {
    grouper.Push(c, k, k / 120.0, 1.0 + k / 120.0, {});
    for (auto& s : grouper.Pop()) sets.push_back(std::move(s));
  };
  for (int64_t k = 0; k < 400; ++k) {
    push(0, k);
    push(1, k);
    for (const int64_t burst : {100, 300})
      if (k == burst + 4)
        for (int64_t late = burst; late < burst + 4; ++late) push(2, late);
    if ((k < 100 || k > 103) && (k < 300 || k > 303)) push(2, k);
  }
  for (auto& s : grouper.Flush()) sets.push_back(std::move(s));
  ASSERT_EQ(sets.size(), 400u);
  for (int k = 100; k <= 104; ++k) EXPECT_FALSE(sets[k].cameras[2].present) << k;
  EXPECT_FALSE(sets[300].cameras[2].present);
  for (int k = 301; k <= 304; ++k) EXPECT_TRUE(sets[k].cameras[2].present) << k;
  EXPECT_EQ(grouper.stats().late, 6);
}

// A frame lost by one camera: its set goes out as soon as that camera delivers its next frame (it
// cannot fill the slot any more), not max_delay_frames periods later. By frame id and by timestamp.
TEST(FrameGrouper, ASetDoesNotWaitForAFrameItsCameraHasMovedPast) {
  for (const auto mode : {FrameGrouperOptions::Mode::kFrameId, FrameGrouperOptions::Mode::kTimestamp}) {
    FrameGrouperOptions o;
    o.mode = mode;
    o.num_cameras = 2;
    o.frame_rate = 100.0;
    o.max_delay_frames = 3.0;
    o.inactive_after_frames = 0.0;  // grouping alone, no camera inferred inactive
    o.lag_window = 0;               // and the fixed wait
    FrameGrouper grouper(o);
    const auto push = [&](int c, int64_t k) {
      const double t = 50.0 + k / 100.0;
      grouper.Push(c, k, t, t + 0.001 * (c + 1), OneBlob(static_cast<double>(k)));
      return grouper.Pop();
    };
    for (int64_t k = 0; k < 5; ++k) {
      EXPECT_TRUE(push(0, k).empty());
      EXPECT_EQ(push(1, k).size(), 1u);
    }
    EXPECT_TRUE(push(0, 5).empty());  // camera 1 loses frame 5
    EXPECT_TRUE(push(0, 6).empty());
    const std::vector<FrameSet> out = push(1, 6);  // camera 1 is past 5: set 5 (partial) and set 6 go
    ASSERT_EQ(out.size(), 2u) << static_cast<int>(mode);
    EXPECT_EQ(out[0].index, 5);
    EXPECT_EQ(out[0].NumPresent(), 1);
    EXPECT_EQ(out[1].index, 6);
    EXPECT_EQ(out[1].NumPresent(), 2);
    EXPECT_EQ(grouper.stats().missing, 1);
  }
}

TEST(FrameGrouper, OptionsCheck) {
  FrameGrouperOptions o;
  EXPECT_NE(o.Check().find("num_cameras"), std::string::npos);
  o.num_cameras = 2;
  o.reference_camera = 2;
  EXPECT_NE(o.Check().find("reference_camera"), std::string::npos);
  EXPECT_THROW(FrameGrouper{o}, Error);
  o.reference_camera = 0;
  o.inactive_after_frames = -1.0;
  EXPECT_NE(o.Check().find("inactive_after_frames"), std::string::npos);
  o.inactive_after_frames = 8.0;
  o.lag_window = -1;
  EXPECT_NE(o.Check().find("lag_window"), std::string::npos);
  o.lag_window = 240;
  o.lag_margin_frames = 0.0;
  EXPECT_NE(o.Check().find("lag_margin_frames"), std::string::npos);
}

// Webcams without a common trigger, stamped by the host when their frames arrive (2 ms after the
// exposure + up to 2 ms of USB jitter, so the stamps jitter too), camera 1 exposing 7.5 ms (0.45
// periods at 60 Hz) after camera 0: its frames sit 0.33 to 0.57 periods from camera 0's, and some
// start sets of their own. With the calibrated offset they are grouped on their exposure instant:
// every set complete, and the set's per-camera timestamps are its instant.
TEST(FrameGrouper, GroupsOnTheExposureInstantCorrectedByTheCalibratedOffsets) {
  const double kRate = 60.0, kOffset = 0.0075;
  for (const bool corrected : {false, true}) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> jitter(0.0, 0.002);
    std::vector<TimedFrame> frames;
    for (int64_t k = 0; k < 600; ++k)
      for (int c = 0; c < 2; ++c) {
        const double exposure = 10.0 + k / kRate + (c == 1 ? kOffset : 0.0);
        const double arrival = exposure + 0.002 + jitter(rng);
        frames.push_back({c, k, arrival, arrival + 1e-4});  // the stamp is the arrival
      }
    std::stable_sort(
        frames.begin(), frames.end(), [](const TimedFrame& a, const TimedFrame& b) { return a.host_t < b.host_t; });
    FrameGrouperOptions o;
    o.num_cameras = 2;
    o.frame_rate = kRate;
    o.inactive_after_frames = 0.0;
    if (corrected) o.exposure_offsets = {0.0, kOffset};
    FrameGrouper grouper(o);
    std::vector<FrameSet> sets;
    for (const auto& f : frames) {
      grouper.Push(f.camera, f.k, f.device_t, f.host_t, OneBlob(0.0));
      for (auto& s : grouper.Pop()) sets.push_back(std::move(s));
    }
    for (auto& s : grouper.Flush()) sets.push_back(std::move(s));
    int wrong = 0;
    for (const FrameSet& s : sets)
      wrong += s.NumPresent() != 2 || s.cameras[0].frame_id != s.cameras[1].frame_id ? 1 : 0;
    std::printf(
        "%s: %zu sets, %d incomplete or mixed\n", corrected ? "offsets corrected" : "uncorrected", sets.size(), wrong);
    if (!corrected) {
      EXPECT_GT(wrong, 20) << "the test no longer exercises the grouping margin";
      continue;
    }
    EXPECT_EQ(sets.size(), 600u);
    EXPECT_EQ(wrong, 0);
    for (size_t i = 100; i < sets.size(); ++i)
      EXPECT_NEAR(sets[i].cameras[1].timestamp, sets[i].cameras[0].timestamp, 2.5e-3) << "set " << i;
  }
}

TEST(FrameGrouper, ExposureOffsetsAreChecked) {
  FrameGrouperOptions o;
  o.num_cameras = 2;
  o.frame_rate = 60.0;
  o.exposure_offsets = {0.0};
  EXPECT_NE(o.Check().find("exposure_offsets: one per camera"), std::string::npos);
  o.exposure_offsets = {0.0, 0.009};  // over half a period (8.3 ms)
  EXPECT_NE(o.Check().find("half a frame period"), std::string::npos);
  o.exposure_offsets = {0.0, std::nan("")};
  EXPECT_NE(o.Check().find("finite"), std::string::npos);
  o.exposure_offsets = {0.0, 0.008};
  EXPECT_EQ(o.Check(), "");
}

}  // namespace
}  // namespace glint::capture
