#include "reconstruct/triangulation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <utility>

#include <gtest/gtest.h>

#include "reconstruct/ldlt3.h"
#include "test_scene.h"

namespace glint::reconstruct {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

std::vector<Observation> Observe(const Rig& rig, const Vector3d& X, double noise, std::mt19937& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<Observation> obs;
  for (int c = 0; c < rig.NumCameras(); ++c) {
    Vector2d uv;
    if (!Project(rig.cameras[c], X, &uv)) continue;
    obs.push_back({c, uv + noise * Vector2d(n01(rng), n01(rng))});
  }
  return obs;
}

TEST(Triangulation, ExactWithoutNoiseWithDistortion) {
  const Rig rig = testing::TestRig(4, -0.08);
  std::mt19937 rng(11);
  for (const Vector3d& X : testing::RandomPoints(rng, 20)) {
    const auto obs = Observe(rig, X, 0.0, rng);
    ASSERT_GE(obs.size(), 2u);
    std::vector<Ray> rays;
    for (const auto& o : obs) rays.push_back(*ObservationRay(rig, o));
    const auto mid = TriangulateMidpoint(rays);
    const auto dlt = geometry::TriangulateDlt(rig.cameras, obs);
    ASSERT_TRUE(mid && dlt);
    EXPECT_LT((*mid - X).norm(), 1e-9);
    EXPECT_LT((*dlt - X).norm(), 1e-9);
    const auto refined = RefinePoint(RefineOptions(), rig, obs, X + Vector3d(0.01, -0.02, 0.015));
    ASSERT_TRUE(refined);
    EXPECT_LT((refined->position - X).norm(), 1e-9);
    EXPECT_LT(refined->residual_px, 1e-6);
    EXPECT_LT(refined->residual_m, 1e-9);
  }
}

// The prepared cameras of the inner loops are core's Project: same pixel, same d(pixel)/d(point), and
// RefinePoint over them gives the rig overload's point.
TEST(Triangulation, ProjectionCameraMatchesCoreProject) {
  // Without distortion (projected as a pinhole): the same pixel and Jacobian as core's Project.
  const Rig pinhole = testing::TestRig(4);
  const std::vector<ProjectionCamera> pinholes = ProjectionCameras(pinhole);
  std::mt19937 rng(13);
  for (const Vector3d& X : testing::RandomPoints(rng, 20)) {
    for (int c = 0; c < pinhole.NumCameras(); ++c) {
      Vector2d uv_core, uv, uv_only;
      Eigen::Matrix<double, 2, 3> J_core, J;
      ASSERT_FALSE(pinholes[c].distorted);
      const bool in_front = Project(pinhole.cameras[c], X, &uv_core, &J_core);
      ASSERT_EQ(pinholes[c].ProjectCamera(pinholes[c].ToCamera(X), &uv, &J), in_front);
      if (!in_front) continue;
      ASSERT_TRUE(pinholes[c].ProjectCamera(pinholes[c].ToCamera(X), &uv_only));
      EXPECT_LT((uv - uv_core).norm(), 1e-9);
      EXPECT_EQ(uv, uv_only);
      EXPECT_LT((J - J_core).norm(), 1e-9 * (1.0 + J_core.norm()));
    }
  }
  const Rig rig = testing::TestRig(4, -0.08);
  const std::vector<ProjectionCamera> cameras = ProjectionCameras(rig);
  ASSERT_EQ(cameras.size(), 4u);
  for (const Vector3d& X : testing::RandomPoints(rng, 20)) {
    for (int c = 0; c < rig.NumCameras(); ++c) {
      Vector2d uv_core, uv;
      Eigen::Matrix<double, 2, 3> J_core, J;
      ASSERT_TRUE(cameras[c].distorted);
      const bool in_front = Project(rig.cameras[c], X, &uv_core, &J_core);
      ASSERT_EQ(cameras[c].ProjectCamera(cameras[c].ToCamera(X), &uv, &J), in_front);
      if (!in_front) continue;
      EXPECT_LT((uv - uv_core).norm(), 1e-9);
      EXPECT_LT((J - J_core).norm(), 1e-9 * (1.0 + J_core.norm()));
    }
    const auto obs = Observe(rig, X, 0.2, rng);
    std::vector<Ray> rays;
    for (const auto& o : obs) rays.push_back(*ObservationRay(rig, o));
    const Vector3d start = X + Vector3d(0.003, -0.002, 0.001);
    const auto a = RefinePoint(RefineOptions(), rig, obs, start);
    const auto b = RefinePoint(RefineOptions(), cameras, obs, start, &rays);
    ASSERT_TRUE(a && b);
    EXPECT_LT((a->position - b->position).norm(), 1e-12);
    EXPECT_NEAR(a->residual_px, b->residual_px, 1e-9);
    ASSERT_EQ(a->errors_px.size(), obs.size());
  }
  // Behind the camera: not projected.
  Vector2d uv;
  EXPECT_FALSE(cameras[0].ProjectCamera(Vector3d(0.0, 0.0, -1.0), &uv));
}

TEST(Triangulation, GaussNewtonResidualMatchesNoiseAndCovarianceIsCalibrated) {
  const Rig rig = testing::TestRig(6);
  std::mt19937 rng(12);
  const double sigma = 0.1;
  RefineOptions options;
  options.pixel_sigma = sigma;
  double sum_sq_res = 0.0, mahal = 0.0, err_sq = 0.0;
  int n_obs = 0, n_dof = 0;
  const auto points = testing::RandomPoints(rng, 400, 0.0);
  for (const Vector3d& X : points) {
    const auto obs = Observe(rig, X, sigma, rng);
    const auto start = geometry::TriangulateDlt(rig.cameras, obs);
    ASSERT_TRUE(start);
    const auto r = RefinePoint(options, rig, obs, *start);
    ASSERT_TRUE(r);
    sum_sq_res += r->residual_px * r->residual_px * obs.size();
    n_obs += static_cast<int>(obs.size());
    n_dof += 2 * static_cast<int>(obs.size()) - 3;
    const Vector3d e = r->position - X;
    mahal += e.dot(r->covariance.inverse() * e);
    err_sq += e.squaredNorm();
  }
  // Least squares: E[Σ r²] = σ² (2n - 3) per point.
  const double sigma_hat = std::sqrt(sum_sq_res / n_dof);
  EXPECT_NEAR(sigma_hat, sigma, 0.01);
  // E[eᵀ Σ⁻¹ e] = 3 if the covariance is right.
  EXPECT_NEAR(mahal / points.size(), 3.0, 0.4);
  EXPECT_LT(std::sqrt(err_sq / points.size()), 0.0005);  // 6 cameras, 0.1 px: well under half a mm
}

TEST(Triangulation, TwoRayMidpointMatchesTheVectorForm) {
  const Rig rig = testing::TestRig(4, -0.08);
  std::mt19937 rng(14);
  for (const Vector3d& X : testing::RandomPoints(rng, 20)) {
    const auto obs = Observe(rig, X, 0.1, rng);
    ASSERT_GE(obs.size(), 2u);
    const Ray a = *ObservationRay(rig, obs[0]), b = *ObservationRay(rig, obs[1]);
    const auto pair = TriangulateMidpoint(a, b);
    const auto vec = TriangulateMidpoint(std::vector<Ray>{a, b});
    ASSERT_TRUE(pair && vec);
    EXPECT_LT((*pair - *vec).norm(), 1e-12);
  }
  Ray p, q;
  q.origin = Vector3d(1, 0, 0);
  EXPECT_FALSE(TriangulateMidpoint(p, q));  // parallel
}

// The closed-form pivoted LDLᵀ against Eigen's LDLT: the same pivots' smallest value, the same
// solution and inverse, on well-conditioned, ill-conditioned, indefinite and singular matrices.
TEST(Triangulation, Ldlt3MatchesEigensLdlt) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Matrix3d g;
    for (int i = 0; i < 9; ++i) g(i / 3, i % 3) = u(rng);
    Eigen::Matrix3d a = g * g.transpose();
    if (trial % 4 == 1) a += Eigen::Vector3d(1e3, 1e-3, 1.0).asDiagonal().toDenseMatrix();  // ill-conditioned
    if (trial % 4 == 2) a = 0.5 * (g + g.transpose());                                      // indefinite
    const Eigen::LDLT<Eigen::Matrix3d> eigen(a);
    const Ldlt3 ours(a);
    ASSERT_TRUE(ours.ok());
    const double scale = a.cwiseAbs().maxCoeff();
    EXPECT_NEAR(ours.MinPivot(), eigen.vectorD().minCoeff(), 1e-12 * scale) << a;
    const Eigen::Vector3d b(u(rng), u(rng), u(rng));
    const double cond = 1.0 / std::abs(eigen.vectorD().minCoeff() / eigen.vectorD().cwiseAbs().maxCoeff());
    EXPECT_LT((ours.Solve(b) - eigen.solve(b)).norm(), 1e-12 * cond * (1.0 + eigen.solve(b).norm())) << a;
    EXPECT_LT((ours.Inverse() * a - Eigen::Matrix3d::Identity()).norm(), 1e-12 * cond) << a;
  }
  // Singular (rank 1): a zero pivot, and its component of a solution set to 0 as Eigen's.
  const Eigen::Vector3d v(1.0, 2.0, 3.0);
  const Ldlt3 rank1(v * v.transpose());
  EXPECT_NEAR(rank1.MinPivot(), 0.0, 1e-15);
  EXPECT_TRUE(rank1.Solve(v).allFinite());
  Eigen::Matrix3d bad = Eigen::Matrix3d::Identity();
  bad(1, 1) = std::nan("");
  EXPECT_FALSE(Ldlt3(bad).ok());
}

