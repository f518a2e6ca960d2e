#include "calibration/bundle_covariance.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <utility>

#include <ceres/ceres.h>

#include "calibration/bundle_problem.h"
#include "calibration/floor.h"
#include "core/error.h"
#include "core/options.h"
#include "geometry/so3.h"

namespace glint::calibration {
namespace {

using Eigen::Matrix;
using Eigen::MatrixXd;
constexpr int kRowMajor = Eigen::RowMajor;

// Each camera's reprojection sigma per axis from its inlier residuals, corrected for the degrees of
// freedom the fit used (see the header); cameras without inliers get the mean of the others.
std::vector<double> ResidualNoise(const BundleProblem& bp,
                                  int free_parameters,
                                  int distances,
                                  std::vector<int>* residuals_per_camera) {
  const int N = static_cast<int>(bp.cameras.size());
  std::vector<double> sum(N, 0.0);
  std::vector<int> n(N, 0);
  const std::vector<double> errors = ReprojectionErrors(bp);
  int total = 0;
  double total_sum = 0.0;
  for (size_t k = 0; k < errors.size(); ++k) {
    const auto& o = bp.observations[k];
    if (!o.inlier || !std::isfinite(errors[k])) continue;
    sum[o.camera] += errors[k] * errors[k];
    n[o.camera] += 2;
    total += 2;
    total_sum += errors[k] * errors[k];
  }
  *residuals_per_camera = n;
  const double residuals = total;
  const double used = std::max(0, free_parameters - distances);
  const double dof = residuals > used ? residuals / (residuals - used) : 1.0;
  const double fallback = total ? std::sqrt(total_sum / total) : 1.0;
  std::vector<double> sigma(N);
  for (int c = 0; c < N; ++c) {
    const double raw = n[c] ? std::sqrt(sum[c] / n[c]) : fallback;
    sigma[c] = std::max(raw, 1e-6) * std::sqrt(dof);
  }
  return sigma;
}

// Free parameters of the problem (tangent sizes of the blocks not held).
int FreeParameters(const ceres::Problem& problem) {
  std::vector<double*> blocks;
  problem.GetParameterBlocks(&blocks);
  int free = 0;
  for (double* b : blocks)
    if (!problem.IsParameterBlockConstant(b)) free += problem.ParameterBlockTangentSize(b);
  return free;
}

// The refined intrinsics of the options (indices into the 9).
std::vector<int> RefinedIntrinsics(const BundleOptions& options) {
  std::vector<int> out;
  for (int i = 0; i < 9; ++i) {
    const bool refined = (i < 2 && options.refine_focal) || ((i == 2 || i == 3) && options.refine_principal_point) ||
                         ((i == 4 || i == 5) && options.refine_distortion);
    if (refined) out.push_back(i);
  }
  return out;
}

// The 15 x 15 ambient block of (w, t, intrinsics9) of cameras a and b from Ceres.
bool AmbientBlock(
    const ceres::Covariance& covariance, const detail::BundleParameters& p, int a, int b, Matrix<double, 15, 15>* out) {
  const double* blocks_a[2] = {p.poses[a].data(), p.intrinsics[a].data()};
  const double* blocks_b[2] = {p.poses[b].data(), p.intrinsics[b].data()};
  const int size[2] = {6, 9}, offset[2] = {0, 6};
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      MatrixXd block(size[i], size[j]);
      Matrix<double, Eigen::Dynamic, Eigen::Dynamic, kRowMajor> row_major(size[i], size[j]);
      if (!covariance.GetCovarianceBlock(blocks_a[i], blocks_b[j], row_major.data())) return false;
      out->block(offset[i], offset[j], size[i], size[j]) = row_major;
    }
  return out->allFinite();
}

}  // namespace

