#include "capture/synthetic/sequence.h"

#include <cmath>
#include <map>
#include <mutex>

#include <gtest/gtest.h>

#include "capture/synthetic/rig_layouts.h"
#include "core/error.h"

namespace glint::synthetic {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

Rig SmallRing(int n = 3) {
  RingLayoutOptions o;
  o.num_cameras = n;
  o.width = 320;
  o.height = 256;
  o.focal_length = 275;
  return MakeRingRig(o);
}

TEST(Sequence, ExposureAndClockTimes) {
  SequenceOptions seq;
  seq.rate_hz = 100;
  seq.timing = {{0.0, 0.0}, {0.002, 10.0}};
  RenderNoiseOptions noise;
  EXPECT_DOUBLE_EQ(ExposureTime(seq, noise, 0, 7), 0.07);
  EXPECT_DOUBLE_EQ(ExposureTime(seq, noise, 1, 7), 0.072);
  EXPECT_DOUBLE_EQ(ClockTime(seq, noise, 1, 7), 10.072);
  noise.jitter = 0.001;
  noise.seed = 3;
  double sum = 0, sum2 = 0;
  const int n = 4000;
  for (int k = 0; k < n; ++k) {
    const double e = ExposureTime(seq, noise, 0, k) - k / 100.0;
    EXPECT_EQ(e, ExposureTime(seq, noise, 0, k) - k / 100.0);  // deterministic
    sum += e;
    sum2 += e * e;
  }
  EXPECT_NEAR(sum / n, 0.0, 1e-4);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.001, 5e-5);
  EXPECT_NE(ExposureTime(seq, noise, 0, 5), ExposureTime(seq, noise, 1, 5) - 0.002);  // cameras jitter independently
}

TEST(Sequence, FrameCountFollowsTheTrajectoriesDuration) {
  Trajectories t({"a"}, 121, 120.0);  // 1 s
  SequenceOptions seq;
  seq.rate_hz = 60;
  EXPECT_EQ(SequenceFrameCount(seq, t), 61);
  seq.num_frames = 10;
  EXPECT_EQ(SequenceFrameCount(seq, t), 10);
  seq.timing.resize(2);
  EXPECT_THROW(seq.Check(3), Error);
}

TEST(Sequence, OcclusionsAreRescaledToTheRenderRate) {
  const auto out = RescaleOcclusions({{-1, 2, 96, 143}}, 120.0, 60.0);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].first_frame, 48);
  EXPECT_EQ(out[0].last_frame, 71);
  EXPECT_EQ(out[0].marker, 2);
  const auto same = RescaleOcclusions({{1, 0, 10, 12}}, 120.0, 120.0);
  EXPECT_EQ(same[0].first_frame, 10);
  EXPECT_EQ(same[0].last_frame, 12);
}

TEST(Sequence, MarkersAreRenderedAtEachCamerasExposureInstant) {
  const Rig rig = SmallRing(2);
  const Scene scene = MakeScene("circle");
  SequenceOptions seq;
  seq.num_frames = 12;
  seq.timing = {{0.0, 0.0}, {0.5 / 120.0, 1.0}};  // camera 1 half a frame late, its clock 1 s ahead
  RenderNoiseOptions noise;
  noise.jitter = 0.0005;
  std::mutex mutex;
  int calls = 0;
  RenderSequence(seq, RenderTruthOptions(), noise, rig, scene.trajectories, [&](const RenderedFrame& f) {
    const double t = ExposureTime(seq, noise, f.camera, f.frame);
    EXPECT_DOUBLE_EQ(f.exposure_time, t);
    EXPECT_DOUBLE_EQ(f.clock_time, t + (f.camera == 1 ? 1.0 : 0.0));
    const auto p = InterpolateMarkers(scene.trajectories, t);
    Vector2d px;
    ASSERT_TRUE(Project(rig.cameras[f.camera], *p[0], &px));
    EXPECT_NEAR(((*f.truth)[0].pixel - px).norm(), 0.0, 1e-9);
    std::lock_guard<std::mutex> lock(mutex);
    ++calls;
  });
  EXPECT_EQ(calls, 24);
}

