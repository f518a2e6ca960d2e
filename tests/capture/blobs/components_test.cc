#include "capture/blobs/components.h"

#include <algorithm>
#include <array>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "capture/blobs/run_scan.h"
#include "tests/capture/blobs/flood_fill.h"

namespace glint::blobs {
namespace {

// Runs of every row; with `cut` a run is given as two pieces, the second starting where the first
// ends (as at a tile edge).
std::vector<Run> Runs(const std::vector<uint8_t>& image, int width, int height, int threshold, bool cut) {
  std::vector<Run> runs;
  for (int y = 0; y < height; ++y) {
    const uint8_t* row = image.data() + static_cast<size_t>(y) * width;
    ForEachRun<uint8_t>(row, 0, width, static_cast<uint8_t>(threshold), [&](int x0, int x1) {
      if (cut && x1 - x0 >= 2) {
        runs.push_back({y, x0, x0 + (x1 - x0) / 2});
        runs.push_back({y, x0 + (x1 - x0) / 2, x1});
      } else {
        runs.push_back({y, x0, x1});
      }
      return true;
    });
  }
  return runs;
}

std::vector<Component> Alive(const ComponentBuilder& builder) {
  std::vector<Component> live;
  for (int i = 0; i < builder.num_components(); ++i)
    if (builder.component(i).alive) live.push_back(builder.component(i));
  return live;
}

void ExpectSameComponents(
    const std::vector<uint8_t>& image, int width, int height, int threshold, bool cut, ComponentBuilder& builder) {
  const std::vector<FloodComponent> expected = FloodFill(image, width, height, threshold);
  const std::vector<Run> runs = Runs(image, width, height, threshold, cut);
  // In two parts, as the detector labels a band of rows at a time.
  builder.Begin(width);
  const int half = static_cast<int>(runs.size()) / 2;
  builder.Label(runs.data(), 0, half);
  builder.Label(runs.data(), half, static_cast<int>(runs.size()));
  const std::vector<Component> live = Alive(builder);
  ASSERT_EQ(live.size(), expected.size());
  for (size_t i = 0; i < live.size(); ++i) {
    const Component& c = live[i];
    const FloodComponent& e = expected[i];
    EXPECT_EQ(c.count, e.count) << "component " << i;
    EXPECT_EQ(c.x_min, e.x_min);
    EXPECT_EQ(c.x_max, e.x_max);
    EXPECT_EQ(c.y_min, e.y_min);
    EXPECT_EQ(c.y_max, e.y_max);
    EXPECT_FALSE(c.masked);
    // The chain holds exactly the component's pixels.
    int chained = 0;
    for (int r = c.first_run; r >= 0; r = builder.next(r)) chained += runs[r].x1 - runs[r].x0;
    EXPECT_EQ(chained, c.count);
  }
}

TEST(ComponentBuilder, MatchesFloodFillOnRandomImages) {
  std::mt19937 rng(11);
  ComponentBuilder builder;
  for (int trial = 0; trial < 200; ++trial) {
    const int width = 1 + static_cast<int>(rng() % 90), height = 1 + static_cast<int>(rng() % 40);
    // From sparse specks to nearly full frames: U shapes, spirals of merges, diagonal contacts.
    const double p = std::array<double, 5>{0.05, 0.3, 0.45, 0.6, 0.9}[trial % 5];
    std::bernoulli_distribution bright(p);
    std::vector<uint8_t> image(static_cast<size_t>(width) * height);
    for (auto& v : image) v = static_cast<uint8_t>(bright(rng) ? 50 + rng() % 206 : rng() % 50);
    ExpectSameComponents(image, width, height, 50, trial % 2 == 1, builder);  // one builder: reuse
  }
}

TEST(ComponentBuilder, MergesAUShapeAndAComb) {
  // Arms that meet only at the bottom: the later component is folded into the earlier one.
  const int W = 12, H = 6;
  const char* rows[H] = {
      "#..#..#..#..", "#..#..#..#..", "#..#..#..#..", "#..#..#..#..", "##########..", "..........##"};
  std::vector<uint8_t> image;
  for (const char* r : rows)
    for (int x = 0; x < W; ++x) image.push_back(r[x] == '#' ? 200 : 0);
  ComponentBuilder builder;
  ExpectSameComponents(image, W, H, 50, false, builder);
  EXPECT_EQ(Alive(builder).size(), 1u);  // the last row touches the bar diagonally
}

TEST(ComponentBuilder, AMaskedRunMarksItsWholeComponent) {
  // Two arms, the right one masked at its top, merged by the bar below: the merged component is
  // masked; the separate speck is not.
  const std::vector<blobs::Run> runs = {{0, 0, 1}, {0, 3, 4}, {1, 0, 4}, {5, 8, 9}};
  const uint8_t masked[] = {0, 1, 0, 0};
  ComponentBuilder builder;
  builder.Begin(10);
  builder.Label(runs.data(), 0, 4, masked);
  const std::vector<Component> live = Alive(builder);
  ASSERT_EQ(live.size(), 2u);
  EXPECT_TRUE(live[0].masked);
  EXPECT_EQ(live[0].count, 6);
  EXPECT_FALSE(live[1].masked);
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
