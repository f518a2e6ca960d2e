#pragma once
// The Ceres problem of a bundle adjustment (bundle_adjustment.h), shared by the solve and by the
// covariance of its solution (bundle_covariance.h): one home for the parameter blocks, the residuals
// and the gauge. Internal to calibration/.

#include <Eigen/Core>
#include <vector>

#include <ceres/ceres.h>

#include "calibration/bundle_adjustment.h"

namespace glint::calibration::detail {

// The Ceres parameter blocks of a problem: a 6-vector pose and the 9 intrinsics per camera, a pose per
// object, and one block per cluster of points joined by distance terms (union-find).
struct BundleParameters {
  std::vector<Eigen::Matrix<double, 6, 1>> poses, objects;
  std::vector<Eigen::Matrix<double, 9, 1>> intrinsics;
  std::vector<int> cluster_of, slot_of;   // per point: its cluster and its place in it
  std::vector<std::vector<int>> members;  // per cluster: its points
  std::vector<std::vector<double>> clusters;
  // What the residuals use.
  std::vector<bool> camera_used, cluster_used, object_used, point_used;
  int num_distances = 0;
  bool any_object = false;
};

// The blocks at the problem's current values.
BundleParameters MakeParameters(const BundleProblem& bp);

// A residual per inlier observation and per distance between two used points. The reprojection
// residuals take the options' robust loss or, with camera_sigma_px (one per camera, > 0), no robust
// loss and a weight 1 / sigma² (what a covariance needs: residuals of unit variance).
void AddResiduals(const BundleOptions& options,
                  const BundleProblem& bp,
                  BundleParameters* p,
                  ceres::Problem* problem,
                  const std::vector<double>* camera_sigma_px = nullptr);

// The intrinsics not refined, the gauge's poses, and (free scale) one translation component held.
void HoldParameters(const BundleOptions& options, BundleParameters* p, ceres::Problem* problem);

}  // namespace glint::calibration::detail
