#include "geometry/align.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace glint::geometry {
namespace {

TEST(AlignPoints, RecoversRigidAndSimilarityTransforms) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(0.3, -0.1, 2.0);
  std::vector<Eigen::Vector3d> a, b, scaled;
  for (int i = 0; i < 5; ++i) {
    a.emplace_back(u(rng), u(rng), u(rng));
    b.push_back(R * a.back() + t);
    scaled.push_back(2.5 * R * a.back() + t);
  }
  auto T = AlignPoints(a, b, false);
  ASSERT_TRUE(T.has_value());
  EXPECT_LT((T->R - R).norm(), 1e-12);
  EXPECT_LT((T->t - t).norm(), 1e-12);
  EXPECT_EQ(T->scale, 1.0);
  const auto S = AlignPoints(a, scaled, true);
  ASSERT_TRUE(S.has_value());
  EXPECT_NEAR(S->scale, 2.5, 1e-12);
  EXPECT_LT((S->R - R).norm(), 1e-12);
  // Weighted, three points (planar): still exact; a zero-weight outlier changes nothing.
  std::vector<Eigen::Vector3d> a3(a.begin(), a.begin() + 3), b3(b.begin(), b.begin() + 3);
  a3.push_back(Eigen::Vector3d(5, 5, 5));
  b3.push_back(Eigen::Vector3d(-9, 0, 1));
  T = AlignPoints(a3, b3, false, {1.0, 2.0, 0.5, 0.0});
  ASSERT_TRUE(T.has_value());
  EXPECT_LT((T->R - R).norm(), 1e-10);
  EXPECT_NEAR(T->R.determinant(), 1.0, 1e-12);
}

TEST(AlignPoints, DegenerateSetsAreRejected) {
  EXPECT_FALSE(AlignPoints({Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()},
                           {Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()},
                           false));  // two points
  const std::vector<Eigen::Vector3d> line = {
      Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(2, 0, 0)};
  EXPECT_FALSE(AlignPoints(line, line, false));                    // collinear
  EXPECT_FALSE(AlignPoints(line, line, false, {0.0, 0.0, 0.0}));   // no weight
  EXPECT_FALSE(AlignPoints(line, line, false, {1.0, -1.0, 1.0}));  // negative weight
  // A nearly collinear set passes a loose threshold and fails a strict one.
  const std::vector<Eigen::Vector3d> thin = {
      Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(2, 1e-4, 0)};
  EXPECT_TRUE(AlignPoints(thin, thin, false, {}, 1e-12));
  EXPECT_FALSE(AlignPoints(thin, thin, false, {}, 1e-3));
}

// Umeyama's solution straight from Eigen's SVD, the reference for the closed-form path; *cond is how
// ill-determined the rotation is (d1 / (d2 ± d3), the smallest sum of singular values with the sign of
// det R's correction) and *cov the weighted cross-covariance.
Similarity3 ReferenceAlign(const std::vector<Eigen::Vector3d>& from,
                           const std::vector<Eigen::Vector3d>& to,
                           double* cond,
                           Eigen::Matrix3d* cov_out) {
  Eigen::Vector3d mf = Eigen::Vector3d::Zero(), mt = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    mf += from[i] / from.size();
    mt += to[i] / from.size();
  }
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double var = 0.0;
  for (size_t i = 0; i < from.size(); ++i) {
    cov += (to[i] - mt) * (from[i] - mf).transpose() / from.size();
    var += (from[i] - mf).squaredNorm() / from.size();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1.0;
  Similarity3 out;
  out.R = svd.matrixU() * S * svd.matrixV().transpose();
  out.scale = (svd.singularValues().asDiagonal() * S).trace() / var;
  const Eigen::Vector3d d = svd.singularValues();
  *cond = d[0] / (d[1] + S(2, 2) * d[2]);
  *cov_out = cov;
  out.t = mt - out.scale * out.R * mf;
  return out;
}

