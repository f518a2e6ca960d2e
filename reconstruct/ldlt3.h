#pragma once
// LDLᵀ of a symmetric 3×3 matrix in closed form, with symmetric pivoting (Golub & Van Loan, "Matrix
// Computations", 4th ed., section 4.2.9) chosen as Eigen's LDLT chooses it: at each step the
// remaining row whose diagonal entry of the matrix as given is largest in magnitude. For the normal equations of
// triangulation, which are solved several times for every marker of every frame: Eigen's generic LDLT costs several
// times this on 3×3 (glint bench reconstruct under callgrind).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace glint::reconstruct {

class Ldlt3 {
 public:
  explicit Ldlt3(const Eigen::Matrix3d& a) {
    // The pivot order depends only on the diagonal as given, so it is found first (by selects, not
    // branches): step 0 takes the first row of largest |a_ii|, step 1 the larger of the two left in
    // the order step 0's swap left them. Then the elimination of P A Pᵀ without pivoting, in the
    // same operations as pivoting row by row (so the same values to the last bit).
    const double g[3] = {std::abs(a(0, 0)), std::abs(a(1, 1)), std::abs(a(2, 2))};
    const bool first_is_1 = g[1] > g[0];
    const bool first_is_2 = g[2] > (first_is_1 ? g[1] : g[0]);
    int q0 = first_is_2 ? 2 : (first_is_1 ? 1 : 0);
    int q1 = first_is_2 ? 1 : (first_is_1 ? 0 : 1);
    int q2 = first_is_2 ? 0 : 2;
    if (g[q2] > g[q1]) std::swap(q1, q2);
    perm_[0] = q0;
    perm_[1] = q1;
    perm_[2] = q2;
    const double* m = a.data();  // column-major: a(i, j) = m[i + 3 j]
    d_[0] = m[q0 + 3 * q0];
    const double t1 = m[q1 + 3 * q0], t2 = m[q2 + 3 * q0];
    l10_ = d_[0] != 0.0 ? t1 / d_[0] : 0.0;
    l20_ = d_[0] != 0.0 ? t2 / d_[0] : 0.0;
    const double m11 = m[q1 + 3 * q1] - l10_ * t1;
    const double m21 = m[q2 + 3 * q1] - l20_ * t1;
    double m22 = m[q2 + 3 * q2] - l20_ * t2;
    d_[1] = m11;
    l21_ = d_[1] != 0.0 ? m21 / d_[1] : 0.0;
    m22 -= l21_ * m21;
    d_[2] = m22;
  }

  // False if the matrix had a NaN or an infinity.
  bool ok() const { return std::isfinite(d_[0]) && std::isfinite(d_[1]) && std::isfinite(d_[2]); }
  // The smallest diagonal entry of D: 0 or below for a singular or indefinite matrix.
  double MinPivot() const { return std::min({d_[0], d_[1], d_[2]}); }

  // x with A x = b; a zero pivot's component is set to 0 (as Eigen's LDLT::solve).
  Eigen::Vector3d Solve(const Eigen::Vector3d& b) const {
    double y0 = b(perm_[0]), y1 = b(perm_[1]), y2 = b(perm_[2]);
    y1 -= l10_ * y0;
    y2 -= l20_ * y0 + l21_ * y1;
    y0 = Divide(y0, d_[0]);
    y1 = Divide(y1, d_[1]);
    y2 = Divide(y2, d_[2]);
    y1 -= l21_ * y2;
    y0 -= l10_ * y1 + l20_ * y2;
    Eigen::Vector3d x;
    x(perm_[0]) = y0;
    x(perm_[1]) = y1;
    x(perm_[2]) = y2;
    return x;
  }

  Eigen::Matrix3d Inverse() const {
    Eigen::Matrix3d out;
    for (int c = 0; c < 3; ++c) out.col(c) = Solve(Eigen::Vector3d::Unit(c));
    return out;
  }

 private:
  static double Divide(double y, double d) { return std::abs(d) > std::numeric_limits<double>::min() ? y / d : 0.0; }

  int perm_[3] = {0, 1, 2};  // row k of the factor is row perm_[k] of A
  double l10_ = 0.0, l20_ = 0.0, l21_ = 0.0;
  double d_[3] = {0.0, 0.0, 0.0};
};

}  // namespace glint::reconstruct
