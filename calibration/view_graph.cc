#include "calibration/view_graph.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "core/error.h"
#include "core/options.h"

namespace glint::calibration {

std::string RelativePoseOptions::Check() const {
  if (!(threshold > 0.0 && threshold < 0.1))
    return std::string("relative pose: threshold must be in (0, 0.1) (normalised units)");
  if (!(confidence > 0.0 && confidence < 1.0)) return std::string("relative pose: confidence must be in (0, 1)");
  if (min_inliers < 5) return std::string("relative pose: min_inliers must be >= 5");
  return {};
}

std::optional<RelativePose> EstimateRelativePose(const RelativePoseOptions& options,
                                                 const std::vector<Eigen::Vector2d>& x_a,
                                                 const std::vector<Eigen::Vector2d>& x_b) {
  CheckOptions(options);
  GLINT_CHECK(x_a.size() == x_b.size());
  if (static_cast<int>(x_a.size()) < options.min_inliers) return std::nullopt;
  std::vector<cv::Point2d> pa, pb;
  for (size_t i = 0; i < x_a.size(); ++i) {
    pa.emplace_back(x_a[i].x(), x_a[i].y());
    pb.emplace_back(x_b[i].x(), x_b[i].y());
  }
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat mask, E;
  try {
    E = cv::findEssentialMat(pa, pb, K, cv::RANSAC, options.confidence, options.threshold, mask);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  // findEssentialMat may return several stacked 3x3 solutions; recoverPose wants one.
  if (E.rows != 3 || E.cols != 3) {
    if (E.rows < 3 || E.cols != 3) return std::nullopt;
    E = E.rowRange(0, 3).clone();
  }
  cv::Mat R, t;
  const int inliers = cv::recoverPose(E, pa, pb, K, R, t, mask);
  if (inliers < options.min_inliers) return std::nullopt;
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(t, te);
  if (!Re.allFinite() || !te.allFinite() || !(te.norm() > 0.5)) return std::nullopt;
  RelativePose rel;
  rel.b_from_a = Pose(Re, te.normalized());
  rel.inliers = inliers;
  rel.inlier_mask.resize(x_a.size());
  for (size_t i = 0; i < x_a.size(); ++i) rel.inlier_mask[i] = mask.at<uchar>(static_cast<int>(i)) != 0;
  return rel;
}

ViewGraphTree BestConnectedTree(int num_cameras, const std::vector<RelativePose>& edges) {
  ViewGraphTree tree;
  tree.parent.assign(num_cameras, -1);
  tree.edge.assign(num_cameras, -1);
  if (num_cameras == 0) return tree;
  std::vector<long> weight(num_cameras, 0);
  for (const auto& e : edges) {
    GLINT_CHECK(e.a >= 0 && e.a < num_cameras && e.b >= 0 && e.b < num_cameras && e.a != e.b);
    weight[e.a] += e.inliers;
    weight[e.b] += e.inliers;
  }
  tree.root = 0;
  for (int c = 1; c < num_cameras; ++c)
    if (weight[c] > weight[tree.root]) tree.root = c;
  std::vector<bool> in_tree(num_cameras, false);
  in_tree[tree.root] = true;
  tree.order.push_back(tree.root);
  // Prim: repeatedly take the heaviest edge from the tree to a camera outside it.
  for (;;) {
    int best = -1;
    for (int k = 0; k < static_cast<int>(edges.size()); ++k) {
      const auto& e = edges[k];
      if (in_tree[e.a] == in_tree[e.b]) continue;
      if (best < 0 || e.inliers > edges[best].inliers) best = k;
    }
    if (best < 0) break;
    const auto& e = edges[best];
    const int added = in_tree[e.a] ? e.b : e.a;
    in_tree[added] = true;
    tree.parent[added] = in_tree[e.a] && added == e.b ? e.a : e.b;
    tree.edge[added] = best;
    tree.order.push_back(added);
  }
  return tree;
}

}  // namespace glint::calibration