// Every kind of set the callers give (3 to 8 points, planar triples, noisy and mirrored targets
// whose best proper rotation needs Umeyama's sign, thin sets near the closed form's limit): the same
// fit as the SVD (the objective tr(Rᵀ cov) to 1e-12 of d1), and the same transform to 1e-10 cond
// (1e-9 to 1e-8) wherever the rotation is well determined (cond < 100; past that both are within
// rounding of the optimum but not of each other).
TEST(AlignPoints, AgreesWithTheSvdOnEveryKindOfSet) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  int well_determined = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const int n = 3 + trial % 6;
    const Eigen::Matrix3d R = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    const double thin = trial % 5 == 0 ? std::pow(10.0, -1.0 - trial % 7) : 1.0;  // 0.1 .. 1e-7 across
    const double sigma = trial % 3 == 0 ? 0.3 : 1e-3;
    const bool mirrored = trial % 4 == 1;
    std::vector<Eigen::Vector3d> a, b;
    for (int i = 0; i < n; ++i) {
      a.emplace_back(u(rng), thin * u(rng), u(rng) * (trial % 2 ? 1.0 : 0.2));
      Eigen::Vector3d p = 1.7 * (R * a.back()) + Eigen::Vector3d(0.2, 0.1, -0.4);
      if (mirrored) p.x() = -p.x();
      b.push_back(p + sigma * Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    }
    double cond = 0.0;
    Eigen::Matrix3d cov;
    const Similarity3 ref = ReferenceAlign(a, b, &cond, &cov);
    const auto got = AlignPoints(a, b, true, {}, 1e-12);
    ASSERT_TRUE(got.has_value()) << "trial " << trial;
    EXPECT_NEAR(got->R.determinant(), 1.0, 1e-12) << "trial " << trial;
    const double d1 = cov.jacobiSvd().singularValues()[0];
    EXPECT_NEAR(got->R.cwiseProduct(cov).sum(), ref.R.cwiseProduct(cov).sum(), 1e-12 * d1) << "trial " << trial;
    if (cond >= 100.0) continue;
    ++well_determined;
    EXPECT_LT((got->R - ref.R).norm(), 1e-10 * std::max(10.0, cond)) << "trial " << trial << ", cond " << cond;
    EXPECT_NEAR(got->scale, ref.scale, 1e-9 * std::abs(ref.scale)) << "trial " << trial;
    EXPECT_LT((got->t - ref.t).norm(), 1e-8) << "trial " << trial;
  }
  EXPECT_GT(well_determined, 1800);
}