BundleCovariance ComputeBundleCovariance(const BundleOptions& options, const BundleProblem& bp) {
  CheckOptions(options);
  const auto start = std::chrono::steady_clock::now();
  BundleCovariance out;
  const int N = static_cast<int>(bp.cameras.size());
  // The problem as solved, first with the solve's weights to count its free parameters.
  detail::BundleParameters p = detail::MakeParameters(bp);
  int free_parameters = 0, distances = 0;
  {
    ceres::Problem count;
    detail::BundleParameters q = detail::MakeParameters(bp);
    detail::AddResiduals(options, bp, &q, &count);
    if (count.NumResidualBlocks() == 0) {
      out.message = "no observations";
      return out;
    }
    detail::HoldParameters(options, &q, &count);
    free_parameters = FreeParameters(count);
    distances = q.num_distances;
  }
  out.noise_px = ResidualNoise(bp, free_parameters, distances, &out.noise_residuals);
  ceres::Problem problem;
  detail::AddResiduals(options, bp, &p, &problem, &out.noise_px);
  detail::HoldParameters(options, &p, &problem);

  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;
  co.sparse_linear_algebra_library_type =
      ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ? ceres::SUITE_SPARSE : ceres::EIGEN_SPARSE;
  co.num_threads = options.num_threads;
  co.apply_loss_function = true;  // the 1 / sigma² weights
  ceres::Covariance covariance(co);
  std::vector<int> used;
  for (int c = 0; c < N; ++c)
    if (p.camera_used[c]) used.push_back(c);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (size_t i = 0; i < used.size(); ++i)
    for (size_t j = i; j < used.size(); ++j)
      for (const double* x : {p.poses[used[i]].data(), p.intrinsics[used[i]].data()})
        for (const double* y : {p.poses[used[j]].data(), p.intrinsics[used[j]].data()})
          if (i != j || x <= y) blocks.emplace_back(x, y);
  if (!covariance.Compute(blocks, &problem)) {
    out.message = "the Jacobian is rank-deficient (a gauge freedom is not held, or a camera is undetermined)";
    return out;
  }
  // Ambient (w, t, intrinsics) to core's left perturbation, reduced to the pose and refined intrinsics.
  out.intrinsics = RefinedIntrinsics(options);
  const int n = 6 + static_cast<int>(out.intrinsics.size());
  std::vector<int> rows = {0, 1, 2, 3, 4, 5};
  for (int i : out.intrinsics) rows.push_back(6 + i);
  out.offset.assign(N, -1);
  for (size_t i = 0; i < used.size(); ++i) out.offset[used[i]] = static_cast<int>(i) * n;
  out.joint = MatrixXd::Zero(n * static_cast<int>(used.size()), n * static_cast<int>(used.size()));
  for (size_t i = 0; i < used.size(); ++i)
    for (size_t j = i; j < used.size(); ++j) {
      Matrix<double, 15, 15> ambient;
      if (!AmbientBlock(covariance, p, used[i], used[j], &ambient)) {
        out.message = "Ceres gave no finite covariance for camera " + std::to_string(used[i]);
        return out;
      }
      Matrix<double, 15, 15> Ai = Matrix<double, 15, 15>::Identity(), Aj = Ai;
      Ai.topLeftCorner<3, 3>() = geometry::LeftJacobianSO3(p.poses[used[i]].head<3>());
      Aj.topLeftCorner<3, 3>() = geometry::LeftJacobianSO3(p.poses[used[j]].head<3>());
      const Matrix<double, 15, 15> tangent = Ai * ambient * Aj.transpose();
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c) {
          out.joint(i * n + r, j * n + c) = tangent(rows[r], rows[c]);
          out.joint(j * n + c, i * n + r) = tangent(rows[r], rows[c]);
        }
    }
  out.joint = 0.5 * (out.joint + out.joint.transpose()).eval();
  out.usable = true;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::optional<CalibrationCovariance> BundleCovariance::CameraCovariance(int c,
                                                                        const std::vector<std::string>& names) const {
  if (!usable || c < 0 || c >= static_cast<int>(offset.size()) || offset[c] < 0) return std::nullopt;
  const int n = 6 + static_cast<int>(intrinsics.size());
  CalibrationCovariance out;
  out.intrinsics = intrinsics;
  out.matrix = joint.block(offset[c], offset[c], n, n);
  for (int d = c + 1; d < static_cast<int>(offset.size()); ++d)
    if (offset[d] >= 0 && d < static_cast<int>(names.size()))
      out.cross[names[d]] = joint.block(offset[c], offset[d], n, n);
  return out;
}

