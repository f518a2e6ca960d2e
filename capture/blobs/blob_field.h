#pragma once
// Test and benchmark frames for blob detection: isolated markers rendered by the synthetic renderer
// into one camera looking down +z, placed at chosen pixels with chosen blob sizes.

#include <cstdint>
#include <vector>

#include "capture/synthetic/renderer.h"
#include "core/blob.h"
#include "core/image.h"

namespace glint::blobs {

struct BlobFieldOptions {
  int width = 640;         // pixels
  int height = 480;        // pixels
  int num_blobs = 60;      // isolated blobs (fewer if they do not fit at min_separation)
  double min_sigma = 1.5;  // pixels, blob sigma drawn uniformly in [min_sigma, max_sigma]
  double max_sigma = 3.0;
  double peak = 200.0;           // DN above background at the blob centre
  double background = 8.0;       // DN
  double read_noise = 3.0;       // DN, Gaussian
  double min_separation = 12.0;  // in units of max_sigma, between blob centres
  uint64_t seed = 1;
};

struct BlobField {
  Image8 image;
  std::vector<synthetic::MarkerTruth2D> truth;  // one per blob, pixel = true centre
};

BlobField RenderBlobField(const BlobFieldOptions& options);

// The world point (camera frame = world) whose blob in RenderBlobField's camera has sigma `sigma`
// at pixel (u, v); with the rig it returns, for tests that render their own arrangements.
Rig BlobFieldRig(int width, int height);
Eigen::Vector3d BlobFieldMarker(const Rig& rig, double u, double v, double sigma);
synthetic::RenderTruthOptions BlobFieldTruthOptions(double peak, double background);

// Matching of detections to the truth: nearest unused visible truth within `radius` pixels.
struct BlobMatch {
  int matched = 0;
  int false_positives = 0;
  int truths = 0;              // visible truth markers
  std::vector<double> errors;  // pixels, one per matched detection
};
BlobMatch MatchBlobs(const std::vector<Eigen::Vector2d>& detections,
                     const std::vector<synthetic::MarkerTruth2D>& truth,
                     double radius = 2.0);
std::vector<Eigen::Vector2d> Centroids(const BlobList& blobs);

}  // namespace glint::blobs
