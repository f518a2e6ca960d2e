#include "capture/blobs/blob_detector.h"

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "capture/blobs/blob_field.h"
#include "capture/blobs/blob_split.h"
#include "capture/blobs/run_scan.h"
#include "capture/synthetic/renderer.h"
#include "core/error.h"
#include "tests/capture/blobs/flood_fill.h"

namespace glint::capture {
namespace {

using blobs::BlobField;
using blobs::BlobFieldMarker;
using blobs::BlobFieldRig;
using blobs::BlobFieldTruthOptions;

BlobField IsolatedBlobs(int width, int height, int n, uint64_t seed) {
  blobs::BlobFieldOptions o;
  o.width = width;
  o.height = height;
  o.num_blobs = n;
  o.seed = seed;
  return blobs::RenderBlobField(o);
}

blobs::BlobMatch MatchToTruth(const BlobList& found,
                              const std::vector<synthetic::MarkerTruth2D>& truth,
                              double radius = 2.0) {
  return blobs::MatchBlobs(blobs::Centroids(found), truth, radius);
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

TEST(BlobDetector, IsolatedNoisyGaussiansAreFoundWithSubpixelAccuracy) {
  BlobDetector detector{BlobDetectorOptions()};
  std::vector<double> errors;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const BlobField scene = IsolatedBlobs(640, 480, 60, seed);
    const BlobList blobs = detector.Detect(scene.image.View());
    const blobs::BlobMatch m = MatchToTruth(blobs, scene.truth);
    EXPECT_EQ(m.matched, static_cast<int>(scene.truth.size())) << "recall, seed " << seed;
    EXPECT_EQ(m.false_positives, 0) << "seed " << seed;
    EXPECT_FALSE(blobs.cap_hit);
    errors.insert(errors.end(), m.errors.begin(), m.errors.end());
  }
  std::printf("mean centroid error %.4f px over %zu blobs, max %.4f px\n",
              Mean(errors),
              errors.size(),
              *std::max_element(errors.begin(), errors.end()));
  EXPECT_LE(Mean(errors), 0.025);
  EXPECT_LE(*std::max_element(errors.begin(), errors.end()), 0.1);
}

TEST(BlobDetector, WeightedCentroidBeatsBinaryCentroid) {
  // The same detection with the weight forced to 1 (a binary centroid) is clearly worse: evidence that
  // the intensity weighting is what gives the accuracy.
  const BlobField scene = IsolatedBlobs(640, 480, 60, 9);
  BlobDetector detector{BlobDetectorOptions()};
  const blobs::BlobMatch weighted = MatchToTruth(detector.Detect(scene.image.View()), scene.truth);
  Image8 binary = scene.image;
  for (auto& p : binary.pixels) p = p >= 48 ? 48 : 0;  // every bright pixel gets weight 1
  const blobs::BlobMatch flat = MatchToTruth(detector.Detect(binary.View()), scene.truth);
  ASSERT_EQ(flat.matched, weighted.matched);
  std::printf("weighted %.4f px, binary %.4f px\n", Mean(weighted.errors), Mean(flat.errors));
  EXPECT_GT(Mean(flat.errors), 2.0 * Mean(weighted.errors));
}

TEST(BlobDetector, OutputIsDeterministicAndOrderedTopToBottom) {
  const BlobField scene = IsolatedBlobs(640, 480, 40, 3);
  BlobDetector a{BlobDetectorOptions()}, b{BlobDetectorOptions()};
  const BlobList first = a.Detect(scene.image.View());
  a.Detect(IsolatedBlobs(640, 480, 10, 4).image.View());  // scratch reuse must not leak state
  const BlobList again = a.Detect(scene.image.View());
  const BlobList other = b.Detect(scene.image.View());
  ASSERT_EQ(first.blobs.size(), again.blobs.size());
  ASSERT_EQ(first.blobs.size(), other.blobs.size());
  for (size_t i = 0; i < first.blobs.size(); ++i) {
    EXPECT_EQ(first.blobs[i].x, again.blobs[i].x);
    EXPECT_EQ(first.blobs[i].y, other.blobs[i].y);
    if (i > 0) {
      EXPECT_LE(first.blobs[i - 1].y - 4.0, first.blobs[i].y);
    }
  }
}

// Every blob of `found` is the flood fill's component of the same rank: exact centroid, area, peak
// (scaled by `scale` for 16-bit copies) and second moments.
void ExpectFloodFillBlobs(const BlobList& found,
                          const std::vector<blobs::FloodComponent>& expected,
                          int scale,
                          const std::string& what) {
  ASSERT_FALSE(found.cap_hit) << what;
  ASSERT_EQ(found.blobs.size(), expected.size()) << what;
  for (size_t i = 0; i < expected.size(); ++i) {
    const blobs::FloodComponent& e = expected[i];
    EXPECT_NEAR(found.blobs[i].x, static_cast<double>(e.wx) / e.w, 1e-9) << what << " blob " << i;
    EXPECT_NEAR(found.blobs[i].y, static_cast<double>(e.wy) / e.w, 1e-9) << what << " blob " << i;
    EXPECT_EQ(found.blobs[i].area, e.count) << what << " blob " << i;
    EXPECT_EQ(found.blobs[i].peak, scale * e.peak) << what << " blob " << i;
    // The second moments too: the same integer sums give the same roundness, to the bit.
    const Blob2D ref = blobs::BlobFromMoments(static_cast<double>(e.w),
                                              static_cast<double>(e.wx),
                                              static_cast<double>(e.wy),
                                              static_cast<double>(e.wxx),
                                              static_cast<double>(e.wyy),
                                              static_cast<double>(e.wxy));
    if (scale == 1)
      EXPECT_EQ(found.blobs[i].roundness, ref.roundness) << what << " blob " << i;
    else
      EXPECT_NEAR(found.blobs[i].roundness, ref.roundness, 1e-12) << what << " blob " << i;
  }
}

TEST(BlobDetector, CentroidsMatchFloodFillWhereNeighboursShareABox) {
  // Dense random specks and shapes: many components' bounding boxes hold pixels of a neighbour, so
  // the moments come from the box where it holds the component alone and from the runs elsewhere.
  // Both must give every component's exact moments: in a contiguous frame (the scan as one long
  // row, its buffer growing and resuming), in a strided one (row by row), in a 16-bit copy (weights
  // times 4: the same centroids), and with a relative threshold over tiles of random size on a flat
  // background (runs cut at tile edges; a component inside one tile summed by its box, one across
  // tiles by its runs).
  std::mt19937 rng(21);
  BlobDetectorOptions options;
  options.min_area = 1;
  options.min_roundness = 0;
  options.split_touching = false;
  options.threshold = 50;
  options.max_area = 1e9;
  options.max_blobs = 1000000;
  BlobDetectorOptions options16 = options;
  options16.threshold = 4 * 50 - 3;  // v >= 50 <=> 4v >= 197; weight 4v - 196 = 4 (v - 49)
  for (int trial = 0; trial < 60; ++trial) {
    const int width = 40 + static_cast<int>(rng() % 300), height = 20 + static_cast<int>(rng() % 200);
    const std::string what = "trial " + std::to_string(trial);
    std::bernoulli_distribution bright(std::array<double, 3>{0.05, 0.2, 0.35}[trial % 3]);
    std::vector<uint8_t> pixels(static_cast<size_t>(width) * height);
    for (auto& v : pixels) v = static_cast<uint8_t>(bright(rng) ? 50 + rng() % 206 : rng() % 50);
    const std::vector<blobs::FloodComponent> expected = blobs::FloodFill(pixels, width, height, 50);
    const int stride = width + 7;
    std::vector<uint8_t> strided(static_cast<size_t>(stride) * height, 255);
    for (int y = 0; y < height; ++y)
      std::copy_n(&pixels[static_cast<size_t>(y) * width], width, &strided[static_cast<size_t>(y) * stride]);
    BlobDetector detector(options);  // a new one: its run buffer grows from empty
    ExpectFloodFillBlobs(detector.Detect(ImageView8(pixels.data(), width, height, width)), expected, 1, what);
    ExpectFloodFillBlobs(
        detector.Detect(ImageView8(strided.data(), width, height, stride)), expected, 1, what + " strided");
    Image16 deep(width, height, 0);
    for (size_t i = 0; i < pixels.size(); ++i) deep.pixels[i] = static_cast<uint16_t>(4 * pixels[i]);
    ExpectFloodFillBlobs(BlobDetector(options16).Detect(deep.View()), expected, 4, what + " 16-bit");

    // Relative: a flat background of 10 and bright pixels far above it, so every tile's threshold
    // is 10 + 20 and the flood fill at 30 is the reference.
    std::vector<uint8_t> flat(pixels.size());
    for (size_t i = 0; i < pixels.size(); ++i)
      flat[i] = static_cast<uint8_t>(pixels[i] >= 50 ? 200 + pixels[i] % 56 : 10);
    BlobDetectorOptions relative = options;
    relative.relative_threshold = 20;
    relative.background_tile = 16 + static_cast<int>(rng() % 52);  // 16+ samples: none lifted by markers
    ExpectFloodFillBlobs(BlobDetector(relative).Detect(ImageView8(flat.data(), width, height, width)),
                         blobs::FloodFill(flat, width, height, 30),
                         1,
                         what + " relative");
  }
}

TEST(BlobDetector, StrideAndRegionOfInterest) {
  const BlobField scene = IsolatedBlobs(320, 240, 10, 5);
  // Copy into a padded buffer: same blobs.
  const int stride = 320 + 37;
  std::vector<uint8_t> padded(static_cast<size_t>(stride) * 240, 255);
  for (int y = 0; y < 240; ++y) std::copy_n(&scene.image.pixels[y * 320], 320, &padded[y * stride]);
  BlobDetector detector{BlobDetectorOptions()};
  const BlobList plain = detector.Detect(scene.image.View());
  const BlobList strided = detector.Detect(ImageView8(padded.data(), 320, 240, stride));
  ASSERT_EQ(plain.blobs.size(), strided.blobs.size());
  for (size_t i = 0; i < plain.blobs.size(); ++i) EXPECT_EQ(plain.blobs[i].x, strided.blobs[i].x);

  BlobDetectorOptions roi;
  roi.roi_x = 0;
  roi.roi_y = 0;
  roi.roi_width = 160;
  roi.roi_height = 240;
  const BlobList left = BlobDetector(roi).Detect(scene.image.View());
  int expected = 0;
  for (const auto& t : scene.truth) expected += (t.pixel.x() < 150) ? 1 : 0;
  EXPECT_GE(static_cast<int>(left.blobs.size()), expected);
  for (const Blob2D& b : left.blobs) EXPECT_LT(b.x, 160.0);
}

// Two blobs of sigma 1.5 px, `separation` px apart, on one row.
BlobField TouchingPair(double separation) {
  const Rig rig = BlobFieldRig(200, 100);
  std::vector<std::optional<Eigen::Vector3d>> markers = {BlobFieldMarker(rig, 100.3 - separation / 2, 50.2, 1.5),
                                                         BlobFieldMarker(rig, 100.3 + separation / 2, 50.2, 1.5)};
  synthetic::RenderNoiseOptions noise;
  noise.read_noise = 1.0;
  BlobField scene;
  synthetic::FrameRenderer(BlobFieldTruthOptions(200.0, 8.0), noise, rig)
      .Render(0, 0, markers, &scene.image, &scene.truth);
  return scene;
}

TEST(BlobDetector, TouchingMarkersAreSplit) {
  const BlobField scene = TouchingPair(5.5);
  BlobDetector detector{BlobDetectorOptions()};
  BlobDetectionStats stats;
  const BlobList blobs = detector.Detect(scene.image.View(), &stats);
  ASSERT_EQ(blobs.blobs.size(), 2u);
  EXPECT_EQ(stats.split, 1);
  for (const Blob2D& b : blobs.blobs) EXPECT_TRUE(b.flags & Blob2D::kSplit);
  const blobs::BlobMatch m = MatchToTruth(blobs, scene.truth, 1.0);
  EXPECT_EQ(m.matched, 2);
  EXPECT_LT(Mean(m.errors), 0.3);

  BlobDetectorOptions no_split;
  no_split.split_touching = false;
  no_split.min_roundness = 0.0;
  EXPECT_EQ(BlobDetector(no_split).Detect(scene.image.View()).blobs.size(), 1u);
}

// A frame that fills the run buffer (max_runs) still reports every blob finished above the point where
// the scan stopped, including those after a split pair (the split once ended the collection there).
TEST(BlobDetector, AFrameThatReachesMaxRunsKeepsTheBlobsAfterASplitPair) {
  const BlobField pair = TouchingPair(5.5);
  Image8 image(640, 480, 0);
  for (int y = 0; y < pair.image.height; ++y)
    for (int x = 0; x < pair.image.width; ++x) image.At(x, y) = pair.image.At(x, y);
  for (int k = 0; k < 3; ++k)  // three 3x3 squares below the pair
    for (int y = 150 + 50 * k; y < 153 + 50 * k; ++y)
      for (int x = 300; x < 303; ++x) image.At(x, y) = 200;
  for (int y = 400; y < 480; y += 2)  // lone pixels at the bottom (too small for blobs): 320 runs a row
    for (int x = 0; x < 640; x += 2) image.At(x, y) = 255;
  BlobDetectorOptions options;
  options.max_runs = 2000;
  BlobDetectionStats stats;
  const BlobList found = BlobDetector(options).Detect(image.View(), &stats);
  EXPECT_TRUE(found.cap_hit);
  EXPECT_EQ(stats.split, 1);
  ASSERT_EQ(found.blobs.size(), 5u);
  for (int i = 0; i < 2; ++i) EXPECT_TRUE(found.blobs[i].flags & Blob2D::kSplit);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(found.blobs[2 + k].x, 301.0, 1e-9) << k;
    EXPECT_NEAR(found.blobs[2 + k].y, 151.0 + 50 * k, 1e-9) << k;
  }
}

TEST(BlobDetector, OneElongatedBlobIsNotSplit) {
  // A single marker (one maximum) must stay whole even when elongated by motion blur.
  Image8 image(100, 60, 5);
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 100; ++x) {
      const double dx = (x - 50.0) / 6.0, dy = (y - 30.0) / 1.8;
      image.At(x, y) = static_cast<uint8_t>(5 + 200 * std::exp(-0.5 * (dx * dx + dy * dy)));
    }
  BlobDetectorOptions options;
  options.min_roundness = 0.1;
  BlobDetectionStats stats;
  const BlobList blobs = BlobDetector(options).Detect(image.View(), &stats);
  ASSERT_EQ(blobs.blobs.size(), 1u);
  EXPECT_EQ(stats.split, 0);
  EXPECT_NEAR(blobs.blobs[0].x, 50.0, 0.01);
  EXPECT_NEAR(blobs.blobs[0].y, 30.0, 0.01);
}

