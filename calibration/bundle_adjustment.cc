#include "calibration/bundle_adjustment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>

#include <ceres/ceres.h>

#include "calibration/bundle_problem.h"
#include "core/error.h"
#include "core/options.h"
#include "geometry/so3.h"

namespace glint::calibration {
namespace {

using geometry::LeftJacobianSO3;
using geometry::PoseFromParams;
using geometry::PoseToParams;
using geometry::Skew;

using Eigen::Matrix;
using Eigen::Vector2d;
using Eigen::Vector3d;
using RowMajor2x6 = Matrix<double, 2, 6, Eigen::RowMajor>;
using RowMajor2x3 = Matrix<double, 2, 3, Eigen::RowMajor>;
using RowMajor2x9 = Matrix<double, 2, 9, Eigen::RowMajor>;

Camera CameraFromBlocks(const double* intrinsics9, const double* pose6) {
  Camera cam;
  cam.intrinsics = CameraIntrinsics::FromParams(0, 0, Eigen::Map<const Matrix<double, 9, 1>>(intrinsics9));
  cam.cam_from_world = PoseFromParams(pose6);
  return cam;
}

// Shared tail of both residuals: project X, fill the residual and the camera-side Jacobians, and
// return d(u,v)/dX for the caller's chain rule.
bool ProjectInto(const double* intrinsics9,
                 const double* cam_pose6,
                 const Vector3d& X,
                 const Vector2d& observed,
                 double* residual2,
                 double* J_pose,
                 double* J_intrinsics,
                 Matrix<double, 2, 3>* J_X) {
  const Camera cam = CameraFromBlocks(intrinsics9, cam_pose6);
  Vector2d pixel;
  Matrix<double, 2, 6> J_left;
  Matrix<double, 2, 9> J_in;
  if (!Project(cam, X, &pixel, J_X, J_pose ? &J_left : nullptr, J_intrinsics ? &J_in : nullptr)) return false;
  residual2[0] = pixel.x() - observed.x();
  residual2[1] = pixel.y() - observed.y();
  if (J_pose) {
    RowMajor2x6 J;
    J.leftCols<3>() = J_left.leftCols<3>() * LeftJacobianSO3(Eigen::Map<const Vector3d>(cam_pose6));
    J.rightCols<3>() = J_left.rightCols<3>();
    Eigen::Map<RowMajor2x6>{J_pose} = J;
  }
  if (J_intrinsics) Eigen::Map<RowMajor2x9>{J_intrinsics} = J_in;
  return true;
}

// A free point that lives in a cluster block: the points tied together by distance terms share one
// parameter block (3 values per point) so that the block stays an independent Schur e-block.
class PointCost final : public ceres::CostFunction {
 public:
  PointCost(const Vector2d& observed, int cluster_size, int slot) : observed_(observed), slot_(slot) {
    set_num_residuals(2);
    *mutable_parameter_block_sizes() = {9, 6, 3 * cluster_size};
  }
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    double J_point[6];
    const bool want_point = jacobians && jacobians[2];
    if (!PointResidual(p[0],
                       p[1],
                       p[2] + 3 * slot_,
                       observed_,
                       residuals,
                       jacobians ? jacobians[1] : nullptr,
                       want_point ? J_point : nullptr,
                       jacobians ? jacobians[0] : nullptr))
      return false;
    if (want_point) {
      const int cols = parameter_block_sizes()[2];
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < cols; ++c) {
          const int k = c - 3 * slot_;
          jacobians[2][r * cols + c] = (k >= 0 && k < 3) ? J_point[r * 3 + k] : 0.0;
        }
    }
    return true;
  }

 private:
  Vector2d observed_;
  int slot_;
};

class ObjectPointCost final : public ceres::SizedCostFunction<2, 9, 6, 6> {
 public:
  ObjectPointCost(const Vector3d& local, const Vector2d& observed) : local_(local), observed_(observed) {}
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    return ObjectPointResidual(p[0],
                               p[1],
                               p[2],
                               local_,
                               observed_,
                               residuals,
                               jacobians ? jacobians[1] : nullptr,
                               jacobians ? jacobians[2] : nullptr,
                               jacobians ? jacobians[0] : nullptr);
  }

 private:
  Vector3d local_;
  Vector2d observed_;
};

