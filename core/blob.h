#pragma once
// A bright blob found in one camera image: the 2D observation of a marker (or of a reflection).

#include <cstdint>
#include <vector>

namespace glint {

struct Blob2D {
  enum Flags : uint32_t {
    kNone = 0,
    kSaturated = 1u << 0,      // at least one pixel at the sensor's maximum
    kTouchesBorder = 1u << 1,  // the blob touches the image border or region of interest
    kSplit = 1u << 2,          // split from a component holding two touching markers
    kRefined = 1u << 3,        // centroid refined by a Gaussian or circle fit
    kMasked = 1u << 4,         // overlaps the static-reflection mask
  };

  double x = 0.0;  // subpixel centroid, pixels (OpenCV convention: pixel centres at integers)
  double y = 0.0;
  double area = 0.0;       // pixels above threshold
  double peak = 0.0;       // highest pixel value (in the sensor's units)
  double sum = 0.0;        // intensity above background summed over the blob
  double roundness = 1.0;  // minor/major axis ratio from second moments, in (0, 1]
  uint32_t flags = kNone;
};

// The blobs found in one frame of one camera.
struct BlobList {
  std::vector<Blob2D> blobs;
  bool cap_hit = false;  // the detector's per-frame blob cap was reached; the list is incomplete
};

}  // namespace glint
