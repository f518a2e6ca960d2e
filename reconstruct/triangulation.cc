#include "reconstruct/triangulation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "core/camera.h"
#include "core/error.h"
#include "reconstruct/ldlt3.h"

namespace glint::reconstruct {

ProjectionCamera::ProjectionCamera(const Camera& camera)
    : rotation(camera.cam_from_world.RotationMatrix()),
      translation(camera.cam_from_world.translation),
      intrinsics(camera.intrinsics),
      distorted(camera.intrinsics.HasDistortion()) {}

bool ProjectionCamera::ProjectCamera(const Eigen::Vector3d& p,
                                     Eigen::Vector2d* pixel,
                                     Eigen::Matrix<double, 2, 3>* J_point) const {
  if (!(p.z() > 1e-9)) return false;
  const double inv_z = 1.0 / p.z();
  const Eigen::Vector2d xy(p.x() * inv_z, p.y() * inv_z);
  const auto pinhole = [&] {
    return Eigen::Vector2d(intrinsics.fx * xy.x() + intrinsics.cx, intrinsics.fy * xy.y() + intrinsics.cy);
  };
  if (!J_point) {
    *pixel = distorted ? DistortNormalized(intrinsics, xy) : pinhole();
    return true;
  }
  Eigen::Matrix2d J_xy;
  if (distorted) {
    *pixel = DistortNormalized(intrinsics, xy, &J_xy);
  } else {
    *pixel = pinhole();
    J_xy << intrinsics.fx, 0.0, 0.0, intrinsics.fy;
  }
  Eigen::Matrix<double, 2, 3> J_xy_cam;
  J_xy_cam << inv_z, 0.0, -p.x() * inv_z * inv_z, 0.0, inv_z, -p.y() * inv_z * inv_z;
  const Eigen::Matrix<double, 2, 3> J_cam = J_xy * J_xy_cam;  // d(u,v)/d(x_cam)
  J_point->noalias() = J_cam * rotation;
  return true;
}

std::vector<ProjectionCamera> ProjectionCameras(const Rig& rig) {
  std::vector<ProjectionCamera> out;
  out.reserve(rig.cameras.size());
  for (const Camera& camera : rig.cameras) out.emplace_back(camera);
  return out;
}

std::optional<Ray> ObservationRay(const Rig& rig, const Observation& observation) {
  GLINT_CHECK(observation.camera >= 0 && observation.camera < rig.NumCameras());
  const Camera& camera = rig.cameras[observation.camera];
  const auto direction = UnprojectToWorldRay(camera, observation.pixel);
  if (!direction) return std::nullopt;
  Ray ray;
  ray.origin = camera.CentreInWorld();
  ray.direction = *direction;
  return ray;
}

namespace {

// The midpoint from the normal equations A x = b, A = Σ (I - d dᵀ), b = Σ (I - d dᵀ) o, of n rays.
std::optional<Eigen::Vector3d> SolveMidpoint(const Eigen::Matrix3d& A, const Eigen::Vector3d& b, int n) {
  // A is symmetric positive semi-definite; its smallest eigenvalue is ~ n sin²(angle between rays).
  // That eigenvalue is at least t exactly when A - t I is positive semi-definite, i.e. when every
  // pivot of its LDLᵀ is >= 0 (Sylvester's criterion): no eigen-decomposition needed.
  const double t = 1e-10 * static_cast<double>(n);
  if (!(Ldlt3(A - t * Eigen::Matrix3d::Identity()).MinPivot() >= 0.0)) return std::nullopt;
  const Eigen::Vector3d x = Ldlt3(A).Solve(b);
  if (!x.allFinite()) return std::nullopt;
  return x;
}

// P = I - d dᵀ added to A and P o = o - d (d·o) to b, entry by entry (P is symmetric).
void AddRay(const Ray& ray, Eigen::Matrix3d* A, Eigen::Vector3d* b) {
  const Eigen::Vector3d& d = ray.direction;
  for (int i = 0; i < 3; ++i) {
    (*A)(i, i) += 1.0 - d(i) * d(i);
    for (int j = i + 1; j < 3; ++j) {
      const double p = -d(i) * d(j);
      (*A)(i, j) += p;
      (*A)(j, i) += p;
    }
  }
  *b += ray.origin - d * d.dot(ray.origin);
}

}  // namespace

std::optional<Eigen::Vector3d> TriangulateMidpoint(const std::vector<Ray>& rays) {
  if (rays.size() < 2) return std::nullopt;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Ray& ray : rays) AddRay(ray, &A, &b);
  return SolveMidpoint(A, b, static_cast<int>(rays.size()));
}