TEST(BlobDetector, StaticReflectionMaskHidesReflectionsOnly) {
  const Rig rig = BlobFieldRig(640, 480);
  synthetic::RenderTruthOptions truth = BlobFieldTruthOptions(190.0, 6.0);
  truth.reflections = {{0, 100.0, 100.0, 3.0, 300.0}, {0, 500.0, 400.0, 2.0, 150.0}};
  synthetic::RenderNoiseOptions noise;
  synthetic::FrameRenderer renderer(truth, noise, rig);
  Image8 empty_frame, frame;
  renderer.Render(0, 0, {}, &empty_frame);
  std::vector<synthetic::MarkerTruth2D> truth2d;
  renderer.Render(
      0, 1, {BlobFieldMarker(rig, 300.2, 200.7, 2.0), BlobFieldMarker(rig, 103.0, 300.0, 2.0)}, &frame, &truth2d);

  BlobDetector detector{BlobDetectorOptions()};
  EXPECT_EQ(detector.Detect(frame.View()).blobs.size(), 4u);
  detector.LearnMask(empty_frame.View());
  EXPECT_GT(detector.MaskedPixels(), 0);
  BlobDetectionStats stats;
  const BlobList blobs = detector.Detect(frame.View(), &stats);
  ASSERT_EQ(blobs.blobs.size(), 2u);
  EXPECT_EQ(stats.rejected, 2);
  EXPECT_EQ(MatchToTruth(blobs, truth2d).matched, 2);
  detector.ClearMask();
  EXPECT_EQ(detector.Detect(frame.View()).blobs.size(), 4u);
}