class DistanceCost final : public ceres::CostFunction {
 public:
  DistanceCost(double metres, double sigma, int cluster_size, int slot_a, int slot_b)
      : metres_(metres), inv_sigma_(1.0 / sigma), a_(slot_a), b_(slot_b) {
    set_num_residuals(1);
    *mutable_parameter_block_sizes() = {3 * cluster_size};
  }
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const Vector3d d = Eigen::Map<const Vector3d>(p[0] + 3 * a_) - Eigen::Map<const Vector3d>(p[0] + 3 * b_);
    const double n = d.norm();
    if (!(n > 1e-12)) return false;
    residuals[0] = (n - metres_) * inv_sigma_;
    if (jacobians && jacobians[0]) {
      const int cols = parameter_block_sizes()[0];
      std::fill(jacobians[0], jacobians[0] + cols, 0.0);
      const Vector3d g = d * (inv_sigma_ / n);
      for (int k = 0; k < 3; ++k) {
        jacobians[0][3 * a_ + k] += g[k];
        jacobians[0][3 * b_ + k] -= g[k];
      }
    }
    return true;
  }

 private:
  double metres_, inv_sigma_;
  int a_, b_;
};

ceres::LossFunction* MakeLoss(const BundleOptions& o) {
  switch (o.loss) {
    case BundleOptions::Loss::kHuber:
      return new ceres::HuberLoss(o.loss_scale_px);
    case BundleOptions::Loss::kCauchy:
      return new ceres::CauchyLoss(o.loss_scale_px);
    case BundleOptions::Loss::kTrivial:
      break;
  }
  return nullptr;
}

double ObservationError(const BundleProblem& problem, const BundleProblem::Observation& o) {
  const Camera& cam = problem.cameras[o.camera];
  const Vector3d X = o.point >= 0 ? problem.points[o.point] : problem.objects[o.object] * o.local;
  Vector2d pixel;
  if (!Project(cam, X, &pixel)) return std::numeric_limits<double>::infinity();
  return (pixel - o.pixel).norm();
}

}  // namespace

bool PointResidual(const double* intrinsics9,
                   const double* cam_pose6,
                   const double* point3,
                   const Vector2d& observed,
                   double* residual2,
                   double* J_pose,
                   double* J_point,
                   double* J_intrinsics) {
  Matrix<double, 2, 3> J_X;
  if (!ProjectInto(intrinsics9,
                   cam_pose6,
                   Eigen::Map<const Vector3d>(point3),
                   observed,
                   residual2,
                   J_pose,
                   J_intrinsics,
                   J_point ? &J_X : nullptr))
    return false;
  if (J_point) Eigen::Map<RowMajor2x3>{J_point} = J_X;
  return true;
}

bool ObjectPointResidual(const double* intrinsics9,
                         const double* cam_pose6,
                         const double* object_pose6,
                         const Vector3d& local,
                         const Vector2d& observed,
                         double* residual2,
                         double* J_pose,
                         double* J_object,
                         double* J_intrinsics) {
  const Pose world_from_object = PoseFromParams(object_pose6);
  const Vector3d rotated = world_from_object.rotation * local;
  const Vector3d X = rotated + world_from_object.translation;
  Matrix<double, 2, 3> J_X;
  if (!ProjectInto(intrinsics9, cam_pose6, X, observed, residual2, J_pose, J_intrinsics, J_object ? &J_X : nullptr))
    return false;
  if (J_object) {
    // X(w + δw) = exp(J_l δw) R p + t  =>  dX/dδw = -[R p]x J_l(w);  dX/dt = I.
    RowMajor2x6 J;
    J.leftCols<3>() = -J_X * Skew(rotated) * LeftJacobianSO3(Eigen::Map<const Vector3d>(object_pose6));
    J.rightCols<3>() = J_X;
    Eigen::Map<RowMajor2x6>{J_object} = J;
  }
  return true;
}

