#include "predict/constraint_matrix.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/options.h"

namespace glint::predict {

std::string ConstraintMatrixOptions::Check() const {
  if (!(max_range > 0.0)) return "ConstraintMatrixOptions.max_range must be > 0 m";
  if (min_frames < 1) return "ConstraintMatrixOptions.min_frames must be >= 1";
  if (iterations < 0) return "ConstraintMatrixOptions.iterations must be >= 0";
  if (!(predicted_weight >= 0.0 && predicted_weight <= 1.0))
    return "ConstraintMatrixOptions.predicted_weight must be in [0, 1]";
  return {};
}

ConstraintMatrix::ConstraintMatrix(int num_markers, const ConstraintMatrixOptions& options)
    : n_(num_markers), options_(options) {
  CheckOptions(options);
  GLINT_CHECK(num_markers >= 0);
  pairs_.assign(static_cast<size_t>(n_) * n_, Pair());
}

void ConstraintMatrix::Update(const std::vector<Eigen::Vector3d>& positions, const std::vector<uint8_t>& measured) {
  GLINT_CHECK(static_cast<int>(positions.size()) == n_ && static_cast<int>(measured.size()) == n_);
  visible_.clear();
  for (int i = 0; i < n_; ++i)
    if (measured[i]) visible_.push_back(i);
  const int v = static_cast<int>(visible_.size());
  for (int a = 0; a < v; ++a) {
    const int i = visible_[a];
    const Eigen::Vector3d& pi = positions[i];
    Pair* row = &pairs_[static_cast<size_t>(i) * n_];
    for (int b = a + 1; b < v; ++b) {
      const int j = visible_[b];
      // Squared distances: no square root per pair and frame.
      const double d2 = (pi - positions[j]).squaredNorm();
      Pair& p = row[j];
      p.min2 = std::min(p.min2, d2);
      p.max2 = std::max(p.max2, d2);
      ++p.count;
    }
  }
}

double ConstraintMatrix::Min(int i, int j) const {
  const double m = At(i, j).min2;
  return std::isinf(m) ? m : std::sqrt(m);
}

double ConstraintMatrix::Max(int i, int j) const { return std::sqrt(At(i, j).max2); }

int ConstraintMatrix::Count(int i, int j) const { return At(i, j).count; }

double ConstraintMatrix::Range(int i, int j) const {
  const Pair& p = At(i, j);
  if (p.count == 0) return std::numeric_limits<double>::infinity();
  return std::sqrt(p.max2) - std::sqrt(p.min2);
}

bool ConstraintMatrix::Valid(int i, int j) const {
  if (i == j) return false;
  return At(i, j).count >= options_.min_frames && Range(i, j) <= options_.max_range;
}

Eigen::Vector3d ConstraintMatrix::Adjust(int target,
                                         const Eigen::Vector3d& estimate,
                                         const std::vector<Eigen::Vector3d>& positions,
                                         const std::vector<uint8_t>& available,
                                         const std::vector<uint8_t>& measured) const {
  GLINT_CHECK(target >= 0 && target < n_);
  GLINT_CHECK(static_cast<int>(positions.size()) == n_ && static_cast<int>(available.size()) == n_ &&
              static_cast<int>(measured.size()) == n_);
  Eigen::Vector3d p = estimate;
  for (int it = 0; it < options_.iterations; ++it) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int used = 0;
    for (int r = 0; r < n_; ++r) {
      if (r == target || !available[r] || !Valid(target, r)) continue;
      const Eigen::Vector3d offset = p - positions[r];
      const double d = offset.norm();
      if (d < 1e-9) continue;
      const double bounded = std::clamp(d, Min(target, r), Max(target, r));
      if (bounded == d) continue;
      ++used;
      const double w = measured[r] ? 1.0 : options_.predicted_weight;
      sum += w * (bounded - d) / d * offset;
    }
    if (used == 0) break;
    const Eigen::Vector3d step = sum / used;
    if (step.squaredNorm() == 0.0) break;
    p += step;
  }
  return p;
}

std::vector<int> ConstraintMatrix::RigidNeighbours(int i) const { return RigidNeighbours(i, options_.max_range); }

std::vector<int> ConstraintMatrix::RigidNeighbours(int i, double max_range) const {
  std::vector<int> out;
  for (int j = 0; j < n_; ++j)
    if (j != i && At(i, j).count >= options_.min_frames && Range(i, j) <= max_range) out.push_back(j);
  std::stable_sort(out.begin(), out.end(), [&](int a, int b) { return Range(i, a) < Range(i, b); });
  return out;
}

}  // namespace glint::predict
