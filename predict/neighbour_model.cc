#include "predict/neighbour_model.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/error.h"
#include "core/options.h"

namespace glint::predict {

std::string NeighbourModelOptions::Check() const {
  if (!(ridge >= 0.0)) return "NeighbourModelOptions.ridge must be >= 0";
  if (!(max_correction >= 0.0)) return "NeighbourModelOptions.max_correction must be >= 0";
  if (!(min_sv_ratio >= 0.0 && min_sv_ratio < 1.0)) return "NeighbourModelOptions.min_sv_ratio must be in [0, 1)";
  if (local_neighbours < 0) return "NeighbourModelOptions.local_neighbours must be >= 0";
  if (!(local_epsilon > 0.0)) return "NeighbourModelOptions.local_epsilon must be > 0 m";
  if (!(pose_weight >= 0.0)) return "NeighbourModelOptions.pose_weight must be >= 0";
  return {};
}

NeighbourModel::NeighbourModel(const NeighbourModelOptions& options) : options_(options) { CheckOptions(options); }

void NeighbourModel::Reset(const std::vector<Eigen::Vector3d>& reference_neighbours,
                           const Eigen::Vector3d& reference_target,
                           const std::vector<double>& weights,
                           const std::vector<Eigen::Vector3d>& reference_pose) {
  GLINT_CHECK(weights.size() == reference_neighbours.size());
  reference_ = reference_neighbours;
  pose_reference_ = reference_pose;
  reference_target_ = reference_target;
  aligner_.Reset(reference_, weights, options_.min_sv_ratio);
  const int d = 3 * NumNeighbours();
  stride_ = (d + 3) / 4 * 4;
  features_.clear();
  targets_.clear();
  poses_.clear();
  b_.setZero(d, 3);
  residuals_.clear();
  samples_ = 0;
  max_residual_ = 0.0;
}

bool NeighbourModel::Features(const std::vector<Eigen::Vector3d>& neighbours,
                              geometry::Similarity3* now_from_reference,
                              Eigen::VectorXd* x) const {
  GLINT_CHECK(neighbours.size() == reference_.size() + pose_reference_.size());
  if (!aligner_.Fit(neighbours.data(), now_from_reference)) return false;
  const Eigen::Matrix3d rt = now_from_reference->R.transpose();
  const int k_count = NumNeighbours();
  x->resize(3 * (k_count + NumPose()));
  for (int k = 0; k < k_count; ++k) x->segment<3>(3 * k) = rt * (neighbours[k] - now_from_reference->t) - reference_[k];
  for (int p = 0; p < NumPose(); ++p)
    x->segment<3>(3 * (k_count + p)) = rt * (neighbours[k_count + p] - now_from_reference->t) - pose_reference_[p];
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
  const int d = 3 * NumNeighbours();
  GLINT_CHECK(x.size() == d + 3 * NumPose());
  // Kept, XᵀX and XᵀY are formed in Solve (Gram below).
  features_.insert(features_.end(), x.data(), x.data() + d);
  features_.resize(features_.size() + (stride_ - d), 0.0);
  poses_.insert(poses_.end(), x.data() + d, x.data() + x.size());
  targets_.insert(targets_.end(), y.data(), y.data() + 3);
  ++samples_;
  max_residual_ = std::max(max_residual_, y.norm());
}

namespace {
// out(r, c) = Σ_k rows_k[r] * columns_k[c] for r < d and c < num_columns, the sum over the samples k
// in order from 0 (as rank-one updates of a zero matrix would give it, bit for bit); with `upper`,
// only r <= c (and the rest of that block of four rows). rows: `samples` x `stride` (stride a
// multiple of 4, zero padded), row-major; columns: `samples` x `column_stride`. Four entries of a
// column at a time, kept in registers over the samples (issue 20: the rank-one updates of the 15x15
// XᵀX, each loading and storing the whole triangle, were a fifth of a short gap's fill time).
void Gram(const double* rows,
          int stride,
          int d,
          const double* columns,
          int column_stride,
          int num_columns,
          int samples,
          bool upper,
          Eigen::MatrixXd* out) {
  for (int c = 0; c < num_columns; ++c) {
    const int end = upper ? std::min(d, c + 1) : d;
    double* column = out->data() + static_cast<size_t>(c) * d;
    for (int r0 = 0; r0 < end; r0 += 4) {
      const double* row = rows + r0;
      const double* w = columns + c;
      double a[4];
#if defined(__SSE2__)
      __m128d a01 = _mm_setzero_pd(), a23 = _mm_setzero_pd();  // two lanes each, no reassociation
      for (int k = 0; k < samples; ++k, row += stride, w += column_stride) {
        const __m128d wk = _mm_set1_pd(*w);
        a01 = _mm_add_pd(a01, _mm_mul_pd(_mm_loadu_pd(row), wk));
        a23 = _mm_add_pd(a23, _mm_mul_pd(_mm_loadu_pd(row + 2), wk));
      }
      _mm_storeu_pd(a, a01);
      _mm_storeu_pd(a + 2, a23);
#else
      a[0] = a[1] = a[2] = a[3] = 0.0;
      for (int k = 0; k < samples; ++k, row += stride, w += column_stride)
        for (int q = 0; q < 4; ++q) a[q] += row[q] * *w;
#endif
      for (int r = r0; r < std::min(d, r0 + 4); ++r) column[r] = a[r - r0];
    }
  }
}

// Solves A B = Y for B, A symmetric positive definite given by its upper triangle in *a, which is
// overwritten by the Cholesky factor U (A = UᵀU; U = Lᵀ of A = L Lᵀ). Column-major, so that every
// inner product runs down contiguous columns. False where A is not positive definite.
bool CholeskySolveInPlace(Eigen::MatrixXd* a, const Eigen::MatrixXd& y, Eigen::MatrixXd* b) {
  const int d = static_cast<int>(a->rows());
  double* u = a->data();
  const auto column = [&](int j) { return u + static_cast<size_t>(j) * d; };
  for (int j = 0; j < d; ++j) {
    const double* uj = column(j);
    double diagonal = uj[j];
    for (int k = 0; k < j; ++k) diagonal -= uj[k] * uj[k];
    if (!(diagonal > 0.0)) return false;
    const double ujj = std::sqrt(diagonal);
    column(j)[j] = ujj;
    for (int i = j + 1; i < d; ++i) {
      double* ui = column(i);
      double v = ui[j];
      for (int k = 0; k < j; ++k) v -= ui[k] * uj[k];
      ui[j] = v / ujj;
    }
  }
  *b = y;
  for (int c = 0; c < static_cast<int>(y.cols()); ++c) {
    double* bc = b->data() + static_cast<size_t>(c) * d;
    for (int i = 0; i < d; ++i) {  // Uᵀ z = y
      const double* ui = column(i);
      double v = bc[i];
      for (int k = 0; k < i; ++k) v -= ui[k] * bc[k];
      bc[i] = v / ui[i];
    }
    for (int i = d - 1; i >= 0; --i) {  // U b = z
      double v = bc[i];
      for (int k = i + 1; k < d; ++k) v -= column(k)[i] * bc[k];
      bc[i] = v / column(i)[i];
    }
  }
  return true;
}
}  // namespace

void NeighbourModel::Solve() {
  const int d = 3 * NumNeighbours();
  b_.setZero(d, 3);
  SolveLinear();
  residuals_.clear();
  if (options_.local_neighbours == 0 || samples_ < options_.local_neighbours) return;
  residuals_.resize(3 * static_cast<size_t>(samples_));
  for (int s = 0; s < samples_; ++s) {
    const Eigen::Map<const Eigen::VectorXd> x(&features_[static_cast<size_t>(s) * stride_], d);
    const Eigen::Map<const Eigen::Vector3d> y(&targets_[3 * static_cast<size_t>(s)]);
    Eigen::Map<Eigen::Vector3d> r(&residuals_[3 * static_cast<size_t>(s)]);
    r = y - b_.transpose() * x;
  }
}

Eigen::Vector3d NeighbourModel::LocalCorrection(const Eigen::VectorXd& x, double pose_scale) const {
  const int k = options_.local_neighbours;
  if (residuals_.empty() || k == 0) return Eigen::Vector3d::Zero();
  const int d = 3 * NumNeighbours();
  const int solved = static_cast<int>(residuals_.size() / 3);  // the samples of the last Solve
  // The candidates: the samples, and the reference instant itself (index -1: x = 0, residual 0 exactly,
  // so that the correction vanishes where the gap starts and the fill stays continuous).
  // The pose markers' z (after x in the query) join the distance, weighted.
  const int dz = 3 * NumPose();
  const double pose_w2 = pose_scale * options_.pose_weight * options_.pose_weight;
  nearest_.resize(solved + 1);
  for (int s = 0; s < solved; ++s) {
    const double* f = &features_[static_cast<size_t>(s) * stride_];
    double d2 = 0.0;
    for (int c = 0; c < d; ++c) d2 += (f[c] - x[c]) * (f[c] - x[c]);
    const double* z = poses_.data() + static_cast<size_t>(s) * dz;  // no pose markers: dz = 0, poses_ empty
    double z2 = 0.0;
    for (int c = 0; c < dz; ++c) z2 += (z[c] - x[d + c]) * (z[c] - x[d + c]);
    nearest_[s] = {d2 + pose_w2 * z2, s};
  }
  nearest_[solved] = {x.head(d).squaredNorm() + pose_w2 * x.tail(dz).squaredNorm(), -1};
  const int kk = std::min(k, solved + 1);
  std::nth_element(nearest_.begin(), nearest_.begin() + (kk - 1), nearest_.end());
  const double h2 = nearest_[kk - 1].first * 1.0201;  // (1.01 times the k-th distance)^2
  const double eps2 = options_.local_epsilon * options_.local_epsilon;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double wsum = 0.0, w2sum = 0.0, sq = 0.0;
  for (int q = 0; q < kk; ++q) {
    // Tricube on the distance relative to the k-th (continuous as the k nearest change), times the
    // inverse squared distance (Shepard 1968: interpolating, so the reference instant's 0 holds there).
    const double u = h2 > 0.0 ? std::sqrt(nearest_[q].first / h2) : 0.0;
    const double t = 1.0 - u * u * u;
    const double w = t * t * t / (nearest_[q].first + eps2);
    if (nearest_[q].second >= 0) {
      const Eigen::Map<const Eigen::Vector3d> r(&residuals_[3 * static_cast<size_t>(nearest_[q].second)]);
      sum += w * r;
      sq += w * r.squaredNorm();
    }
    wsum += w;
    w2sum += w * w;
  }
  if (!(wsum > 0.0)) return Eigen::Vector3d::Zero();
  // Shrunk towards zero by the spread of the neighbours' residuals (James-Stein-like): m² / (m² + v),
  // v the variance of the weighted mean. Where the nearest frames disagree, their configuration does
  // not tell the residual, and the linear model stands alone (measured, docs/prediction.md: without it
  // the whole limb at 0.5 s was worse than the linear model's).
  const Eigen::Vector3d mean = sum / wsum;
  const double m2 = mean.squaredNorm();
  const double var_mean = std::max(0.0, sq / wsum - m2) * w2sum / (wsum * wsum);
  return m2 > 0.0 ? Eigen::Vector3d(mean * (m2 / (m2 + var_mean))) : mean;
}

void NeighbourModel::SolveLinear() {
  const int d = 3 * NumNeighbours();
  if (!options_.regression || samples_ == 0 || d == 0) return;
  l_.resize(d, d);
  xty_.resize(d, 3);
  Gram(features_.data(), stride_, d, features_.data(), stride_, d, samples_, true, &l_);  // XᵀX, upper
  Gram(features_.data(), stride_, d, targets_.data(), 3, 3, samples_, false, &xty_);      // XᵀY
  const double lambda = options_.ridge * l_.diagonal().sum() / d;
  if (!(lambda > 0.0)) return;  // no deformation seen: plain rigid
  // XᵀX + λI is positive definite (λ > 0): Cholesky by hand on the upper triangle (issue 20:
  // Eigen's pivoting LDLT of the 15x15 system, with its blocked kernels, was a tenth of a short
  // gap's fill time).
  l_.diagonal().array() += lambda;
  if (!CholeskySolveInPlace(&l_, xty_, &b_) || !b_.allFinite()) b_.setZero(d, 3);
}

bool NeighbourModel::Residual(const std::vector<Eigen::Vector3d>& neighbours,
                              const Eigen::Vector3d& target,
                              Eigen::Vector3d* residual) const {
  geometry::Similarity3 t;
  if (!Features(neighbours, &t, &x_)) return false;
  const Eigen::Vector3d y = t.R.transpose() * (target - t.t) - reference_target_;
  *residual = y - b_.transpose() * x_.head(3 * NumNeighbours());
  return residual->allFinite();
}

bool NeighbourModel::Predict(const std::vector<Eigen::Vector3d>& neighbours,
                             Eigen::Vector3d* target,
                             const Eigen::Vector3d& local_offset,
                             double local_weight,
                             double pose_scale) const {
  geometry::Similarity3 t;
  if (!Features(neighbours, &t, &x_)) return false;
  Eigen::Vector3d correction = b_.transpose() * x_.head(3 * NumNeighbours());
  if (local_weight > 0.0) correction += local_weight * LocalCorrection(x_, pose_scale);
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
