#pragma once
// Triangulation of one 3D point from its 2D observations in calibrated cameras (world frame, metres).
//
//  - TriangulateMidpoint: the point closest, in the least-squares sense, to every observation ray
//    (the N-view midpoint; Hartley & Sturm, "Triangulation", CVIU 68(2), 1997, section 5.3).
//  - the linear (DLT) estimate is geometry::TriangulateDlt (geometry/triangulation.h).
//  - RefinePoint: Gauss–Newton on the reprojection error in distorted pixels over every supporting
//    view (core's Project and its d(u,v)/d(point) Jacobian), and the 3×3 covariance of the point from
//    the centroid noise: Σ = σ² (Jᵀ J)⁻¹ (Hartley & Zisserman, section 5.2.3, first-order propagation).
//
// Rays come from core's UnprojectToWorldRay (the distortion model inverted by Newton iteration).

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/rig.h"
#include "geometry/triangulation.h"

namespace glint::reconstruct {

// One 2D observation of a point: a blob centroid (distorted pixels) in a rig camera (its index).
using geometry::Observation;

// A ray in the world frame: origin (the camera centre) and unit direction, metres.
struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
};

// A rig camera prepared for repeated projection: core's Project (the same model and arithmetic
// order) with the rotation held as a matrix (Project rotates by the quaternion and converts it to a
// matrix for every Jacobian), and a camera without distortion coefficients projected as the pinhole
// it is (what core's DistortNormalized computes with zero coefficients, without evaluating them).
// For the inner loops of refinement and support search.
struct ProjectionCamera {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // cam_from_world
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();   // cam_from_world, metres
  CameraIntrinsics intrinsics;
  bool distorted = false;  // intrinsics.HasDistortion()

  ProjectionCamera() = default;
  explicit ProjectionCamera(const Camera& camera);

  Eigen::Vector3d ToCamera(const Eigen::Vector3d& point_in_world) const {
    return rotation * point_in_world + translation;
  }
  // The distorted pixel of a point in camera coordinates and, when J is given, d(pixel)/d(world
  // point); false if the point is not in front of the camera (z <= 1e-9 m), as core's Project.
  bool ProjectCamera(const Eigen::Vector3d& point_in_camera,
                     Eigen::Vector2d* pixel,
                     Eigen::Matrix<double, 2, 3>* J_point = nullptr) const;
};

// One ProjectionCamera per rig camera, in rig order.
std::vector<ProjectionCamera> ProjectionCameras(const Rig& rig);

// The world ray of an observation; nullopt where the distortion model cannot be inverted.
std::optional<Ray> ObservationRay(const Rig& rig, const Observation& observation);

// The point minimising the sum of squared distances to the rays. Returns nullopt (an expected
// failure) for fewer than 2 rays or rays so close to parallel that the point is undetermined (the
// smallest eigenvalue of Σ (I - d dᵀ) below 1e-10 per ray).
std::optional<Eigen::Vector3d> TriangulateMidpoint(const std::vector<Ray>& rays);

// The same for two rays, without a vector.
std::optional<Eigen::Vector3d> TriangulateMidpoint(const Ray& ray_a, const Ray& ray_b);

struct RefineOptions {
  int max_iterations = 10;       // Gauss–Newton iterations at most
  double step_tolerance = 1e-8;  // m: stop when the update is shorter than this (10 nm)
  double pixel_sigma = 0.1;      // px, standard deviation of a centroid per axis (for the covariance)

  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

// A refined point with its quality figures.
struct RefinedPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();    // world, metres
  double residual_px = 0.0;                              // RMS reprojection error over the views, pixels
  double residual_m = 0.0;                               // RMS distance from the point to the observation rays, metres
  double max_error_px = 0.0;                             // largest reprojection error of one view, pixels
  std::vector<double> errors_px;                         // reprojection error per observation, pixels (same order)
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // m², from pixel_sigma and the ray geometry
  int iterations = 0;
};

// Gauss–Newton refinement of `initial` over the observations (>= 2); it stops when the next step
// would be shorter than step_tolerance (the point is then within about that distance of the optimum). Returns nullopt
// (an expected failure) if the point falls behind a camera or the normal equations are singular (parallel rays).
// `rays`, when given, are the observations' rays (same order), saving their undistortion.
std::optional<RefinedPoint> RefinePoint(const RefineOptions& options,
                                        const Rig& rig,
                                        const std::vector<Observation>& observations,
                                        const Eigen::Vector3d& initial,
                                        const std::vector<Ray>* rays = nullptr);

// The same over prepared cameras (ProjectionCameras(rig); observation.camera indexes them); `rays`
// is required here.
std::optional<RefinedPoint> RefinePoint(const RefineOptions& options,
                                        const std::vector<ProjectionCamera>& cameras,
                                        const std::vector<Observation>& observations,
                                        const Eigen::Vector3d& initial,
                                        const std::vector<Ray>* rays = nullptr);

// The same, written into *out (false where the others return nullopt; *out is then unspecified):
// out->errors_px's buffer is reused, so a caller that keeps its RefinedPoint allocates nothing.
bool RefinePoint(const RefineOptions& options,
                 const std::vector<ProjectionCamera>& cameras,
                 const std::vector<Observation>& observations,
                 const Eigen::Vector3d& initial,
                 const std::vector<Ray>& rays,
                 RefinedPoint* out);

}  // namespace glint::reconstruct
