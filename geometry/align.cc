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

// The 2x2 minors of rows 0-1 (s) and rows 2-3 (c) of a 4x4 matrix (row-major), from which its
// determinant and adjugate follow by the Laplace expansion (Eberly, "The Laplace expansion theorem:
// computing the determinants and inverses of matrices", Geometric Tools, 2008).
struct Minors4 {
  double s[6], c[6];
  explicit Minors4(const double (&a)[4][4]) {
    s[0] = a[0][0] * a[1][1] - a[1][0] * a[0][1];
    s[1] = a[0][0] * a[1][2] - a[1][0] * a[0][2];
    s[2] = a[0][0] * a[1][3] - a[1][0] * a[0][3];
    s[3] = a[0][1] * a[1][2] - a[1][1] * a[0][2];
    s[4] = a[0][1] * a[1][3] - a[1][1] * a[0][3];
    s[5] = a[0][2] * a[1][3] - a[1][2] * a[0][3];
    c[5] = a[2][2] * a[3][3] - a[3][2] * a[2][3];
    c[4] = a[2][1] * a[3][3] - a[3][1] * a[2][3];
    c[3] = a[2][1] * a[3][2] - a[3][1] * a[2][2];
    c[2] = a[2][0] * a[3][3] - a[3][0] * a[2][3];
    c[1] = a[2][0] * a[3][2] - a[3][0] * a[2][2];
    c[0] = a[2][0] * a[3][1] - a[3][0] * a[2][1];
  }
  double Determinant() const {
    return s[0] * c[5] - s[1] * c[4] + s[2] * c[3] + s[3] * c[2] - s[4] * c[1] + s[5] * c[0];
  }
  // The adjugate (det · inverse) of `a`, row-major.
  void Adjugate(const double (&a)[4][4], double (&adj)[4][4]) const {
    adj[0][0] = a[1][1] * c[5] - a[1][2] * c[4] + a[1][3] * c[3];
    adj[0][1] = -a[0][1] * c[5] + a[0][2] * c[4] - a[0][3] * c[3];
    adj[0][2] = a[3][1] * s[5] - a[3][2] * s[4] + a[3][3] * s[3];
    adj[0][3] = -a[2][1] * s[5] + a[2][2] * s[4] - a[2][3] * s[3];
    adj[1][0] = -a[1][0] * c[5] + a[1][2] * c[2] - a[1][3] * c[1];
    adj[1][1] = a[0][0] * c[5] - a[0][2] * c[2] + a[0][3] * c[1];
    adj[1][2] = -a[3][0] * s[5] + a[3][2] * s[2] - a[3][3] * s[1];
    adj[1][3] = a[2][0] * s[5] - a[2][2] * s[2] + a[2][3] * s[1];
    adj[2][0] = a[1][0] * c[4] - a[1][1] * c[2] + a[1][3] * c[0];
    adj[2][1] = -a[0][0] * c[4] + a[0][1] * c[2] - a[0][3] * c[0];
    adj[2][2] = a[3][0] * s[4] - a[3][1] * s[2] + a[3][3] * s[0];
    adj[2][3] = -a[2][0] * s[4] + a[2][1] * s[2] - a[2][3] * s[0];
    adj[3][0] = -a[1][0] * c[3] + a[1][1] * c[1] - a[1][2] * c[0];
    adj[3][1] = a[0][0] * c[3] - a[0][1] * c[1] + a[0][2] * c[0];
    adj[3][2] = -a[3][0] * s[3] + a[3][1] * s[1] - a[3][2] * s[0];
    adj[3][3] = a[2][0] * s[3] - a[2][1] * s[1] + a[2][2] * s[0];
  }
};