TEST(BlobDetector, RelativeThresholdCopesWithUnevenLighting) {
  BlobField scene = IsolatedBlobs(640, 480, 30, 6);
  // A background ramp from 0 to 90 DN across the image: an absolute threshold of 48 floods half of it.
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const int v = scene.image.At(x, y) + x * 90 / 640;
      scene.image.At(x, y) = static_cast<uint8_t>(std::min(v, 255));
    }
  BlobDetectorOptions absolute;
  const blobs::BlobMatch flooded = MatchToTruth(BlobDetector(absolute).Detect(scene.image.View()), scene.truth);
  EXPECT_LT(flooded.matched, 30);
  BlobDetectorOptions relative;
  relative.relative_threshold = 40;
  const blobs::BlobMatch m = MatchToTruth(BlobDetector(relative).Detect(scene.image.View()), scene.truth);
  EXPECT_EQ(m.matched, 30);
  EXPECT_EQ(m.false_positives, 0);
  EXPECT_LT(Mean(m.errors), 0.05);
}

TEST(BlobDetector, SixteenBitFramesGiveTheSameCentroids) {
  const BlobField scene = IsolatedBlobs(640, 480, 30, 7);
  Image16 deep(640, 480);
  for (size_t i = 0; i < deep.pixels.size(); ++i) deep.pixels[i] = static_cast<uint16_t>(scene.image.pixels[i] * 4);
  BlobDetectorOptions o8, o16;
  o16.bit_depth = 10;
  o16.threshold = o8.threshold * 4 - 3;  // the same set of pixels, weights scaled by 4
  const BlobList a = BlobDetector(o8).Detect(scene.image.View());
  const BlobList b = BlobDetector(o16).Detect(deep.View());
  ASSERT_EQ(a.blobs.size(), b.blobs.size());
  for (size_t i = 0; i < a.blobs.size(); ++i) {
    EXPECT_NEAR(a.blobs[i].x, b.blobs[i].x, 1e-9);
    EXPECT_NEAR(a.blobs[i].y, b.blobs[i].y, 1e-9);
  }
  // Values above the stated bit depth are counted, clamped, and do not crash.
  deep.At(10, 10) = 65535;
  BlobDetectionStats stats;
  BlobDetector(o16).Detect(deep.View(), &stats);
  EXPECT_EQ(stats.invalid_pixels, 1);
}

