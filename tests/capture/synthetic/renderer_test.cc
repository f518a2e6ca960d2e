#include "capture/synthetic/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "capture/synthetic/rig_layouts.h"
#include "core/error.h"
#include "core/options.h"

namespace glint::synthetic {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using Markers = std::vector<std::optional<Vector3d>>;

// Intensity-weighted centroid in a window around `around`, background removed: the weight of a pixel is
// its value above background + threshold (pixels below get none).
Vector2d MeasureCentroid(const Image8& image, const Vector2d& around, int half, double background, double threshold) {
  const int cx = static_cast<int>(std::lround(around.x())), cy = static_cast<int>(std::lround(around.y()));
  double sw = 0, sx = 0, sy = 0;
  for (int y = std::max(0, cy - half); y <= std::min(image.height - 1, cy + half); ++y)
    for (int x = std::max(0, cx - half); x <= std::min(image.width - 1, cx + half); ++x) {
      const double w = image.At(x, y) - background - threshold;
      if (w <= 0) continue;
      sw += w;
      sx += w * x;
      sy += w * y;
    }
  return sw > 0 ? Vector2d(sx / sw, sy / sw) : Vector2d(-1e9, -1e9);
}

int MaxInWindow(const Image8& image, const Vector2d& around, int half) {
  const int cx = static_cast<int>(std::lround(around.x())), cy = static_cast<int>(std::lround(around.y()));
  int best = 0;
  for (int y = std::max(0, cy - half); y <= std::min(image.height - 1, cy + half); ++y)
    for (int x = std::max(0, cx - half); x <= std::min(image.width - 1, cx + half); ++x)
      best = std::max<int>(best, image.At(x, y));
  return best;
}

// Random marker positions inside the capture volume (|x|, |y| < 1.5 m, 0.1 < z < 2 m).
std::vector<Vector3d> RandomPoints(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-1.5, 1.5), z(0.1, 2.0);
  std::vector<Vector3d> out;
  for (int i = 0; i < n; ++i) out.emplace_back(xy(rng), xy(rng), z(rng));
  return out;
}

// Renders each point alone (an isolated, unoccluded marker) in every camera and returns the largest
// centroid error over all visible renders.
double WorstCentroidError(const RenderTruthOptions& truth,
                          const RenderNoiseOptions& noise,
                          const Rig& rig,
                          const std::vector<Vector3d>& points,
                          double threshold,
                          int* measured) {
  FrameRenderer renderer(truth, noise, rig);
  Image8 image;
  std::vector<MarkerTruth2D> t2d;
  double worst = 0.0, sum_error = 0.0;
  *measured = 0;
  for (size_t i = 0; i < points.size(); ++i)
    for (int c = 0; c < rig.NumCameras(); ++c) {
      renderer.Render(c, static_cast<int64_t>(i), Markers{points[i]}, &image, &t2d);
      if (!t2d[0].Visible()) continue;
      const Vector2d& p = t2d[0].pixel;
      const int half = static_cast<int>(std::ceil(4 * t2d[0].sigma)) + 1;
      if (p.x() < half || p.y() < half || p.x() > image.width - 1 - half || p.y() > image.height - 1 - half) continue;
      const Vector2d m = MeasureCentroid(image, p, half, truth.background, threshold);
      worst = std::max(worst, (m - p).norm());
      sum_error += (m - p).norm();
      ++*measured;
    }
  std::printf("[ centroid ] %d blobs: mean error %.4f px, worst %.4f px\n",
              *measured,
              *measured ? sum_error / *measured : 0.0,
              worst);
  return worst;
}

TEST(Renderer, NoiseFreeCentroidIsTheProjection) {
  const Rig rig = MakeRingRig(RingLayoutOptions());
  RenderTruthOptions truth;
  RenderNoiseOptions noise;
  noise.read_noise = 0.0;
  int measured = 0;
  const double worst = WorstCentroidError(truth, noise, rig, RandomPoints(60, 7), 0.0, &measured);
  EXPECT_GT(measured, 150);
  // Only the 8-bit rounding of each pixel is left.
  EXPECT_LT(worst, 0.01) << "worst centroid error " << worst << " px over " << measured << " blobs";
}

