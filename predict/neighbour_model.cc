#include "predict/neighbour_model.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/options.h"

namespace glint::predict {

std::string NeighbourModelOptions::Check() const {
  if (!(ridge >= 0.0)) return "NeighbourModelOptions.ridge must be >= 0";
  if (!(max_correction >= 0.0)) return "NeighbourModelOptions.max_correction must be >= 0";
  if (!(min_sv_ratio >= 0.0 && min_sv_ratio < 1.0)) return "NeighbourModelOptions.min_sv_ratio must be in [0, 1)";
  return {};
}

NeighbourModel::NeighbourModel(const NeighbourModelOptions& options) : options_(options) { CheckOptions(options); }

void NeighbourModel::Reset(const std::vector<Eigen::Vector3d>& reference_neighbours,
                           const Eigen::Vector3d& reference_target,
                           const std::vector<double>& weights) {
  GLINT_CHECK(weights.size() == reference_neighbours.size());
  reference_ = reference_neighbours;
  reference_target_ = reference_target;
  aligner_.Reset(reference_, weights, options_.min_sv_ratio);
  const int d = 3 * NumNeighbours();
  xtx_.setZero(d, d);
  xty_.setZero(d, 3);
  b_.setZero(d, 3);
  samples_ = 0;
  max_residual_ = 0.0;
}

bool NeighbourModel::Features(const std::vector<Eigen::Vector3d>& neighbours,
                              geometry::Similarity3* now_from_reference,
                              Eigen::VectorXd* x) const {
  GLINT_CHECK(neighbours.size() == reference_.size());
  if (!aligner_.Fit(neighbours.data(), now_from_reference)) return false;
  const Eigen::Matrix3d rt = now_from_reference->R.transpose();
  x->resize(3 * NumNeighbours());
  for (int k = 0; k < NumNeighbours(); ++k)
    x->segment<3>(3 * k) = rt * (neighbours[k] - now_from_reference->t) - reference_[k];
  return true;
}

bool NeighbourModel::AddSample(const std::vector<Eigen::Vector3d>& neighbours, const Eigen::Vector3d& target) {
  Eigen::Vector3d y;
  if (!SampleFeatures(neighbours, target, &sample_x_, &y)) return false;
  AddFeatures(sample_x_, y);
  return true;
}

bool NeighbourModel::SampleFeatures(const std::vector<Eigen::Vector3d>& neighbours,
                                    const Eigen::Vector3d& target,
                                    Eigen::VectorXd* x,
                                    Eigen::Vector3d* y) const {
  geometry::Similarity3 t;
  if (!Features(neighbours, &t, x)) return false;
  *y = t.R.transpose() * (target - t.t) - reference_target_;
  return true;
}

void NeighbourModel::AddFeatures(const Eigen::VectorXd& x, const Eigen::Vector3d& y) {
  GLINT_CHECK(x.size() == 3 * NumNeighbours());
  xtx_.selfadjointView<Eigen::Lower>().rankUpdate(x);
  xty_.noalias() += x * y.transpose();
  ++samples_;
  max_residual_ = std::max(max_residual_, y.norm());
}

namespace {
// Solves A B = Y for B, A symmetric positive definite given by its lower triangle in *a, which is
// overwritten by its Cholesky factor L (A = L Lᵀ). False where A is not positive definite.
bool CholeskySolveInPlace(Eigen::MatrixXd* a, const Eigen::MatrixXd& y, Eigen::MatrixXd* b) {
  Eigen::MatrixXd& l = *a;
  const int d = static_cast<int>(l.rows());
  for (int j = 0; j < d; ++j) {
    double diagonal = l(j, j);
    for (int k = 0; k < j; ++k) diagonal -= l(j, k) * l(j, k);
    if (!(diagonal > 0.0)) return false;
    l(j, j) = std::sqrt(diagonal);
    for (int i = j + 1; i < d; ++i) {
      double v = l(i, j);
      for (int k = 0; k < j; ++k) v -= l(i, k) * l(j, k);
      l(i, j) = v / l(j, j);
    }
  }
  *b = y;
  for (int c = 0; c < static_cast<int>(y.cols()); ++c) {
    for (int i = 0; i < d; ++i) {  // L z = y
      double v = (*b)(i, c);
      for (int k = 0; k < i; ++k) v -= l(i, k) * (*b)(k, c);
      (*b)(i, c) = v / l(i, i);
    }
    for (int i = d - 1; i >= 0; --i) {  // Lᵀ b = z
      double v = (*b)(i, c);
      for (int k = i + 1; k < d; ++k) v -= l(k, i) * (*b)(k, c);
      (*b)(i, c) = v / l(i, i);
    }
  }
  return true;
}
}  // namespace

void NeighbourModel::Solve() {
  const int d = 3 * NumNeighbours();
  b_.setZero(d, 3);
  if (!options_.regression || samples_ == 0 || d == 0) return;
  const double lambda = options_.ridge * xtx_.trace() / d;
  if (!(lambda > 0.0)) return;  // no deformation seen: plain rigid
  // XᵀX + λI is positive definite (λ > 0): Cholesky by hand on the lower triangle that AddSample
  // fills (issue 20: Eigen's pivoting LDLT of the 15x15 system, with its blocked kernels, was a
  // tenth of a short gap's fill time).
  l_ = xtx_;
  l_.diagonal().array() += lambda;
  if (!CholeskySolveInPlace(&l_, xty_, &b_) || !b_.allFinite()) b_.setZero(d, 3);
}

bool NeighbourModel::Residual(const std::vector<Eigen::Vector3d>& neighbours,
                              const Eigen::Vector3d& target,
                              Eigen::Vector3d* residual) const {
  geometry::Similarity3 t;
  if (!Features(neighbours, &t, &x_)) return false;
  const Eigen::Vector3d y = t.R.transpose() * (target - t.t) - reference_target_;
  *residual = y - b_.transpose() * x_;
  return residual->allFinite();
}

bool NeighbourModel::Predict(const std::vector<Eigen::Vector3d>& neighbours,
                             Eigen::Vector3d* target,
                             const Eigen::Vector3d& local_offset) const {
  geometry::Similarity3 t;
  if (!Features(neighbours, &t, &x_)) return false;
  Eigen::Vector3d correction = b_.transpose() * x_;
  const double limit = options_.max_correction * max_residual_;
  const double length = correction.norm();
  if (length > limit) correction *= length > 0.0 ? limit / length : 0.0;
  const Eigen::Vector3d local = reference_target_ + correction + local_offset;
  const Eigen::Vector3d p = t * local;
  if (!p.allFinite()) return false;
  *target = p;
  return true;
}

}  // namespace glint::predict