std::string BundleOptions::Check() const {
  if (!(loss_scale_px > 0.0)) return std::string("bundle adjustment: loss_scale_px must be > 0");
  if (!(distance_sigma_m > 0.0)) return std::string("bundle adjustment: distance_sigma_m must be > 0");
  if (max_iterations < 1) return std::string("bundle adjustment: max_iterations must be >= 1");
  if (!(function_tolerance > 0.0)) return std::string("bundle adjustment: function_tolerance must be > 0");
  if (!(initial_trust_region_radius > 0.0))
    return std::string("bundle adjustment: initial_trust_region_radius must be > 0");
  if (num_threads < 1) return std::string("bundle adjustment: num_threads must be >= 1");
  return {};
}

namespace detail {

BundleParameters MakeParameters(const BundleProblem& bp) {
  BundleParameters p;
  const int num_cameras = static_cast<int>(bp.cameras.size());
  p.poses.resize(num_cameras);
  p.intrinsics.resize(num_cameras);
  p.objects.resize(bp.objects.size());
  for (int c = 0; c < num_cameras; ++c) {
    p.poses[c] = PoseToParams(bp.cameras[c].cam_from_world);
    p.intrinsics[c] = bp.cameras[c].intrinsics.Params();
  }
  for (size_t k = 0; k < bp.objects.size(); ++k) p.objects[k] = PoseToParams(bp.objects[k]);
  const int num_points = static_cast<int>(bp.points.size());
  std::vector<int> root(num_points);
  for (int i = 0; i < num_points; ++i) root[i] = i;
  std::function<int(int)> find = [&](int i) { return root[i] == i ? i : root[i] = find(root[i]); };
  for (const auto& d : bp.distances) {
    GLINT_CHECK(d.a >= 0 && d.a < num_points && d.b >= 0 && d.b < num_points && d.a != d.b);
    root[find(d.a)] = find(d.b);
  }
  p.cluster_of.resize(num_points);
  p.slot_of.resize(num_points);
  std::vector<int> cluster_index(num_points, -1);
  for (int i = 0; i < num_points; ++i) {
    const int r = find(i);
    if (cluster_index[r] < 0) {
      cluster_index[r] = static_cast<int>(p.members.size());
      p.members.emplace_back();
    }
    p.cluster_of[i] = cluster_index[r];
    p.slot_of[i] = static_cast<int>(p.members[p.cluster_of[i]].size());
    p.members[p.cluster_of[i]].push_back(i);
  }
  p.clusters.resize(p.members.size());
  for (size_t k = 0; k < p.members.size(); ++k)
    for (int i : p.members[k])
      for (int j = 0; j < 3; ++j) p.clusters[k].push_back(bp.points[i][j]);
  p.camera_used.assign(num_cameras, false);
  p.cluster_used.assign(p.members.size(), false);
  p.object_used.assign(bp.objects.size(), false);
  p.point_used.assign(num_points, false);
  return p;
}

// A residual per inlier observation and per distance between two used points.
void AddResiduals(const BundleOptions& options,
                  const BundleProblem& bp,
                  BundleParameters* p,
                  ceres::Problem* problem,
                  const std::vector<double>* camera_sigma_px) {
  for (const auto& o : bp.observations) {
    if (!o.inlier) continue;
    p->camera_used[o.camera] = true;
    // The solve's robust loss, or (covariance) each camera's residuals in units of its noise.
    ceres::LossFunction* loss =
        camera_sigma_px
            ? new ceres::ScaledLoss(
                  nullptr, 1.0 / ((*camera_sigma_px)[o.camera] * (*camera_sigma_px)[o.camera]), ceres::TAKE_OWNERSHIP)
            : MakeLoss(options);
    if (o.point >= 0) {
      const int k = p->cluster_of[o.point];
      p->cluster_used[k] = true;
      p->point_used[o.point] = true;
      problem->AddResidualBlock(new PointCost(o.pixel, static_cast<int>(p->members[k].size()), p->slot_of[o.point]),
                                loss,
                                p->intrinsics[o.camera].data(),
                                p->poses[o.camera].data(),
                                p->clusters[k].data());
    } else {
      p->object_used[o.object] = true;
      p->any_object = true;
      problem->AddResidualBlock(new ObjectPointCost(o.local, o.pixel),
                                loss,
                                p->intrinsics[o.camera].data(),
                                p->poses[o.camera].data(),
                                p->objects[o.object].data());
    }
  }
  for (const auto& d : bp.distances) {
    if (!p->point_used[d.a] || !p->point_used[d.b]) continue;
    const int k = p->cluster_of[d.a];
    problem->AddResidualBlock(new DistanceCost(d.metres,
                                               options.distance_sigma_m,
                                               static_cast<int>(p->members[k].size()),
                                               p->slot_of[d.a],
                                               p->slot_of[d.b]),
                              nullptr,
                              p->clusters[k].data());
    ++p->num_distances;
  }
}

// The intrinsics not refined, the gauge's poses, and (free scale) one translation component held.
void HoldParameters(const BundleOptions& options, BundleParameters* p, ceres::Problem* problem) {
  std::vector<int> held;
  for (int i = 0; i < 9; ++i) {
    const bool refined = (i < 2 && options.refine_focal) || ((i == 2 || i == 3) && options.refine_principal_point) ||
                         ((i == 4 || i == 5) && options.refine_distortion);
    if (!refined) held.push_back(i);
  }
  for (int c = 0; c < static_cast<int>(p->poses.size()); ++c) {
    if (!p->camera_used[c]) continue;
    if (held.size() == 9) {
      problem->SetParameterBlockConstant(p->intrinsics[c].data());
    } else {
      problem->SetManifold(p->intrinsics[c].data(), new ceres::SubsetManifold(9, held));
    }
    bool fixed = false;
    for (int f : options.fixed_poses) fixed = fixed || f == c;
    if (fixed) {
      problem->SetParameterBlockConstant(p->poses[c].data());
    } else if (c == options.scale_camera && p->num_distances == 0 && !p->any_object) {
      int largest = 3;
      for (int k = 4; k < 6; ++k)
        if (std::abs(p->poses[c][k]) > std::abs(p->poses[c][largest])) largest = k;
      problem->SetManifold(p->poses[c].data(), new ceres::SubsetManifold(6, {largest}));
    }
  }
}

}  // namespace detail

