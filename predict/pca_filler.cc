#include "predict/pca_filler.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/options.h"

namespace glint::predict {

std::string PcaFillOptions::Check() const {
  if (!(context > 0.0)) return "PcaFillOptions.context must be > 0 s";
  if (!(sigma > 0.0)) return "PcaFillOptions.sigma must be > 0 m";
  if (!(missing_weight > 0.0 && missing_weight <= 1.0)) return "PcaFillOptions.missing_weight must be in (0, 1]";
  if (!(variance_kept > 0.0 && variance_kept <= 1.0)) return "PcaFillOptions.variance_kept must be in (0, 1]";
  if (!(min_presence >= 0.0 && min_presence <= 1.0)) return "PcaFillOptions.min_presence must be in [0, 1]";
  if (min_training_frames < 2) return "PcaFillOptions.min_training_frames must be >= 2";
  return spline.Check();
}

namespace {

bool IsMeasured(const Trajectories& t, int f, int m) { return t.At(f, m).provenance == Provenance::kMeasured; }

// The PCA reconstruction of one gap of marker i; false if there is too little to learn from.
bool PcaGap(
    const PcaFillOptions& options, const Trajectories& t, int i, const GapRun& g, std::vector<Eigen::Vector3d>* out) {
  const int frames = t.NumFrames();
  const double rate = t.Rate() > 0.0 ? t.Rate() : 100.0;
  const int context = std::max(1, static_cast<int>(std::lround(options.context * rate)));
  const int begin = std::max(0, g.begin - context), end = std::min(frames, g.end + context);

  // (1) The markers measured throughout the gap and in most of the window frames where i is.
  int i_frames = 0;
  for (int f = begin; f < end; ++f) i_frames += IsMeasured(t, f, i);
  std::vector<int> used;
  for (int j = 0; j < t.NumMarkers(); ++j) {
    if (j == i) continue;
    bool through = true;
    for (int f = g.begin; f < g.end && through; ++f) through = IsMeasured(t, f, j);
    if (!through) continue;
    int both = 0;
    for (int f = begin; f < end; ++f) both += IsMeasured(t, f, i) && IsMeasured(t, f, j);
    if (both >= options.min_presence * i_frames) used.push_back(j);
  }
  if (used.empty()) return false;
  std::vector<int> training;
  for (int f = begin; f < end; ++f) {
    if (!IsMeasured(t, f, i)) continue;
    bool all = true;
    for (int j : used) all = all && IsMeasured(t, f, j);
    if (all) training.push_back(f);
  }
  const int rows = static_cast<int>(training.size());
  if (rows < options.min_training_frames) return false;

  // (2) Rows of coordinates relative to the mean trajectory; i's three columns last.
  const int k = static_cast<int>(used.size());
  const int d = 3 * (k + 1);
  auto centroid = [&](int f) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int j : used) c += t.At(f, j).position;
    return Eigen::Vector3d(c / k);
  };
  auto row = [&](int f, bool with_target, Eigen::VectorXd* x) {
    const Eigen::Vector3d c = centroid(f);
    x->resize(d);
    for (int q = 0; q < k; ++q) x->segment<3>(3 * q) = t.At(f, used[q]).position - c;
    x->tail<3>() = with_target ? Eigen::Vector3d(t.At(f, i).position - c) : Eigen::Vector3d::Zero();
  };
  Eigen::MatrixXd data(rows, d);
  Eigen::VectorXd x;
  for (int r = 0; r < rows; ++r) {
    row(training[r], true, &x);
    data.row(r) = x.transpose();
  }
  // (3) Normalisation.
  const Eigen::RowVectorXd mean = data.colwise().mean();
  data.rowwise() -= mean;
  Eigen::RowVectorXd scale = (data.colwise().squaredNorm() / std::max(1, rows - 1)).cwiseSqrt();
  for (int c = 0; c < d; ++c)
    if (!(scale(c) > 1e-9)) scale(c) = 1.0;  // a constant coordinate
  // (4) Distance weights.
  Eigen::RowVectorXd weight(d);
  for (int q = 0; q < k; ++q) {
    double dist = 0.0;
    for (int f : training) dist += (t.At(f, used[q]).position - t.At(f, i).position).norm();
    dist /= rows;
    weight.segment<3>(3 * q).setConstant(std::exp(-dist * dist / (2.0 * options.sigma * options.sigma)));
  }
  weight.tail<3>().setConstant(options.missing_weight);
  // Columns of markers far away have weights that underflow; a floor keeps the problem well posed.
  weight = weight.cwiseMax(1e-6);
  const Eigen::RowVectorXd factor = weight.cwiseQuotient(scale);
  data.array().rowwise() *= factor.array();

