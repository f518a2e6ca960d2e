#include "geometry/so3.h"

#include <cmath>

namespace glint::geometry {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& w) {
  const double theta2 = w.squaredNorm();
  const Eigen::Matrix3d W = Skew(w);
  if (theta2 < 1e-10) return Eigen::Matrix3d::Identity() + 0.5 * W + W * W / 6.0;
  const double theta = std::sqrt(theta2);
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(theta)) / theta2 * W +
         (theta - std::sin(theta)) / (theta2 * theta) * W * W;
}

Eigen::Matrix<double, 6, 1> PoseToParams(const Pose& pose) {
  Eigen::Matrix<double, 6, 1> p;
  p.head<3>() = RotationVectorFromQuaternion(pose.rotation);
  p.tail<3>() = pose.translation;
  return p;
}

Pose PoseFromParams(const double* p) {
  return Pose(QuaternionFromRotationVector(Eigen::Vector3d(p[0], p[1], p[2])), Eigen::Vector3d(p[3], p[4], p[5]));
}

}  // namespace glint::geometry
