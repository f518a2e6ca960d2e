// The bumped-camera monitor on synthetic takes: markers moving through a 6-camera ring, projected
// with 0.1 px centroid noise; one camera turned about its centre part way through.
#include "reconstruct/camera_drift.h"

#include <chrono>
#include <cmath>
#include <optional>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/reconstruct/test_scene.h"

namespace glint::reconstruct {
namespace {

struct Outcome {
  std::optional<double> detected_s;  // when the bumped camera was declared moved
  std::optional<double> recovered_s;
  int false_alarms = 0;  // other cameras (or any camera before the bump) declared moved
  double centre_error_mm = 0.0, rotation_error_deg = 0.0;  // re-estimated pose against the bumped truth
};

// Markers on smooth, different paths through the volume (metres) at time t.
std::vector<Eigen::Vector3d> Markers(double t) {
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 40; ++k) {
    const double a = 0.37 * k, w = 0.4 + 0.05 * (k % 7);
    points.emplace_back(1.2 * std::sin(w * t + a) + 0.3 * std::cos(3.1 * a),
                        1.2 * std::cos(0.8 * w * t + 1.7 * a) + 0.3 * std::sin(2.3 * a),
                        1.0 + 0.7 * std::sin(0.6 * w * t + 2.9 * a));
  }
  return points;
}

Pose Turned(const Pose& cam_from_world, const Eigen::Vector3d& axis, double degrees) {
  const Eigen::Vector3d centre = cam_from_world.SourceOriginInTarget();
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()));
  const Eigen::Quaterniond rotation = turn * cam_from_world.rotation;
  return Pose(rotation, -(rotation * centre));
}

// A take of `seconds` at `rate` Hz; from `bump_s` on, camera `bumped` is turned by `degrees` about `axis`
// (and its centre moved by `shift`, world, metres).
Outcome RunTake(double seconds,
                double bump_s,
                int bumped,
                double degrees,
                const Eigen::Vector3d& axis,
                double rate = 60.0,
                const Eigen::Vector3d& shift = Eigen::Vector3d::Zero()) {
  const Rig calibrated = testing::TestRig(6);
  Rig truth = calibrated;
  const Pose turned = Turned(calibrated.cameras[bumped].cam_from_world, axis, degrees);
  truth.cameras[bumped].cam_from_world =
      Pose(turned.rotation, -(turned.rotation * (turned.SourceOriginInTarget() + shift)));
  CameraDriftMonitor monitor(DriftOptions(), calibrated);
  auto reconstructor = std::make_unique<Reconstructor>(CorrespondenceOptions(), calibrated);
  std::mt19937 rng(11);
  std::vector<std::vector<int>> truth_blob;
  Outcome out;
  for (int f = 0; f < static_cast<int>(seconds * rate); ++f) {
    const double t = f / rate;
    FrameSet frame = testing::ProjectFrame(
        t >= bump_s ? truth : calibrated, Markers(t), 0.1, rng, &truth_blob, [](int, int) { return false; });
    frame.index = f;
    frame.timestamp = t;
    FrameSet used = frame;
    for (int c = 0; c < calibrated.NumCameras(); ++c) used.cameras[c].present = !monitor.Excluded(c);
    const DriftStatus before = monitor.cameras()[bumped].status;
    monitor.Add(frame, reconstructor->Reconstruct(used));
    for (int c = 0; c < calibrated.NumCameras(); ++c) {
      if (!monitor.Excluded(c) || (c == bumped && t >= bump_s)) continue;
      ++out.false_alarms;
    }
    const DriftStatus after = monitor.cameras()[bumped].status;
    if (after == DriftStatus::kDrifted && before != after && t >= bump_s && !out.detected_s) out.detected_s = t;
    if (after == DriftStatus::kRecovered && before != after) {
      out.recovered_s = t;
      reconstructor = std::make_unique<Reconstructor>(CorrespondenceOptions(), monitor.rig());
    }
    for (const std::string& line : monitor.TakeMessages()) std::printf("  t = %6.2f s: %s\n", t, line.c_str());
  }
  const Pose& estimated = monitor.rig().cameras[bumped].cam_from_world;
  const Pose& real = truth.cameras[bumped].cam_from_world;
  out.centre_error_mm = 1e3 * (estimated.SourceOriginInTarget() - real.SourceOriginInTarget()).norm();
  out.rotation_error_deg = Eigen::AngleAxisd(estimated.rotation * real.rotation.conjugate()).angle() * 180.0 / M_PI;
  return out;
}

TEST(CameraDrift, NoFalseAlarmInTwoMinutesOfAnUnbumpedTake) {
  const Outcome o = RunTake(120.0, 1e9, 2, 0.0, Eigen::Vector3d::UnitX(), 30.0);
  EXPECT_EQ(o.false_alarms, 0);
  EXPECT_FALSE(o.detected_s.has_value());
}

class Bumped : public ::testing::TestWithParam<double> {};

TEST_P(Bumped, IsDetectedWithin5sAndItsPoseReestimated) {
  const double degrees = GetParam();
  const double bump_s = 10.3;
  const Outcome o = RunTake(24.0, bump_s, 2, degrees, Eigen::Vector3d(0.3, 1.0, 0.2));
  ASSERT_TRUE(o.detected_s.has_value()) << degrees << " deg";
  EXPECT_LE(*o.detected_s - bump_s, 5.0);
  EXPECT_EQ(o.false_alarms, 0);
  ASSERT_TRUE(o.recovered_s.has_value());
  EXPECT_LT(o.centre_error_mm, 0.2);
  EXPECT_LT(o.rotation_error_deg, 0.01);
  std::printf("%.2f deg: detected after %.2f s, recovered after %.2f s; pose off by %.4f mm, %.5f deg\n",
              degrees,
              *o.detected_s - bump_s,
              *o.recovered_s - bump_s,
              o.centre_error_mm,
              o.rotation_error_deg);
}