namespace {

// The pivoted LDLᵀ row by row (the swap at each step as it comes, Golub & Van Loan 4.2.9), as Ldlt3
// computed it before it chose its pivots first: its solution of a x = b and its smallest pivot.
std::pair<Eigen::Vector3d, double> RowByRowLdltSolve(const Eigen::Matrix3d& a, const Eigen::Vector3d& b) {
  double m[3][3], given[3], d[3];
  int perm[3] = {0, 1, 2};
  for (int i = 0; i < 3; ++i) {
    given[i] = std::abs(a(i, i));
    for (int j = 0; j < 3; ++j) m[i][j] = a(i, j);
  }
  for (int k = 0; k < 3; ++k) {
    int best = k;
    for (int i = k + 1; i < 3; ++i)
      if (given[i] > given[best]) best = i;
    if (best != k) {
      for (int j = 0; j < 3; ++j) std::swap(m[k][j], m[best][j]);
      for (int i = 0; i < 3; ++i) std::swap(m[i][k], m[i][best]);
      std::swap(given[k], given[best]);
      std::swap(perm[k], perm[best]);
    }
    d[k] = m[k][k];
    double t[3] = {0.0, 0.0, 0.0};
    for (int i = k + 1; i < 3; ++i) {
      t[i] = m[i][k];
      m[i][k] = d[k] != 0.0 ? t[i] / d[k] : 0.0;
    }
    for (int i = k + 1; i < 3; ++i)
      for (int j = k + 1; j < 3; ++j) m[i][j] -= m[i][k] * t[j];
  }
  auto divide = [](double y, double p) { return std::abs(p) > std::numeric_limits<double>::min() ? y / p : 0.0; };
  double y0 = b(perm[0]), y1 = b(perm[1]), y2 = b(perm[2]);
  y1 -= m[1][0] * y0;
  y2 -= m[2][0] * y0 + m[2][1] * y1;
  y0 = divide(y0, d[0]);
  y1 = divide(y1, d[1]);
  y2 = divide(y2, d[2]);
  y1 -= m[2][1] * y2;
  y0 -= m[1][0] * y1 + m[2][0] * y2;
  Eigen::Vector3d x;
  x(perm[0]) = y0;
  x(perm[1]) = y1;
  x(perm[2]) = y2;
  return {x, std::min({d[0], d[1], d[2]})};
}

}  // namespace

