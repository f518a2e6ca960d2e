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
    double m[3][3], given[3];
    for (int i = 0; i < 3; ++i) {
      given[i] = std::abs(a(i, i));
      for (int j = 0; j < 3; ++j) m[i][j] = a(i, j);
    }
    for (int k = 0; k < 3; ++k) {
      int best = k;
      for (int i = k + 1; i < 3; ++i)
        if (given[i] > given[best]) best = i;
      if (best != k) {  // rows carry the factor's columns before k, columns the trailing block
        for (int j = 0; j < 3; ++j) std::swap(m[k][j], m[best][j]);
        for (int i = 0; i < 3; ++i) std::swap(m[i][k], m[i][best]);
        std::swap(given[k], given[best]);
        std::swap(perm_[k], perm_[best]);
      }
      d_[k] = m[k][k];
      double t[3] = {0.0, 0.0, 0.0};
      for (int i = k + 1; i < 3; ++i) {
        t[i] = m[i][k];
        m[i][k] = d_[k] != 0.0 ? t[i] / d_[k] : 0.0;
      }
      for (int i = k + 1; i < 3; ++i)
        for (int j = k + 1; j < 3; ++j) m[i][j] -= m[i][k] * t[j];
    }
    l10_ = m[1][0];
    l20_ = m[2][0];
    l21_ = m[2][1];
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
