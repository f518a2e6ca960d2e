#pragma once
// Synthetic multi-view observations for the reconstruction tests: ring rigs, truth points in the
// capture volume, projected with core's Project plus seeded Gaussian centroid noise.

#include <Eigen/Core>
#include <random>
#include <vector>

#include "capture/synthetic/rig_layouts.h"
#include "core/camera.h"
#include "core/frame_set.h"
#include "core/rig.h"

namespace glint::reconstruct::testing {

inline Rig TestRig(int cameras, double k1 = 0.0) {
  synthetic::RingLayoutOptions o;
  o.num_cameras = cameras;
  o.k1 = k1;
  return synthetic::MakeRingRig(o);
}

// The image-based tests' rig: a ring of 4 small cameras (640x512, f = 550 px) with a slight barrel.
inline Rig SmallImageRig() {
  synthetic::RingLayoutOptions ring;
  ring.num_cameras = 4;
  ring.width = 640;
  ring.height = 512;
  ring.focal_length = 550;
  ring.k1 = -0.03;
  return synthetic::MakeRingRig(ring);
}

// Uniform points in a box of the volume (metres), at least min_separation apart.
inline std::vector<Eigen::Vector3d> RandomPoints(std::mt19937& rng, int n, double min_separation = 0.03) {
  std::uniform_real_distribution<double> xy(-1.0, 1.0), z(0.1, 1.9);
  std::vector<Eigen::Vector3d> pts;
  while (static_cast<int>(pts.size()) < n) {
    const Eigen::Vector3d p(xy(rng), xy(rng), z(rng));
    bool ok = true;
    for (const auto& q : pts) ok = ok && (p - q).norm() >= min_separation;
    if (ok) pts.push_back(p);
  }
  return pts;
}

// The frame set seeing `points`; truth_blob[c][k] is the blob index of point k in camera c (-1 if
// unseen). Blobs are shuffled per camera. `hidden(c, k)` hides a point from a camera.
template <typename Hidden>
FrameSet ProjectFrame(const Rig& rig,
                      const std::vector<Eigen::Vector3d>& points,
                      double noise_px,
                      std::mt19937& rng,
                      std::vector<std::vector<int>>* truth_blob,
                      Hidden&& hidden) {
  std::normal_distribution<double> n01(0.0, 1.0);
  FrameSet fs;
  fs.cameras.resize(rig.NumCameras());
  truth_blob->assign(rig.NumCameras(), std::vector<int>(points.size(), -1));
  for (int c = 0; c < rig.NumCameras(); ++c) {
    CameraObservation& o = fs.cameras[c];
    o.camera = c;
    o.present = true;
    std::vector<std::pair<Blob2D, int>> blobs;
    for (size_t k = 0; k < points.size(); ++k) {
      if (hidden(c, static_cast<int>(k))) continue;
      Eigen::Vector2d uv;
      if (!Project(rig.cameras[c], points[k], &uv)) continue;
      const auto& in = rig.cameras[c].intrinsics;
      if (uv.x() < 0 || uv.y() < 0 || uv.x() > in.width - 1 || uv.y() > in.height - 1) continue;
      Blob2D b;
      b.x = uv.x() + noise_px * n01(rng);
      b.y = uv.y() + noise_px * n01(rng);
      b.area = 10;
      blobs.emplace_back(b, static_cast<int>(k));
    }
    std::shuffle(blobs.begin(), blobs.end(), rng);
    for (size_t i = 0; i < blobs.size(); ++i) {
      o.blobs.blobs.push_back(blobs[i].first);
      (*truth_blob)[c][blobs[i].second] = static_cast<int>(i);
    }
  }
  return fs;
}

inline FrameSet ProjectFrame(const Rig& rig,
                             const std::vector<Eigen::Vector3d>& points,
                             double noise_px,
                             std::mt19937& rng,
                             std::vector<std::vector<int>>* truth_blob) {
  return ProjectFrame(rig, points, noise_px, rng, truth_blob, [](int, int) { return false; });
}

}  // namespace glint::reconstruct::testing
