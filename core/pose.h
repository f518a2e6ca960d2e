#pragma once
// Rigid transforms as small value types. Names say which frame maps to which (STYLE.md, habit 4):
// `cam_from_world * point_in_world` gives the point in the camera frame, and
// `a_from_c = a_from_b * b_from_c`.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace glint {

struct Pose {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // unit quaternion
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();         // metres

  Pose() = default;
  Pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) : rotation(q.normalized()), translation(t) {}
  Pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);

  static Pose Identity() { return Pose(); }

  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }
  Eigen::Matrix<double, 3, 4> Matrix3x4() const;

  // x_b = R * x_a + t for a pose b_from_a.
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const { return rotation * point + translation; }
  // a_from_c = a_from_b * b_from_c.
  Pose operator*(const Pose& b_from_c) const;
  Pose Inverse() const;

  // The position of this pose's source-frame origin seen from the target frame's side, i.e. for
  // cam_from_world the camera centre in world coordinates: -R^T t.
  Eigen::Vector3d SourceOriginInTarget() const { return rotation.conjugate() * (-translation); }
};

// Rotation vector (axis * angle, radians) to quaternion and back; exact near zero.
Eigen::Quaterniond QuaternionFromRotationVector(const Eigen::Vector3d& w);
Eigen::Vector3d RotationVectorFromQuaternion(const Eigen::Quaterniond& q);

// A pose at `position_in_world` whose optical axis (+z) points at `target_in_world`, with image +y
// (down) as close to world -`up` as possible. Returns cam_from_world.
Pose LookAt(const Eigen::Vector3d& position_in_world,
            const Eigen::Vector3d& target_in_world,
            const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

}  // namespace glint
