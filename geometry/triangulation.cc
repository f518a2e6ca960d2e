#include "geometry/triangulation.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace glint::geometry {

std::optional<Eigen::Vector3d> TriangulateDlt(const std::vector<Camera>& cameras,
                                              const std::vector<Observation>& observations) {
  // The null vector of A (two rows per view) as the eigenvector of A^T A with the smallest eigenvalue.
  Eigen::Matrix4d AtA = Eigen::Matrix4d::Zero();
  int rows = 0;
  for (const auto& o : observations) {
    GLINT_CHECK(o.camera >= 0 && o.camera < static_cast<int>(cameras.size()));
    const auto xy = UndistortToNormalized(cameras[o.camera].intrinsics, o.pixel);
    if (!xy) continue;
    const Eigen::Matrix<double, 3, 4> P = cameras[o.camera].cam_from_world.Matrix3x4();
    const Eigen::RowVector4d r1 = xy->x() * P.row(2) - P.row(0), r2 = xy->y() * P.row(2) - P.row(1);
    AtA += r1.transpose() * r1 + r2.transpose() * r2;
    rows += 2;
  }
  if (rows < 4) return std::nullopt;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(AtA);
  if (eig.info() != Eigen::Success) return std::nullopt;
  const Eigen::Vector4d h = eig.eigenvectors().col(0);
  // Parallel rays: a second (near) null direction.
  if (!(std::abs(h[3]) > 1e-12) || !(eig.eigenvalues()[1] > 1e-14 * eig.eigenvalues()[3])) return std::nullopt;
  const Eigen::Vector3d X = h.head<3>() / h[3];
  if (!X.allFinite()) return std::nullopt;
  return X;
}

namespace {

// Which observations X reprojects within the threshold (in front of the camera), and the sum of
// their squared errors.
int Support(const std::vector<Camera>& cameras,
            const std::vector<Observation>& observations,
            const Eigen::Vector3d& X,
            double threshold_px,
            std::vector<bool>* agree,
            double* sum_sq) {
  agree->assign(observations.size(), false);
  *sum_sq = 0.0;
  int n = 0;
  for (size_t i = 0; i < observations.size(); ++i) {
    Eigen::Vector2d pixel;
    if (!Project(cameras[observations[i].camera], X, &pixel)) continue;
    const double e2 = (pixel - observations[i].pixel).squaredNorm();
    if (!(e2 <= threshold_px * threshold_px)) continue;
    (*agree)[i] = true;
    *sum_sq += e2;
    ++n;
  }
  return n;
}

std::vector<Observation> Selected(const std::vector<Observation>& observations, const std::vector<bool>& use) {
  std::vector<Observation> out;
  for (size_t i = 0; i < observations.size(); ++i)
    if (use[i]) out.push_back(observations[i]);
  return out;
}

}  // namespace

std::optional<Eigen::Vector3d> TriangulateRobust(const std::vector<Camera>& cameras,
                                                 const std::vector<Observation>& observations,
                                                 double threshold_px,
                                                 int min_views,
                                                 std::vector<bool>* kept) {
  const int n = static_cast<int>(observations.size());
  const int needed = std::max(2, min_views);
  if (n < needed) return std::nullopt;
  std::vector<bool> use;
  double sum_sq = 0.0;
  auto X = TriangulateDlt(cameras, observations);
  if (!X || Support(cameras, observations, *X, threshold_px, &use, &sum_sq) < n) {
    // Not every view agrees: the hypothesis of every pair of views, the one most views agree with
    // (then the smallest error) wins; an exhaustive RANSAC over minimal sets.
    int best = 0;
    double best_sq = 0.0;
    std::vector<bool> agree;
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n; ++b) {
        const auto P = TriangulateDlt(cameras, {observations[a], observations[b]});
        if (!P) continue;
        const int support = Support(cameras, observations, *P, threshold_px, &agree, &sum_sq);
        if (support > best || (support == best && support > 0 && sum_sq < best_sq)) {
          best = support;
          best_sq = sum_sq;
          use = agree;
        }
      }
    if (best < needed) return std::nullopt;
    // Refit to the views that agree until they stay the same.
    for (int round = 0; round < 3; ++round) {
      X = TriangulateDlt(cameras, Selected(observations, use));
      if (!X) return std::nullopt;
      const int support = Support(cameras, observations, *X, threshold_px, &agree, &sum_sq);
      if (support < needed) return std::nullopt;
      if (agree == use) break;
      use = agree;
    }
    if (Support(cameras, observations, *X, threshold_px, &agree, &sum_sq) < needed || agree != use) return std::nullopt;
  }
  if (kept) *kept = use;
  return X;
}

}  // namespace glint::geometry
