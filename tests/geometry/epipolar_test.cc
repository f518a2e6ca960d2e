#include "geometry/epipolar.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/calibration/ring_rigs.h"

namespace glint::geometry {
namespace {

TEST(Epipolar, ProjectionsOfOnePointSatisfyTheEpipolarConstraint) {
  const Rig rig = calibration::testing::RingRig(4);  // no distortion: pixels are ideal pixels
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d X(u(rng), u(rng), 1.0 + u(rng));
    Eigen::Vector2d a, b, c;
    ASSERT_TRUE(Project(rig.cameras[0], X, &a) && Project(rig.cameras[1], X, &b));
    const Eigen::Matrix3d F = FundamentalMatrix(rig.cameras[0], rig.cameras[1]);
    const Eigen::Vector3d line = F * a.homogeneous();                              // the epipolar line of a in camera 1
    EXPECT_LT(std::abs(b.homogeneous().dot(line)) / line.head<2>().norm(), 1e-6);  // px
    // Another point's projection is off the line.
    ASSERT_TRUE(Project(rig.cameras[1], X + Eigen::Vector3d(0.0, 0.0, 0.05), &c));
    EXPECT_GT(std::abs(c.homogeneous().dot(line)) / line.head<2>().norm(), 1.0);
  }
}

}  // namespace
}  // namespace glint::geometry