TEST(BlobDetector, HugeSixteenBitComponentIsSummedWithoutOverflow) {
  // One row of 2^18 bright 16-bit pixels: Σw·x² is about 4e20, past 2^64, so the integer sums would
  // wrap; the detector must see that and sum this component in floating point instead.
  Image16 line(1 << 18, 1, 60000);
  BlobDetectorOptions o;
  o.threshold = 500;
  o.max_area = 1e6;
  o.min_roundness = 0.0;
  o.split_touching = false;
  const BlobList blobs = BlobDetector(o).Detect(line.View());
  ASSERT_EQ(blobs.blobs.size(), 1u);
  const Blob2D& b = blobs.blobs[0];
  EXPECT_NEAR(b.x, ((1 << 18) - 1) / 2.0, 1e-6);
  EXPECT_EQ(b.y, 0.0);
  EXPECT_EQ(b.area, 1 << 18);
  // A line: minor/major = sqrt((1/12) / ((2^36 - 1)/12)) = 2^-18.
  EXPECT_NEAR(b.roundness, 1.0 / (1 << 18), 1e-8);

  // Pixels above the bit depth are counted on this path too.
  o.bit_depth = 12;
  BlobDetectionStats stats;
  BlobDetector(o).Detect(line.View(), &stats);
  EXPECT_EQ(stats.invalid_pixels, 1 << 18);
}