// The aligner's quaternion path (Horn 1987) on every kind of set: 3 to 8 points, planar triples,
// turns near 180 degrees (the quaternion's w near 0), noisy and mirrored targets, thin sets; far from
// the origin. Where d2 >= 1e-3 d1 (thinner sets go through AlignPoints' eigen-decomposition, tested
// above) the same fit as the SVD (the objective tr(Rᵀ cov) to 1e-12 of d1) and, where the rotation is
// well determined, the same transform.
TEST(RigidAligner, AgreesWithTheSvdOnEveryKindOfSet) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  int compared = 0, well_determined = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const int n = 3 + trial % 6;
    const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const double angle = trial % 7 == 3 ? M_PI - std::pow(10.0, -1.0 - trial % 9) : 3.1 * u(rng);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    const double thin = trial % 5 == 0 ? std::pow(10.0, -1.0 - trial % 7) : 1.0;
    const double sigma = trial % 3 == 0 ? 0.3 : (trial % 3 == 1 ? 1e-3 : 0.0);
    const bool mirrored = trial % 4 == 1;
    const Eigen::Vector3d t(u(rng), u(rng), 500.0 * u(rng));
    std::vector<Eigen::Vector3d> a, b;
    for (int i = 0; i < n; ++i) {
      a.emplace_back(u(rng), thin * u(rng), u(rng) * (trial % 2 ? 1.0 : 0.2));
      Eigen::Vector3d p = R * a.back();
      if (mirrored) p.x() = -p.x();
      b.push_back(p + t + sigma * Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    }
    double cond = 0.0;
    Eigen::Matrix3d cov;
    const Similarity3 ref = ReferenceAlign(a, b, &cond, &cov);
    RigidAligner aligner;
    ASSERT_TRUE(aligner.Reset(a, {}, 1e-12));
    Similarity3 got;
    ASSERT_TRUE(aligner.Fit(b.data(), &got)) << "trial " << trial;
    EXPECT_NEAR(got.R.determinant(), 1.0, 1e-12) << "trial " << trial;
    const Eigen::Vector3d d = cov.jacobiSvd().singularValues();
    if (d[1] < 1e-3 * d[0]) continue;
    ++compared;
    EXPECT_NEAR(got.R.cwiseProduct(cov).sum(), ref.R.cwiseProduct(cov).sum(), 1e-12 * d[0]) << "trial " << trial;
    if (cond >= 100.0) continue;
    ++well_determined;
    EXPECT_LT((got.R - ref.R).norm(), 1e-10 * std::max(10.0, cond)) << "trial " << trial << ", cond " << cond;
    Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mb = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      ma += a[i] / n;
      mb += b[i] / n;
    }
    EXPECT_LT((got.t - (mb - ref.R * ma)).norm(), 1e-10 * std::max(10.0, cond) * 500.0) << "trial " << trial;
  }
  EXPECT_GT(compared, 1700);
  EXPECT_GT(well_determined, 1500);
}

// The pre-centred aligner agrees with AlignPoints (no scale) on random weighted sets, noisy and
// exact, and rejects what it rejects.
TEST(RigidAligner, AgreesWithAlignPoints) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int compared = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 3 + trial % 6;
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(3.0 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
    const Eigen::Vector3d t(u(rng), u(rng), 1000.0 * u(rng));  // far from the origin too
    std::vector<Eigen::Vector3d> a, b;
    std::vector<double> w;
    for (int i = 0; i < n; ++i) {
      a.emplace_back(u(rng), u(rng), u(rng));
      b.push_back(R * a.back() + t + 0.01 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
      w.push_back(0.1 + std::abs(u(rng)));
    }
    // Thin sets (second singular value near the threshold) decide by rounding: not compared here.
    if (!AlignPoints(a, b, false, w, 0.05)) continue;
    ++compared;
    RigidAligner aligner;
    ASSERT_TRUE(aligner.Reset(a, w, 1e-3));
    EXPECT_EQ(aligner.Size(), n);
    Similarity3 fit;
    ASSERT_TRUE(aligner.Fit(b.data(), &fit)) << trial;
    const auto want = AlignPoints(a, b, false, w, 1e-3);
    ASSERT_TRUE(want.has_value());
    EXPECT_LT((fit.R - want->R).norm(), 1e-9) << trial;
    EXPECT_LT((fit.t - want->t).norm(), 1e-8) << trial;
    EXPECT_EQ(fit.scale, 1.0);
  }
  EXPECT_GT(compared, 150);
  // Rejections: too few points, a negative weight, no weight, collinear targets.
  RigidAligner aligner;
  const std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_FALSE(aligner.Reset(two, {}, 1e-3));
  const std::vector<Eigen::Vector3d> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_FALSE(aligner.Reset(three, {1.0, -1.0, 1.0}, 1e-3));
  EXPECT_FALSE(aligner.Reset(three, {0.0, 0.0, 0.0}, 1e-3));
  Similarity3 fit;
  EXPECT_FALSE(aligner.Fit(three.data(), &fit));  // after a failed Reset
  ASSERT_TRUE(aligner.Reset(three, {}, 1e-3));
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  EXPECT_FALSE(aligner.Fit(line.data(), &fit));
  EXPECT_FALSE(AlignPoints(three, line, false, {}, 1e-3).has_value());
}

}  // namespace
}  // namespace glint::geometry