// Ldlt3 chooses its pivots before eliminating: the same solutions and pivots, bit for bit, as
// pivoting row by row, including diagonals whose magnitudes tie (the order of ties decides).
TEST(Triangulation, Ldlt3EqualsRowByRowPivotingBitForBit) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 3);
  for (int trial = 0; trial < 2000; ++trial) {
    Eigen::Matrix3d g;
    for (int i = 0; i < 9; ++i) g(i / 3, i % 3) = u(rng);
    Eigen::Matrix3d a =
        trial % 2 == 0 ? Eigen::Matrix3d(g * g.transpose()) : Eigen::Matrix3d(0.5 * (g + g.transpose()));
    // Ties of |a_ii| (equal or opposite values) in every pattern, and zero pivots.
    const double tie = u(rng);
    for (int i = 0; i < 3; ++i) {
      const int k = pick(rng);
      if (k == 1) a(i, i) = tie;
      if (k == 2) a(i, i) = -tie;
      if (k == 3 && trial % 7 == 0) a(i, i) = 0.0;
    }
    const Ldlt3 ours(a);
    for (int r = 0; r < 3; ++r) {
      const Eigen::Vector3d b(u(rng), u(rng), u(rng));
      const auto [x, min_pivot] = RowByRowLdltSolve(a, b);
      const Eigen::Vector3d y = ours.Solve(b);
      for (int i = 0; i < 3; ++i)
        ASSERT_EQ(std::memcmp(&x(i), &y(i), sizeof(double)), 0) << a << "\n" << x << " vs " << y;
      ASSERT_TRUE(min_pivot == ours.MinPivot() || (std::isnan(min_pivot) && std::isnan(ours.MinPivot()))) << a;
    }
  }
}

TEST(Triangulation, ParallelRaysAreAnExpectedFailure) {
  Ray a, b;
  a.origin = Vector3d(0, 0, 0);
  b.origin = Vector3d(1, 0, 0);
  a.direction = b.direction = Vector3d::UnitZ();
  EXPECT_FALSE(TriangulateMidpoint({a, b}));
  EXPECT_FALSE(TriangulateMidpoint({a}));
  const Rig rig = testing::TestRig(4);
  EXPECT_FALSE(geometry::TriangulateDlt(rig.cameras, {{0, Vector2d(640, 512)}}));
}

TEST(Triangulation, PointBehindACameraFailsRefinement) {
  const Rig rig = testing::TestRig(4);
  std::mt19937 rng(13);
  const Vector3d X(0.2, 0.1, 1.0);
  const auto obs = Observe(rig, X, 0.0, rng);
  // Start from behind camera 0.
  const Vector3d behind = rig.cameras[0].CentreInWorld() * 1.5;
  const auto r = RefinePoint(RefineOptions(), rig, obs, behind);
  EXPECT_FALSE(r);
}

TEST(Triangulation, OptionsCheckSaysWhatIsWrong) {
  RefineOptions o;
  EXPECT_TRUE(o.Check().empty());
  o.pixel_sigma = 0.0;
  EXPECT_NE(o.Check().find("pixel_sigma"), std::string::npos);
}

}  // namespace
}  // namespace glint::reconstruct
