#include "core/camera.h"

#include <cmath>

namespace glint {

Eigen::Matrix<double, 9, 1> CameraIntrinsics::Params() const {
  Eigen::Matrix<double, 9, 1> p;
  p << fx, fy, cx, cy, dist[0], dist[1], dist[2], dist[3], dist[4];
  return p;
}

CameraIntrinsics CameraIntrinsics::FromParams(int w, int h, const Eigen::Matrix<double, 9, 1>& p) {
  CameraIntrinsics intr;
  intr.width = w;
  intr.height = h;
  intr.fx = p[0];
  intr.fy = p[1];
  intr.cx = p[2];
  intr.cy = p[3];
  for (int i = 0; i < 5; ++i) intr.dist[i] = p[4 + i];
  return intr;
}

bool CameraIntrinsics::HasDistortion() const {
  for (double d : dist)
    if (d != 0.0) return true;
  return false;
}

Eigen::Vector2d DistortNormalized(const CameraIntrinsics& c,
                                  const Eigen::Vector2d& xy,
                                  Eigen::Matrix2d* J_xy,
                                  Eigen::Matrix<double, 2, 9>* J_intr) {
  const double k1 = c.dist[0], k2 = c.dist[1], p1 = c.dist[2], p2 = c.dist[3], k3 = c.dist[4];
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double radial = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  if (J_xy) {
    const double dradial_dr2 = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;
    const double dxd_dx = radial + 2.0 * x * x * dradial_dr2 + 2.0 * p1 * y + 6.0 * p2 * x;
    const double dxd_dy = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
    const double dyd_dx = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
    const double dyd_dy = radial + 2.0 * y * y * dradial_dr2 + 6.0 * p1 * y + 2.0 * p2 * x;
    *J_xy << c.fx * dxd_dx, c.fx * dxd_dy, c.fy * dyd_dx, c.fy * dyd_dy;
  }
  if (J_intr) {
    J_intr->setZero();
    (*J_intr)(0, 0) = xd;
    (*J_intr)(1, 1) = yd;
    (*J_intr)(0, 2) = 1.0;
    (*J_intr)(1, 3) = 1.0;
    (*J_intr)(0, 4) = c.fx * x * r2;
    (*J_intr)(1, 4) = c.fy * y * r2;
    (*J_intr)(0, 5) = c.fx * x * r4;
    (*J_intr)(1, 5) = c.fy * y * r4;
    (*J_intr)(0, 6) = c.fx * 2.0 * x * y;
    (*J_intr)(1, 6) = c.fy * (r2 + 2.0 * y * y);
    (*J_intr)(0, 7) = c.fx * (r2 + 2.0 * x * x);
    (*J_intr)(1, 7) = c.fy * 2.0 * x * y;
    (*J_intr)(0, 8) = c.fx * x * r6;
    (*J_intr)(1, 8) = c.fy * y * r6;
  }
  return {c.fx * xd + c.cx, c.fy * yd + c.cy};
}

bool Project(const Camera& camera,
             const Eigen::Vector3d& point_in_world,
             Eigen::Vector2d* pixel,
             Eigen::Matrix<double, 2, 3>* J_point,
             Eigen::Matrix<double, 2, 6>* J_pose,
             Eigen::Matrix<double, 2, 9>* J_intrinsics) {
  const Eigen::Vector3d rotated = camera.cam_from_world.rotation * point_in_world;
  const Eigen::Vector3d p = rotated + camera.cam_from_world.translation;
  if (!(p.z() > 1e-9)) return false;
  const double inv_z = 1.0 / p.z();
  const Eigen::Vector2d xy(p.x() * inv_z, p.y() * inv_z);
  Eigen::Matrix2d J_xy;
  const bool need_chain = J_point || J_pose;
  *pixel = DistortNormalized(camera.intrinsics, xy, need_chain ? &J_xy : nullptr, J_intrinsics);
  if (need_chain) {
    Eigen::Matrix<double, 2, 3> J_xy_cam;
    J_xy_cam << inv_z, 0.0, -p.x() * inv_z * inv_z, 0.0, inv_z, -p.y() * inv_z * inv_z;
    const Eigen::Matrix<double, 2, 3> J_cam = J_xy * J_xy_cam;  // d(u,v)/d(x_cam)
    if (J_point) *J_point = J_cam * camera.cam_from_world.RotationMatrix();
    if (J_pose) {
      // d(exp(δw) R x)/dδw = -[R x]_×
      Eigen::Matrix3d skew;
      skew << 0.0, -rotated.z(), rotated.y(), rotated.z(), 0.0, -rotated.x(), -rotated.y(), rotated.x(), 0.0;
      J_pose->leftCols<3>() = -J_cam * skew;
      J_pose->rightCols<3>() = J_cam;
    }
  }
  return true;
}

std::optional<Eigen::Vector2d> UndistortToNormalized(const CameraIntrinsics& intr, const Eigen::Vector2d& pixel) {
  const Eigen::Vector2d target((pixel.x() - intr.cx) / intr.fx, (pixel.y() - intr.cy) / intr.fy);
  if (!intr.HasDistortion()) return target;
  // Newton on f(xy) = distort(xy) - pixel, starting from the distorted point. The Jacobian of
  // DistortNormalized is in pixels; work in pixels so the tolerance is meaningful.
  Eigen::Vector2d xy = target;
  for (int iter = 0; iter < 50; ++iter) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d r = DistortNormalized(intr, xy, &J) - pixel;
    if (!r.allFinite()) return std::nullopt;
    if (r.norm() < 1e-11) return xy;
    const double det = J.determinant();
    if (!(std::abs(det) > 1e-12)) return std::nullopt;
    Eigen::Vector2d step = J.inverse() * r;
    // Damp steps that would jump far outside the image: the polynomial turns over there.
    const double max_step = 0.5 * (1.0 + xy.norm());
    if (step.norm() > max_step) step *= max_step / step.norm();
    xy -= step;
  }
  // Accept a solution that stalled just above the tolerance from rounding.
  const Eigen::Vector2d r = DistortNormalized(intr, xy) - pixel;
  if (r.norm() < 1e-8) return xy;
  return std::nullopt;
}

std::optional<Eigen::Vector2d> UndistortPixel(const CameraIntrinsics& intr, const Eigen::Vector2d& pixel) {
  const auto xy = UndistortToNormalized(intr, pixel);
  if (!xy) return std::nullopt;
  return Eigen::Vector2d(intr.fx * xy->x() + intr.cx, intr.fy * xy->y() + intr.cy);
}

std::optional<Eigen::Vector3d> UnprojectToWorldRay(const Camera& camera, const Eigen::Vector2d& pixel) {
  const auto xy = UndistortToNormalized(camera.intrinsics, pixel);
  if (!xy) return std::nullopt;
  const Eigen::Vector3d ray_cam = Eigen::Vector3d(xy->x(), xy->y(), 1.0).normalized();
  return camera.cam_from_world.rotation.conjugate() * ray_cam;
}

}  // namespace glint
