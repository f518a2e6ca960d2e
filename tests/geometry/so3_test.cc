#include "geometry/so3.h"

#include <Eigen/Geometry>

#include <gtest/gtest.h>

namespace glint::geometry {
namespace {

using Eigen::Vector3d;

TEST(So3, LeftJacobianIsExactNearZeroAndLarge) {
  for (const Vector3d& w : {Vector3d(1e-9, 0, 0), Vector3d(0.3, -0.2, 0.1), Vector3d(2.5, 1.0, -0.4)}) {
    // exp(w + d) ≈ exp(J_l d) exp(w) for a small d.
    const Vector3d d(1e-6, -2e-6, 1.5e-6);
    const Eigen::Quaterniond lhs = QuaternionFromRotationVector(w + d);
    const Eigen::Quaterniond rhs =
        QuaternionFromRotationVector(LeftJacobianSO3(w) * d) * QuaternionFromRotationVector(w);
    EXPECT_LT(lhs.angularDistance(rhs), 1e-11);
  }
}

TEST(So3, SkewIsTheCrossProduct) {
  const Vector3d v(0.3, -1.2, 2.0), x(-0.7, 0.4, 1.1);
  EXPECT_LT((Skew(v) * x - v.cross(x)).norm(), 1e-15);
}

TEST(So3, PoseParamsRoundTrip) {
  const Pose pose(QuaternionFromRotationVector(Vector3d(0.4, -0.9, 1.7)), Vector3d(0.1, -2.0, 3.5));
  const auto p = PoseToParams(pose);
  const Pose back = PoseFromParams(p.data());
  EXPECT_LT(back.rotation.angularDistance(pose.rotation), 1e-12);
  EXPECT_LT((back.translation - pose.translation).norm(), 1e-15);
}

}  // namespace
}  // namespace glint::geometry
