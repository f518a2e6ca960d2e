#pragma once
// The static-reflection mask of one camera, learnt from the live frames: a pixel is masked when it
// is at or above the detector's threshold in at least `min_fraction` of `frames` consecutive frames
// (a reflection off a shiny fixture or a lamp stays; a marker moving through does not), grown by
// `grow` pixels. BlobDetector (capture/blobs/blob_detector.h) then drops every blob overlapping it.
// The mask is saved as an 8-bit PGM beside the rig file (255 = masked) and read again at start.

#include <cstdint>
#include <string>

#include "capture/blobs/blob_detector.h"
#include "capture/blobs/detector_mask.h"
#include "capture/camera_source.h"
#include "core/image.h"

namespace glint::studio {

struct ReflectionMaskOptions {
  int frames = 30;            // frames to watch (the wand out of view)
  double min_fraction = 0.9;  // bright in at least this fraction of them: masked
  int grow = 2;               // pixels added around every masked pixel

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

// Counts, per pixel, the frames at or above `threshold`.
class ReflectionMaskLearner {
 public:
  ReflectionMaskLearner(const ReflectionMaskOptions& options, int threshold);
  // Adds a frame (8- or 16-bit); true once `frames` frames were added. A frame of another size than
  // the first restarts the count.
  bool Add(const capture::Frame& frame);
  int frames_seen() const { return seen_; }
  // The mask (255 = masked, 0 = not), of the frames' size.
  Image8 Mask() const;

 private:
  ReflectionMaskOptions options_;
  int threshold_;
  int width_ = 0, height_ = 0, seen_ = 0;
  std::vector<uint16_t> counts_;
};

// Pixels of a mask that are masked.
int64_t MaskedPixels(const Image8& mask);
// A detector with `options` that drops blobs overlapping `mask` (255 = masked); no mask if empty.
using capture::DetectorWithMask;  // capture/blobs/detector_mask.h (capture nodes use it too)

// The mask file of camera `camera` beside `rig_path` ("rig.json" -> "rig.mask.cam0.pgm").
std::string MaskPath(const std::string& rig_path, const std::string& camera);
void WriteMask(const std::string& path, const Image8& mask);      // atomically; throws glint::Error
Image8 ReadMask(const std::string& path, int width, int height);  // empty if absent; throws if malformed

}  // namespace glint::studio