std::optional<Eigen::Vector3d> TriangulateMidpoint(const Ray& ray_a, const Ray& ray_b) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  AddRay(ray_a, &A, &b);
  AddRay(ray_b, &A, &b);
  return SolveMidpoint(A, b, 2);
}

namespace {

// Distance (metres) from a point to a ray (to the ray's origin if the point is behind it).
double PointRayDistance(const Ray& ray, const Eigen::Vector3d& point) {
  const Eigen::Vector3d d = point - ray.origin;
  const double along = d.dot(ray.direction);
  if (along <= 0.0) return d.norm();
  return (d - along * ray.direction).norm();
}

}  // namespace

std::string RefineOptions::Check() const {
  std::ostringstream os;
  if (max_iterations < 0) os << "max_iterations must be >= 0 (got " << max_iterations << "); ";
  if (!(step_tolerance > 0.0)) os << "step_tolerance must be > 0 m (got " << step_tolerance << "); ";
  if (!(pixel_sigma > 0.0)) os << "pixel_sigma must be > 0 px (got " << pixel_sigma << "); ";
  return os.str();
}

namespace {

// The linearisation of the reprojection error at one point.
struct Linearisation {
  Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
  double sum_sq = 0.0;  // px²
};

// Residuals, normal matrix and gradient at `point`; errors (px per observation) are written when
// given. False if the point is behind a camera.
bool Linearise(const std::vector<ProjectionCamera>& cameras,
               const std::vector<Observation>& observations,
               const Eigen::Vector3d& point,
               Linearisation* lin,
               std::vector<double>* errors) {
  lin->JtJ.setZero();
  lin->Jtr.setZero();
  lin->sum_sq = 0.0;
  if (errors) errors->resize(observations.size());
  for (size_t i = 0; i < observations.size(); ++i) {
    const Observation& o = observations[i];
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> J;
    const ProjectionCamera& camera = cameras[o.camera];
    if (!camera.ProjectCamera(camera.ToCamera(point), &uv, &J)) return false;
    const Eigen::Vector2d r = uv - o.pixel;
    // JᵀJ is symmetric: its upper triangle here, the lower one mirrored once all views are in.
    for (int a = 0; a < 3; ++a) {
      for (int b = a; b < 3; ++b) lin->JtJ(a, b) += J(0, a) * J(0, b) + J(1, a) * J(1, b);
      lin->Jtr(a) += J(0, a) * r(0) + J(1, a) * r(1);
    }
    const double r2 = r.squaredNorm();
    if (errors) (*errors)[i] = std::sqrt(r2);
    lin->sum_sq += r2;
  }
  lin->JtJ(1, 0) = lin->JtJ(0, 1);
  lin->JtJ(2, 0) = lin->JtJ(0, 2);
  lin->JtJ(2, 1) = lin->JtJ(1, 2);
  return true;
}

// The quality figures of `point`, whose linearisation `lin` and per-view errors are already known.
std::optional<RefinedPoint> Finish(const RefineOptions& options,
                                   const std::vector<Observation>& observations,
                                   const Eigen::Vector3d& point,
                                   const std::vector<Ray>& rays,
                                   int iterations,
                                   const Linearisation& lin,
                                   std::vector<double>&& errors) {
  const Ldlt3 ldlt(lin.JtJ);
  if (!ldlt.ok() || !(ldlt.MinPivot() > 1e-12 * std::max(1.0, lin.JtJ.trace()))) return std::nullopt;
  RefinedPoint out;
  out.position = point;
  out.iterations = iterations;
  const double n = static_cast<double>(observations.size());
  out.residual_px = std::sqrt(lin.sum_sq / n);
  for (double e : errors) out.max_error_px = std::max(out.max_error_px, e);
  out.errors_px = std::move(errors);
  out.covariance = options.pixel_sigma * options.pixel_sigma * ldlt.Inverse();
  double ray_sq = 0.0;
  for (const Ray& ray : rays) {
    const double d = PointRayDistance(ray, point);
    ray_sq += d * d;
  }
  out.residual_m = std::sqrt(ray_sq / n);
  if (!out.position.allFinite() || !out.covariance.allFinite() || !std::isfinite(out.residual_px)) return std::nullopt;
  return out;
}

}  // namespace

