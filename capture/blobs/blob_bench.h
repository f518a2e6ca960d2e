#pragma once
// The blob-detection benchmark (`glint bench blobs`): on rendered frames of several sizes and marker
// counts, in one process on the same frames, the time per frame and the accuracy of
//  - "read floor": a plain SIMD sum over the frame (how fast the memory can be read at all);
//  - "glint": BlobDetector; "glint_sse2": the same with its SSE2 scan, where "glint" uses AVX2;
//  - "cv_contours": cv::threshold + cv::findContours + an intensity-weighted centroid per contour;
//  - "cv_components": cv::threshold + cv::connectedComponentsWithStats (binary centroids);
//  - "cv_simpleblob": cv::SimpleBlobDetector tuned for bright blobs.
// Times are medians over repetitions; ratios are to the read floor of the same frame in the same run.
// Two cache conditions: "warm" runs every repetition on the same frame (it stays in the CPU caches,
// as a frame the CPU itself has just written, e.g. by a copy or a format conversion, may be), "cold"
// cycles through copies of the frame spread over more memory than the caches hold (a frame written
// by DMA, read from main memory).
//
// The headline is the cold condition. A camera frame reaches the host by DMA (the USB or network
// controller writes it to memory the CPU has not touched), so the detector's first look at a live
// frame reads it from memory, and so does the floor: the cold floor is the time below which no
// detector can have seen every pixel of a live frame. The warm floor measures how fast the CPU sums
// data already in its caches; for small frames (640x480 is 300 KB and fits in L2) it is far below the
// cold one, so "within 2x of the warm floor" there would ask the per-blob work to cost next to
// nothing, against a floor no live frame has. Warm rows are still measured and reported beside it.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace glint::blobs {

struct BlobBenchOptions {
  std::vector<std::pair<int, int>> sizes = {{640, 480}, {1280, 1024}, {2048, 1536}};  // pixels
  std::vector<int> marker_counts = {20, 60, 200};
  int repetitions = 60;    // timed runs per method and frame (the median is reported)
  double min_sigma = 1.5;  // pixels
  double max_sigma = 3.0;
  double peak = 200.0;      // DN
  double read_noise = 3.0;  // DN
  int threshold = 48;       // DN, the same for every method
  uint64_t seed = 1;
  bool allow_avx2 = false;               // the detector's AVX2 scan (and the floor's AVX2 read) where the CPU has it
  bool cold = true;                      // also measure the cold-cache condition
  size_t cold_bytes = size_t{96} << 20;  // memory spanned by the frame copies of the cold condition

  std::string Check() const;  // empty if usable
};

struct BlobBenchRow {
  int width = 0, height = 0, markers = 0;
  std::string method;
  std::string cache;                                             // "warm" or "cold"
  double time_us = 0.0;                                          // median per frame
  double ratio_to_floor = 0.0;                                   // time_us / read floor's time_us
  double mean_error = 0.0, median_error = 0.0, max_error = 0.0;  // pixels, matched detections
  double recall = 0.0;                                           // matched / rendered markers
  int false_positives = 0;
};

// The targets for one frame size and cache condition: the detector within 1.25x of the read floor
// cold and 2x warm (issue 20; issue 3 asked 2x for both) and at least 4x faster than the fastest
// OpenCV pipeline (issue 3), all measured in the same run. The floor reads with the SIMD width of
// the detector's scan (AVX2 where it uses AVX2).
struct BlobBenchTarget {
  int width = 0, height = 0, markers = 0;
  std::string cache;  // "warm" or "cold"
  double glint_us = 0.0, floor_us = 0.0;
  double ratio_to_floor = 0.0;  // glint_us / floor_us; target <= FloorTarget(cache)
  std::string best_opencv;      // the fastest OpenCV method in the same condition
  double opencv_us = 0.0;
  double speedup = 0.0;  // opencv_us / glint_us; target >= 4
  bool floor_met = false, opencv_met = false;
};
inline constexpr double kColdFloorTarget = 1.25, kWarmFloorTarget = 2.0, kOpenCvTarget = 4.0;
inline double FloorTarget(const std::string& cache) { return cache == "cold" ? kColdFloorTarget : kWarmFloorTarget; }
inline constexpr const char* kHeadlineCache = "cold";  // see the comment at the top

// One entry per frame size and cache condition with `markers` markers, in the order of `rows`.
std::vector<BlobBenchTarget> EvaluateBlobTargets(const std::vector<BlobBenchRow>& rows, int markers = 60);

// For a profiler: renders the first size with the first marker count of `options` and runs only the
// detector on it `options.repetitions` times, on the same frame (cold = false) or cycling through
// copies spread over options.cold_bytes (cold = true). Returns the blobs of the last run, so that
// nothing is optimised away.
size_t ProfileBlobDetector(const BlobBenchOptions& options, bool cold);

// Runs every method on every frame. `progress` (optional) is told each finished frame configuration.
std::vector<BlobBenchRow> RunBlobBench(const BlobBenchOptions& options,
                                       const std::function<void(const std::string&)>& progress = nullptr);

}  // namespace glint::blobs