namespace {

using detail::BundleParameters;

// The linear solver and the Schur elimination order: points and objects first, then cameras.
ceres::Solver::Options SolverOptions(const BundleOptions& options, BundleParameters* p) {
  ceres::Solver::Options solver;
  switch (options.solver) {
    case BundleOptions::Solver::kSparseSchur:
      solver.linear_solver_type = ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)
                                      ? ceres::SPARSE_SCHUR
                                      : ceres::DENSE_SCHUR;
      break;
    case BundleOptions::Solver::kDenseSchur:
      solver.linear_solver_type = ceres::DENSE_SCHUR;
      break;
    case BundleOptions::Solver::kIterativeSchur:
      solver.linear_solver_type = ceres::ITERATIVE_SCHUR;
      solver.preconditioner_type = ceres::SCHUR_JACOBI;
      break;
  }
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (size_t k = 0; k < p->clusters.size(); ++k)
    if (p->cluster_used[k]) ordering->AddElementToGroup(p->clusters[k].data(), 0);
  for (size_t k = 0; k < p->objects.size(); ++k)
    if (p->object_used[k]) ordering->AddElementToGroup(p->objects[k].data(), 0);
  for (size_t c = 0; c < p->poses.size(); ++c) {
    if (!p->camera_used[c]) continue;
    ordering->AddElementToGroup(p->poses[c].data(), 1);
    ordering->AddElementToGroup(p->intrinsics[c].data(), 1);
  }
  solver.linear_solver_ordering = ordering;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = options.function_tolerance;
  solver.initial_trust_region_radius = options.initial_trust_region_radius;
  solver.num_threads = options.num_threads;
  solver.logging_type = ceres::SILENT;
  return solver;
}

