#include "geometry/statistics.h"

#include <gtest/gtest.h>

namespace glint::geometry {
namespace {

TEST(Statistics, MedianIsASampleAndTheUpperOfTwoMiddleOnes) {
  EXPECT_EQ(Median({3.0}), 3.0);
  EXPECT_EQ(Median({5.0, 1.0, 4.0}), 4.0);
  EXPECT_EQ(Median({4.0, 1.0, 3.0, 2.0}), 3.0);
}

TEST(Statistics, QuantileIsTheNearestRank) {
  const std::vector<double> v = {10, 0, 30, 20, 40};
  EXPECT_EQ(Quantile(v, 0.0), 0.0);
  EXPECT_EQ(Quantile(v, 1.0), 40.0);
  EXPECT_EQ(Quantile(v, 0.5), 20.0);
  EXPECT_EQ(Quantile(v, 0.3), 10.0);  // rank round(0.3 * 4) = 1
  EXPECT_EQ(Quantile({}, 0.5), 0.0);
  EXPECT_EQ(Quantile({4.0, 1.0, 3.0, 2.0}, 0.5), Median({4.0, 1.0, 3.0, 2.0}));
}

}  // namespace
}  // namespace glint::geometry
