#include "geometry/triangulation.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/calibration/ring_rigs.h"

namespace glint::geometry {
namespace {

std::vector<Camera> Ring6() { return calibration::testing::RingRig(6, -0.05, 0.02).cameras; }

TEST(Triangulation, DltRecoversExactPoint) {
  const std::vector<Camera> cams = Ring6();
  const Eigen::Vector3d X(0.3, -0.4, 1.2);
  std::vector<geometry::Observation> obs;
  for (int c = 0; c < 6; ++c) {
    Eigen::Vector2d px;
    ASSERT_TRUE(Project(cams[c], X, &px));
    obs.push_back({c, px});
  }
  const auto Y = TriangulateDlt(cams, obs);
  ASSERT_TRUE(Y.has_value());
  EXPECT_LT((*Y - X).norm(), 1e-9);
  EXPECT_FALSE(TriangulateDlt(cams, {obs[0]}).has_value());
}

// One wild outlier among few views spoils the first estimate so that dropping the worst view alone
// can throw away good ones; the robust triangulation must still find the point and flag the outlier.
TEST(Triangulation, RobustFindsThePointDespiteOneWildOutlier) {
  const std::vector<Camera> cams = Ring6();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  int trials = 0;
  for (int t = 0; t < 2000; ++t) {
    const Eigen::Vector3d X(u(rng), u(rng), 1.1 + 0.6 * u(rng));
    const int views = 3 + static_cast<int>(u01(rng) * 3.0);  // 3 to 5
    std::vector<geometry::Observation> obs;
    for (int c = 0; c < views; ++c) {
      Eigen::Vector2d px;
      ASSERT_TRUE(Project(cams[c], X, &px));
      obs.push_back({c, px});
    }
    const int bad = static_cast<int>(u01(rng) * views) % views;
    const Eigen::Vector2d wild(u01(rng) * 1279.0, u01(rng) * 1023.0);
    if ((wild - obs[bad].pixel).norm() < 20.0) continue;
    obs[bad].pixel = wild;
    ++trials;
    std::vector<bool> kept;
    const auto Y = TriangulateRobust(cams, obs, 2.0, 2, &kept);
    ASSERT_TRUE(Y.has_value()) << "trial " << t;
    EXPECT_LT((*Y - X).norm(), 1e-6) << "trial " << t;
    for (int k = 0; k < views; ++k) EXPECT_EQ(kept[k], k != bad) << "trial " << t << " view " << k;
  }
  EXPECT_GT(trials, 1900);
}

TEST(Triangulation, RobustGivesUpWithoutTwoConsistentViews) {
  const std::vector<Camera> cams = Ring6();
  const std::vector<geometry::Observation> obs = {{0, {100.0, 100.0}}, {1, {1200.0, 900.0}}, {2, {640.0, 20.0}}};
  EXPECT_FALSE(TriangulateRobust(cams, obs, 1.0, 2).has_value());
}

}  // namespace
}  // namespace glint::geometry
