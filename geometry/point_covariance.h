#pragma once
// The expected uncertainty of a triangulated point: first-order propagation of independent, isotropic
// centroid noise (sigma px per axis in view i) through the projections, i.e. the inverse of the
// Gauss–Newton normal matrix of the reprojection error at the point (R. Hartley, A. Zisserman,
// "Multiple View Geometry", 2nd ed., sec. 5.2.3, covariance of an ML estimate):
//
//   Σ = ( Σ_i J_iᵀ J_i / σ_i² )⁻¹,   J_i = d(u, v) / d(X) of view i (core's Project)
//
// It depends only on the geometry and the noise, not on observations: what a rig can do at a point.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "core/camera.h"
#include "core/rig.h"

namespace glint::geometry {

// Σ (m²) of `point` (world, metres) seen by `cameras` with per-axis centroid noise `sigma_px` (one per
// camera, > 0). nullopt with fewer than two cameras, a camera the point is not in front of, or rays
// too close to parallel for the normal matrix to be inverted (its condition number over 1e12).
std::optional<Eigen::Matrix3d> PointCovariance(const std::vector<const Camera*>& cameras,
                                               const std::vector<double>& sigma_px,
                                               const Eigen::Vector3d& point);

// Σ = information⁻¹ for the normal matrix of a point, Σ_i J_iᵀ J_i / σ_i² (what PointCovariance sums);
// nullopt where it is not positive definite or its condition number is over 1e12.
std::optional<Eigen::Matrix3d> InvertInformation(const Eigen::Matrix3d& information);

// The centroid noise per axis (px) of each rig camera as its calibration measured it: the rig file's
// "wand_noise_px" (per axis, corrected for the fit's degrees of freedom; core/rig_covariance.h), else
// its "wand_rms_px" (the raw RMS reprojection error of the bundle adjustment, a 2D norm) / sqrt(2);
// cameras with neither (or with a value that is not a positive number) get `fallback_px`.
std::vector<double> RigCentroidNoise(const Rig& rig, double fallback_px);

// The RMS 3D error that Σ predicts: sqrt(trace Σ), metres.
inline double RmsError(const Eigen::Matrix3d& covariance) { return std::sqrt(std::max(0.0, covariance.trace())); }

}  // namespace glint::geometry
