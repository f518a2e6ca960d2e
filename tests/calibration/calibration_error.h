#pragma once
// A calibrated camera's error against the truth in the parameters of its calibration covariance
// (core/rig_covariance.h): (δw, δt) of core's left perturbation from the true pose, then the refined
// intrinsics. What the covariance tests compare with it (d² = dᵀ Σ⁻¹ d).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/camera.h"
#include "core/pose.h"
#include "core/rig_covariance.h"

namespace glint::calibration::testing {

inline Eigen::VectorXd CalibrationError(const Camera& estimate, const Camera& truth, const CalibrationCovariance& cov) {
  Eigen::VectorXd d(cov.Size());
  const Eigen::Matrix3d dR =
      estimate.cam_from_world.RotationMatrix() * truth.cam_from_world.RotationMatrix().transpose();
  d.head<3>() = RotationVectorFromQuaternion(Eigen::Quaterniond(dR));
  d.segment<3>(3) = estimate.cam_from_world.translation - truth.cam_from_world.translation;
  const auto a = estimate.intrinsics.Params(), b = truth.intrinsics.Params();
  for (size_t k = 0; k < cov.intrinsics.size(); ++k) d(6 + k) = a(cov.intrinsics[k]) - b(cov.intrinsics[k]);
  return d;
}

}  // namespace glint::calibration::testing
