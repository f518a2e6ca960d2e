#include "geometry/point_covariance.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdlib>

namespace glint::geometry {

std::optional<Eigen::Matrix3d> PointCovariance(const std::vector<const Camera*>& cameras,
                                               const std::vector<double>& sigma_px,
                                               const Eigen::Vector3d& point) {
  if (cameras.size() < 2 || sigma_px.size() != cameras.size()) return std::nullopt;
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < cameras.size(); ++i) {
    Eigen::Vector2d pixel;
    Eigen::Matrix<double, 2, 3> J;
    if (!(sigma_px[i] > 0.0) || !Project(*cameras[i], point, &pixel, &J)) return std::nullopt;
    information += J.transpose() * J / (sigma_px[i] * sigma_px[i]);
  }
  return InvertInformation(information);
}

std::optional<Eigen::Matrix3d> InvertInformation(const Eigen::Matrix3d& information) {
  if (!information.allFinite()) return std::nullopt;
  // Closed-form eigenvalues for the condition check and a Cholesky solve for the inverse: this runs
  // for every reconstructed marker of every frame (glint bench reconstruct measures it).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(information, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d values = eigen.eigenvalues();  // ascending
  if (!(values(0) > 0.0) || values(2) / values(0) > 1e12) return std::nullopt;
  const Eigen::LLT<Eigen::Matrix3d> llt(information);
  if (llt.info() != Eigen::Success) return std::nullopt;
  return llt.solve(Eigen::Matrix3d::Identity());
}

std::vector<double> RigCentroidNoise(const Rig& rig, double fallback_px) {
  std::vector<double> noise(rig.cameras.size(), fallback_px);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const auto it = rig.cameras[c].extra.find("wand_rms_px");
    if (it == rig.cameras[c].extra.end()) continue;
    char* end = nullptr;
    const double rms = std::strtod(it->second.c_str(), &end);
    if (end != it->second.c_str() && std::isfinite(rms) && rms > 0.0) noise[c] = rms / std::sqrt(2.0);
  }
  return noise;
}

}  // namespace glint::geometry