TEST(BlobDetector, AComponentOpenAcrossManyBandsLeavesTheOthersSummedOnce) {
  // A bright column down the whole frame stays open through every band of rows; the markers beside
  // it close band after band. Each must be summed exactly once: its invalid 16-bit pixel counted
  // once, and its centroid that of the flood fill.
  Image16 frame(64, 1000, 0);
  for (int y = 0; y < 1000; ++y) frame.At(0, y) = 100;
  for (int y = 3; y < 1000; y += 40)
    for (int dy = 0; dy < 3; ++dy)
      for (int dx = 0; dx < 3; ++dx) frame.At(10 + dx, y + dy) = 300;
  frame.At(11, 4) = 2000;  // above 10 bits: clamped to 1023 and counted
  BlobDetectorOptions o;
  o.bit_depth = 10;
  o.threshold = 50;
  o.max_area = 1e6;
  o.min_roundness = 0.0;
  o.split_touching = false;
  BlobDetectionStats stats;
  const BlobList found = BlobDetector(o).Detect(frame.View(), &stats);
  EXPECT_EQ(stats.invalid_pixels, 1);
  ASSERT_EQ(found.blobs.size(), 26u);  // the column, then 25 markers
  EXPECT_EQ(found.blobs[0].area, 1000);
  for (size_t i = 1; i < found.blobs.size(); ++i) {
    EXPECT_EQ(found.blobs[i].area, 9);
    EXPECT_NEAR(found.blobs[i].x, 11.0, i == 1 ? 0.2 : 1e-12) << i;  // the first holds the clamped pixel
    EXPECT_NEAR(found.blobs[i].y, 3 + 40.0 * (i - 1) + 1, i == 1 ? 0.2 : 1e-12);
  }
}

