#include "geometry/align.h"

#include <Eigen/Geometry>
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

}  // namespace
}  // namespace glint::geometry
