#include "calibration/rig_comparison.h"

#include <cmath>

#include <gtest/gtest.h>

#include "calibration/floor.h"
#include "core/error.h"
#include "tests/calibration/ring_rigs.h"

namespace glint::calibration {
namespace {

Rig Ring6() { return testing::RingRig(6); }

TEST(RigComparison, SimilarityMovedRigIsTheSame) {
  const Rig truth = Ring6();
  geometry::Similarity3 moved;
  moved.scale = 0.37;
  moved.R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  moved.t = Eigen::Vector3d(4, -5, 6);
  const Rig estimate = TransformRig(truth, moved);
  const RigComparison c = CompareRigs(truth, estimate, true);
  EXPECT_LT(c.max_centre_error_m, 1e-9);
  EXPECT_LT(c.max_rotation_error_rad, 1e-9);
  EXPECT_NEAR(c.reference_from_estimate.scale, 1.0 / 0.37, 1e-9);
  // Without scale the size difference remains.
  EXPECT_GT(CompareRigs(truth, estimate, false).max_centre_error_m, 1.0);
}

TEST(RigComparison, OneMovedCameraShowsItsError) {
  const Rig truth = Ring6();
  Rig estimate = truth;
  Camera& cam = estimate.cameras[2];
  const Eigen::Vector3d centre = cam.CentreInWorld() + Eigen::Vector3d(0.0, 0.0, 0.006);
  cam.cam_from_world.translation = -(cam.cam_from_world.rotation * centre);
  estimate.cameras[4].intrinsics.fx *= 1.01;
  const RigComparison c = CompareRigs(truth, estimate, false);
  // The rigid alignment spreads a 6 mm move of one of six cameras: it stays the largest error.
  EXPECT_GT(c.centre_error_m[2], 0.0025);
  EXPECT_LT(c.centre_error_m[2], 0.006);
  EXPECT_EQ(c.max_centre_error_m, c.centre_error_m[2]);
  EXPECT_NEAR(c.focal_error[4], 0.01, 1e-12);
  EXPECT_EQ(c.focal_error[0], 0.0);
}

TEST(RigComparison, MismatchedOrDegenerateRigsAreErrors) {
  const Rig truth = Ring6();
  Rig fewer = truth;
  fewer.cameras.pop_back();
  EXPECT_THROW(CompareRigs(truth, fewer, true), Error);
  Rig two = truth;
  two.cameras.resize(2);
  EXPECT_THROW(CompareRigs(two, two, true), Error);
}

}  // namespace
}  // namespace glint::calibration
