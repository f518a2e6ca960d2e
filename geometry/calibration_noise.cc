#include "geometry/calibration_noise.h"

#include "core/error.h"
#include "geometry/so3.h"

namespace glint::geometry {

CalibrationNoise::CalibrationNoise(const Rig& rig) {
  const int N = rig.NumCameras();
  offset_.assign(N, 0);
  size_.assign(N, 0);
  intrinsics_.resize(N);
  std::vector<std::optional<CalibrationCovariance>> cov(N);
  int total = 0;
  for (int c = 0; c < N; ++c) {
    cov[c] = GetCalibrationCovariance(rig.cameras[c]);
    if (!cov[c]) continue;
    offset_[c] = total;
    size_[c] = cov[c]->Size();
    intrinsics_[c] = cov[c]->intrinsics;
    total += size_[c];
  }
  if (total == 0) return;
  joint_ = Eigen::MatrixXd::Zero(total, total);
  for (int c = 0; c < N; ++c) {
    if (!cov[c]) continue;
    joint_.block(offset_[c], offset_[c], size_[c], size_[c]) = cov[c]->matrix;
    for (const auto& [name, block] : cov[c]->cross) {
      const int d = rig.FindCamera(name);
      if (d < 0 || !cov[d] || block.rows() != size_[c] || block.cols() != size_[d]) continue;
      joint_.block(offset_[c], offset_[d], size_[c], size_[d]) = block;
      joint_.block(offset_[d], offset_[c], size_[d], size_[c]) = block.transpose();
    }
  }
  blocks_.resize(N * N);
  for (int c = 0; c < N; ++c)
    for (int d = 0; d < N; ++d)
      if (size_[c] > 0 && size_[d] > 0) blocks_[c * N + d] = joint_.block(offset_[c], offset_[d], size_[c], size_[d]);
  v_cameras_.reserve(N);
  g_.reserve(N);
  k_.reserve(N);
  c_.reserve(static_cast<size_t>(N) * N);
  bool all10 = true;
  for (int c = 0; c < N; ++c) all10 = all10 && (size_[c] == 0 || size_[c] == 10);
  if (!all10) return;
  blocks10_.assign(N * N, Eigen::Matrix<double, 10, 10>::Zero());
  for (int k = 0; k < N * N; ++k)
    if (blocks_[k].size() == 100) blocks10_[k] = blocks_[k];
}

CalibrationNoise::Jacobian CalibrationNoise::ViewJacobian(int c, const Camera& camera, const Eigen::Vector3d& p) const {
  Jacobian K = Jacobian::Zero(2, size_[c]);
  if (!(p.z() > 1e-9)) return K;
  const double inv_z = 1.0 / p.z();
  const Eigen::Vector2d xy(p.x() * inv_z, p.y() * inv_z);
  Eigen::Matrix2d J_xy;
  Eigen::Matrix<double, 2, 9> J_in;
  DistortNormalized(camera.intrinsics, xy, &J_xy, intrinsics_[c].empty() ? nullptr : &J_in);
  Eigen::Matrix<double, 2, 3> J_xy_cam;
  J_xy_cam << inv_z, 0.0, -p.x() * inv_z * inv_z, 0.0, inv_z, -p.y() * inv_z * inv_z;
  const Eigen::Matrix<double, 2, 3> J_cam = J_xy * J_xy_cam;               // d(u,v)/d(x_cam)
  K.leftCols<3>() = -J_cam * Skew(p - camera.cam_from_world.translation);  // x_cam - t = R X
  K.middleCols<3>(3) = J_cam;
  for (size_t k = 0; k < intrinsics_[c].size(); ++k) K.col(6 + k) = J_in.col(intrinsics_[c][k]);
  return K;
}

Eigen::Matrix3d CalibrationNoise::PointCovariance(const Rig& rig,
                                                  const std::vector<int>& cameras,
                                                  const std::vector<Eigen::Matrix<double, 2, 3>>& J,
                                                  const std::vector<double>& sigma_px,
                                                  const Eigen::Matrix3d& covariance,
                                                  const Eigen::Vector3d& point) const {
  GLINT_CHECK(cameras.size() == J.size() && cameras.size() == sigma_px.size());
  v_cameras_.clear();
  g_.clear();
  k_.clear();
  for (size_t v = 0; v < cameras.size(); ++v) {
    const int c = cameras[v];
    if (!Has(c)) continue;
    const Camera& camera = rig.cameras[c];
    g_.emplace_back(covariance * J[v].transpose() / (sigma_px[v] * sigma_px[v]));
    k_.push_back(ViewJacobian(c, camera, camera.cam_from_world * point));
    v_cameras_.push_back(c);
  }
  const int V = static_cast<int>(v_cameras_.size());
  const int N = static_cast<int>(size_.size());
  c_.resize(static_cast<size_t>(V) * V);
  if (!blocks10_.empty()) {  // every camera with pose + 4 intrinsics (the wand's): fixed-size products
    for (int i = 0; i < V; ++i) {
      const Eigen::Matrix<double, 2, 10> ki = k_[i];
      for (int j = i; j < V; ++j) {
        const Eigen::Matrix<double, 2, 10> kj = k_[j];
        const Eigen::Matrix<double, 2, 10> y = ki.lazyProduct(blocks10_[v_cameras_[i] * N + v_cameras_[j]]);
        c_[i * V + j] = y.lazyProduct(kj.transpose());
      }
    }
  } else {
    Jacobian y;
    for (int i = 0; i < V; ++i) {
      for (int j = i; j < V; ++j) {
        y.noalias() = k_[i].lazyProduct(Between(v_cameras_[i], v_cameras_[j]));
        c_[i * V + j].noalias() = y.lazyProduct(k_[j].transpose());
      }
    }
  }
  return SumPixelTerms();
}

Eigen::Matrix3d CalibrationNoise::SumPixelTerms() const {
  const int V = static_cast<int>(g_.size());
  Eigen::Matrix3d out = Eigen::Matrix3d::Zero();
  for (int i = 0; i < V; ++i) {
    Eigen::Matrix<double, 2, 3> d = Eigen::Matrix<double, 2, 3>::Zero();  // Σ_j C_ij G_jᵀ
    for (int j = 0; j < i; ++j) d.noalias() += c_[j * V + i].transpose() * g_[j].transpose();
    for (int j = i; j < V; ++j) d.noalias() += c_[i * V + j] * g_[j].transpose();
    out.noalias() += g_[i] * d;
  }
  return 0.5 * (out + out.transpose());
}

}  // namespace glint::geometry
