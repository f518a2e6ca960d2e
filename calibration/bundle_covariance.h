#pragma once
// The calibration's own uncertainty (issue 19): the covariance of each camera's pose and refined
// intrinsics at the solution of a bundle adjustment, computed with Ceres's Covariance (sparse QR of
// the Jacobian; ceres-solver.org, "Covariance Estimation"): C = (Jᵀ J)⁻¹ of the residuals in units of
// their noise, i.e. first-order propagation of the centroid noise into the parameters (Hartley &
// Zisserman, "Multiple View Geometry", 2nd ed., sec. 5.2.3; Triggs et al. 2000, sec. 10).
//
// The noise: each camera's reprojection residuals give its sigma per axis, sqrt(SSR_c / 2 n_c),
// corrected for the degrees of freedom the fit used, × sqrt(m / (m - p_eff)) with m the residuals and
// p_eff the free parameters less the distance terms (as wand_scenario.h's expected RMS); wand-length
// terms keep their distance_sigma_m. The robust loss is left out (outliers are already rejected).
//
// The gauge: a bundle adjustment's solution is defined up to a similarity (7 degrees of freedom);
// the covariance is computed with the gauge the solve used (BundleOptions::fixed_poses held, and the
// scale either from distance terms and objects or from scale_camera's held translation component),
// so it is the uncertainty of every camera relative to the held camera, in the world frame the
// solve defines; a held pose has zero covariance. The result is in the tangent space of
// core's left perturbation (core/rig.h, CalibrationCovariance): δw = J_l(w) dw for the rotation
// vector w of the solve's parameters (geometry/so3.h), δt = dt.

#include <optional>
#include <string>
#include <vector>

#include "calibration/bundle_adjustment.h"
#include "core/rig.h"
#include "core/rig_covariance.h"

namespace glint::calibration {

struct BundleCovariance {
  bool usable = false;  // Ceres computed it (false: rank-deficient, e.g. a gauge freedom left free)
  std::string message;  // why not, when not usable
  // The joint covariance of every used camera's parameters (pose + the intrinsics the options refine,
  // n = 6 + intrinsics.size() per camera), camera c's at rows offset[c] (-1: no residual uses it).
  std::vector<int> intrinsics;
  std::vector<int> offset;
  Eigen::MatrixXd joint;
  std::vector<double> noise_px;      // per camera: the sigma per axis used (see above), px
  std::vector<int> noise_residuals;  // per camera: the residuals noise_px is from (0: the others' mean)
  double seconds = 0.0;

  // Camera c's covariance with its cross blocks to the later cameras, named by `names` (rig order).
  std::optional<CalibrationCovariance> CameraCovariance(int c, const std::vector<std::string>& names) const;
  // The standard deviation of camera c's intrinsic `intrinsic` (index into the 9: 0 fx, 1 fy, ...)
  // when the solve refined it and the covariance is usable.
  std::optional<double> IntrinsicSigma(int c, int intrinsic) const;
};

// The covariance at the problem's current values, for the same options (refined intrinsics, gauge)
// as the solve that produced them.
BundleCovariance ComputeBundleCovariance(const BundleOptions& options, const BundleProblem& problem);

// Writes each camera's covariance into rig->cameras (same order as the problem's; cameras without
// one are left as they are).
void AttachCalibrationCovariance(const BundleCovariance& covariance, Rig* rig);

// Writes each camera's corrected noise (noise_px, per axis) as its rig field "wand_noise_px"
// (core/rig_covariance.h), the centroid noise the reconstruction reads; for wand calibrations, whose
// residuals are the markers' own blob centroids (a board's corners are not).
void AttachWandNoise(const BundleCovariance& covariance, Rig* rig);

// The rig's covariances after its world frame moved (floor.h's TransformRig, called with the cameras'
// new poses in *rig): x_new = s R x_old + t. With R' a camera's new rotation, from
// (exp(δw) R', s (t_c + δt) - exp(δw) R' t): δw' = δw, δt' = s δt + [R' t]× δw, i.e. T = [[I, 0],
// [[R' t]×, s I]] per camera, intrinsics unchanged; Σ_cd' = T_c Σ_cd T_dᵀ.
void MoveCalibrationCovariances(const Eigen::Vector3d& new_from_old_t, double scale, Rig* rig);

// The rig moved rigidly (floor.h's TransformRig, covariances with it) so that camera `camera` has the
// pose it has in `reference`: a calibration compared with the truth in the gauge of its covariance
// (the held camera's).
Rig InGaugeOf(const Rig& rig, const Rig& reference, int camera);

}  // namespace glint::calibration