// The solved values back into the problem.
void WriteBack(const BundleParameters& p, BundleProblem* bp) {
  for (size_t c = 0; c < bp->cameras.size(); ++c) {
    const CameraIntrinsics& old = bp->cameras[c].intrinsics;
    bp->cameras[c].intrinsics = CameraIntrinsics::FromParams(old.width, old.height, p.intrinsics[c]);
    bp->cameras[c].cam_from_world = PoseFromParams(p.poses[c].data());
  }
  for (size_t k = 0; k < bp->objects.size(); ++k) bp->objects[k] = PoseFromParams(p.objects[k].data());
  for (size_t k = 0; k < p.members.size(); ++k)
    for (size_t m = 0; m < p.members[k].size(); ++m)
      bp->points[p.members[k][m]] = Eigen::Map<const Vector3d>(p.clusters[k].data() + 3 * m);
}

}  // namespace

BundleSummary SolveBundle(const BundleOptions& options, BundleProblem* problem) {
  CheckOptions(options);
  GLINT_CHECK(problem != nullptr);
  const auto start = std::chrono::steady_clock::now();
  BundleProblem& bp = *problem;
  const int num_cameras = static_cast<int>(bp.cameras.size());
  for (auto& o : bp.observations) {
    GLINT_CHECK(o.camera >= 0 && o.camera < num_cameras);
    GLINT_CHECK((o.point >= 0) != (o.object >= 0));
    GLINT_CHECK(o.point < static_cast<int>(bp.points.size()) && o.object < static_cast<int>(bp.objects.size()));
    if (o.inlier && !std::isfinite(ObservationError(bp, o))) o.inlier = false;
  }
  BundleParameters params = detail::MakeParameters(bp);
  ceres::Problem ceres_problem;  // owns the cost and loss functions (one loss object per residual)
  detail::AddResiduals(options, bp, &params, &ceres_problem);
  BundleSummary summary;
  if (ceres_problem.NumResidualBlocks() == 0) {
    summary.message = "no observations";
    return summary;
  }
  detail::HoldParameters(options, &params, &ceres_problem);
  const ceres::Solver::Options solver = SolverOptions(options, &params);
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver, &ceres_problem, &ceres_summary);

  summary.usable = ceres_summary.IsSolutionUsable();
  summary.iterations = static_cast<int>(ceres_summary.iterations.size());
  summary.initial_cost = ceres_summary.initial_cost;
  summary.final_cost = ceres_summary.final_cost;
  summary.message = ceres_summary.BriefReport();
  if (summary.usable) WriteBack(params, &bp);
  summary.rms_px = InlierRms(bp);
  for (const auto& o : bp.observations) summary.inliers += o.inlier ? 1 : 0;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

std::vector<double> ReprojectionErrors(const BundleProblem& problem) {
  std::vector<double> errors;
  errors.reserve(problem.observations.size());
  for (const auto& o : problem.observations) errors.push_back(ObservationError(problem, o));
  return errors;
}

int ClassifyObservations(double threshold_px, BundleProblem* problem) {
  int inliers = 0;
  for (auto& o : problem->observations) {
    o.inlier = ObservationError(*problem, o) <= threshold_px;
    inliers += o.inlier ? 1 : 0;
  }
  return inliers;
}

double InlierRms(const BundleProblem& problem) {
  double sum = 0.0;
  int n = 0;
  for (const auto& o : problem.observations) {
    if (!o.inlier) continue;
    const double e = ObservationError(problem, o);
    if (!std::isfinite(e)) continue;
    sum += e * e;
    ++n;
  }
  return n ? std::sqrt(sum / n) : 0.0;
}

}  // namespace glint::calibration
