#pragma once
// Bright-blob detection for IR marker images: one pass of SIMD compare-and-skip over the frame
// (capture/blobs/run_scan.h) in bands of rows, connected components of each band's bright runs
// (8-connected, two-row run labelling: capture/blobs/components.h), the moments of each component
// once it is closed, over its bounding box (capture/blobs/box_moments.h), and per component an
// intensity-weighted subpixel centroid. The weight of a pixel is its value
// above the threshold (plus one), so the weight is continuous where a pixel crosses the threshold and
// noise at the rim barely moves the centroid; a binary (mask) centroid is several times less accurate.
//
// Options: absolute threshold, or threshold relative to a local background estimated per tile; area,
// roundness and peak filters; splitting of two touching markers where the component has two separate
// maxima; a static-reflection mask learnt from frames without markers; a region of interest; a hard
// cap on blobs per frame (flagged). Output is deterministic. One detector per camera: a detector
// keeps scratch buffers (behind a pointer: the SIMD scanner and the component builder stay private to
// blob_detector.cc) and is not shared between threads.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/blob.h"
#include "core/image.h"

namespace glint::capture {

struct BlobDetectorOptions {
  // Absolute threshold in pixel units: pixels >= threshold are bright. Used unless
  // relative_threshold > 0.
  int threshold = 48;
  // If > 0: a pixel is bright when it exceeds the local background (median-free tile mean of dark
  // pixels) by this much. For uneven IR lighting and LED markers of differing brightness.
  int relative_threshold = 0;
  // Tile size in pixels for the local background (relative threshold only).
  int background_tile = 64;
  // Sensor bit depth of 16-bit frames (10, 12 or 16); pixels above 2^bits - 1 are counted as invalid.
  int bit_depth = 16;

  double min_area = 2.0;       // pixels
  double max_area = 5000.0;    // pixels
  double min_roundness = 0.3;  // minor/major axis ratio from second moments
  int min_peak = 0;            // blobs whose brightest pixel is below this are dropped

  // Splitting touching markers: components at least this large whose roundness is below
  // split_roundness are examined for two maxima separated by a dip.
  bool split_touching = true;
  double split_min_area = 12.0;
  double split_roundness = 0.75;
  double split_dip = 0.85;  // the saddle must be below this fraction of the weaker peak

  // Region of interest (pixels); width or height 0 means the whole image.
  int roi_x = 0, roi_y = 0, roi_width = 0, roi_height = 0;

  int max_blobs = 1000;   // hard cap per frame; BlobList::cap_hit says when it was reached
  int max_runs = 200000;  // bound on the work for flooded frames (also sets cap_hit)

  // The 8-bit scan in AVX2 (two passes) where the CPU has it (asked at run time); false: the SSE2
  // one-pass scan, the x86-64 baseline. Both give the same blobs; AVX2 measured no faster (run_scan.h).
  bool allow_avx2 = false;

  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

// What a detection saw besides the blobs.
struct BlobDetectionStats {
  int components = 0;          // connected components before filtering
  int rejected = 0;            // dropped by the area/roundness/peak filters or the mask
  int split = 0;               // components split into two markers
  int64_t invalid_pixels = 0;  // 16-bit pixels above the stated bit depth (clamped)
};

class BlobDetector {
 public:
  explicit BlobDetector(const BlobDetectorOptions& options);  // throws glint::Error if !Check().empty()
  BlobDetector(const BlobDetector& other);                    // copies the options and the mask
  BlobDetector& operator=(const BlobDetector& other);
  BlobDetector(BlobDetector&&) noexcept;
  BlobDetector& operator=(BlobDetector&&) noexcept;
  ~BlobDetector();

  const BlobDetectorOptions& options() const;

  // Throws glint::Error for an image the detector cannot read (null data with non-zero size, a
  // stride smaller than the row), naming what is wrong. A zero-size image gives no blobs.
  BlobList Detect(const ImageView8& image, BlobDetectionStats* stats = nullptr);
  BlobList Detect(const ImageView16& image, BlobDetectionStats* stats = nullptr);

  // Static-reflection mask: every bright pixel of a frame without markers (grown by `grow` pixels)
  // is masked from then on; call it on several frames to accumulate. Blobs that overlap the mask are
  // dropped. ClearMask() forgets it.
  void LearnMask(const ImageView8& frame_without_markers, int grow = 2);
  void LearnMask(const ImageView16& frame_without_markers, int grow = 2);
  void ClearMask();
  int64_t MaskedPixels() const;

 private:
  struct Impl;  // the options, the scratch buffers reused between frames, the mask (blob_detector.cc)
  std::unique_ptr<Impl> impl_;
};

}  // namespace glint::capture
