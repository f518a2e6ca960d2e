// Cameras exposing at different instants (reconstruct/time_alignment.h): a 4-camera ring whose
// cameras expose 0, 2, 5 and 8 ms after the set's instant, moving markers, reconstructed with the rig's
// "time_offset_s" ignored and used, against the truth at the set's instants.

#include "reconstruct/time_alignment.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "calibration/calibration_session.h"
#include "capture/synthetic/scenes.h"
#include "capture/synthetic/sequence.h"
#include "core/error.h"
#include "reconstruct/pipeline.h"
#include "reconstruct/trajectory_comparison.h"
#include "test_scene.h"

namespace glint::reconstruct {
namespace {

constexpr double kRate = 60.0;
const std::vector<double> kOffsets = {0.0, 0.002, 0.005, 0.008};

Rig WithOffsets(Rig rig, const std::vector<double>& offsets) {
  for (size_t c = 0; c < offsets.size(); ++c) rig.cameras[c].extra["time_offset_s"] = std::to_string(offsets[c]);
  return rig;
}

// Marker m at time t: Lissajous curves through the volume at 1 to 2.5 m/s.
Eigen::Vector3d Marker(int m, double t) {
  const double a = 0.7 + 0.13 * m, b = 1.1 + 0.07 * m, phase = 0.9 * m;
  return Eigen::Vector3d(
      0.9 * std::sin(a * t + phase), 0.8 * std::sin(b * t + 2 * phase), 1.0 + 0.5 * std::sin(0.6 * t + m));
}

struct Take {
  std::vector<FrameSet> frames;
  Trajectories truth;  // at the sets' instants k / kRate
};

// Camera c's frame k shows the markers at k / kRate + offsets[c] (0.1 px of centroid noise).
Take ProjectedTake(const Rig& rig, const std::vector<double>& offsets, int markers, int frames) {
  std::mt19937 rng(3);
  Take take;
  std::vector<std::string> labels;
  for (int m = 0; m < markers; ++m) labels.push_back("T" + std::to_string(m));
  take.truth = Trajectories(labels, frames, kRate);
  for (int k = 0; k < frames; ++k) {
    FrameSet set;
    set.index = k;
    set.timestamp = k / kRate;
    for (int c = 0; c < rig.NumCameras(); ++c) {
      std::vector<Eigen::Vector3d> at;
      for (int m = 0; m < markers; ++m) at.push_back(Marker(m, k / kRate + offsets[c]));
      std::vector<std::vector<int>> truth_blob;
      FrameSet one = testing::ProjectFrame(rig, at, 0.1, rng, &truth_blob);
      set.cameras.push_back(one.cameras[c]);
      set.cameras.back().timestamp = set.timestamp;
    }
    take.frames.push_back(set);
    for (int m = 0; m < markers; ++m) {
      Sample& s = take.truth.At(k, m);
      s.position = Marker(m, k / kRate);
      s.provenance = Provenance::kMeasured;
    }
  }
  return take;
}

struct Figures {
  TrajectoryComparison cmp;
  TrajectoryComparison settled;  // from the third frame on (a camera's first frames have no velocity)
  PipelineSummary summary;
  TimeAlignmentStats alignment;
  int markers = 0;
  double p95_mm = 0.0;                     // 95th percentile of the measured samples' 3D errors
  std::vector<std::pair<int, int>> large;  // (frame, truth marker) of the samples off by over 2 mm
};

// The 3D errors of the measured samples against the truth marker each one follows (CompareTrajectories).
void Errors(const Trajectories& out, const Trajectories& truth, const TrajectoryComparison& cmp, Figures* f) {
  std::vector<double> e;
  for (int m = 0; m < out.NumMarkers(); ++m) {
    const int t = cmp.truth_of_marker[m];
    if (t < 0) continue;
    for (int k = 0; k < out.NumFrames(); ++k) {
      if (out.At(k, m).provenance != Provenance::kMeasured || truth.At(k, t).provenance == Provenance::kMissing)
        continue;
      e.push_back(1000 * (out.At(k, m).position - truth.At(k, t).position).norm());
      if (e.back() > 2.0) f->large.emplace_back(k, t);
    }
  }
  std::sort(e.begin(), e.end());
  f->p95_mm = e.empty() ? 0.0 : e[static_cast<size_t>(0.95 * (e.size() - 1))];
}

Figures Reconstruct(const Rig& rig, const Take& take, const TimeAlignmentOptions& alignment = {}) {
  PipelineOptions options;
  options.time_alignment = alignment;
  options.camera_check.enabled = false;
  SequenceReconstructor reconstructor(options, rig);
  for (const FrameSet& fs : take.frames) reconstructor.Push(fs);
  Figures f;
  const Trajectories out = reconstructor.Finish(kRate, &f.summary);
  f.cmp = CompareTrajectories(out, take.truth);
  Trajectories settled = out;
  for (int k = 0; k < 2 && k < settled.NumFrames(); ++k)
    for (int m = 0; m < settled.NumMarkers(); ++m) settled.At(k, m).provenance = Provenance::kMissing;
  f.settled = CompareTrajectories(settled, take.truth);
  f.markers = out.NumMarkers();
  Errors(out, take.truth, f.cmp, &f);
  TimeAligner aligner(alignment, rig);
  for (const FrameSet& fs : take.frames) aligner.Align(fs);
  f.alignment = aligner.stats();
  return f;
}

void Print(const char* what, const Figures& f) {
  std::printf(
      "%-34s RMSE %.3f mm, p95 %.3f, max %.3f mm (from frame 2: %.3f, %.3f), residual %.3f px, %d tracks "
      "(%s), %lld samples; blobs moved %lld, left %lld, by %.2f px\n",
      what,
      1000 * f.cmp.measured_rmse_m,
      f.p95_mm,
      1000 * f.cmp.measured_max_m,
      1000 * f.settled.measured_rmse_m,
      1000 * f.settled.measured_max_m,
      f.summary.mean_residual_px,
      f.markers,
      f.cmp.one_to_one ? "one per marker" : "split",
      static_cast<long long>(f.cmp.measured),
      static_cast<long long>(f.alignment.moved),
      static_cast<long long>(f.alignment.unmatched),
      f.alignment.mean_shift_px);
  if (f.large.empty() || f.large.size() > 12) return;
  std::printf("  off by over 2 mm:");
  for (const auto& [k, m] : f.large) std::printf(" frame %d marker %d;", k, m);
  std::printf("\n");
}

TEST(TimeAlignment, MovesEachCamerasBlobsToTheSetsInstant) {
  const Rig truth_rig = testing::TestRig(4);
  const int kMarkers = 10, kFrames = 300;
  const Take synchronised = ProjectedTake(truth_rig, {0, 0, 0, 0}, kMarkers, kFrames);
  const Take take = ProjectedTake(truth_rig, kOffsets, kMarkers, kFrames);
  const Figures sync = Reconstruct(truth_rig, synchronised);
  const Figures ignored = Reconstruct(truth_rig, take);  // the rig says nothing of the offsets
  const Rig rig = WithOffsets(truth_rig, kOffsets);
  TimeAlignmentOptions linear;
  linear.order = 1;
  const Figures first = Reconstruct(rig, take, linear);
  const Figures used = Reconstruct(rig, take);
  TimeAlignmentOptions off;
  off.enabled = false;
  const Figures disabled = Reconstruct(rig, take, off);
  Print("synchronised cameras:", sync);
  Print("offsets 0/2/5/8 ms, ignored:", ignored);
  Print("offsets used, linear (order 1):", first);
  Print("offsets used, quadratic (order 2):", used);

  EXPECT_EQ(disabled.cmp.measured_rmse_m, ignored.cmp.measured_rmse_m) << "enabled = false ignores the offsets";
  // Uncompensated, the 8 ms camera sees the markers up to 2 cm away from the others.
  EXPECT_GT(ignored.cmp.measured_rmse_m, 4 * used.cmp.measured_rmse_m);
  EXPECT_GT(ignored.summary.mean_residual_px, 4 * used.summary.mean_residual_px);
  // Compensated: as good as synchronised cameras (within 20 %) once every camera has two frames
  // before (a camera's first frame has no velocity and is left as seen), one track per marker.
  EXPECT_LT(used.settled.measured_rmse_m, 1.2 * sync.settled.measured_rmse_m);
  EXPECT_LT(used.p95_mm, 1.2 * sync.p95_mm);
  EXPECT_LT(used.summary.mean_residual_px, 1.2 * sync.summary.mean_residual_px);
  EXPECT_EQ(used.markers, kMarkers);
  EXPECT_TRUE(used.cmp.one_to_one);
  EXPECT_GE(used.cmp.measured, static_cast<int64_t>(0.95 * kMarkers * kFrames));
  EXPECT_LE(used.settled.measured_rmse_m, first.settled.measured_rmse_m) << "the quadratic is the default for a reason";
}

// The rendered walker (images, detection) at 60 Hz with per-camera exposure offsets from the
// renderer: what glint reconstruct does with the rig's offsets ignored and used. Left as seen, and so
// off by up to 1 cm, are only the blobs without a track in their camera: every marker's first frame
// and the left ankle's first frame after its occlusion (0.8-1.2 s); the 95th percentile shows the rest.
TEST(TimeAlignment, RenderedWalkerWithExposureOffsets) {
  const Rig truth_rig = testing::SmallImageRig();
  synthetic::SceneOptions so;
  so.rate_hz = kRate;
  so.duration = 1.6;
  const synthetic::Scene scene = synthetic::MakeScene("walker", so);
  Take takes[2];
  for (int offsets = 0; offsets < 2; ++offsets) {
    synthetic::SequenceOptions seq;
    seq.rate_hz = kRate;
    seq.threads = 2;
    seq.num_frames = 95;  // the last of the scene's 96 instants is not rendered: 8 ms later there is no motion
    for (int c = 0; c < 4; ++c) seq.timing.push_back({offsets ? kOffsets[c] : 0.0, 0.0});
    synthetic::RenderNoiseOptions noise;
    noise.seed = 21;
    takes[offsets].frames = calibration::RenderBlobs(seq,
                                                     synthetic::TruthForScene(scene, kRate),
                                                     noise,
                                                     capture::BlobDetectorOptions(),
                                                     truth_rig,
                                                     scene.trajectories);
    takes[offsets].truth =
        synthetic::ResampleTrajectories(scene.trajectories, kRate, static_cast<int>(takes[offsets].frames.size()));
  }
  const Figures sync = Reconstruct(truth_rig, takes[0]);
  const Figures ignored = Reconstruct(truth_rig, takes[1]);
  const Figures used = Reconstruct(WithOffsets(truth_rig, kOffsets), takes[1]);
  TimeAlignmentOptions linear;
  linear.order = 1;
  const Figures first = Reconstruct(WithOffsets(truth_rig, kOffsets), takes[1], linear);
  Print("rendered walker, synchronised:", sync);
  Print("rendered walker, offsets ignored:", ignored);
  Print("rendered walker, offsets used, order 1:", first);
  Print("rendered walker, offsets used:", used);
  EXPECT_GT(ignored.cmp.measured_rmse_m, 4 * used.cmp.measured_rmse_m);
  EXPECT_GT(ignored.p95_mm, 10 * used.p95_mm);
  EXPECT_LT(used.p95_mm, 2 * sync.p95_mm);
  EXPECT_GT(ignored.summary.mean_residual_px, 5 * used.summary.mean_residual_px);
  EXPECT_LE(used.large.size(), 12u) << "only the markers' first frames and the ankle's reappearance";
  EXPECT_EQ(used.markers, sync.markers) << "the same tracks as with synchronised cameras";
}

TEST(TimeAligner, InterpolatesAlongEachBlobsTrackInItsCamera) {
  Rig rig = testing::TestRig(2);
  rig.cameras[1].extra["time_offset_s"] = "0.004";
  // Camera 1 sees two blobs: one in uniform acceleration, x(t) = 100 + 300 t + 600 t^2 px, and one
  // that stands still; frames at 50 Hz.
  auto x = [](double t) { return 100.0 + 300.0 * t + 600.0 * t * t; };
  for (const int order : {1, 2}) {
    TimeAlignmentOptions o;
    o.order = order;
    TimeAligner aligner(o, rig);
    ASSERT_TRUE(aligner.active());
    for (int k = 0; k < 4; ++k) {
      const double t = 0.02 * k;
      FrameSet set;
      set.index = k;
      set.timestamp = t;
      set.cameras.resize(2);
      for (int c = 0; c < 2; ++c) {
        set.cameras[c].camera = c;
        set.cameras[c].present = true;
        Blob2D moving, still;
        moving.x = c == 1 ? x(t + 0.004) : x(t);
        moving.y = 200.0;
        still.x = 500.0;
        still.y = 300.0;
        set.cameras[c].blobs.blobs = {moving, still};
      }
      const FrameSet& out = aligner.Align(set);
      EXPECT_EQ(out.cameras[0].blobs.blobs[0].x, set.cameras[0].blobs.blobs[0].x) << "an offset of 0: untouched";
      const double got = out.cameras[1].blobs.blobs[0].x;
      if (k == 0) {
        EXPECT_EQ(got, x(0.004)) << "no earlier frame: left as seen";
      } else if (order == 2 && k >= 2) {
        EXPECT_NEAR(got, x(t), 1e-9) << "the quadratic is exact for uniform acceleration";
      } else {
        // Linear: above the convex curve by a * o * (dt - o) / 2 = 1200 * 0.004 * 0.016 / 2.
        EXPECT_NEAR(got, x(t) + 0.0384, 1e-9) << "order " << order << " frame " << k;
      }
      EXPECT_NEAR(out.cameras[1].blobs.blobs[1].x, 500.0, 1e-12);
    }
  }
}

TEST(TimeAligner, LeavesAmbiguousBlobsAndGapsAsSeen) {
  Rig rig = testing::TestRig(2);
  rig.cameras[1].extra["time_offset_s"] = "-0.005";
  TimeAligner aligner(TimeAlignmentOptions(), rig);
  auto set_of = [](int64_t index, std::vector<double> xs) {
    FrameSet set;
    set.index = index;
    set.timestamp = index / 100.0;
    set.cameras.resize(2);
    for (int c = 0; c < 2; ++c) {
      set.cameras[c].camera = c;
      set.cameras[c].present = true;
      for (const double xv : xs) {
        Blob2D b;
        b.x = xv;
        b.y = 10.0;
        set.cameras[c].blobs.blobs.push_back(b);
      }
    }
    return set;
  };
  aligner.Align(set_of(0, {100.0, 106.0}));
  // Both blobs moved by 3.5 px: the first is 3.5 and 2.5 px from the blobs before (not 2x farther:
  // ambiguous); the second's nearest (106, 3.5 px) is nearer to the first (not mutual): neither moves.
  const FrameSet& a = aligner.Align(set_of(1, {103.5, 109.5}));
  EXPECT_EQ(a.cameras[1].blobs.blobs[0].x, 103.5);
  EXPECT_EQ(a.cameras[1].blobs.blobs[1].x, 109.5);
  // A set missing (index 2): nothing to interpolate from in index 3.
  const FrameSet& b = aligner.Align(set_of(3, {130.0, 200.0}));
  EXPECT_EQ(b.cameras[1].blobs.blobs[0].x, 130.0);
  // Then a clear match: 1 px per frame, 0.5 frame earlier: extrapolated forward by 0.5 px.
  const FrameSet& c = aligner.Align(set_of(4, {131.0, 200.0}));
  EXPECT_NEAR(c.cameras[1].blobs.blobs[0].x, 131.5, 1e-9);
  EXPECT_EQ(aligner.stats().unmatched, 6);
  EXPECT_EQ(aligner.stats().moved, 2);  // the still blob at 200 is matched and moved by 0
}

TEST(TimeAligner, RigOffsetsAreReadAndCheckedNamingTheCamera) {
  Rig rig = testing::TestRig(3);
  EXPECT_EQ(RigTimeOffsets(rig), std::vector<double>({0.0, 0.0, 0.0}));
  EXPECT_FALSE(TimeAligner(TimeAlignmentOptions(), rig).active());
  rig.cameras[2].extra["time_offset_s"] = "0.0075";
  EXPECT_EQ(RigTimeOffsets(rig), std::vector<double>({0.0, 0.0, 0.0075}));
  rig.cameras[1].extra["time_offset_s"] = "\"2 ms\"";
  try {
    RigTimeOffsets(rig);
    FAIL() << "a string offset was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("\"cam1\""), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("seconds"), std::string::npos) << e.what();
  }
  rig.cameras[1].extra["time_offset_s"] = "1.5";
  EXPECT_THROW(RigTimeOffsets(rig), Error);
  TimeAlignmentOptions o;
  o.order = 3;
  EXPECT_NE(o.Check().find("order"), std::string::npos);
  o.order = 2;
  o.gate_px = 0.0;
  EXPECT_NE(o.Check().find("gate_px"), std::string::npos);
}

}  // namespace
}  // namespace glint::reconstruct