INSTANTIATE_TEST_SUITE_P(Degrees, Bumped, ::testing::Values(0.05, 0.2, 1.0));

// The re-estimation tries a turn about the centre first; a camera whose centre moved too (a mount that
// slipped) gets its full pose, since the turn alone leaves its residuals above normal.
TEST(CameraDrift, ACameraThatAlsoMovedGetsItsFullPose) {
  const double bump_s = 10.3;
  const Outcome o =
      RunTake(26.0, bump_s, 2, 0.2, Eigen::Vector3d(0.3, 1.0, 0.2), 60.0, Eigen::Vector3d(0.02, 0.0, 0.01));
  ASSERT_TRUE(o.detected_s.has_value());
  EXPECT_LE(*o.detected_s - bump_s, 5.0);
  EXPECT_EQ(o.false_alarms, 0);
  ASSERT_TRUE(o.recovered_s.has_value());
  std::printf("0.2 deg and 22 mm: recovered after %.2f s; pose off by %.4f mm, %.5f deg\n",
              *o.recovered_s - bump_s,
              o.centre_error_mm,
              o.rotation_error_deg);
  EXPECT_LT(o.centre_error_mm, 0.2);
  EXPECT_LT(o.rotation_error_deg, 0.01);
}

// A compact cloud (half a metre across) hardly tells a shift of the centre from a turn: the
// turn about the centre recovers a pure turn exactly where the full pose strays.
TEST(SolveCameraPose, KeepCentreSolvesATurnAboutTheCentre) {
  const Rig rig = testing::TestRig(6);
  const Camera& cam = rig.cameras[1];
  Camera truth = cam;
  truth.cam_from_world = Turned(cam.cam_from_world, Eigen::Vector3d(1.0, 0.2, -0.4), 0.3);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::uniform_real_distribution<double> box(-0.25, 0.25);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> blobs;
  while (points.size() < 1500) {
    const Eigen::Vector3d p(box(rng), box(rng), 1.0 + 2 * box(rng));
    Eigen::Vector2d uv;
    if (!Project(truth, p, &uv)) continue;
    points.push_back(p);
    blobs.push_back(uv + Eigen::Vector2d(noise(rng), noise(rng)));
  }
  const Pose turn = SolveCameraPose(cam, cam.cam_from_world, points, blobs, 1.0, nullptr, true);
  EXPECT_NEAR((turn.SourceOriginInTarget() - cam.CentreInWorld()).norm(), 0.0, 1e-9);
  EXPECT_LT(Eigen::AngleAxisd(turn.rotation * truth.cam_from_world.rotation.conjugate()).angle() * 180 / M_PI, 0.005);
  const Pose full = SolveCameraPose(cam, cam.cam_from_world, points, blobs, 1.0);
  std::printf("compact cloud: full pose centre off by %.2f mm\n",
              1e3 * (full.SourceOriginInTarget() - cam.CentreInWorld()).norm());
}

// What one judged frame costs (printed, not asserted: the machine's load decides the figure), against
// the reconstruction of the same frame as the baseline.
TEST(CameraDrift, CostOfAJudgedFrameBesideTheReconstruction) {
  const Rig rig = testing::TestRig(8);
  CameraDriftMonitor monitor(DriftOptions(), rig);
  Reconstructor reconstructor(CorrespondenceOptions(), rig);
  std::mt19937 rng(3);
  std::vector<std::vector<int>> truth_blob;
  std::vector<FrameSet> frames;
  std::vector<std::vector<Marker3D>> markers;
  for (int f = 0; f < 200; ++f) {
    std::vector<Eigen::Vector3d> points = Markers(f / 120.0);
    points.resize(40);
    frames.push_back(testing::ProjectFrame(rig, points, 0.1, rng, &truth_blob, [](int, int) { return false; }));
    frames.back().timestamp = f / 120.0;
  }
  const auto t0 = std::chrono::steady_clock::now();
  for (const FrameSet& f : frames) markers.push_back(reconstructor.Reconstruct(f));
  const auto t1 = std::chrono::steady_clock::now();
  for (size_t f = 0; f < frames.size(); ++f) monitor.Add(frames[f], markers[f]);
  const auto t2 = std::chrono::steady_clock::now();
  const double reconstruct_us = std::chrono::duration<double, std::micro>(t1 - t0).count() / frames.size();
  const double judge_us = std::chrono::duration<double, std::micro>(t2 - t1).count() / frames.size();
  std::printf("8 cameras, 40 markers: reconstruction %.0f us per frame, a judged frame %.0f us (%.2fx)\n",
              reconstruct_us,
              judge_us,
              judge_us / reconstruct_us);
  EXPECT_GT(judge_us, 0.0);
}

TEST(CameraDrift, RefusesBadOptionsAndSmallRigs) {
  DriftOptions bad;
  bad.window_s = 0;
  EXPECT_THROW(CameraDriftMonitor(bad, testing::TestRig(4)), Error);
  EXPECT_THROW(CameraDriftMonitor(DriftOptions(), testing::TestRig(2)), Error);
}

}  // namespace
}  // namespace glint::reconstruct