TEST(Renderer, CentroidWithinTwoHundredthsOfAPixelAtRealisticNoise) {
  const Rig rig = MakeRingRig(RingLayoutOptions());
  RenderTruthOptions truth;  // 14 mm markers, 0.7 px lens blur, peak 190 DN, background 6 DN
  RenderNoiseOptions noise;  // read noise 1 DN
  noise.seed = 42;
  int measured = 0;
  const double worst = WorstCentroidError(truth, noise, rig, RandomPoints(60, 11), 3.0 * noise.read_noise, &measured);
  EXPECT_GT(measured, 150);
  EXPECT_LT(worst, 0.02) << "worst centroid error " << worst << " px over " << measured << " blobs";
}

TEST(Renderer, CentroidWithDistortionAndShotNoise) {
  RingLayoutOptions layout;
  layout.k1 = -0.05;
  const Rig rig = MakeRingRig(layout);
  RenderTruthOptions truth;
  RenderNoiseOptions noise;
  noise.shot_noise_gain = 0.01;
  noise.seed = 5;
  int measured = 0;
  const double worst = WorstCentroidError(truth, noise, rig, RandomPoints(40, 3), 3.0 * noise.read_noise, &measured);
  EXPECT_GT(measured, 100);
  EXPECT_LT(worst, 0.02) << "worst centroid error " << worst << " px over " << measured << " blobs";
}

TEST(Renderer, SameSeedSameBytesOtherSeedOtherNoise) {
  const Rig rig = MakeRingRig(RingLayoutOptions());
  RenderTruthOptions truth;
  truth.reflections = RandomReflections(rig, 2, 9);
  RenderNoiseOptions noise;
  noise.seed = 123;
  const Markers markers = {Vector3d(0.1, 0.2, 1.0), Vector3d(-0.4, 0.3, 1.5), std::nullopt};
  Image8 a, b, c, d;
  FrameRenderer r1(truth, noise, rig), r2(truth, noise, rig);
  r1.Render(1, 17, markers, &a);
  r1.Render(2, 3, markers, &d);  // other work in between must not matter
  r1.Render(1, 17, markers, &d);
  r2.Render(1, 17, markers, &b);
  EXPECT_EQ(a.pixels, b.pixels);
  EXPECT_EQ(a.pixels, d.pixels);
  noise.seed = 124;
  FrameRenderer r3(truth, noise, rig);
  r3.Render(1, 17, markers, &c);
  ASSERT_EQ(a.pixels.size(), c.pixels.size());
  size_t differ = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) differ += a.pixels[i] != c.pixels[i];
  EXPECT_GT(differ, a.pixels.size() / 4);
  // Another frame of the same camera has other noise too.
  r1.Render(1, 18, markers, &d);
  EXPECT_NE(a.pixels, d.pixels);
}

TEST(Renderer, BackgroundNoiseHasTheConfiguredLevel) {
  const Rig rig = MakeRingRig(RingLayoutOptions());
  RenderTruthOptions truth;
  truth.background = 20.0;
  RenderNoiseOptions noise;
  noise.read_noise = 2.5;
  FrameRenderer renderer(truth, noise, rig);
  Image8 image;
  renderer.Render(0, 0, {}, &image);
  double sum = 0, sum2 = 0;
  for (uint8_t p : image.pixels) {
    sum += p;
    sum2 += double(p) * p;
  }
  const double n = static_cast<double>(image.pixels.size());
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 20.0, 0.02);
  EXPECT_NEAR(sd, std::sqrt(2.5 * 2.5 + 1.0 / 12.0), 0.03);  // read noise plus 8-bit rounding
}

TEST(Renderer, OccludedMarkerLeavesNoBlobAndIsFlagged) {
  const Rig rig = MakeRingRig(RingLayoutOptions());
  const Vector3d marker(0.0, 0.0, 1.0);
  const Vector3d cam0 = rig.cameras[0].CentreInWorld();
  RenderTruthOptions truth;
  truth.occluders.push_back(Occluder::Sphere(0.5 * (marker + cam0), 0.2));
  RenderNoiseOptions noise;
  FrameRenderer renderer(truth, noise, rig);
  Image8 image;
  std::vector<MarkerTruth2D> t2d;
  renderer.Render(0, 0, Markers{marker}, &image, &t2d);
  EXPECT_EQ(t2d[0].visibility, Visibility::kOccluded);
  EXPECT_FALSE(t2d[0].Visible());
  EXPECT_LE(MaxInWindow(image, t2d[0].pixel, 8), truth.background + 6 * noise.read_noise);
  // The camera opposite sees it.
  renderer.Render(2, 0, Markers{marker}, &image, &t2d);
  EXPECT_EQ(t2d[0].visibility, Visibility::kVisible);
  EXPECT_GT(MaxInWindow(image, t2d[0].pixel, 8), 60);
}