TEST(Sequence, ABumpedCameraIsRenderedWithItsNewPoseFromItsFirstFrameOn) {
  const Rig rig = SmallRing(2);
  const Scene scene = MakeScene("circle");
  SequenceOptions seq;
  seq.num_frames = 12;
  const Pose turned = TurnedAboutCentre(rig.cameras[1].cam_from_world, Vector3d(1.0, 0.2, -0.4), 0.5);
  EXPECT_NEAR((turned.SourceOriginInTarget() - rig.cameras[1].CentreInWorld()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(turned.rotation * rig.cameras[1].cam_from_world.rotation.conjugate()).angle(),
              0.5 * M_PI / 180.0,
              1e-12);
  seq.bumps = {{1, 5, turned}};
  Rig bumped = rig;
  bumped.cameras[1].cam_from_world = turned;
  RenderSequence(seq, RenderTruthOptions(), RenderNoiseOptions(), rig, scene.trajectories, [&](const RenderedFrame& f) {
    const auto p = InterpolateMarkers(scene.trajectories, f.exposure_time);
    Vector2d px;
    const Rig& truth = f.camera == 1 && f.frame >= 5 ? bumped : rig;
    ASSERT_TRUE(Project(truth.cameras[f.camera], *p[0], &px));
    EXPECT_NEAR(((*f.truth)[0].pixel - px).norm(), 0.0, 1e-9) << f.camera << " " << f.frame;
  });
  seq.bumps = {{1, 5, turned}, {1, 7, turned}};
  EXPECT_THROW(seq.Check(2), Error);
  seq.bumps = {{2, 5, turned}};
  EXPECT_THROW(seq.Check(2), Error);
}

TEST(Sequence, OutputDoesNotDependOnTheNumberOfThreads) {
  const Rig rig = SmallRing(3);
  const Scene scene = MakeScene("walker");
  RenderTruthOptions truth = TruthForScene(scene, 120.0);
  truth.reflections = RandomReflections(rig, 2, 5);
  RenderNoiseOptions noise;
  noise.seed = 99;
  auto render = [&](int threads) {
    SequenceOptions seq;
    seq.num_frames = 20;
    seq.threads = threads;
    std::map<std::pair<int, int64_t>, std::vector<uint8_t>> images;
    std::mutex mutex;
    int last_progress = -1;
    RenderSequence(
        seq,
        truth,
        noise,
        rig,
        scene.trajectories,
        [&](const RenderedFrame& f) {
          std::lock_guard<std::mutex> lock(mutex);
          images[{f.camera, f.frame}] = f.image->pixels;
        },
        [&](int done, int total) {
          EXPECT_GE(done, last_progress);
          EXPECT_EQ(total, 20);
          last_progress = done;
        });
    EXPECT_EQ(last_progress, 20);
    return images;
  };
  const auto one = render(1), two = render(2), four = render(4);
  EXPECT_EQ(one.size(), 60u);
  EXPECT_TRUE(one == two);
  EXPECT_TRUE(one == four);
}

TEST(Sequence, TruthForSceneTakesTheScenesMarkerSizeAndGaps) {
  const Scene walker = MakeScene("walker");
  const RenderTruthOptions at60 = TruthForScene(walker, 60.0);
  ASSERT_EQ(at60.scripted.size(), 1u);
  EXPECT_EQ(at60.scripted[0].first_frame, 48);
  const Scene groove = MakeScene("groove");
  EXPECT_DOUBLE_EQ(TruthForScene(groove, 120.0).marker_diameter, 0.03);
}

TEST(Sequence, ResampledTruthIsAtTheNominalInstants) {
  const Scene scene = MakeScene("circle");
  const Trajectories r = ResampleTrajectories(scene.trajectories, 60.0, 30);
  EXPECT_EQ(r.NumFrames(), 30);
  EXPECT_DOUBLE_EQ(r.Rate(), 60.0);
  for (int k = 0; k < 30; ++k) EXPECT_EQ(r.At(k, 0).position, scene.trajectories.At(2 * k, 0).position);
}

}  // namespace
}  // namespace glint::synthetic