// The same rotation without trigonometry or a 3x3 eigen-solver, for the fits of one reference to many
// frames (issue 20: RotationFromEigen was a quarter of a short gap's fill time). Horn's closed form
// ("Closed-form solution of absolute orientation using unit quaternions", JOSA A 4(4), 1987): R is
// the rotation of the unit quaternion q, the eigenvector of the largest eigenvalue λ of the symmetric
// 4x4 matrix N built from Sᵀ = cov (eq. 39 there; the best proper rotation, as Umeyama's S gives);
// λ = d1 + d2 ± d3 by Newton's method on N's characteristic polynomial λ⁴ - 2|S|²λ² - 8 det(S) λ +
// det(N), from the upper bound `bound` = (Σ w|from|² + Σ w|to|²) / 2 about their means, where it
// converges monotonically (Theobald, "Rapid calculation of RMSDs using a quaternion-based
// characteristic polynomial", Acta Cryst. A61, 2005); q from the adjugate of N - λI. Only where the
// caller's rejection surely passes (d2 >= min_sv_ratio d1 follows from the invariants: I2 = Σ_{i<j}
// d_i² d_j² <= 3 d1² d2² and |S|² >= d1², so I2 >= 3 r² |S|⁴ suffices) and λ is well separated from
// the next eigenvalue; false elsewhere, where RotationFromEigen decides.
bool RotationFromQuaternion(const Eigen::Matrix3d& cov, double bound, double min_sv_ratio, Eigen::Matrix3d* R) {
  const Eigen::Matrix3d S = cov.transpose();  // S(a, b) = Σ w from_a to_b (Horn's M)
  const double f = S.squaredNorm();
  const Eigen::Vector3d c0 = S.col(1).cross(S.col(2)), c1 = S.col(2).cross(S.col(0)), c2 = S.col(0).cross(S.col(1));
  const double i2 = c0.squaredNorm() + c1.squaredNorm() + c2.squaredNorm();  // Σ of the 2x2 minors²
  if (!(f > 0.0) || !(i2 >= 3.0 * min_sv_ratio * min_sv_ratio * f * f) || !(bound > 0.0)) return false;
  const double det_s = S.col(0).dot(c0);
  const double sxx = S(0, 0), sxy = S(0, 1), sxz = S(0, 2), syx = S(1, 0), syy = S(1, 1), syz = S(1, 2), szx = S(2, 0),
               szy = S(2, 1), szz = S(2, 2);
  double n[4][4] = {{sxx + syy + szz, syz - szy, szx - sxz, sxy - syx},
                    {syz - szy, sxx - syy - szz, sxy + syx, szx + sxz},
                    {szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy},
                    {sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz}};
  const double p2 = -2.0 * f, p1 = -8.0 * det_s, p0 = Minors4(n).Determinant();
  double lambda = bound, slope = 0.0;
  for (int it = 0; it < 50; ++it) {
    const double l2 = lambda * lambda;
    const double value = (l2 + p2) * l2 + p1 * lambda + p0;
    slope = (4.0 * l2 + 2.0 * p2) * lambda + p1;
    if (!(slope > 0.0)) return false;
    const double step = value / slope;
    lambda -= step;
    if (!(std::abs(step) > 1e-10 * bound)) break;  // quadratic: what is left is below rounding
  }
  // slope = Π_j (λ - λ_j) over the other three eigenvalues, each |λ - λ_j| <= λ + sqrt(3 f): a gap
  // λ - λ_2 of at least 1e-3 λ.
  const double spread = lambda + std::sqrt(3.0 * f);
  if (!(lambda > 0.0) || !(slope >= 1e-3 * lambda * spread * spread)) return false;
  for (int i = 0; i < 4; ++i) n[i][i] -= lambda;
  // adj(N - λI) = c q qᵀ: its column with the largest diagonal entry.
  double adj[4][4];
  Minors4(n).Adjugate(n, adj);
  int k = 0;
  for (int i = 1; i < 4; ++i)
    if (std::abs(adj[i][i]) > std::abs(adj[k][k])) k = i;
  const Eigen::Vector4d q(adj[0][k], adj[1][k], adj[2][k], adj[3][k]);
  const double norm = q.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) return false;
  const double inv = 1.0 / norm, w = q[0] * inv, x = q[1] * inv, y = q[2] * inv, z = q[3] * inv;
  *R << 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),  //
      2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),    //
      2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y);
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
  var_from_ = 0.0;
  for (size_t i = 0; i < from.size(); ++i) {
    const double w = (weights.empty() ? 1.0 : weights[i]) / wsum;
    weights_.push_back(w);
    centred_.push_back(from[i] - mean_);
    var_from_ += w * centred_.back().squaredNorm();
  }
  ok_ = var_from_ > 0.0;
  return ok_;
}

bool RigidAligner::Fit(const Eigen::Vector3d* to, Similarity3* out) const {
  if (!ok_) return false;
  // About to[0] (any point would do, Σ w (from - mf) being 0): no cancellation far from the origin.
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  double to2 = 0.0;  // Σ w |to - to_0|²
  for (size_t i = 0; i < centred_.size(); ++i) {
    const Eigen::Vector3d d = to[i] - to[0];
    const Eigen::Vector3d wt = weights_[i] * d;
    shift += wt;
    to2 += wt.dot(d);
    cov.noalias() += wt * centred_[i].transpose();
  }
  const Eigen::Vector3d mt = to[0] + shift;
  const double var_to = to2 - shift.squaredNorm();  // Σ w |to - mt|²
  double trace_ds = 0.0;
  Eigen::Matrix3d R;
  if (!RotationFromQuaternion(cov, 0.5 * (var_from_ + var_to), min_sv_ratio_, &R) &&
      !RotationFromEigen(cov, min_sv_ratio_, &R, &trace_ds) && !RotationFromSvd(cov, min_sv_ratio_, &R, &trace_ds))
    return false;
  const Eigen::Vector3d t = mt - R * mean_;
  if (!R.allFinite() || !t.allFinite()) return false;
  out->scale = 1.0;
  out->R = R;
  out->t = t;
  return true;
}

}  // namespace glint::geometry
