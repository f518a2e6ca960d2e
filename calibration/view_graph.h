#pragma once
// Relative camera poses from 2D-2D correspondences and the view graph that joins them.
//
// Pairwise: each camera's own intrinsics turn its pixels into normalised image points (core's
// UndistortToNormalized); the essential matrix is estimated with the five-point algorithm in RANSAC
// (D. Nistér, "An efficient solution to the five-point relative pose problem", IEEE TPAMI 26(6), 2004;
// cv::findEssentialMat) and decomposed with the cheirality check (cv::recoverPose).
//
// Graph: cameras are nodes, pairs with a relative pose are edges weighted by their inlier count; the
// maximum spanning tree (Prim) gives the best-connected pairs along which poses are chained.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/pose.h"

namespace glint::calibration {

struct RelativePoseOptions {
  double threshold = 1e-3;    // RANSAC inlier threshold on the normalised image plane (pixels / focal)
  double confidence = 0.999;  // RANSAC confidence
  int min_inliers = 15;       // fewer: no relative pose

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

struct RelativePose {
  int a = -1, b = -1;             // camera indices
  Pose b_from_a;                  // |translation| = 1 (scale unknown)
  int inliers = 0;                // correspondences in front of both cameras within the threshold
  std::vector<bool> inlier_mask;  // per input correspondence
};

// From normalised points x_a[i] <-> x_b[i] of the same 3D points. nullopt when there are too few
// correspondences or inliers (a degenerate configuration, e.g. all points on a line).
std::optional<RelativePose> EstimateRelativePose(const RelativePoseOptions& options,
                                                 const std::vector<Eigen::Vector2d>& x_a,
                                                 const std::vector<Eigen::Vector2d>& x_b);

struct ViewGraphTree {
  int root = -1;
  std::vector<int> order;   // cameras in the order they join (root first); unreachable cameras absent
  std::vector<int> parent;  // per camera: its parent in the tree, -1 for the root and unreachable ones
  std::vector<int> edge;    // per camera: the index of its parent edge in `edges`, -1 if none
};

// The maximum spanning tree of the graph over `num_cameras` nodes, grown from the camera with the
// largest total edge weight.
ViewGraphTree BestConnectedTree(int num_cameras, const std::vector<RelativePose>& edges);

}  // namespace glint::calibration