std::optional<RefinedPoint> RefinePoint(const RefineOptions& options,
                                        const Rig& rig,
                                        const std::vector<Observation>& observations,
                                        const Eigen::Vector3d& initial,
                                        const std::vector<Ray>* rays) {
  if (observations.size() < 2 || !initial.allFinite()) return std::nullopt;
  GLINT_CHECK(!rays || rays->size() == observations.size());
  for (const Observation& o : observations) GLINT_CHECK(o.camera >= 0 && o.camera < rig.NumCameras());
  if (rays) return RefinePoint(options, ProjectionCameras(rig), observations, initial, rays);
  std::vector<Ray> own;
  for (const Observation& o : observations) {
    const auto ray = ObservationRay(rig, o);
    if (!ray) return std::nullopt;
    own.push_back(*ray);
  }
  return RefinePoint(options, ProjectionCameras(rig), observations, initial, &own);
}

std::optional<RefinedPoint> RefinePoint(const RefineOptions& options,
                                        const std::vector<ProjectionCamera>& cameras,
                                        const std::vector<Observation>& observations,
                                        const Eigen::Vector3d& initial,
                                        const std::vector<Ray>* rays) {
  if (observations.size() < 2 || !initial.allFinite()) return std::nullopt;
  GLINT_CHECK_MSG(rays && rays->size() == observations.size(), "RefinePoint over prepared cameras needs every ray");
  Eigen::Vector3d x = initial;
  Linearisation lin, lin_c;
  std::vector<double> errors, errors_c;
  if (!Linearise(cameras, observations, x, &lin, &errors)) return std::nullopt;
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    const Ldlt3 ldlt(lin.JtJ);
    if (!ldlt.ok()) return std::nullopt;
    const Eigen::Vector3d step = -ldlt.Solve(lin.Jtr);
    if (!step.allFinite()) return std::nullopt;
    // Converged: a step this short would not move the point measurably (and costs a linearisation).
    if (step.norm() < options.step_tolerance) break;
    // Gauss–Newton with step halving: the reprojection error is not quadratic far from the optimum.
    double scale = 1.0;
    bool improved = false;
    Eigen::Vector3d candidate;
    for (int halving = 0; halving < 6; ++halving, scale *= 0.5) {
      candidate = x + scale * step;
      if (Linearise(cameras, observations, candidate, &lin_c, &errors_c) && lin_c.sum_sq <= lin.sum_sq) {
        improved = true;
        break;
      }
    }
    if (!improved) break;
    x = candidate;
    lin = lin_c;
    std::swap(errors, errors_c);
    if ((scale * step).norm() < options.step_tolerance) {
      ++it;
      break;
    }
  }
  // The linearisation at x is the last accepted one: Finish does not need to repeat it.
  return Finish(options, observations, x, *rays, it, lin, std::move(errors));
}

}  // namespace glint::reconstruct
