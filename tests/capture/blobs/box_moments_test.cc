#include "capture/blobs/box_moments.h"

#include <array>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "tests/capture/blobs/flood_fill.h"

namespace glint::blobs {
namespace {

// Bright pixels (>= threshold) of an image inside a box, brute force.
int BrightInBox(const std::vector<uint8_t>& image, int width, const FloodComponent& c, int threshold) {
  int n = 0;
  for (int y = c.y_min; y <= c.y_max; ++y)
    for (int x = c.x_min; x <= c.x_max; ++x) n += image[static_cast<size_t>(y) * width + x] >= threshold;
  return n;
}

void ExpectMoments(const Moments& m, const FloodComponent& e) {
  EXPECT_EQ(m.w, e.w);
  EXPECT_EQ(m.wx, e.wx);
  EXPECT_EQ(m.wy, e.wy);
  EXPECT_EQ(m.wxx, e.wxx);
  EXPECT_EQ(m.wyy, e.wyy);
  EXPECT_EQ(m.wxy, e.wxy);
  EXPECT_EQ(m.peak, e.peak);
}

TEST(BoxMoments, MatchFloodFillWhereTheBoxHoldsOneComponent) {
  std::mt19937 rng(3);
  int alone = 0, shared = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int width = 20 + static_cast<int>(rng() % 120), height = 4 + static_cast<int>(rng() % 60);
    const int threshold = 1 + static_cast<int>(rng() % 200);
    std::bernoulli_distribution bright(std::array<double, 3>{0.03, 0.2, 0.5}[trial % 3]);
    std::vector<uint8_t> image(static_cast<size_t>(width) * height);
    for (auto& v : image)
      v = static_cast<uint8_t>(bright(rng) ? threshold + rng() % (256 - threshold) : rng() % threshold);
    for (const FloodComponent& c : FloodFill(image, width, height, threshold)) {
      if (!BoxFits8(c.x_min, c.x_max, c.y_min, c.y_max, width, height, width)) continue;
      Moments m;
      const int n =
          BoxMoments8(image.data(), width, c.x_min, c.x_max, c.y_min, c.y_max, static_cast<uint8_t>(threshold), &m);
      EXPECT_EQ(n, BrightInBox(image, width, c, threshold));
      if (n == c.count) {
        ++alone;
        ExpectMoments(m, c);
      } else {
        ++shared;
      }
    }
  }
  EXPECT_GT(alone, 1000);
  EXPECT_GT(shared, 100);  // the caller's fallback case is seen too
}

TEST(BoxMoments, LargestBoxOfFullWeightStaysExact) {
  // A 64 x 128 block of 255 at threshold 1 (weight 255) far from the origin: every lane at its largest.
  const int width = 3000, height = 3000, x0 = 2900, y0 = 2850;
  std::vector<uint8_t> image(static_cast<size_t>(width) * height, 0);
  for (int y = y0; y < y0 + kMaxBoxHeight; ++y)
    for (int x = x0; x < x0 + kMaxBoxWidth; ++x) image[static_cast<size_t>(y) * width + x] = 255;
  const FloodComponent e = FloodFill(image, width, height, 1).at(0);
  ASSERT_TRUE(BoxFits8(e.x_min, e.x_max, e.y_min, e.y_max, width, height, width));
  Moments m;
  EXPECT_EQ(BoxMoments8(image.data(), width, e.x_min, e.x_max, e.y_min, e.y_max, 1, &m), e.count);
  ExpectMoments(m, e);
}

TEST(BoxMoments, FitsOnlyWhereItsLoadsStayInTheFrame) {
  // 16-byte chunks from x_min: past the width only on rows above the last.
  EXPECT_TRUE(BoxFits8(0, 15, 0, 9, 16, 10, 16));
  EXPECT_TRUE(BoxFits8(10, 12, 0, 8, 20, 10, 20));                // reads into the next row's memory
  EXPECT_FALSE(BoxFits8(10, 12, 0, 9, 20, 10, 20));               // the last row: no read past its width
  EXPECT_FALSE(BoxFits8(10, 12, 0, 9, 20, 10, 64));               // not even with padding between the rows
  EXPECT_TRUE(BoxFits8(30, 50, 0, 8, 60, 10, 64));                // two chunks, the second into the padding
  EXPECT_FALSE(BoxFits8(0, kMaxBoxWidth, 0, 3, 200, 10, 200));    // too wide
  EXPECT_FALSE(BoxFits8(0, 3, 0, kMaxBoxHeight, 200, 200, 200));  // too tall
  EXPECT_FALSE(BoxFits8(5, 4, 0, 3, 200, 10, 200));               // empty
}

}  // namespace
}  // namespace glint::blobs
