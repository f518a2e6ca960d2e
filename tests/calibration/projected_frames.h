#pragma once
// Blob frames of known points projected into every camera of a rig with Gaussian centroid noise
// (the calibration tests' L-frames and one-marker paths, without rendering).

#include <Eigen/Core>
#include <random>
#include <vector>

#include "core/camera.h"
#include "core/frame_set.h"
#include "core/rig.h"

namespace glint::calibration::testing {

// Frame f holds every camera's projection of points[f] (those in front of it, in the image), each
// centroid moved by N(0, noise_px) per axis.
inline std::vector<FrameSet> ProjectedFrames(const Rig& rig,
                                             const std::vector<std::vector<Eigen::Vector3d>>& points,
                                             double noise_px,
                                             unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<FrameSet> out(points.size());
  for (size_t f = 0; f < points.size(); ++f) {
    out[f].index = static_cast<int>(f);
    out[f].cameras.resize(rig.NumCameras());
    for (int c = 0; c < rig.NumCameras(); ++c) {
      CameraObservation& o = out[f].cameras[c];
      o.camera = c;
      o.present = true;
      for (const Eigen::Vector3d& X : points[f]) {
        Eigen::Vector2d px;
        if (!Project(rig.cameras[c], X, &px)) continue;
        Blob2D b;
        b.x = px.x() + noise(rng);
        b.y = px.y() + noise(rng);
        o.blobs.blobs.push_back(b);
      }
    }
  }
  return out;
}

}  // namespace glint::calibration::testing
