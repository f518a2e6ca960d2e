#include "calibration/bundle_adjustment.h"

#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "geometry/so3.h"

namespace glint::calibration {
namespace {

using Eigen::Matrix;
using Eigen::Vector2d;
using Eigen::Vector3d;
using geometry::PoseFromParams;

struct Blocks {
  Matrix<double, 9, 1> intrinsics;
  Matrix<double, 6, 1> pose, object;
  Vector3d point;
};

Blocks RandomBlocks(std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Blocks b;
  b.intrinsics << 1000 + 50 * u(*rng), 990 + 50 * u(*rng), 640 + 10 * u(*rng), 512 + 10 * u(*rng),
      -0.1 + 0.05 * u(*rng), 0.02 * u(*rng), 0.001 * u(*rng), 0.001 * u(*rng), 0.01 * u(*rng);
  b.pose << 1.5 * u(*rng), 1.5 * u(*rng), 1.5 * u(*rng), 0.3 * u(*rng), 0.3 * u(*rng), 3.0;
  b.object << 2.0 * u(*rng), 2.0 * u(*rng), 2.0 * u(*rng), 0.1 * u(*rng), 0.1 * u(*rng), 0.1 * u(*rng);
  // A point in front of the camera: place it in the camera frame, then map to the world.
  const Pose cam_from_world = PoseFromParams(b.pose.data());
  b.point = cam_from_world.Inverse() * Vector3d(0.4 * u(*rng), 0.3 * u(*rng), 1.0 + 0.5 * (1 + u(*rng)));
  return b;
}

// Central differences of a residual function over one parameter block.
template <int N, typename F>
Matrix<double, 2, N> NumericJacobian(F residual, double* block, double h) {
  Matrix<double, 2, N> J;
  for (int i = 0; i < N; ++i) {
    const double saved = block[i];
    Vector2d plus, minus;
    block[i] = saved + h;
    residual(plus.data());
    block[i] = saved - h;
    residual(minus.data());
    block[i] = saved;
    J.col(i) = (plus - minus) / (2 * h);
  }
  return J;
}

TEST(BundleAdjustment, PointResidualJacobiansMatchFiniteDifferences) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    Blocks b = RandomBlocks(&rng);
    const Vector2d observed(600, 500);
    Matrix<double, 2, 6, Eigen::RowMajor> J_pose;
    Matrix<double, 2, 3, Eigen::RowMajor> J_point;
    Matrix<double, 2, 9, Eigen::RowMajor> J_intr;
    Vector2d r;
    ASSERT_TRUE(PointResidual(b.intrinsics.data(),
                              b.pose.data(),
                              b.point.data(),
                              observed,
                              r.data(),
                              J_pose.data(),
                              J_point.data(),
                              J_intr.data()));
    auto f = [&](double* out) {
      ASSERT_TRUE(
          PointResidual(b.intrinsics.data(), b.pose.data(), b.point.data(), observed, out, nullptr, nullptr, nullptr));
    };
    const auto Np = NumericJacobian<6>(f, b.pose.data(), 1e-6);
    const auto Nx = NumericJacobian<3>(f, b.point.data(), 1e-6);
    const auto Ni = NumericJacobian<9>(f, b.intrinsics.data(), 1e-7);
    const double scale = 1.0 + J_pose.norm();
    EXPECT_LT((Matrix<double, 2, 6>(J_pose) - Np).norm(), 1e-5 * scale) << "trial " << trial;
    EXPECT_LT((Matrix<double, 2, 3>(J_point) - Nx).norm(), 1e-5 * (1.0 + J_point.norm()));
    EXPECT_LT((Matrix<double, 2, 9>(J_intr) - Ni).norm(), 1e-4 * (1.0 + J_intr.norm()));
  }
}

