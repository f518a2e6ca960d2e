#pragma once
// Blob geometry from intensity moments, and the split of one component into two touching markers.

#include <vector>

#include "core/blob.h"

namespace glint::blobs {

// Centroid and roundness from the weight sums Σw, Σwx, Σwy, Σwx², Σwy², Σwxy (pixel coordinates).
// Each pixel contributes its own extent (variance 1/12 per axis), so a one-pixel blob is round.
Blob2D BlobFromMoments(double w, double wx, double wy, double wxx, double wyy, double wxy);

// The weights of one component in its bounding box (0 outside the component).
struct SplitInput {
  int x0 = 0, y0 = 0;  // bounding box origin in the image
  int width = 0, height = 0;
  std::vector<float> weights;  // row-major, width * height
  float value_offset = 0;      // pixel value = weight + value_offset (for the blobs' peaks)
};

// If the component has two maxima at least 2 px apart with a saddle between them below
// `dip` × the weaker maximum, splits it by weighted two-means (seeded at the maxima) into two blobs
// and returns true. Otherwise returns false and leaves `out` untouched.
bool SplitTwo(const SplitInput& in, double dip, Blob2D out[2]);

}  // namespace glint::blobs