std::optional<double> BundleCovariance::IntrinsicSigma(int c, int intrinsic) const {
  if (!usable || c < 0 || c >= static_cast<int>(offset.size()) || offset[c] < 0) return std::nullopt;
  for (size_t k = 0; k < intrinsics.size(); ++k)
    if (intrinsics[k] == intrinsic) {
      const int row = offset[c] + 6 + static_cast<int>(k);
      return std::sqrt(std::max(joint(row, row), 0.0));
    }
  return std::nullopt;
}

void AttachCalibrationCovariance(const BundleCovariance& covariance, Rig* rig) {
  GLINT_CHECK(rig != nullptr);
  if (!covariance.usable) return;
  std::vector<std::string> names;
  for (const auto& cam : rig->cameras) names.push_back(cam.name);
  for (int c = 0; c < rig->NumCameras(); ++c)
    if (const auto cov = covariance.CameraCovariance(c, names)) SetCalibrationCovariance(*cov, &rig->cameras[c]);
}

void AttachWandNoise(const BundleCovariance& covariance, Rig* rig) {
  GLINT_CHECK(rig != nullptr);
  for (int c = 0; c < rig->NumCameras() && c < static_cast<int>(covariance.noise_px.size()); ++c) {
    const double sigma = covariance.noise_px[c];
    const bool measured = c < static_cast<int>(covariance.noise_residuals.size()) && covariance.noise_residuals[c] > 0;
    if (!measured || !(std::isfinite(sigma) && sigma > 0.0)) continue;  // not the others' mean as its own
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6f", sigma);
    rig->cameras[c].extra[kWandNoiseKey] = buf;
  }
}

void MoveCalibrationCovariances(const Eigen::Vector3d& new_from_old_t, double scale, Rig* rig) {
  GLINT_CHECK(rig != nullptr);
  const int N = rig->NumCameras();
  std::vector<std::optional<CalibrationCovariance>> cov(N);
  std::vector<MatrixXd> T(N);
  for (int c = 0; c < N; ++c) {
    cov[c] = GetCalibrationCovariance(rig->cameras[c]);
    if (!cov[c]) continue;
    T[c] = MatrixXd::Identity(cov[c]->Size(), cov[c]->Size());
    T[c].block<3, 3>(3, 0) = geometry::Skew(rig->cameras[c].cam_from_world.RotationMatrix() * new_from_old_t);
    T[c].block<3, 3>(3, 3) *= scale;
  }
  for (int c = 0; c < N; ++c) {
    if (!cov[c]) continue;
    cov[c]->matrix = T[c] * cov[c]->matrix * T[c].transpose();
    for (auto& [name, block] : cov[c]->cross) {
      const int d = rig->FindCamera(name);
      if (d >= 0 && cov[d] && T[d].rows() == block.cols()) block = T[c] * block * T[d].transpose();
    }
    SetCalibrationCovariance(*cov[c], &rig->cameras[c]);
  }
}

Rig InGaugeOf(const Rig& rig, const Rig& reference, int camera) {
  GLINT_CHECK(camera >= 0 && camera < rig.NumCameras() && camera < reference.NumCameras());
  // new_from_old = reference_cam⁻¹ ∘ rig_cam: x_new = R_refᵀ (R_rig x_old + t_rig - t_ref).
  const Pose& a = rig.cameras[camera].cam_from_world;
  const Pose& b = reference.cameras[camera].cam_from_world;
  geometry::Similarity3 new_from_old;
  new_from_old.R = b.RotationMatrix().transpose() * a.RotationMatrix();
  new_from_old.t = b.RotationMatrix().transpose() * (a.translation - b.translation);
  return TransformRig(rig, new_from_old);
}

}  // namespace glint::calibration
