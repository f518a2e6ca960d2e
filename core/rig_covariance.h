#pragma once
// An optional field of the rig file (core/rig.h, README "The rig file"): a camera's calibration
// covariance. Read and checked by ParseRig, kept in Camera::extra as written (so a rig round-trips
// exactly, and rigs without it load as before).

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"

namespace glint {

// The calibration's own uncertainty of one camera (optional rig field "calibration_covariance", written
// by the wand calibration; README "The rig file"): the covariance of the camera's pose and of the
// intrinsics the calibration refined, from the bundle adjustment (calibration/bundle_covariance.h).
// The pose part is in the tangent space of cam_from_world under core's left perturbation
// (camera.h, Project's J_pose): cam_from_world' = (exp(δw) R, t + δt), parameters (wx, wy, wz) in
// radians (a rotation vector in the camera frame) and (tx, ty, tz) in metres; then the refined
// intrinsics among fx, fy, cx, cy, k1, k2, p1, p2, k3 in that order, pixels and unitless.
// The gauge is the calibration's: the uncertainty is relative to the camera whose pose it held.
// The cameras of one calibration are correlated (they share its points and its gauge): "cross" holds
// the covariance between this camera's parameters (rows) and those of each later camera of the rig
// (columns, that camera's own parameter order), by camera name.
struct CalibrationCovariance {
  std::vector<int> intrinsics;  // indices into CameraIntrinsics::Params of the refined intrinsics, ascending
  Eigen::MatrixXd matrix;       // (6 + intrinsics) square, symmetric, positive semi-definite
  std::map<std::string, Eigen::MatrixXd> cross;  // with later cameras, by name (may be empty)

  int Size() const { return 6 + static_cast<int>(intrinsics.size()); }
};

// The field's key in the rig file and its parameter names, in the order above.
inline constexpr const char* kCalibrationCovarianceKey = "calibration_covariance";

// The field of a camera's centroid noise as its wand calibration measured it (optional, written by
// calibration/wand.h): the per-axis sigma of its reprojection residuals in pixels, corrected for the
// degrees of freedom the bundle adjustment used (BundleCovariance::noise_px: the raw RMS is biased low
// by sqrt(1 - p_eff / m)). The reconstruction reads it before "wand_rms_px" (the raw 2D RMS, / sqrt 2;
// geometry/point_covariance.h's RigCentroidNoise). ParseRig checks it is a positive number.
inline constexpr const char* kWandNoiseKey = "wand_noise_px";

// The camera's calibration covariance (nullopt when the rig file has none). The field is checked by
// ParseRig, so this does not throw for a rig that was read.
std::optional<CalibrationCovariance> GetCalibrationCovariance(const Camera& camera);
// Stores it in the camera's rig fields (kept exactly through a write and a read).
void SetCalibrationCovariance(const CalibrationCovariance& covariance, Camera* camera);

}  // namespace glint
