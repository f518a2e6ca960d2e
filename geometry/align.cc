#include "geometry/align.h"

#include <Eigen/Dense>
#include <cmath>

#include "core/error.h"

namespace glint::geometry {
namespace {

// Umeyama's eqs. (39)-(43) from the SVD cov = U D Vᵀ: R = U S Vᵀ with S = diag(1, 1, ±1) so that
// det R = +1, and tr(D S). False where the second singular value is below min_sv_ratio times the
// first (the rotation about the points' line is undetermined).
bool RotationFromSvd(const Eigen::Matrix3d& cov, double min_sv_ratio, Eigen::Matrix3d* R, double* trace_ds) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  if (!(d[0] > 0.0) || !(d[1] >= min_sv_ratio * d[0])) return false;
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1.0;
  *R = svd.matrixU() * S * svd.matrixV().transpose();
  *trace_ds = (d.asDiagonal() * S).trace();
  return true;
}

// The same rotation, about 3x cheaper, from the closed-form eigen-decomposition of covᵀ cov = V D² Vᵀ:
// u_i = cov v_i / d_i for the two largest singular values, and R = [u1, u2, det(V) u1 × u2] Vᵀ (the
// third column makes det R = +1 whatever the sign of det cov, which is Umeyama's S; d_3 is never
// divided by, so planar sets, three points for instance, are exact). Only where d_2 >= 1e-4 d_1:
// there the squared eigenvalues keep ~8 digits (the error of v_2 is about eps d_1² / d_2²); thinner
// sets go through the SVD. False where it does not apply.
bool RotationFromEigen(const Eigen::Matrix3d& cov, double min_sv_ratio, Eigen::Matrix3d* R, double* trace_ds) {
  constexpr double kMinRatio = 1e-4;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(cov.transpose() * cov);  // eigenvalues in increasing order
  const Eigen::Vector3d l = eigen.eigenvalues();
  if (!(l[2] > 0.0) || !(l[1] >= kMinRatio * kMinRatio * l[2]) || !l.allFinite()) return false;
  const double d1 = std::sqrt(l[2]), d2 = std::sqrt(l[1]);
  if (!(d2 >= min_sv_ratio * d1)) return false;
  const Eigen::Matrix3d& V = eigen.eigenvectors();
  const Eigen::Vector3d v1 = V.col(2), v2 = V.col(1), v3 = V.col(0);
  const Eigen::Vector3d u1 = (cov * v1 / d1).normalized();
  const Eigen::Vector3d u2 = (cov * v2 / d2 - u1.dot(cov * v2 / d2) * u1).normalized();  // Gram-Schmidt
  const double det_v = v1.cross(v2).dot(v3) < 0.0 ? -1.0 : 1.0;
  *R = u1 * v1.transpose() + u2 * v2.transpose() + det_v * u1.cross(u2) * v3.transpose();
  *trace_ds = R->cwiseProduct(cov).sum();
  return R->allFinite();
}

}  // namespace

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
  Similarity3 sim;
  double trace_ds = 0.0;  // tr(D S) = tr(Rᵀ cov), the scale's numerator
  if (!RotationFromEigen(cov, min_sv_ratio, &sim.R, &trace_ds) &&
      !RotationFromSvd(cov, min_sv_ratio, &sim.R, &trace_ds))
    return std::nullopt;
  if (!(var_from > 0.0)) return std::nullopt;
  sim.scale = with_scale ? trace_ds / var_from : 1.0;
  sim.t = mt - sim.scale * sim.R * mf;
  if (!sim.R.allFinite() || !sim.t.allFinite() || !std::isfinite(sim.scale)) return std::nullopt;
  return sim;
}

bool RigidAligner::Reset(const std::vector<Eigen::Vector3d>& from,
                         const std::vector<double>& weights,
                         double min_sv_ratio) {
  GLINT_CHECK(weights.empty() || weights.size() == from.size());
  min_sv_ratio_ = min_sv_ratio;
  centred_.clear();
  weights_.clear();
  ok_ = false;
  if (from.size() < 3) return false;
  double wsum = 0.0;
  mean_.setZero();
  for (size_t i = 0; i < from.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w >= 0.0)) return false;
    wsum += w;
    mean_ += w * from[i];
  }
  if (!(wsum > 0.0)) return false;
  mean_ /= wsum;
  double var_from = 0.0;
  for (size_t i = 0; i < from.size(); ++i) {
    const double w = (weights.empty() ? 1.0 : weights[i]) / wsum;
    weights_.push_back(w);
    centred_.push_back(from[i] - mean_);
    var_from += w * centred_.back().squaredNorm();
  }
  ok_ = var_from > 0.0;
  return ok_;
}

bool RigidAligner::Fit(const Eigen::Vector3d* to, Similarity3* out) const {
  if (!ok_) return false;
  // About to[0] (any point would do, Σ w (from - mf) being 0): no cancellation far from the origin.
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < centred_.size(); ++i) {
    const Eigen::Vector3d wt = weights_[i] * (to[i] - to[0]);
    shift += wt;
    cov.noalias() += wt * centred_[i].transpose();
  }
  const Eigen::Vector3d mt = to[0] + shift;
  double trace_ds = 0.0;
  Eigen::Matrix3d R;
  if (!RotationFromEigen(cov, min_sv_ratio_, &R, &trace_ds) && !RotationFromSvd(cov, min_sv_ratio_, &R, &trace_ds))
    return false;
  const Eigen::Vector3d t = mt - R * mean_;
  if (!R.allFinite() || !t.allFinite()) return false;
  out->scale = 1.0;
  out->R = R;
  out->t = t;
  return true;
}

}  // namespace glint::geometry