TEST(BundleAdjustment, ObjectPointResidualJacobiansMatchFiniteDifferences) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 20; ++trial) {
    Blocks b = RandomBlocks(&rng);
    // The local point such that the object point is the in-front point.
    const Vector3d local = PoseFromParams(b.object.data()).Inverse() * b.point;
    const Vector2d observed(600, 500);
    Matrix<double, 2, 6, Eigen::RowMajor> J_pose, J_object;
    Matrix<double, 2, 9, Eigen::RowMajor> J_intr;
    Vector2d r;
    ASSERT_TRUE(ObjectPointResidual(b.intrinsics.data(),
                                    b.pose.data(),
                                    b.object.data(),
                                    local,
                                    observed,
                                    r.data(),
                                    J_pose.data(),
                                    J_object.data(),
                                    J_intr.data()));
    auto f = [&](double* out) {
      ASSERT_TRUE(ObjectPointResidual(
          b.intrinsics.data(), b.pose.data(), b.object.data(), local, observed, out, nullptr, nullptr, nullptr));
    };
    const auto No = NumericJacobian<6>(f, b.object.data(), 1e-6);
    const auto Np = NumericJacobian<6>(f, b.pose.data(), 1e-6);
    EXPECT_LT((Matrix<double, 2, 6>(J_object) - No).norm(), 1e-5 * (1.0 + J_object.norm())) << "trial " << trial;
    EXPECT_LT((Matrix<double, 2, 6>(J_pose) - Np).norm(), 1e-5 * (1.0 + J_pose.norm()));
  }
}

// Two cameras, 100 points, noise-free: from perturbed poses and points the solver returns to the
// truth (gauge: camera 0 held, scale from distance terms).
TEST(BundleAdjustment, ConvergesToTruthWithDistanceTerms) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  BundleProblem truth;
  for (int c = 0; c < 3; ++c) {
    Camera cam;
    cam.intrinsics.width = 1280;
    cam.intrinsics.height = 1024;
    cam.intrinsics.fx = cam.intrinsics.fy = 1000;
    cam.intrinsics.cx = 640;
    cam.intrinsics.cy = 512;
    const double a = 0.6 * c;
    cam.cam_from_world = LookAt(Vector3d(4 * std::cos(a), 4 * std::sin(a), 1.0), Vector3d::Zero());
    truth.cameras.push_back(cam);
  }
  for (int p = 0; p < 100; ++p) truth.points.emplace_back(u(rng), u(rng), u(rng));
  for (int p = 0; p + 1 < 100; p += 2)
    truth.distances.push_back({p, p + 1, (truth.points[p] - truth.points[p + 1]).norm()});
  for (int c = 0; c < 3; ++c)
    for (int p = 0; p < 100; ++p) {
      BundleProblem::Observation o;
      o.camera = c;
      o.point = p;
      ASSERT_TRUE(Project(truth.cameras[c], truth.points[p], &o.pixel));
      truth.observations.push_back(o);
    }
  BundleProblem problem = truth;
  for (int c = 1; c < 3; ++c) {
    Pose& pose = problem.cameras[c].cam_from_world;
    pose = Pose(QuaternionFromRotationVector(0.02 * Vector3d(n(rng), n(rng), n(rng))) * pose.rotation,
                pose.translation + 0.05 * Vector3d(n(rng), n(rng), n(rng)));
  }
  for (auto& X : problem.points) X += 0.02 * Vector3d(n(rng), n(rng), n(rng));
  BundleOptions options;
  options.function_tolerance = 1e-14;
  const BundleSummary s = SolveBundle(options, &problem);
  EXPECT_TRUE(s.usable) << s.message;
  std::printf("%s\n", s.message.c_str());
  EXPECT_LT(s.rms_px, 1e-5);
  for (int c = 0; c < 3; ++c)
    EXPECT_LT((problem.cameras[c].CentreInWorld() - truth.cameras[c].CentreInWorld()).norm(), 1e-6);
  // The same problem through the other two solvers.
  for (auto solver : {BundleOptions::Solver::kDenseSchur, BundleOptions::Solver::kIterativeSchur}) {
    BundleProblem again = truth;
    again.cameras[1].cam_from_world.translation += Vector3d(0.03, -0.02, 0.01);
    options.solver = solver;
    EXPECT_TRUE(SolveBundle(options, &again).usable);
    EXPECT_LT(InlierRms(again), 1e-4);
  }
}

}  // namespace
}  // namespace glint::calibration
