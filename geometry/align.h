#pragma once
// Least-squares alignment of two point sets: the similarity (or rigid transform) b = s R a + t
// minimising Σ w_i |s R a_i + t - b_i|² (Umeyama, "Least-squares estimation of transformation
// parameters between two point patterns", IEEE PAMI 13(4), 1991, eqs. 34-43; without scale this is
// Kabsch's rotation, Acta Cryst. A32, 1976). Used for the floor and origin and rig comparisons
// (calibration/), rigid bodies (reconstruct/) and rigid-neighbour gap filling (predict/).

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace glint::geometry {

// x_to = scale * R * x_from + t.
struct Similarity3 {
  double scale = 1.0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return scale * R * x + t; }
};

// The transform that best maps `from` onto `to` (same size). `weights` may be empty (all 1).
// nullopt, an expected failure, for fewer than 3 points, a non-positive total weight, or points so
// close to a line that the rotation about it is undetermined: the second singular value of the
// weighted cross-covariance below min_sv_ratio times the first.
std::optional<Similarity3> AlignPoints(const std::vector<Eigen::Vector3d>& from,
                                       const std::vector<Eigen::Vector3d>& to,
                                       bool with_scale,
                                       const std::vector<double>& weights = {},
                                       double min_sv_ratio = 1e-9);

// The same rigid fit (no scale) of one fixed `from` set, weighted, onto many `to` sets (issue 20: the
// causal fill fits the same reference configuration to dozens of frames per gap). The reference is
// centred once; since Σ w (from - mf) = 0, the cross-covariance needs no centring of `to`:
// cov = Σ w (to - to_0) (from - mf)ᵀ / Σ w, t = mt - R mf. The rotation by Horn's quaternion method
// where it is well determined (align.cc), else as AlignPoints. Same rotation and rejections as
// AlignPoints (equal to rounding).
class RigidAligner {
 public:
  // False (and Fit always false) for fewer than 3 points, a negative weight or no positive total.
  bool Reset(const std::vector<Eigen::Vector3d>& from, const std::vector<double>& weights, double min_sv_ratio);
  int Size() const { return static_cast<int>(centred_.size()); }
  // to: Size() points. False where AlignPoints would return nullopt.
  bool Fit(const Eigen::Vector3d* to, Similarity3* out) const;

 private:
  std::vector<Eigen::Vector3d> centred_;  // from - mf
  std::vector<double> weights_;           // w / Σ w
  Eigen::Vector3d mean_ = Eigen::Vector3d::Zero();
  double var_from_ = 0.0;  // Σ w |from - mf|² / Σ w
  double min_sv_ratio_ = 1e-9;
  bool ok_ = false;
};

}  // namespace glint::geometry