  // (5) PCA.
  const Eigen::MatrixXd cov = data.transpose() * data / std::max(1, rows - 1);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::VectorXd values = eig.eigenvalues().reverse().cwiseMax(0.0);  // largest first
  const Eigen::MatrixXd vectors = eig.eigenvectors().rowwise().reverse();
  const double total = values.sum();
  if (!(total > 0.0)) return false;
  int kept = 0;
  double sum = 0.0;
  while (kept < d && sum < options.variance_kept * total) sum += values(kept++);
  kept = std::clamp(kept, 1, 3 * k - 1 > 0 ? 3 * k - 1 : 1);
  const Eigen::MatrixXd v_known = vectors.topLeftCorner(3 * k, kept);
  const Eigen::MatrixXd v_target = vectors.block(3 * k, 0, 3, kept);
  // (6) Least squares for the scores from the known coordinates: s = (Vk^T Vk)^-1 Vk^T x_known.
  const Eigen::MatrixXd projector = (v_known.transpose() * v_known).ldlt().solve(v_known.transpose());  // kept x 3k
  auto reconstruct = [&](int f) {
    row(f, false, &x);
    const Eigen::VectorXd known =
        ((x.head(3 * k).transpose() - mean.head(3 * k)).array() * factor.head(3 * k).array()).matrix().transpose();
    const Eigen::Vector3d target = v_target * (projector * known);
    const Eigen::Vector3d local =
        target.array() / factor.tail<3>().transpose().array() + mean.tail<3>().transpose().array();
    return Eigen::Vector3d(local + centroid(f));
  };

  out->resize(g.end - g.begin);
  for (int f = g.begin; f < g.end; ++f) (*out)[f - g.begin] = reconstruct(f);
  // (7) Join the measurements at the ends (only where the neighbours are there too).
  if (options.match_ends) {
    auto end_error = [&](int f, Eigen::Vector3d* e) {
      if (f < 0 || f >= frames || !IsMeasured(t, f, i)) return false;
      for (int j : used)
        if (!IsMeasured(t, f, j)) return false;
      *e = t.At(f, i).position - reconstruct(f);
      return true;
    };
    Eigen::Vector3d ea = Eigen::Vector3d::Zero(), eb = Eigen::Vector3d::Zero();
    const bool has_a = g.has_before && end_error(g.begin - 1, &ea);
    const bool has_b = g.has_after && end_error(g.end, &eb);
    if (!has_a) ea = eb;
    if (!has_b) eb = ea;
    const int a = g.begin - 1, b = g.end;
    for (int f = g.begin; f < g.end; ++f) {
      const double w = static_cast<double>(f - a) / (b - a);
      (*out)[f - g.begin] += (1.0 - w) * ea + w * eb;
    }
  }
  for (const Eigen::Vector3d& p : *out)
    if (!p.allFinite()) return false;
  return true;
}

}  // namespace

Trajectories FillPca(const PcaFillOptions& options, const Trajectories& input) {
  CheckOptions(options);
  Trajectories out = input;
  std::vector<Eigen::Vector3d> values;
  for (int i = 0; i < input.NumMarkers(); ++i)
    for (const GapRun& g : FindGaps(input, i)) {
      if (!PcaGap(options, input, i, g, &values)) SplineFillGap(options.spline, input, i, g, &values);
      for (int f = g.begin; f < g.end; ++f) out.At(f, i) = FilledSample(values[f - g.begin], FillMethod::kPca);
    }
  return out;
}

}  // namespace glint::predict
