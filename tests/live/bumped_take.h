#pragma once
// A take for the tests of the live camera monitor: 30 markers moving through a 6-camera ring
// (projections with 0.1 px noise, 60 frames a second, 22 s), camera 1 turned by 0.5 degrees about its
// centre from t = 5.3 s on.

#include <cmath>
#include <random>
#include <vector>

#include "tests/reconstruct/test_scene.h"

namespace glint::live::testing {

struct BumpedTake {
  Rig calibrated, bumped;
  std::vector<FrameSet> sets;  // index f and timestamp f / 60 s
};

inline BumpedTake MakeBumpedTake() {
  BumpedTake take;
  take.calibrated = reconstruct::testing::TestRig(6);
  take.bumped = take.calibrated;
  const Pose before = take.calibrated.cameras[1].cam_from_world;
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(0.5 * M_PI / 180.0, Eigen::Vector3d(1.0, 0.2, -0.4).normalized()));
  take.bumped.cameras[1].cam_from_world =
      Pose(turn * before.rotation, -(turn * before.rotation * before.SourceOriginInTarget()));
  std::mt19937 rng(5);
  for (int f = 0; f < 60 * 22; ++f) {
    const double t = f / 60.0;
    std::vector<Eigen::Vector3d> points;
    for (int k = 0; k < 30; ++k)
      points.emplace_back(1.1 * std::sin(0.5 * t + 0.4 * k),
                          1.1 * std::cos(0.37 * t + 0.9 * k),
                          1.0 + 0.6 * std::sin(0.3 * t + 1.3 * k));
    std::vector<std::vector<int>> truth;
    take.sets.push_back(reconstruct::testing::ProjectFrame(
        t >= 5.3 ? take.bumped : take.calibrated, points, 0.1, rng, &truth, [](int, int) { return false; }));
    take.sets.back().index = f;
    take.sets.back().timestamp = t;
  }
  return take;
}

}  // namespace glint::live::testing
