#include "capture/blobs/detector_mask.h"

#include <algorithm>

namespace glint::capture {

BlobDetector DetectorWithMask(const BlobDetectorOptions& options, const Image8& mask) {
  BlobDetector d(options);
  if (std::none_of(mask.pixels.begin(), mask.pixels.end(), [](uint8_t v) { return v != 0; })) return d;
  // BlobDetector learns a mask from the bright pixels of a frame: a 16-bit frame at the top of the
  // range where the mask is set is bright for any threshold (absolute or relative), nothing else is.
  Image16 bright;
  bright.width = mask.width;
  bright.height = mask.height;
  bright.pixels.resize(mask.pixels.size());
  for (size_t i = 0; i < mask.pixels.size(); ++i) bright.pixels[i] = mask.pixels[i] ? 65535 : 0;
  d.LearnMask(bright.View(), 0);
  return d;
}

}  // namespace glint::capture