TEST(BlobDetector, FloodedAndSaturatedFramesAreBoundedAndFlagged) {
  // Speckle: every other pixel bright, a worst case for run count.
  Image8 speckle(640, 480, 0);
  for (int y = 0; y < 480; ++y)
    for (int x = (y & 1); x < 640; x += 2) speckle.At(x, y) = 255;
  BlobDetectorOptions options;
  options.max_runs = 10000;
  const BlobList s = BlobDetector(options).Detect(speckle.View());
  EXPECT_TRUE(s.cap_hit);

  // Many small blobs: the blob cap.
  options = BlobDetectorOptions();
  options.max_blobs = 50;
  options.min_area = 1;
  Image8 dots(640, 480, 0);
  for (int y = 2; y < 480; y += 6)
    for (int x = 2; x < 640; x += 6) dots.At(x, y) = 200;
  const BlobList d = BlobDetector(options).Detect(dots.View());
  EXPECT_TRUE(d.cap_hit);
  EXPECT_EQ(d.blobs.size(), 50u);

  // All white: one huge component, rejected by max_area; nothing crashes.
  Image8 white(640, 480, 255);
  BlobDetectionStats stats;
  const BlobList w = BlobDetector(BlobDetectorOptions()).Detect(white.View(), &stats);
  EXPECT_TRUE(w.blobs.empty());
  EXPECT_EQ(stats.components, 1);
  EXPECT_EQ(stats.rejected, 1);
}

TEST(BlobDetector, BadInputGivesClearErrors) {
  BlobDetector detector{BlobDetectorOptions()};
  EXPECT_TRUE(detector.Detect(ImageView8()).blobs.empty());
  std::vector<uint8_t> buf(100, 0);
  ImageView8 bad;
  bad.data = buf.data();
  bad.width = 20;
  bad.height = 5;
  bad.stride_bytes = 10;  // smaller than a row
  EXPECT_THROW(detector.Detect(bad), Error);
  bad.data = nullptr;
  bad.stride_bytes = 20;
  EXPECT_THROW(detector.Detect(bad), Error);
  BlobDetectorOptions o;
  o.threshold = 0;
  EXPECT_THROW(BlobDetector{o}, Error);
  o = BlobDetectorOptions();
  o.min_area = 10;
  o.max_area = 5;
  EXPECT_NE(o.Check().find("min_area"), std::string::npos);
}

// Scalar reference for ScanRow.
template <typename T>
std::vector<blobs::Run> ReferenceRuns(const std::vector<T>& row, int begin, int end, T threshold) {
  std::vector<blobs::Run> runs;
  for (int x = begin; x < end;) {
    if (row[x] < threshold) {
      ++x;
      continue;
    }
    const int start = x;
    while (x < end && row[x] >= threshold) ++x;
    runs.push_back({0, start, x});
  }
  return runs;
}

template <typename T>
void ExpectScanMatchesReference(uint32_t seed, blobs::ScanPath path = blobs::ScanPath::kSse2) {
  std::mt19937 rng(seed);
  for (int trial = 0; trial < 300; ++trial) {
    const int width = 1 + static_cast<int>(rng() % 300);
    // Sparse, dense and run-heavy rows: bright probability from 1 % to 90 %.
    const double p = std::array<double, 4>{0.01, 0.2, 0.5, 0.9}[trial % 4];
    std::vector<T> row(width);
    std::bernoulli_distribution bright(p);
    for (auto& v : row) v = static_cast<T>(bright(rng) ? 50 + rng() % 100 : rng() % 50);
    const int begin = static_cast<int>(rng() % width);
    const int end = begin + static_cast<int>(rng() % (width - begin + 1));
    std::vector<blobs::Run> runs;
    ASSERT_TRUE(blobs::ScanRow<T>(row.data(), 0, begin, end, 50, 1 << 20, &runs, path));
    const auto expected = ReferenceRuns<T>(row, begin, end, 50);
    ASSERT_EQ(runs.size(), expected.size()) << "width " << width << " begin " << begin << " end " << end;
    for (size_t i = 0; i < runs.size(); ++i) {
      EXPECT_EQ(runs[i].x0, expected[i].x0);
      EXPECT_EQ(runs[i].x1, expected[i].x1);
    }
    if (expected.size() > 1) {
      std::vector<blobs::Run> capped;
      EXPECT_FALSE(blobs::ScanRow<T>(row.data(), 0, begin, end, 50, 1, &capped, path));
      EXPECT_EQ(capped.size(), 1u);
    }
  }
}

TEST(RunScan, ScanRowMatchesScalarReference) {
  ExpectScanMatchesReference<uint8_t>(1);
  ExpectScanMatchesReference<uint16_t>(2);
}

