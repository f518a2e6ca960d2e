#include "core/pose.h"

#include <cmath>

#include "core/error.h"

namespace glint {

Pose::Pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) : rotation(R), translation(t) { rotation.normalize(); }

Eigen::Matrix<double, 3, 4> Pose::Matrix3x4() const {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = RotationMatrix();
  m.col(3) = translation;
  return m;
}

Pose Pose::operator*(const Pose& b_from_c) const {
  Pose a_from_c;
  a_from_c.rotation = (rotation * b_from_c.rotation).normalized();
  a_from_c.translation = rotation * b_from_c.translation + translation;
  return a_from_c;
}

Pose Pose::Inverse() const {
  Pose inv;
  inv.rotation = rotation.conjugate();
  inv.translation = inv.rotation * (-translation);
  return inv;
}

Eigen::Quaterniond QuaternionFromRotationVector(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  if (theta < 1e-12) {
    // First-order expansion keeps the result exact to double precision near zero.
    return Eigen::Quaterniond(1.0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z()).normalized();
  }
  const Eigen::Vector3d axis = w / theta;
  return Eigen::Quaterniond(Eigen::AngleAxisd(theta, axis));
}

Eigen::Vector3d RotationVectorFromQuaternion(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();
  const double theta = 2.0 * std::atan2(s, q.w());
  return q.vec() * (theta / s);
}

Pose LookAt(const Eigen::Vector3d& position, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - position).normalized();
  GLINT_CHECK_MSG(z.allFinite(), "LookAt: camera position equals its target");
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitX());  // looking straight along `up`
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam_R;
  world_from_cam_R.col(0) = x;
  world_from_cam_R.col(1) = y;
  world_from_cam_R.col(2) = z;
  const Eigen::Matrix3d R = world_from_cam_R.transpose();
  return Pose(R, -R * position);
}

}  // namespace glint
