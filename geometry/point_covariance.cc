#include "geometry/point_covariance.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdlib>

#include "core/rig_covariance.h"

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
  // A positive number in the camera's rig field `key`, else 0.
  const auto field = [&rig](size_t c, const char* key) {
    const auto it = rig.cameras[c].extra.find(key);
    if (it == rig.cameras[c].extra.end()) return 0.0;
    char* end = nullptr;
    const double value = std::strtod(it->second.c_str(), &end);
    return end != it->second.c_str() && std::isfinite(value) && value > 0.0 ? value : 0.0;
  };
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    if (const double corrected = field(c, kWandNoiseKey); corrected > 0.0)
      noise[c] = corrected;  // per axis, corrected for the fit's degrees of freedom
    else if (const double rms = field(c, "wand_rms_px"); rms > 0.0)
      noise[c] = rms / std::sqrt(2.0);  // older rigs: the raw 2D RMS
  }
  return noise;
}

}  // namespace glint::geometry