// The AVX2 first pass, where this CPU has it, on the same rows (and on long rows of many pieces).
TEST(RunScan, Avx2ScanMatchesScalarReference) {
  if (!blobs::CpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2";
  ASSERT_EQ(blobs::ChooseScanPath(true), blobs::ScanPath::kAvx2);
  ExpectScanMatchesReference<uint8_t>(1, blobs::ScanPath::kAvx2);
  ExpectScanMatchesReference<uint8_t>(3, blobs::ScanPath::kAvx2);
  std::mt19937 rng(4);
  for (int trial = 0; trial < 40; ++trial) {
    // 1-40 pieces of kPieceBlocks blocks; bright runs sparse, crossing block and piece edges.
    const int width = 1 + static_cast<int>(rng() % (40 * 128 * blobs::kPieceBlocks));
    std::vector<uint8_t> row(width, 10);
    for (int k = 0; k < 50; ++k) {
      const int x0 = static_cast<int>(rng() % width), len = 1 + static_cast<int>(rng() % 300);
      for (int x = x0; x < std::min(width, x0 + len); ++x) row[x] = static_cast<uint8_t>(50 + rng() % 200);
    }
    for (const blobs::ScanPath path : {blobs::ScanPath::kSse2, blobs::ScanPath::kAvx2}) {
      std::vector<blobs::Run> runs;
      ASSERT_TRUE(blobs::ScanRow<uint8_t>(row.data(), 0, 0, width, 50, 1 << 20, &runs, path));
      const auto expected = ReferenceRuns<uint8_t>(row, 0, width, 50);
      ASSERT_EQ(runs.size(), expected.size()) << blobs::ScanPathName(path) << " width " << width;
      for (size_t i = 0; i < runs.size(); ++i) {
        EXPECT_EQ(runs[i].x0, expected[i].x0);
        EXPECT_EQ(runs[i].x1, expected[i].x1);
      }
    }
  }
}

TEST(RunScan, DividerMatchesDivision) {
  std::mt19937 rng(6);
  std::vector<int> divisors = {1, 2, 3, 7, 64, 639, 640, 641, 1280, 2047, 2048, 2049, 8191, 65535, 1 << 30, INT_MAX};
  for (int k = 0; k < 200; ++k) divisors.push_back(1 + static_cast<int>(rng() % 100000));
  for (const int d : divisors) {
    const blobs::Divider div(d);
    std::vector<int> values = {0, 1, d - 1, d, INT_MAX, INT_MAX - 1};
    if (d < INT_MAX) values.push_back(d + 1);  // INT_MAX + 1 would overflow
    for (int m : {1, 2, 1000, 1 << 20})
      if (static_cast<int64_t>(d) * m <= INT_MAX) {
        values.push_back(d * m);
        values.push_back(d * m - 1);
      }
    for (int k = 0; k < 200; ++k) values.push_back(static_cast<int>(rng() & 0x7FFFFFFF));
    for (const int a : values)
      if (a >= 0) ASSERT_EQ(div(a), a / d) << a << " / " << d;
  }
}

TEST(RunScan, RunsAcrossChunkBoundariesAndRowEnds) {
  std::vector<uint8_t> row(200, 0);
  for (int x = 60; x < 140; ++x) row[x] = 255;  // spans chunks 0..2
  row[199] = 255;                               // ends at the row end
  std::vector<blobs::Run> runs;
  ASSERT_TRUE(blobs::ScanRow<uint8_t>(row.data(), 3, 0, 200, 1, 100, &runs));
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].x0, 60);
  EXPECT_EQ(runs[0].x1, 140);
  EXPECT_EQ(runs[0].y, 3);
  EXPECT_EQ(runs[1].x0, 199);
  EXPECT_EQ(runs[1].x1, 200);
}

TEST(RunScan, RunMomentsMatchScalarSums) {
  std::mt19937 rng(9);
  std::vector<uint8_t> row(200);
  for (auto& v : row) v = static_cast<uint8_t>(60 + rng() % 196);
  for (int x0 = 0; x0 < 120; x0 += 7) {
    for (int len = 1; len <= 70; len += 3) {
      const int x1 = std::min(x0 + len, 200);
      for (int readable_end : {200, x1}) {  // a buffer that ends right after the run: no over-read
        const blobs::RunSums s = blobs::RunMoments8(row.data(), x0, x1, readable_end, 50);
        int64_t ew = 0, ewx = 0, ewxx = 0;
        int epeak = 0;
        for (int x = x0; x < x1; ++x) {
          const int64_t w = row[x] - 50 + 1, dx = x - x0;
          ew += w;
          ewx += w * dx;
          ewxx += w * dx * dx;
          epeak = std::max<int>(epeak, row[x]);
        }
        EXPECT_EQ(static_cast<int64_t>(s.w), ew);
        EXPECT_EQ(static_cast<int64_t>(s.wdx), ewx);
        EXPECT_EQ(static_cast<int64_t>(s.wdx2), ewxx);
        EXPECT_EQ(s.peak, epeak);
      }
    }
  }
}

