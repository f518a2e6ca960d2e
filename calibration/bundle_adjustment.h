#pragma once
// Bundle adjustment over cameras (pose and, optionally, focal length, principal point and k1, k2),
// free 3D points, rigid objects with known local points (calibration boards) and known point-to-point
// distances (wand lengths), solved with Ceres (Levenberg–Marquardt, Schur complement: B. Triggs et al.,
// "Bundle Adjustment — A Modern Synthesis", 2000; S. Agarwal et al., "Bundle Adjustment in the Large",
// ECCV 2010).
//
// Residuals, each observation of each camera:
//   r = Project(camera, X) - observed pixel                 [pixels], under a robust loss
// with X a free point, or X = world_from_object * local for a point of a rigid object; and for each
// known distance between two free points a and b:
//   r = (|X_a - X_b| - metres) / sigma                       [dimensionless]
//
// Parameterisation: every pose is a 6-vector (w, t), cam_from_world = (exp(w), t) with w a rotation
// vector (geometry/so3.h). The Jacobians are analytic: core's Project gives them for the left perturbation
// exp(δw) R, and exp(w + δw) = exp(J_l(w) δw) exp(w) with J_l the left Jacobian of SO(3)
// (T. Barfoot, "State Estimation for Robotics", 2017, eq. 7.77a).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"

namespace glint::calibration {

// The reprojection residual of a free point and its Jacobians (row-major, each only when non-null)
// with respect to the camera pose block (2x6), the point (2x3) and the intrinsics
// (fx, fy, cx, cy, k1, k2, p1, p2, k3; 2x9). false when the point is not in front of the camera.
bool PointResidual(const double* intrinsics9,
                   const double* cam_pose6,
                   const double* point3,
                   const Eigen::Vector2d& observed,
                   double* residual2,
                   double* J_pose,
                   double* J_point,
                   double* J_intrinsics);

// The same for a point `local` of a rigid object whose pose block holds world_from_object: Jacobians
// with respect to the camera pose (2x6), the object pose (2x6) and the intrinsics (2x9).
bool ObjectPointResidual(const double* intrinsics9,
                         const double* cam_pose6,
                         const double* object_pose6,
                         const Eigen::Vector3d& local,
                         const Eigen::Vector2d& observed,
                         double* residual2,
                         double* J_pose,
                         double* J_object,
                         double* J_intrinsics);

struct BundleProblem {
  std::vector<Camera> cameras;          // initial values in, refined values out
  std::vector<Eigen::Vector3d> points;  // free points, world, metres
  std::vector<Pose> objects;            // rigid objects: world_from_object
  struct Observation {
    int camera = 0;
    int point = -1;                                   // a free point, or
    int object = -1;                                  // a point of a rigid object ...
    Eigen::Vector3d local = Eigen::Vector3d::Zero();  // ... at this position in its frame, metres
    Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // observed, pixels
    bool inlier = true;                               // outliers are left out of the problem
  };
  std::vector<Observation> observations;
  struct Distance {
    int a = 0, b = 0;  // free points
    double metres = 0.0;
  };
  std::vector<Distance> distances;
};

struct BundleOptions {
  enum class Loss { kTrivial, kHuber, kCauchy };
  enum class Solver { kSparseSchur, kDenseSchur, kIterativeSchur };
  Loss loss = Loss::kHuber;             // robust loss on the reprojection residuals
  double loss_scale_px = 1.0;           // where the robust loss leaves the quadratic, pixels
  double distance_sigma_m = 2e-4;       // standard deviation of a distance term, metres
  bool refine_focal = false;            // fx, fy per camera
  bool refine_principal_point = false;  // cx, cy per camera
  bool refine_distortion = false;       // k1, k2 per camera (p1, p2, k3 stay fixed)
  std::vector<int> fixed_poses = {0};   // cameras whose pose is held (the gauge)
  // Without distance terms and with objects absent the scale is free: hold camera `scale_camera`'s
  // largest translation component as well (-1: do not).
  int scale_camera = 1;
  Solver solver = Solver::kSparseSchur;  // SPARSE_SCHUR falls back to DENSE_SCHUR without SuiteSparse
  int max_iterations = 100;
  double function_tolerance = 1e-9;
  // Levenberg-Marquardt's first trust region (Ceres's default 1e4). Larger: the first steps are
  // closer to Gauss-Newton, which converges in a few iterations from a good start; Ceres shrinks it
  // after a step that fails.
  double initial_trust_region_radius = 1e4;
  int num_threads = 2;

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

struct BundleSummary {
  bool usable = false;  // Ceres finished with a usable solution
  int iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;  // Ceres's cost (0.5 sum of robustified squares)
  double rms_px = 0.0;                          // RMS reprojection error over the inlier observations, pixels
  int inliers = 0;
  double seconds = 0.0;
  std::string message;  // Ceres's one-line summary
};

// Refines the problem in place. Observations marked as outliers, and inliers whose point is behind the
// camera at the start, are left out (the latter are marked as outliers).
BundleSummary SolveBundle(const BundleOptions& options, BundleProblem* problem);

// Reprojection error (pixels) of every observation under the current values; +inf behind the camera.
std::vector<double> ReprojectionErrors(const BundleProblem& problem);

// Marks inliers whose error exceeds threshold_px as outliers and outliers back within it as inliers.
// Returns the number of inliers.
int ClassifyObservations(double threshold_px, BundleProblem* problem);

// RMS of the inlier errors (pixels), 0 for none.
double InlierRms(const BundleProblem& problem);

}  // namespace glint::calibration
