// The centroid error of flagged blobs against unflagged ones, on rendered images with the truth
// (capture/synthetic/renderer.h, the blob detector of capture/blobs): what the reconstruction's
// growth factors for blobs split from two touching markers (Blob2D::kSplit,
// CorrespondenceOptions::merged_noise_factor) and blobs touching the image border (kTouchesBorder,
// clipped_noise_factor) are calibrated from (issue 19, item 1; docs/accuracy.md). Here beside the
// calibration's noise figures, since the factors scale the noise the calibration measures.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "capture/blobs/blob_detector.h"
#include "capture/synthetic/renderer.h"
#include "capture/synthetic/rig_layouts.h"
#include "reconstruct/correspondence.h"  // the factors' defaults (header only)

namespace glint {
namespace {

// The world point that camera `cam` (no distortion) images at `pixel` at `depth` metres.
Eigen::Vector3d AtPixel(const Camera& cam, const Eigen::Vector2d& pixel, double depth) {
  const auto& k = cam.intrinsics;
  const Eigen::Vector3d in_camera(depth * (pixel.x() - k.cx) / k.fx, depth * (pixel.y() - k.cy) / k.fy, depth);
  return cam.cam_from_world.Inverse() * in_camera;
}

enum Kind { kIsolated, kPair, kBorder };

struct Placed {
  Kind kind;
  int marker;  // index into the frame's markers
};

// Per kind: squared errors per axis of the matched blobs, and the blobs' flags seen.
struct Errors {
  double sq[3] = {0, 0, 0};
  int n[3] = {0, 0, 0};
  double Rms(int kind) const { return n[kind] ? std::sqrt(sq[kind] / n[kind]) : 0.0; }
};

// One frame: isolated markers, pairs 2.5 to 5 px apart, and markers just inside an image edge,
// on a grid of cells far enough apart that only a pair's two markers touch.
void RenderFrame(synthetic::FrameRenderer* renderer,
                 capture::BlobDetector* detector,
                 int64_t frame,
                 std::mt19937* rng,
                 Errors* errors) {
  const Camera& cam = renderer->rig().cameras[0];
  const int width = cam.intrinsics.width, height = cam.intrinsics.height;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<std::optional<Eigen::Vector3d>> markers;
  std::vector<Placed> placed;
  constexpr double kDepth = 4.3;
  constexpr int kCell = 60;
  const auto add = [&](Kind kind, const Eigen::Vector2d& pixel) {
    placed.push_back({kind, static_cast<int>(markers.size())});
    markers.emplace_back(AtPixel(cam, pixel, kDepth + 0.2 * unit(*rng)));
  };
  for (int y = kCell; y + kCell < height; y += kCell)
    for (int x = kCell; x + kCell < width; x += kCell) {
      const Eigen::Vector2d centre(x + 20 * unit(*rng), y + 20 * unit(*rng));
      if ((x / kCell + y / kCell) % 2 == 0) {
        add(kIsolated, centre);
      } else {
        const double a = 2 * M_PI * unit(*rng), s = 2.5 + 2.5 * unit(*rng);
        const Eigen::Vector2d half = 0.5 * s * Eigen::Vector2d(std::cos(a), std::sin(a));
        add(kPair, centre - half);
        add(kPair, centre + half);
      }
    }
  // Along the edges: every 60 px, centres 0.1 to 3.1 px inside the image's edge (at -0.5 px in the
  // pixel-centre convention; the renderer draws no marker whose centre is outside), away from the corners.
  const auto inside = [&] { return -0.4 + 3.0 * unit(*rng); };
  for (int x = kCell; x + kCell < width; x += kCell) {
    add(kBorder, Eigen::Vector2d(x + 20 * unit(*rng), inside()));
    add(kBorder, Eigen::Vector2d(x + 20 * unit(*rng), height - 1 - inside()));
  }
  for (int y = kCell; y + kCell < height; y += kCell) {
    add(kBorder, Eigen::Vector2d(inside(), y + 20 * unit(*rng)));
    add(kBorder, Eigen::Vector2d(width - 1 - inside(), y + 20 * unit(*rng)));
  }
  Image8 image;
  std::vector<synthetic::MarkerTruth2D> truth;
  renderer->Render(0, frame, markers, &image, &truth);
  const BlobList blobs = detector->Detect(image.View());
  // Each blob's nearest visible marker: a marker and a blob are matched when each is the other's
  // nearest, within 3 px (wide enough for a clipped blob's shifted centroid, and the partner of a
  // pair is the nearer marker of its own blob).
  std::vector<int> nearest_marker(blobs.blobs.size(), -1);
  for (size_t i = 0; i < blobs.blobs.size(); ++i) {
    double best_d = 3.0;
    for (size_t m = 0; m < truth.size(); ++m) {
      if (!truth[m].Visible()) continue;
      const double d = (Eigen::Vector2d(blobs.blobs[i].x, blobs.blobs[i].y) - truth[m].pixel).norm();
      if (d < best_d) best_d = d, nearest_marker[i] = static_cast<int>(m);
    }
  }
  for (const Placed& p : placed) {
    const synthetic::MarkerTruth2D& t = truth[p.marker];
    if (!t.Visible()) continue;
    const Blob2D* best = nullptr;
    double best_d = 3.0;
    for (size_t i = 0; i < blobs.blobs.size(); ++i) {
      const double d = (Eigen::Vector2d(blobs.blobs[i].x, blobs.blobs[i].y) - t.pixel).norm();
      if (d < best_d && nearest_marker[i] == p.marker) best_d = d, best = &blobs.blobs[i];
    }
    if (!best) continue;
    // Classified by the flag the reconstruction sees: a pair left whole is not split (no factor).
    const bool split = best->flags & Blob2D::kSplit, border = best->flags & Blob2D::kTouchesBorder;
    int kind = -1;
    if (p.kind == kIsolated && !split && !border) kind = kIsolated;
    if (p.kind == kPair && split && !border) kind = kPair;
    if (p.kind == kBorder && border && !split) kind = kBorder;
    if (kind < 0) continue;
    const Eigen::Vector2d e = Eigen::Vector2d(best->x, best->y) - t.pixel;
    errors->sq[kind] += e.squaredNorm();
    errors->n[kind] += 2;
  }
}

Errors Measure(double read_noise, int frames) {
  synthetic::RingLayoutOptions layout;
  layout.num_cameras = 1;
  const Rig rig = synthetic::MakeRingRig(layout);
  synthetic::RenderNoiseOptions sensor;
  sensor.read_noise = read_noise;
  synthetic::FrameRenderer renderer(synthetic::RenderTruthOptions(), sensor, rig);
  capture::BlobDetector detector{capture::BlobDetectorOptions()};
  std::mt19937 rng(7);
  Errors errors;
  for (int f = 0; f < frames; ++f) RenderFrame(&renderer, &detector, f, &rng, &errors);
  return errors;
}

// The measured ratios of the flagged blobs' RMS centroid error to the unflagged ones': the defaults of
// the reconstruction's factors are these (rounded), at the rendered tests' sensor noise (6 DN).
TEST(BlobFlagNoise, SplitAndClippedBlobsErrAsTheFactorsSay) {
  const reconstruct::CorrespondenceOptions defaults;
  for (const double read_noise : {6.0, 12.0}) {
    const Errors e = Measure(read_noise, 6);
    const double merged = e.Rms(kPair) / e.Rms(kIsolated), clipped = e.Rms(kBorder) / e.Rms(kIsolated);
    std::printf(
        "read noise %.0f DN: unflagged %.4f px per axis (%d), split %.4f px (%d, ×%.2f), touching the border "
        "%.4f px (%d, ×%.2f)\n",
        read_noise,
        e.Rms(kIsolated),
        e.n[kIsolated] / 2,
        e.Rms(kPair),
        e.n[kPair] / 2,
        merged,
        e.Rms(kBorder),
        e.n[kBorder] / 2,
        clipped);
    ASSERT_GT(e.n[kIsolated], 400);
    ASSERT_GT(e.n[kPair], 100);
    ASSERT_GT(e.n[kBorder], 100);
    if (read_noise == 6.0) {
      EXPECT_NEAR(defaults.merged_noise_factor, merged, 0.25 * merged);
      EXPECT_NEAR(defaults.clipped_noise_factor, clipped, 0.25 * clipped);
    }
  }
}

}  // namespace
}  // namespace glint