TEST(Renderer, ScriptedOcclusionHidesOneMarkerInOneCameraForItsFrames) {
  const Rig rig = MakeRingRig(RingLayoutOptions());
  RenderTruthOptions truth;
  truth.scripted.push_back({1, 0, 10, 12});
  FrameRenderer renderer(truth, RenderNoiseOptions(), rig);
  const std::optional<Vector3d> p = Vector3d(0.2, -0.1, 1.3);
  EXPECT_EQ(renderer.Predict(1, 9, 0, p).visibility, Visibility::kVisible);
  EXPECT_EQ(renderer.Predict(1, 10, 0, p).visibility, Visibility::kHidden);
  EXPECT_EQ(renderer.Predict(1, 12, 0, p).visibility, Visibility::kHidden);
  EXPECT_EQ(renderer.Predict(1, 13, 0, p).visibility, Visibility::kVisible);
  EXPECT_EQ(renderer.Predict(0, 11, 0, p).visibility, Visibility::kVisible);
  EXPECT_EQ(renderer.Predict(1, 11, 1, p).visibility, Visibility::kVisible);
  Image8 image;
  std::vector<MarkerTruth2D> t2d;
  renderer.Render(1, 11, Markers{p}, &image, &t2d);
  EXPECT_LE(MaxInWindow(image, t2d[0].pixel, 8), truth.background + 6);
}

TEST(Renderer, MarkersBehindOrOutsideOrMissingAreInvisible) {
  const Rig rig = MakeRingRig(RingLayoutOptions());
  FrameRenderer renderer(RenderTruthOptions(), RenderNoiseOptions(), rig);
  const Camera& cam = rig.cameras[0];
  const Vector3d centre = cam.CentreInWorld();
  const Vector3d forward = cam.cam_from_world.rotation.conjugate() * Vector3d::UnitZ();
  const Vector3d right = cam.cam_from_world.rotation.conjugate() * Vector3d::UnitX();
  EXPECT_EQ(renderer.Predict(0, 0, 0, centre - forward).visibility, Visibility::kBehindCamera);
  EXPECT_EQ(renderer.Predict(0, 0, 0, centre + forward + 5.0 * right).visibility, Visibility::kOutsideImage);
  EXPECT_EQ(renderer.Predict(0, 0, 0, std::nullopt).visibility, Visibility::kMissing);
  EXPECT_EQ(renderer.Predict(0, 0, 0, centre + 3.0 * forward).visibility, Visibility::kVisible);
}

TEST(Renderer, BlobSizeFollowsDiameterAndDistance) {
  const Rig rig = MakeRingRig(RingLayoutOptions());
  const Camera& cam = rig.cameras[0];
  const Vector3d centre = cam.CentreInWorld();
  const Vector3d forward = cam.cam_from_world.rotation.conjugate() * Vector3d::UnitZ();
  RenderTruthOptions small, big;
  big.marker_diameter = 0.03;
  FrameRenderer rs(small, RenderNoiseOptions(), rig), rb(big, RenderNoiseOptions(), rig);
  const double near = rs.Predict(0, 0, 0, centre + 2.0 * forward).sigma;
  const double far = rs.Predict(0, 0, 0, centre + 5.0 * forward).sigma;
  const double near_big = rb.Predict(0, 0, 0, centre + 2.0 * forward).sigma;
  EXPECT_GT(near, far);
  EXPECT_GT(near_big, near);
  EXPECT_GT(far, small.lens_blur);
  const double disc = cam.intrinsics.fx * 0.014 / (4.0 * 2.0);
  EXPECT_NEAR(near, std::sqrt(disc * disc + small.lens_blur * small.lens_blur), 1e-9);
}

