#include "capture/blobs/components.h"

#include <algorithm>
#include <array>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "capture/blobs/run_scan.h"

namespace glint::blobs {
namespace {

// A reference component: 8-connected flood fill of the bright pixels, first pixel in raster order.
struct RefComponent {
  uint64_t w = 0, wx = 0, wy = 0, wxx = 0, wyy = 0, wxy = 0;
  int count = 0, peak = 0;
  int x_min = 1 << 30, x_max = -1, y_min = 1 << 30, y_max = -1;
};

std::vector<RefComponent> FloodFill(const std::vector<uint8_t>& image, int width, int height, int threshold) {
  std::vector<int> label(image.size(), -1);
  std::vector<RefComponent> out;
  std::vector<int> stack;
  for (int start = 0; start < width * height; ++start) {
    if (image[start] < threshold || label[start] >= 0) continue;
    RefComponent c;
    const int id = static_cast<int>(out.size());
    label[start] = id;
    stack.assign(1, start);
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      const int x = i % width, y = i / width;
      const uint64_t w = image[i] - threshold + 1, ux = x, uy = y;
      c.w += w;
      c.wx += w * ux;
      c.wy += w * uy;
      c.wxx += w * ux * ux;
      c.wyy += w * uy * uy;
      c.wxy += w * ux * uy;
      ++c.count;
      c.peak = std::max<int>(c.peak, image[i]);
      c.x_min = std::min(c.x_min, x);
      c.x_max = std::max(c.x_max, x);
      c.y_min = std::min(c.y_min, y);
      c.y_max = std::max(c.y_max, y);
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= width || yy >= height) continue;
          const int j = yy * width + xx;
          if (image[j] >= threshold && label[j] < 0) {
            label[j] = id;
            stack.push_back(j);
          }
        }
    }
    out.push_back(c);
  }
  return out;
}

// Runs of every row, each added with its sums; with `cut` a run is added as two pieces, the second
// starting where the first ends (as at a tile edge).
void Build(const std::vector<uint8_t>& image, int width, int height, int threshold, bool cut,
           ComponentBuilder* builder) {
  builder->Reset(1 << 20, width);
  for (int y = 0; y < height; ++y) {
    const uint8_t* row = image.data() + static_cast<size_t>(y) * width;
    const auto add = [&](int x0, int x1) {
      ASSERT_TRUE(builder->Add(y, x0, x1, RunMoments8(row, x0, x1, width, static_cast<uint8_t>(threshold)), false));
    };
    ForEachRun<uint8_t>(row, 0, width, static_cast<uint8_t>(threshold), [&](int x0, int x1) {
      if (cut && x1 - x0 >= 2) {
        add(x0, x0 + (x1 - x0) / 2);
        add(x0 + (x1 - x0) / 2, x1);
      } else {
        add(x0, x1);
      }
      return true;
    });
  }
  builder->Finish();
}

void ExpectSameComponents(const std::vector<uint8_t>& image, int width, int height, int threshold, bool cut) {
  const std::vector<RefComponent> expected = FloodFill(image, width, height, threshold);
  ComponentBuilder builder;
  Build(image, width, height, threshold, cut, &builder);
  std::vector<Component> live;
  for (const Component& c : builder.components())
    if (c.alive) live.push_back(c);
  ASSERT_EQ(live.size(), expected.size());
  for (size_t i = 0; i < live.size(); ++i) {
    const Component& c = live[i];
    const RefComponent& e = expected[i];
    EXPECT_EQ(c.count, e.count) << "component " << i;
    EXPECT_EQ(c.w, e.w);
    EXPECT_EQ(c.wx, e.wx);
    EXPECT_EQ(c.wy, e.wy);
    EXPECT_EQ(c.wxx, e.wxx);
    EXPECT_EQ(c.wyy, e.wyy);
    EXPECT_EQ(c.wxy, e.wxy);
    EXPECT_EQ(c.peak, e.peak);
    EXPECT_EQ(c.x_min, e.x_min);
    EXPECT_EQ(c.x_max, e.x_max);
    EXPECT_EQ(c.y_min, e.y_min);
    EXPECT_EQ(c.y_max, e.y_max);
    // The chain holds exactly the component's pixels.
    int chained = 0;
    for (int r = c.first_run; r >= 0; r = builder.runs()[r].next) chained += builder.runs()[r].x1 - builder.runs()[r].x0;
    EXPECT_EQ(chained, c.count);
  }
}

TEST(ComponentBuilder, MatchesFloodFillOnRandomImages) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    const int width = 1 + static_cast<int>(rng() % 90), height = 1 + static_cast<int>(rng() % 40);
    // From sparse specks to nearly full frames: U shapes, spirals of merges, diagonal contacts.
    const double p = std::array<double, 5>{0.05, 0.3, 0.45, 0.6, 0.9}[trial % 5];
    std::bernoulli_distribution bright(p);
    std::vector<uint8_t> image(static_cast<size_t>(width) * height);
    for (auto& v : image) v = static_cast<uint8_t>(bright(rng) ? 50 + rng() % 206 : rng() % 50);
    ExpectSameComponents(image, width, height, 50, trial % 2 == 1);
  }
}

TEST(ComponentBuilder, MergesAUShapeAndAComb) {
  // Arms that meet only at the bottom: the later component is folded into the earlier one.
  const int W = 12, H = 6;
  const char* rows[H] = {"#..#..#..#..", "#..#..#..#..", "#..#..#..#..", "#..#..#..#..", "##########..", "..........##"};
  std::vector<uint8_t> image;
  for (const char* r : rows)
    for (int x = 0; x < W; ++x) image.push_back(r[x] == '#' ? 200 : 0);
  ExpectSameComponents(image, W, H, 50, false);
  ComponentBuilder builder;
  Build(image, W, H, 50, false, &builder);
  int alive = 0;
  for (const Component& c : builder.components()) alive += c.alive;
  EXPECT_EQ(alive, 1);  // the last row touches the bar diagonally
}

TEST(ComponentBuilder, RunCapStopsAdding) {
  ComponentBuilder builder;
  builder.Reset(3, 100);
  RunSums s;
  s.w = 1;
  EXPECT_TRUE(builder.Add(0, 0, 1, s, false));
  EXPECT_TRUE(builder.Add(0, 5, 6, s, false));
  EXPECT_TRUE(builder.Add(1, 0, 1, s, false));
  EXPECT_FALSE(builder.Add(1, 5, 6, s, false));
  EXPECT_EQ(builder.num_runs(), 3);
}

TEST(ComponentBuilder, OverflowBoundIsConservative) {
  Component small;
  small.count = 5000;
  small.x_max = 8191;
  small.y_max = 8191;
  EXPECT_FALSE(MomentsMayOverflow(small, 65535));  // 5000 · 65535 · 8192² ≈ 2.2e16
  Component huge = small;
  huge.count = 1 << 24;
  EXPECT_TRUE(MomentsMayOverflow(huge, 65535));  // ≈ 7.4e19 could pass 2^63
}

}  // namespace
}  // namespace glint::blobs
