#pragma once
// Frames of a mostly dark recording held compactly in memory: every pixel at or above `keep_above`
// is kept exactly, as runs of row pixels; every other pixel is replaced by one fill value. A blob
// detector with an absolute threshold (no relative_threshold: that one estimates the background from
// the dark pixels) of at least `keep_above`, and above `fill`, finds exactly the same blobs in an
// expanded frame as in the original (no pixel below the threshold has weight), at about 1/200 of the
// memory for marker footage. glint bench live replays 4 cameras x 1280x1024 this way: the full frames took
// 1.9 GB, and the kernel's page sampling over that much memory showed up as stalls of the whole
// machine in the latency tail.

#include <cstdint>
#include <vector>

#include "capture/camera_source.h"

namespace glint::live {

struct CompactFrame {
  struct Run {
    int y = 0, x0 = 0;            // first pixel
    std::vector<uint8_t> pixels;  // the run's values, left to right
  };
  int camera = 0;
  int64_t frame_id = -1;
  double device_timestamp = 0.0;
  int bit_depth = 8;
  std::vector<Run> runs;
};

struct CompactFrames {
  int width = 0, height = 0;
  uint8_t keep_above = 0;  // pixels >= keep_above are kept exactly
  uint8_t fill = 0;        // the value of every other pixel
  std::vector<CompactFrame> frames;
};

// `frame` (8-bit, of the size of `into`) compacted with into's keep_above, for into.frames; throws
// glint::Error for a 16-bit frame or one of another size.
CompactFrame MakeCompactFrame(const capture::Frame& frame, const CompactFrames& into);

// Frame k of `frames` expanded into `out` (its image replaced; metadata copied).
void ExpandFrame(const CompactFrames& frames, size_t k, capture::Frame* out);
// Frame k's pixels into `image`, which must be frames.width x frames.height (else glint::Error).
void ExpandPixels(const CompactFrames& frames, size_t k, Image8* image);
// `image` holds frame `from` expanded (unchanged since); makes it frame k by writing only the two
// frames' kept runs (frame from's back to the fill value, then frame k's): a replay that reuses its
// images writes the few bright pixels of a frame instead of all of them. glint::Error for an image
// of another size.
void ReplacePixels(const CompactFrames& frames, size_t from, size_t k, Image8* image);

}  // namespace glint::live
