#pragma once
// The coordinate conventions the stream servers offer (live/stream_vrpn.h, live/stream_natnet.h): the
// rig's world frame as it is (z up, metres), or turned -90 degrees about x into y up (x, z, -y), the
// convention of Unity, of Motive's default and of its VRPN. A pose is conjugated, so that a body at rest
// in one frame is at rest (identity rotation) in the other.

#include <Eigen/Geometry>
#include <cmath>

#include "core/pose.h"

namespace glint::live {

inline const Eigen::Quaterniond& YUpFromZUpRotation() {
  static const Eigen::Quaterniond turn(Eigen::AngleAxisd(-M_PI / 2.0, Eigen::Vector3d::UnitX()));
  return turn;
}

inline Eigen::Vector3d YUpFromZUp(const Eigen::Vector3d& p) { return Eigen::Vector3d(p.x(), p.z(), -p.y()); }

inline Pose YUpFromZUp(const Pose& p) {
  const Eigen::Quaterniond& turn = YUpFromZUpRotation();
  return Pose(turn * p.rotation * turn.conjugate(), YUpFromZUp(p.translation));
}

}  // namespace glint::live
