#include "geometry/epipolar.h"

#include <Eigen/Dense>

#include "geometry/so3.h"

namespace glint::geometry {
namespace {

Eigen::Matrix3d IntrinsicMatrix(const CameraIntrinsics& in) {
  Eigen::Matrix3d K;
  K << in.fx, 0.0, in.cx, 0.0, in.fy, in.cy, 0.0, 0.0, 1.0;
  return K;
}

}  // namespace

Eigen::Matrix3d FundamentalMatrix(const Camera& camera_i, const Camera& camera_j) {
  const Eigen::Matrix3d Ri = camera_i.cam_from_world.RotationMatrix();
  const Eigen::Matrix3d Rj = camera_j.cam_from_world.RotationMatrix();
  const Eigen::Matrix3d R = Rj * Ri.transpose();  // cam_j_from_cam_i
  const Eigen::Vector3d t = camera_j.cam_from_world.translation - R * camera_i.cam_from_world.translation;
  const Eigen::Matrix3d E = Skew(t) * R;  // essential matrix, H&Z eq. 9.12
  return IntrinsicMatrix(camera_j.intrinsics).inverse().transpose() * E *
         IntrinsicMatrix(camera_i.intrinsics).inverse();
}

}  // namespace glint::geometry