TEST(Renderer, ReflectionsAreStaticAndSaturate) {
  const Rig rig = MakeRingRig(RingLayoutOptions());
  RenderTruthOptions truth;
  truth.reflections = RandomReflections(rig, 3, 77);
  ASSERT_EQ(truth.reflections.size(), 12u);
  FrameRenderer renderer(truth, RenderNoiseOptions(), rig);
  Image8 a, b;
  renderer.Render(2, 0, {}, &a);
  renderer.Render(2, 50, {}, &b);
  for (const Reflection& r : truth.reflections) {
    if (r.camera != 2) continue;
    const Vector2d at(r.x, r.y);
    EXPECT_EQ(MaxInWindow(a, at, 1), 255);
    EXPECT_EQ(MaxInWindow(b, at, 1), 255);
  }
}

TEST(Occluder, ShapesBlockTheSegmentsThatCrossThem) {
  const Occluder sphere = Occluder::Sphere(Vector3d(0, 0, 1), 0.2);
  EXPECT_TRUE(sphere.Blocks(Vector3d(-2, 0, 1), Vector3d(2, 0, 1)));
  EXPECT_FALSE(sphere.Blocks(Vector3d(-2, 0.3, 1), Vector3d(2, 0.3, 1)));
  EXPECT_FALSE(sphere.Blocks(Vector3d(-2, 0, 1), Vector3d(-1, 0, 1)));  // stops short of it
  const Occluder box = Occluder::Box(Vector3d(-0.5, -0.5, 0), Vector3d(0.5, 0.5, 1));
  EXPECT_TRUE(box.Blocks(Vector3d(-2, 0, 0.5), Vector3d(2, 0, 0.5)));
  EXPECT_FALSE(box.Blocks(Vector3d(-2, 0, 1.5), Vector3d(2, 0, 1.5)));
  EXPECT_TRUE(box.Blocks(Vector3d(0, 0, 3), Vector3d(0, 0, 0.5)));  // straight down into it
  const Occluder pole = Occluder::Cylinder(1.0, 1.0, 0.1, 0.0, 2.0);
  EXPECT_TRUE(pole.Blocks(Vector3d(0, 0, 1), Vector3d(2, 2, 1)));
  EXPECT_FALSE(pole.Blocks(Vector3d(0, 0, 2.5), Vector3d(2, 2, 2.5)));  // over the top
  EXPECT_FALSE(pole.Blocks(Vector3d(0, 0.5, 1), Vector3d(2, 0.5, 1)));
  EXPECT_TRUE(pole.Blocks(Vector3d(1, 1, 3), Vector3d(1, 1, 1)));  // down the axis
}

TEST(Occluder, ParsesTheCommandLineForms) {
  std::string why;
  auto s = ParseOccluder("sphere:0,0,1,0.25", &why);
  ASSERT_TRUE(s) << why;
  EXPECT_EQ(s->shape, Occluder::Shape::kSphere);
  EXPECT_DOUBLE_EQ(s->radius, 0.25);
  auto b = ParseOccluder("box:1,1,0,0,0,2", &why);
  ASSERT_TRUE(b) << why;
  EXPECT_EQ(b->box_min, Vector3d(0, 0, 0));
  EXPECT_EQ(b->box_max, Vector3d(1, 1, 2));
  auto c = ParseOccluder("cylinder:0.5,0.5,0.1,0,1.8", &why);
  ASSERT_TRUE(c) << why;
  EXPECT_DOUBLE_EQ(c->z_max, 1.8);
  EXPECT_FALSE(ParseOccluder("sphere:0,0,1", &why));
  EXPECT_NE(why.find("4 numbers"), std::string::npos);
  EXPECT_FALSE(ParseOccluder("cone:0,0,1,1", &why));
  EXPECT_NE(why.find("unknown shape"), std::string::npos);
  EXPECT_FALSE(ParseOccluder("sphere:0,0,x,1", &why));
  EXPECT_FALSE(ParseOccluder("sphere:0,0,1,-1", &why));
}

TEST(RenderOptions, CheckNamesTheBadField) {
  RenderTruthOptions truth;
  truth.marker_diameter = -1;
  try {
    CheckOptions(truth);
    FAIL() << "expected glint::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("marker_diameter"), std::string::npos);
  }
  RenderNoiseOptions noise;
  noise.read_noise = -0.5;
  EXPECT_THROW(CheckOptions(noise), Error);
  EXPECT_NO_THROW(CheckOptions(RenderTruthOptions()));
  EXPECT_NO_THROW(CheckOptions(RenderNoiseOptions()));
}

}  // namespace
}  // namespace glint::synthetic
