#pragma once
// Pinhole camera with OpenCV's 5-coefficient Brown–Conrady distortion (k1, k2, p1, p2, k3).
// Projection agrees with cv::projectPoints; pixel coordinates follow OpenCV (the centre of the
// top-left pixel is (0, 0)).
//
//   x_cam = R * x_world + t                    (cam_from_world)
//   (x, y) = (X / Z, Y / Z),  r² = x² + y²
//   x_d = x (1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2 x²)
//   y_d = y (1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2 y²) + 2 p2 x y
//   u = fx x_d + cx,  v = fy y_d + cy

#include <Eigen/Core>
#include <array>
#include <map>
#include <optional>
#include <string>

#include "core/pose.h"

namespace glint {

struct CameraIntrinsics {
  int width = 0;                                 // pixels
  int height = 0;                                // pixels
  double fx = 1.0, fy = 1.0;                     // focal lengths, pixels
  double cx = 0.0, cy = 0.0;                     // principal point, pixels
  std::array<double, 5> dist = {0, 0, 0, 0, 0};  // k1, k2, p1, p2, k3 (OpenCV order)

  // Parameter order used by the intrinsics Jacobian: fx, fy, cx, cy, k1, k2, p1, p2, k3.
  static constexpr int kNumParams = 9;
  Eigen::Matrix<double, kNumParams, 1> Params() const;
  static CameraIntrinsics FromParams(int width, int height, const Eigen::Matrix<double, kNumParams, 1>& p);

  bool HasDistortion() const;
};

struct Camera {
  std::string name;
  CameraIntrinsics intrinsics;
  Pose cam_from_world;
  // Rig-file fields Glint does not interpret (serial, exposure, ...), kept as raw JSON text by key
  // so that a rig file round-trips exactly.
  std::map<std::string, std::string> extra;

  Eigen::Vector3d CentreInWorld() const { return cam_from_world.SourceOriginInTarget(); }
};

// Normalised image point (x, y) = (X/Z, Y/Z) to distorted pixel. The Jacobians, when non-null, are
// d(u,v)/d(x,y) and d(u,v)/d(fx, fy, cx, cy, k1, k2, p1, p2, k3).
Eigen::Vector2d DistortNormalized(const CameraIntrinsics& intr,
                                  const Eigen::Vector2d& xy,
                                  Eigen::Matrix2d* J_xy = nullptr,
                                  Eigen::Matrix<double, 2, 9>* J_intrinsics = nullptr);

// Projects a world point. Returns false (and leaves outputs untouched) if the point is not in front
// of the camera (Z <= 1e-9 m). Jacobians are computed only when asked for:
//  - J_point: d(u,v)/d(point_in_world);
//  - J_pose: d(u,v)/d(δw, δt) for the left perturbation cam_from_world' = (exp(δw) R, t + δt),
//    δw a rotation vector in the camera frame;
//  - J_intrinsics: d(u,v)/d(fx, fy, cx, cy, k1, k2, p1, p2, k3).
bool Project(const Camera& camera,
             const Eigen::Vector3d& point_in_world,
             Eigen::Vector2d* pixel,
             Eigen::Matrix<double, 2, 3>* J_point = nullptr,
             Eigen::Matrix<double, 2, 6>* J_pose = nullptr,
             Eigen::Matrix<double, 2, 9>* J_intrinsics = nullptr);

// Undistorts a pixel to the normalised image point (x, y) (the ray direction is (x, y, 1) in the
// camera frame) by Newton iteration on the distortion model, to 1e-12 in normalised units. Returns
// nullopt where the model cannot be inverted (outside the region where it is monotonic).
std::optional<Eigen::Vector2d> UndistortToNormalized(const CameraIntrinsics& intr, const Eigen::Vector2d& pixel);

// The pixel the same ray would hit in the distortion-free pinhole camera with the same fx, fy, cx, cy
// (what cv::undistortPoints returns with P = K).
std::optional<Eigen::Vector2d> UndistortPixel(const CameraIntrinsics& intr, const Eigen::Vector2d& pixel);

// The unit ray through a pixel, in world coordinates, from the camera centre.
std::optional<Eigen::Vector3d> UnprojectToWorldRay(const Camera& camera, const Eigen::Vector2d& pixel);

}  // namespace glint