TEST(RunScan, SumPixelsMatchesScalarSum) {
  std::mt19937 rng(5);
  std::vector<uint8_t> buf(333 * 17);
  for (auto& b : buf) b = static_cast<uint8_t>(rng());
  uint64_t expected = 0;
  for (int y = 0; y < 17; ++y)
    for (int x = 0; x < 301; ++x) expected += buf[y * 333 + x];
  EXPECT_EQ(blobs::SumPixels(buf.data(), 301, 17, 333), expected);
  if (blobs::CpuHasAvx2()) EXPECT_EQ(blobs::SumPixels(buf.data(), 301, 17, 333, blobs::ScanPath::kAvx2), expected);
}

void ExpectSameBlobs(const BlobList& a, const BlobList& b, const std::string& what) {
  ASSERT_EQ(a.blobs.size(), b.blobs.size()) << what;
  EXPECT_EQ(a.cap_hit, b.cap_hit) << what;
  for (size_t i = 0; i < a.blobs.size(); ++i) {
    const Blob2D &p = a.blobs[i], &q = b.blobs[i];
    EXPECT_TRUE(p.x == q.x && p.y == q.y && p.area == q.area && p.peak == q.peak && p.sum == q.sum &&
                p.roundness == q.roundness && p.flags == q.flags)
        << what << ", blob " << i << ": (" << p.x << ", " << p.y << ") against (" << q.x << ", " << q.y << ")";
  }
}

// The detector with the AVX2 scan and with the SSE2 one on the same frames: blob for blob, bit for
// bit. Frame widths that are and are not multiples of a block, frames of many pieces, crowded
// frames, a region of interest, a stride, a flooded frame that hits max_runs.
TEST(BlobDetector, Avx2AndSse2ScansGiveTheSameBlobs) {
  if (!blobs::CpuHasAvx2()) GTEST_SKIP() << "this CPU has no AVX2";
  BlobDetectorOptions o;
  o.allow_avx2 = false;
  BlobDetector sse2(o);
  o.allow_avx2 = true;
  BlobDetector avx2(o);
  int compared = 0;
  for (const auto& [w, h, n] : std::vector<std::array<int, 3>>{
           {640, 480, 60}, {1280, 1024, 200}, {2048, 1536, 60}, {333, 211, 40}, {129, 97, 10}, {64, 64, 3}}) {
    for (uint64_t seed = 1; seed <= 2; ++seed) {
      const BlobField scene = IsolatedBlobs(w, h, n, seed);
      const std::string what = std::to_string(w) + "x" + std::to_string(h) + " seed " + std::to_string(seed);
      const BlobList a = sse2.Detect(scene.image.View()), b = avx2.Detect(scene.image.View());
      EXPECT_GE(a.blobs.size(), static_cast<size_t>(n) / 2) << what;
      ExpectSameBlobs(a, b, what);
      compared += static_cast<int>(a.blobs.size());
      // A region of interest and a stride (rows of the frame seen inside a wider buffer).
      BlobDetectorOptions roi = o;
      roi.roi_x = 37;
      roi.roi_y = 11;
      roi.roi_width = w / 2;
      roi.roi_height = h / 2;
      BlobDetector roi_avx2(roi);
      roi.allow_avx2 = false;
      BlobDetector roi_sse2(roi);
      ExpectSameBlobs(roi_sse2.Detect(scene.image.View()), roi_avx2.Detect(scene.image.View()), what + " roi");
      const ImageView8 strided(scene.image.pixels.data(), w / 2, h, w);
      ExpectSameBlobs(sse2.Detect(strided), avx2.Detect(strided), what + " stride");
    }
  }
  EXPECT_GT(compared, 500);
  Image8 flooded(700, 300, 0);
  std::mt19937 rng(8);
  for (auto& v : flooded.pixels) v = static_cast<uint8_t>(rng() % 2 ? 200 : 0);
  BlobDetectorOptions few = o;
  few.max_runs = 5000;
  BlobDetector few_avx2(few);
  few.allow_avx2 = false;
  BlobDetector few_sse2(few);
  const BlobList a = few_sse2.Detect(flooded.View()), b = few_avx2.Detect(flooded.View());
  EXPECT_TRUE(a.cap_hit);
  ExpectSameBlobs(a, b, "flooded");
}

}  // namespace
}  // namespace glint::capture
