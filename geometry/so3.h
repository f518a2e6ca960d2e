#pragma once
// Rotations as rotation vectors (the exponential map of SO(3)) and the 6-vector pose blocks (w, t)
// that the bundle adjustments optimise: cam_from_world = (exp(w), t). The left Jacobian relates a
// change of w to a left perturbation of the rotation: exp(w + δw) = exp(J_l(w) δw) exp(w) (T. Barfoot,
// "State Estimation for Robotics", 2017, eqs. 7.77a and 7.14).

#include <Eigen/Core>

#include "core/pose.h"

namespace glint::geometry {

// The cross-product matrix: Skew(v) * x = v × x.
Eigen::Matrix3d Skew(const Eigen::Vector3d& v);

// The left Jacobian of SO(3) at rotation vector w (series expansion near w = 0).
Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& w);

// The pose block (w, t) of a pose and back.
Eigen::Matrix<double, 6, 1> PoseToParams(const Pose& pose);
Pose PoseFromParams(const double* params6);

}  // namespace glint::geometry
