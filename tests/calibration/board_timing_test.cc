#include "calibration/board_timing.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "calibration/board_rig.h"
#include "capture/synthetic/rig_layouts.h"
#include "core/camera.h"

namespace glint::calibration {
namespace {

// A detection of corners 0..n-1 at `frame`, corner i at origin + (10 i, 0) px.
BoardDetection Row(int64_t frame, const Eigen::Vector2d& origin, int n) {
  BoardDetection d;
  d.frame = frame;
  for (int i = 0; i < n; ++i) {
    d.ids.push_back(i);
    d.image_points.push_back(origin + Eigen::Vector2d(10.0 * i, 0.0));
  }
  return d;
}

TEST(CornerVelocities, CentralDifferenceOverInstantsOneSidedAtTheEnds) {
  BoardViews views;
  const Eigen::Vector2d v(3.0, -4.0);  // pixels per instant
  // Frames 0, 1, 2 at instants 10, 12, 13; frame 5 has no neighbour.
  views.views = {Row(0, 10.0 * v, 4), Row(1, 12.0 * v, 4), Row(2, 13.0 * v, 3), Row(5, Eigen::Vector2d(1, 1), 4)};
  const std::vector<int64_t> instants = {10, 12, 13, 14, 15, 16};
  const CornerVelocities cv = EstimateCornerVelocities(views, instants);
  ASSERT_EQ(cv.velocity.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_LT((cv.velocity[0][i] - v).norm(), 1e-12);  // forward only
  for (int i = 0; i < 3; ++i) EXPECT_LT((cv.velocity[1][i] - v).norm(), 1e-12);  // central, over 3 instants
  EXPECT_LT((cv.velocity[1][3] - v).norm(), 1e-12);  // corner 3 missing in frame 2: backward
  for (int i = 0; i < 3; ++i) EXPECT_LT((cv.velocity[2][i] - v).norm(), 1e-12);  // backward only
  for (int i = 0; i < 4; ++i) EXPECT_EQ(cv.velocity[3][i], Eigen::Vector2d::Zero());
  EXPECT_NEAR(cv.speed[1], 5.0, 1e-12);
  EXPECT_EQ(cv.speed[3], -1.0);
}

TEST(TimeShiftFit, RecoversTheShiftShrinksWithoutMotionAndClamps) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.2);
  TimeShiftFit fit, still;
  for (int i = 0; i < 30; ++i) {
    const Eigen::Vector2d v(20.0 + i, 10.0 - i);
    fit.Add(0.23 * v + Eigen::Vector2d(noise(rng), noise(rng)), v);
    still.Add(Eigen::Vector2d(noise(rng), noise(rng)), Eigen::Vector2d::Zero());
  }
  EXPECT_NEAR(fit.Shift(11.0, 0.5), 0.23, 0.01);
  EXPECT_EQ(still.Shift(11.0, 0.5), 0.0);
  EXPECT_EQ(fit.Shift(11.0, 0.1), 0.1);
}

// A board moved through a 4-camera rig whose cameras are exposed at k + offset_c + jitter_c,k instead
// of at instant k: with per-view time shifts the rig comes out closer to the truth and the RMS falls to
// the corner noise.
constexpr int kInstants = 40;

struct Scene {
  Rig rig;
  std::vector<BoardRigCamera> cameras;
  std::vector<std::vector<double>> exposure;  // [camera][frame]: the true exposure instant
};

Scene JitteredScene(const BoardSpec& board, uint32_t seed) {
  synthetic::RingLayoutOptions ring;
  ring.ring_radius = 1.2;
  ring.camera_height = 2.2;
  ring.target_height = 1.0;
  Scene s;
  s.rig = synthetic::MakeRingRig(ring);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.08, 0.08);
  std::normal_distribution<double> noise(0.0, 0.15);
  const double offsets[4] = {0.0, 0.1, -0.12, 0.08};  // instants
  const Eigen::Vector3d centre_in_board(0.5 * board.cols * board.square, 0.5 * board.rows * board.square, 0.0);
  const auto world_from_board = [&](double t) {
    const Eigen::Quaterniond q = Eigen::AngleAxisd(0.6 * std::sin(0.21 * t), Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(0.35 * std::sin(0.17 * t), Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(0.3 * std::cos(0.13 * t), Eigen::Vector3d::UnitY());
    const Eigen::Vector3d p(0.25 * std::cos(0.15 * t), 0.25 * std::sin(0.15 * t), 1.0 + 0.1 * std::sin(0.3 * t));
    return Pose(q, p - q * centre_in_board);
  };
  for (int c = 0; c < 4; ++c) {
    BoardRigCamera cam;
    cam.name = s.rig.cameras[c].name;
    cam.intrinsics = s.rig.cameras[c].intrinsics;
    cam.views.camera = cam.name;
    cam.views.width = cam.intrinsics->width;
    cam.views.height = cam.intrinsics->height;
    s.exposure.emplace_back();
    for (int k = 0; k < kInstants; ++k) {
      s.exposure[c].push_back(k + offsets[c] + jitter(rng));
      const Pose pose = world_from_board(s.exposure[c][k]);
      BoardDetection d;
      d.frame = k;
      for (int id = 0; id < board.NumCorners(); ++id) {
        Eigen::Vector2d px;
        if (!Project(s.rig.cameras[c], pose * board.CornerInBoard(id), &px)) continue;
        d.ids.push_back(id);
        d.image_points.push_back(px + Eigen::Vector2d(noise(rng), noise(rng)));
      }
      cam.views.views.push_back(d);
    }
    cam.views.frames_read = kInstants;
    s.cameras.push_back(cam);
  }
  return s;
}

// Largest centre-distance error (fraction) and relative-rotation error (degrees) over camera pairs.
std::pair<double, double> PairErrors(const Rig& truth, const Rig& rig) {
  double dist = 0.0, rot = 0.0;
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) {
      const double d0 = (truth.cameras[a].CentreInWorld() - truth.cameras[b].CentreInWorld()).norm();
      const double d = (rig.cameras[a].CentreInWorld() - rig.cameras[b].CentreInWorld()).norm();
      const auto rel = [](const Rig& r, int i, int j) {
        return r.cameras[i].cam_from_world.rotation * r.cameras[j].cam_from_world.rotation.conjugate();
      };
      dist = std::max(dist, std::abs(d - d0) / d0);
      rot = std::max(rot, rel(rig, a, b).angularDistance(rel(truth, a, b)) * 180.0 / M_PI);
    }
  return {dist, rot};
}

TEST(BoardRigTimeShift, PerViewShiftsUndoUnsynchronisedExposures) {
  const BoardSpec board = ParseBoardSpec("charuco:5x6:0.045");
  const Scene s = JitteredScene(board, 11);
  BoardRigOptions options;
  options.refine_intrinsics = false;
  const BoardRigResult plain = CalibrateBoardRig(options, board, s.cameras);
  options.time_shift = BoardRigOptions::TimeShift::kPerView;
  const BoardRigResult shifted = CalibrateBoardRig(options, board, s.cameras);
  const auto [d0, r0] = PairErrors(s.rig, plain.rig);
  const auto [d1, r1] = PairErrors(s.rig, shifted.rig);
  std::printf(
      "no shift: RMS %.3f px, distances %.3f %%, rotations %.3f deg; per-view shift: RMS %.3f px, %.3f %%, "
      "%.3f deg (%d rounds)\n",
      plain.rms_px,
      100 * d0,
      r0,
      shifted.rms_px,
      100 * d1,
      r1,
      shifted.time_shift_rounds);
  for (const auto& c : shifted.cameras)
    std::printf("  %s: RMS shift %.3f instants\n", c.name.c_str(), c.rms_time_shift);
  EXPECT_GT(plain.rms_px, 1.0);     // the timing errors are visible ...
  EXPECT_LT(shifted.rms_px, 0.25);  // ... and gone (corner noise 0.15 px per axis: 0.21 px)
  EXPECT_LT(d1, 0.2 * d0);
  EXPECT_LT(r1, 0.2 * r0);
  // The shifts themselves: exposure of the view minus the root camera's at that instant.
  const int root = shifted.tree.front().first;
  double sum = 0.0;
  int n = 0;
  for (int c = 0; c < 4; ++c)
    for (const auto& [instant, shift] : shifted.cameras[c].time_shifts) {
      const double truth = s.exposure[c][instant] - s.exposure[root][instant];
      sum += (shift - truth) * (shift - truth);
      ++n;
    }
  ASSERT_EQ(n, 4 * kInstants);
  std::printf("per-view shifts: RMS error %.4f instants\n", std::sqrt(sum / n));
  EXPECT_LT(std::sqrt(sum / n), 0.025);  // the true shifts spread 0.12 instants RMS

  // One shift per camera takes out the constant offsets, not the jitter.
  options.time_shift = BoardRigOptions::TimeShift::kPerCamera;
  const BoardRigResult constant = CalibrateBoardRig(options, board, s.cameras);
  const auto [d2, r2] = PairErrors(s.rig, constant.rig);
  std::printf("per-camera shift: RMS %.3f px, %.3f %%, %.3f deg (%d rounds)\n",
              constant.rms_px,
              100 * d2,
              r2,
              constant.time_shift_rounds);
  EXPECT_LT(constant.rms_px, plain.rms_px);
  EXPECT_GT(constant.rms_px, shifted.rms_px);
}

TEST(BoardRigTimeShift, FastViewsAreLeftOutAboveTheSpeedLimit) {
  const BoardSpec board = ParseBoardSpec("charuco:5x6:0.045");
  const Scene s = JitteredScene(board, 3);
  std::vector<double> speeds;
  for (const BoardRigCamera& c : s.cameras)
    for (double v : EstimateCornerVelocities(c.views, c.instant_of_frame).speed) speeds.push_back(v);
  std::nth_element(speeds.begin(), speeds.begin() + speeds.size() / 2, speeds.end());
  BoardRigOptions options;
  options.refine_intrinsics = false;
  options.max_board_speed_px = speeds[speeds.size() / 2];  // the median view speed
  const BoardRigResult r = CalibrateBoardRig(options, board, s.cameras);
  int fast = 0, used = 0;
  for (const auto& c : r.cameras) {
    fast += c.fast_views;
    used += c.views;
  }
  EXPECT_EQ(fast + used, 4 * kInstants);
  EXPECT_NEAR(fast, 2 * kInstants, 2);  // the views above the median
}

}  // namespace
}  // namespace glint::calibration
