#pragma once
// The calibration's share of a triangulated point's uncertainty (issue 19): cameras whose poses and
// intrinsics are known only to within their calibration covariance (core/rig_covariance.h: each
// camera's block and its cross blocks with the other cameras of the same calibration) move each view's
// projection by K_i δθ_i, to first order, with
//
//   K_i = d(u, v) / d(δw, δt, refined intrinsics)   of view i at the point,
//
// d(x_cam)/d(δw) = -[R X]×, d(x_cam)/d(δt) = I for core's left perturbation (cam_from_world' =
// (exp(δw) R, t + δt)) and the intrinsics' Jacobian of core's DistortNormalized. The point fitted to
// the views with weights W_i = I / σ_i² moves by dX = -H⁻¹ Σ_i J_iᵀ W_i K_i δθ_i (H = Σ_i J_iᵀ W_i J_i),
// so the calibration adds
//
//   Σ_cal = Σ_i Σ_j A_i Σ_ij A_jᵀ,   A_i = H⁻¹ J_iᵀ W_i K_i,
//
// to the centroid term H⁻¹ (reconstruct/correspondence.h). The cross blocks matter: the cameras of one
// calibration err together (a common scale, poses relative to the held camera), and a marker's views
// then agree on a displaced point instead of averaging their errors out. A rig whose file has no cross
// blocks is taken as independent cameras.

#include <Eigen/Core>
#include <vector>

#include "core/camera.h"
#include "core/rig.h"
#include "core/rig_covariance.h"

namespace glint::geometry {

class CalibrationNoise {
 public:
  static constexpr int kMaxParams = 15;  // 6 pose + 9 intrinsics per camera
  using Jacobian = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxParams>;

  CalibrationNoise() = default;
  // From the rig's fields; empty() when no camera has a calibration covariance.
  explicit CalibrationNoise(const Rig& rig);

  bool empty() const { return joint_.size() == 0; }
  bool Has(int camera) const { return camera >= 0 && camera < static_cast<int>(size_.size()) && size_[camera] > 0; }
  int Size(int camera) const { return size_[camera]; }
  using Block = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxParams, kMaxParams>;
  // Σ_cd, the covariance between cameras c's and d's parameters (both Has()).
  const Block& Between(int c, int d) const { return blocks_[c * size_.size() + d]; }

  // K of camera c (Has(c)) for a point at `point_in_camera` (= R X + t, z > 0): 2 × Size(c).
  Jacobian ViewJacobian(int c, const Camera& camera, const Eigen::Vector3d& point_in_camera) const;

  // Σ_cal (m²) of a point fitted with per-view weights 1 / σ_i²: `cameras` and `sigma_px` per view,
  // J the views' d(u,v)/dX, `covariance` the centroid term H⁻¹; views of cameras without a covariance
  // contribute nothing. Uses scratch space: one object per thread.
  //
  // Computed in pixel space: K_i has rank 2, so with G_i = H⁻¹ J_iᵀ W_i (A_i = G_i K_i)
  //   Σ_cal = Σ_i Σ_j G_i C_ij G_jᵀ,   C_ij = K_i Σ_ij K_jᵀ (2 × 2, C_ji = C_ijᵀ),
  // the same sum regrouped: per camera pair 2·10·10 + 2·10·2 products instead of 3·10·10 + 3·10·3.
  Eigen::Matrix3d PointCovariance(const Rig& rig,
                                  const std::vector<int>& cameras,
                                  const std::vector<Eigen::Matrix<double, 2, 3>>& J,
                                  const std::vector<double>& sigma_px,
                                  const Eigen::Matrix3d& covariance,
                                  const Eigen::Vector3d& point) const;

 private:
  std::vector<int> offset_, size_;            // per rig camera (size 0: none)
  std::vector<std::vector<int>> intrinsics_;  // per rig camera: its refined intrinsics
  Eigen::MatrixXd joint_;
  std::vector<Block> blocks_;  // Σ_cd per camera pair (c * cameras + d), fixed capacity (no allocation)
  // The same as fixed 10 x 10 matrices when every camera has 10 parameters (pose, fx, fy, k1, k2).
  std::vector<Eigen::Matrix<double, 10, 10>> blocks10_;
  // Scratch per view of a camera with a covariance: its camera, G_i, K_i; and C_ij (i <= j, i * V + j).
  mutable std::vector<int> v_cameras_;
  mutable std::vector<Eigen::Matrix<double, 3, 2>> g_;
  mutable std::vector<Jacobian> k_;
  mutable std::vector<Eigen::Matrix2d> c_;

  // Σ_i G_i Σ_j C_ij G_jᵀ from g_ and c_ (symmetrised).
  Eigen::Matrix3d SumPixelTerms() const;
};

}  // namespace glint::geometry
