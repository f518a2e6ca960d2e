#include "geometry/calibration_noise.h"

#include <Eigen/Dense>
#include <random>

#include <gtest/gtest.h>

#include "capture/synthetic/rig_layouts.h"
#include "core/camera.h"
#include "core/rig_covariance.h"

namespace glint::geometry {
namespace {

// A dense joint covariance over the parameters of the cameras that have one (sizes per camera, 0:
// none), split into each camera's block and its cross blocks with later cameras; returns the joint.
Eigen::MatrixXd SetRandomCovariances(const std::vector<std::vector<int>>& intrinsics,
                                     const std::vector<bool>& has,
                                     std::mt19937* rng,
                                     Rig* rig) {
  std::vector<int> offset, size;
  int total = 0;
  for (size_t c = 0; c < has.size(); ++c) {
    offset.push_back(total);
    size.push_back(has[c] ? 6 + static_cast<int>(intrinsics[c].size()) : 0);
    total += size.back();
  }
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd B(total, total);
  for (int r = 0; r < total; ++r)
    for (int k = 0; k < total; ++k) B(r, k) = normal(*rng);
  Eigen::VectorXd scale(total);
  for (size_t c = 0; c < has.size(); ++c)
    for (int k = 0; k < size[c]; ++k) scale(offset[c] + k) = k < 6 ? 1e-4 : (intrinsics[c][k - 6] < 4 ? 0.1 : 1e-3);
  const Eigen::MatrixXd joint = scale.asDiagonal() * (B * B.transpose() / total) * scale.asDiagonal();
  for (size_t c = 0; c < has.size(); ++c) {
    if (!has[c]) continue;
    CalibrationCovariance cov;
    cov.intrinsics = intrinsics[c];
    cov.matrix = joint.block(offset[c], offset[c], size[c], size[c]);
    for (size_t d = c + 1; d < has.size(); ++d)
      if (has[d]) cov.cross[rig->cameras[d].name] = joint.block(offset[c], offset[d], size[c], size[d]);
    SetCalibrationCovariance(cov, &rig->cameras[c]);
  }
  return joint;
}

// Σ_cal = Σ_i Σ_j A_i Σ_ij A_jᵀ, A_i = H⁻¹ J_iᵀ K_i / σ_i², written out from core's Project (its pose
// and intrinsics Jacobians) and the joint matrix: the definition, not the implementation's regrouping.
Eigen::Matrix3d Reference(const Rig& rig,
                          const Eigen::MatrixXd& joint,
                          const std::vector<std::vector<int>>& intrinsics,
                          const std::vector<bool>& has,
                          const std::vector<int>& views,
                          const std::vector<double>& sigma,
                          const Eigen::Vector3d& X,
                          Eigen::Matrix3d* centroid,
                          std::vector<Eigen::Matrix<double, 2, 3>>* J) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  J->clear();
  for (size_t v = 0; v < views.size(); ++v) {
    Eigen::Vector2d px;
    Eigen::Matrix<double, 2, 3> Jv;
    EXPECT_TRUE(Project(rig.cameras[views[v]], X, &px, &Jv));
    J->push_back(Jv);
    H += Jv.transpose() * Jv / (sigma[v] * sigma[v]);
  }
  *centroid = H.inverse();
  std::vector<int> offset;
  int total = 0;
  for (size_t c = 0; c < has.size(); ++c) {
    offset.push_back(total);
    total += has[c] ? 6 + static_cast<int>(intrinsics[c].size()) : 0;
  }
  std::vector<Eigen::MatrixXd> A(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    const int c = views[v];
    if (!has[c]) continue;
    Eigen::Vector2d px;
    Eigen::Matrix<double, 2, 6> J_pose;
    Eigen::Matrix<double, 2, 9> J_intr;
    Project(rig.cameras[c], X, &px, nullptr, &J_pose, &J_intr);
    Eigen::MatrixXd K(2, 6 + intrinsics[c].size());
    K.leftCols(6) = J_pose;
    for (size_t k = 0; k < intrinsics[c].size(); ++k) K.col(6 + k) = J_intr.col(intrinsics[c][k]);
    A[v] = *centroid * (*J)[v].transpose() * K / (sigma[v] * sigma[v]);
  }
  Eigen::Matrix3d out = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < views.size(); ++i)
    for (size_t j = 0; j < views.size(); ++j) {
      if (A[i].size() == 0 || A[j].size() == 0) continue;
      out += A[i] * joint.block(offset[views[i]], offset[views[j]], A[i].cols(), A[j].cols()) * A[j].transpose();
    }
  return out;
}

void ExpectMatchesDefinition(const std::vector<std::vector<int>>& intrinsics, const std::vector<bool>& has) {
  synthetic::RingLayoutOptions ring;
  ring.num_cameras = static_cast<int>(has.size());
  ring.k1 = -0.08;
  Rig rig = synthetic::MakeRingRig(ring);
  std::mt19937 rng(7);
  const Eigen::MatrixXd joint = SetRandomCovariances(intrinsics, has, &rng, &rig);
  const CalibrationNoise noise(rig);
  ASSERT_FALSE(noise.empty());
  std::uniform_real_distribution<double> coord(-1.0, 1.0), sigma_px(0.05, 0.3);
  int compared = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Eigen::Vector3d X(coord(rng), coord(rng), 1.0 + 0.8 * coord(rng));
    // Every camera, or every other one, with one σ per view.
    std::vector<int> views;
    for (int c = trial % 2; c < rig.NumCameras(); c += 1 + trial % 2) views.push_back(c);
    std::vector<double> sigma;
    for (size_t v = 0; v < views.size(); ++v) sigma.push_back(sigma_px(rng));
    Eigen::Matrix3d centroid;
    std::vector<Eigen::Matrix<double, 2, 3>> J;
    const Eigen::Matrix3d expected = Reference(rig, joint, intrinsics, has, views, sigma, X, &centroid, &J);
    const Eigen::Matrix3d got = noise.PointCovariance(rig, views, J, sigma, centroid, X);
    ASSERT_GT(expected.norm(), 0.0);
    EXPECT_LT((got - expected).norm(), 1e-12 * expected.norm()) << "trial " << trial;
    EXPECT_LT((got - got.transpose()).norm(), 1e-15 * expected.norm());
    ++compared;
  }
  EXPECT_EQ(compared, 40);
}

TEST(CalibrationNoise, PointCovarianceIsTheDefinitionsSumWithTenParametersPerCamera) {
  // Pose, fx, fy, k1, k2 on every camera (the wand's): the fixed-size path.
  ExpectMatchesDefinition(std::vector<std::vector<int>>(6, {0, 1, 4, 5}), std::vector<bool>(6, true));
}

TEST(CalibrationNoise, PointCovarianceIsTheDefinitionsSumWithMixedCameras) {
  // A camera without a covariance, one with the principal point too, one with the pose only.
  ExpectMatchesDefinition({{0, 1, 4, 5}, {}, {0, 1, 2, 3, 4}, {}, {0, 1, 4, 5}}, {true, false, true, true, true});
}

}  // namespace
}  // namespace glint::geometry
