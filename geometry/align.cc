#include "geometry/align.h"

#include <Eigen/Dense>
#include <cmath>

#include "core/error.h"

namespace glint::geometry {

std::optional<Similarity3> AlignPoints(const std::vector<Eigen::Vector3d>& from,
                                       const std::vector<Eigen::Vector3d>& to,
                                       bool with_scale,
                                       const std::vector<double>& weights,
                                       double min_sv_ratio) {
  GLINT_CHECK(weights.empty() || weights.size() == from.size());
  if (from.size() != to.size() || from.size() < 3) return std::nullopt;
  const auto weight = [&](size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  double wsum = 0.0;
  Eigen::Vector3d mf = Eigen::Vector3d::Zero(), mt = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    const double w = weight(i);
    if (!(w >= 0.0)) return std::nullopt;
    wsum += w;
    mf += w * from[i];
    mt += w * to[i];
  }
  if (!(wsum > 0.0)) return std::nullopt;
  mf /= wsum;
  mt /= wsum;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();  // Σ w (to - mt)(from - mf)ᵀ / Σ w
  double var_from = 0.0;
  for (size_t i = 0; i < from.size(); ++i) {
    const double w = weight(i);
    cov += w * (to[i] - mt) * (from[i] - mf).transpose();
    var_from += w * (from[i] - mf).squaredNorm();
  }
  cov /= wsum;
  var_from /= wsum;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  if (!(d[0] > 0.0) || !(d[1] >= min_sv_ratio * d[0]) || !(var_from > 0.0)) return std::nullopt;
  // Eq. (39)-(43): R = U S Vᵀ with S = diag(1, 1, ±1) so that det R = +1; s = tr(D S) / σ²_from.
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1.0;
  Similarity3 sim;
  sim.R = svd.matrixU() * S * svd.matrixV().transpose();
  sim.scale = with_scale ? (d.asDiagonal() * S).trace() / var_from : 1.0;
  sim.t = mt - sim.scale * sim.R * mf;
  if (!sim.R.allFinite() || !sim.t.allFinite() || !std::isfinite(sim.scale)) return std::nullopt;
  return sim;
}

}  // namespace glint::geometry
