#include "capture/blobs/blob_field.h"

#include <cmath>
#include <random>

namespace glint::blobs {
namespace {
constexpr double kDiameter = 0.02;  // m
constexpr double kLensBlur = 0.5;   // pixels
constexpr double kFocal = 1000.0;   // pixels
}  // namespace

Rig BlobFieldRig(int width, int height) {
  Camera cam;
  cam.name = "cam0";
  cam.intrinsics.width = width;
  cam.intrinsics.height = height;
  cam.intrinsics.fx = cam.intrinsics.fy = kFocal;
  cam.intrinsics.cx = (width - 1) / 2.0;
  cam.intrinsics.cy = (height - 1) / 2.0;
  Rig rig;
  rig.cameras.push_back(cam);
  return rig;
}

Eigen::Vector3d BlobFieldMarker(const Rig& rig, double u, double v, double sigma) {
  // The renderer's sigma² = (f d / (4 D))² + blur² solved for the depth D.
  const auto& in = rig.cameras[0].intrinsics;
  const double disc = std::sqrt(std::max(sigma * sigma - kLensBlur * kLensBlur, 1e-6));
  const double depth = in.fx * kDiameter / (4.0 * disc);
  return Eigen::Vector3d((u - in.cx) / in.fx * depth, (v - in.cy) / in.fy * depth, depth);
}

synthetic::RenderTruthOptions BlobFieldTruthOptions(double peak, double background) {
  synthetic::RenderTruthOptions truth;
  truth.marker_diameter = kDiameter;
  truth.lens_blur = kLensBlur;
  truth.marker_peak = peak;
  truth.background = background;
  truth.falloff_exponent = 0.0;
  return truth;
}

BlobField RenderBlobField(const BlobFieldOptions& o) {
  const Rig rig = BlobFieldRig(o.width, o.height);
  std::mt19937 rng(static_cast<uint32_t>(o.seed));
  const double margin = 4.0 * o.max_sigma + 2.0;
  std::uniform_real_distribution<double> ux(margin, o.width - 1 - margin), uy(margin, o.height - 1 - margin);
  std::uniform_real_distribution<double> us(o.min_sigma, o.max_sigma);
  const double min_d = o.min_separation * o.max_sigma;
  std::vector<Eigen::Vector2d> placed;
  std::vector<std::optional<Eigen::Vector3d>> markers;
  for (int tries = 0; static_cast<int>(placed.size()) < o.num_blobs && tries < 200 * o.num_blobs + 1000; ++tries) {
    const Eigen::Vector2d c(ux(rng), uy(rng));
    const double sigma = us(rng);
    bool far = true;
    for (const auto& p : placed) far = far && (p - c).norm() > min_d;
    if (!far) continue;
    placed.push_back(c);
    markers.push_back(BlobFieldMarker(rig, c.x(), c.y(), sigma));
  }
  synthetic::RenderNoiseOptions noise;
  noise.read_noise = o.read_noise;
  noise.seed = o.seed;
  synthetic::FrameRenderer renderer(BlobFieldTruthOptions(o.peak, o.background), noise, rig);
  BlobField field;
  renderer.Render(0, 0, markers, &field.image, &field.truth);
  return field;
}

BlobMatch MatchBlobs(const std::vector<Eigen::Vector2d>& detections,
                     const std::vector<synthetic::MarkerTruth2D>& truth,
                     double radius) {
  BlobMatch m;
  std::vector<bool> used(truth.size(), false);
  for (const auto& t : truth) m.truths += t.Visible() ? 1 : 0;
  for (const Eigen::Vector2d& d : detections) {
    int best = -1;
    double best_d = radius;
    for (size_t i = 0; i < truth.size(); ++i) {
      if (!truth[i].Visible() || used[i]) continue;
      const double e = (truth[i].pixel - d).norm();
      if (e < best_d) {
        best_d = e;
        best = static_cast<int>(i);
      }
    }
    if (best < 0) {
      ++m.false_positives;
      continue;
    }
    used[best] = true;
    ++m.matched;
    m.errors.push_back(best_d);
  }
  return m;
}

std::vector<Eigen::Vector2d> Centroids(const BlobList& blobs) {
  std::vector<Eigen::Vector2d> c;
  c.reserve(blobs.blobs.size());
  for (const Blob2D& b : blobs.blobs) c.emplace_back(b.x, b.y);
  return c;
}

}  // namespace glint::blobs
