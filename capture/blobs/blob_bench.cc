#include "capture/blobs/blob_bench.h"

#include <algorithm>
#include <chrono>
#include <functional>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/blobs/blob_detector.h"
#include "capture/blobs/blob_field.h"
#include "capture/blobs/run_scan.h"
#include "geometry/statistics.h"

namespace glint::blobs {
namespace {

using Clock = std::chrono::steady_clock;

// Median wall time of `fn` in microseconds over `reps` runs (after one warm-up run).
// The median times of several methods measured in turn, one repetition of each after the other, so
// that the machine's own changes of speed (other tenants of the host, frequency) fall on all of them
// alike and the ratios between them hold: measured one method after the other in blocks, the ratio
// of the detector to the floor moved by a quarter between runs here. `before` runs, untimed, before
// each timed call, to start every method from the same state of the caches.
std::vector<double> InterleavedMedianMicros(int reps,
                                            const std::vector<std::function<void()>>& fns,
                                            const std::function<void()>& before) {
  std::vector<std::vector<double>> t(fns.size(), std::vector<double>(reps));
  for (const auto& fn : fns) fn();
  for (int i = 0; i < reps; ++i)
    for (size_t m = 0; m < fns.size(); ++m) {
      before();
      const auto start = Clock::now();
      fns[m]();
      t[m][i] = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    }
  std::vector<double> medians;
  for (auto& v : t) medians.push_back(geometry::Median(std::move(v)));
  return medians;
}

double MedianMicros(int reps, const std::function<void()>& fn) {
  return InterleavedMedianMicros(reps, {fn}, [] {})[0];
}

std::vector<Eigen::Vector2d> ContoursWeighted(const cv::Mat& image, int threshold) {
  cv::Mat binary;
  cv::threshold(image, binary, threshold - 1, 255, cv::THRESH_BINARY);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(binary, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  std::vector<Eigen::Vector2d> out;
  out.reserve(contours.size());
  for (const auto& c : contours) {
    const cv::Rect box = cv::boundingRect(c);
    double w = 0, wx = 0, wy = 0;
    for (int y = box.y; y < box.y + box.height; ++y) {
      const uint8_t* row = image.ptr<uint8_t>(y);
      for (int x = box.x; x < box.x + box.width; ++x) {
        if (row[x] < threshold) continue;
        const double v = row[x] - threshold + 1;
        w += v;
        wx += v * x;
        wy += v * y;
      }
    }
    if (w > 0 && c.size() >= 1) out.emplace_back(wx / w, wy / w);
  }
  return out;
}

std::vector<Eigen::Vector2d> Components(
    const cv::Mat& image, int threshold, cv::Mat& binary, cv::Mat& labels, cv::Mat& stats, cv::Mat& centroids) {
  cv::threshold(image, binary, threshold - 1, 255, cv::THRESH_BINARY);
  const int n = cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8, CV_32S);
  std::vector<Eigen::Vector2d> out;
  for (int i = 1; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) >= 2)
      out.emplace_back(centroids.at<double>(i, 0), centroids.at<double>(i, 1));
  return out;
}

cv::Ptr<cv::SimpleBlobDetector> BrightBlobDetector(int threshold) {
  cv::SimpleBlobDetector::Params p;
  p.filterByColor = true;
  p.blobColor = 255;
  p.minThreshold = static_cast<float>(threshold);
  p.maxThreshold = static_cast<float>(threshold + 60);
  p.thresholdStep = 30;  // few threshold levels: the fastest setting that still finds every marker
  p.minRepeatability = 1;
  p.minDistBetweenBlobs = 3;
  p.filterByArea = true;
  p.minArea = 2;
  p.maxArea = 5000;
  p.filterByCircularity = false;
  p.filterByInertia = false;
  p.filterByConvexity = false;
  return cv::SimpleBlobDetector::create(p);
}

BlobBenchRow Score(const std::string& method,
                   const BlobField& field,
                   const std::vector<Eigen::Vector2d>& found,
                   double time_us) {
  BlobBenchRow row;
  row.width = field.image.width;
  row.height = field.image.height;
  row.method = method;
  row.time_us = time_us;
  const BlobMatch m = MatchBlobs(found, field.truth, 2.0);
  row.markers = m.truths;
  row.false_positives = m.false_positives;
  row.recall = m.truths ? static_cast<double>(m.matched) / m.truths : 0.0;
  if (!m.errors.empty()) {
    std::vector<double> e = m.errors;
    std::sort(e.begin(), e.end());
    double sum = 0;
    for (double x : e) sum += x;
    row.mean_error = sum / e.size();
    row.median_error = e[e.size() / 2];
    row.max_error = e.back();
  }
  return row;
}

// The rendered frame of one configuration.
BlobFieldOptions FieldOptions(const BlobBenchOptions& o, int width, int height, int count) {
  BlobFieldOptions fo;
  fo.width = width;
  fo.height = height;
  fo.num_blobs = count;
  fo.min_sigma = o.min_sigma;
  fo.max_sigma = o.max_sigma;
  fo.peak = o.peak;
  fo.read_noise = o.read_noise;
  fo.seed = o.seed;
  // 200 markers do not fit 12 sigma apart in a small frame: place them closer there.
  fo.min_separation = std::min(12.0, std::sqrt(static_cast<double>(width) * height / (2.0 * count)) / o.max_sigma);
  return fo;
}

// Copies of a frame spread over `bytes` (at least 2) for the cold condition.
std::vector<Image8> ColdCopies(const Image8& frame, size_t bytes) {
  const size_t frame_bytes = frame.pixels.size();
  return std::vector<Image8>(std::clamp<size_t>(bytes / frame_bytes, 2, 4096), frame);
}

}  // namespace

size_t ProfileBlobDetector(const BlobBenchOptions& o, bool cold) {
  const auto [width, height] = o.sizes.at(0);
  const BlobField field = RenderBlobField(FieldOptions(o, width, height, o.marker_counts.at(0)));
  const std::vector<Image8> frames = cold ? ColdCopies(field.image, o.cold_bytes) : std::vector<Image8>{field.image};
  capture::BlobDetectorOptions detector_options;
  detector_options.threshold = o.threshold;
  detector_options.allow_avx2 = o.allow_avx2;
  capture::BlobDetector detector(detector_options);
  BlobList blobs;
  for (int i = 0; i < o.repetitions; ++i) blobs = detector.Detect(frames[i % frames.size()].View());
  return blobs.blobs.size();
}

std::string BlobBenchOptions::Check() const {
  if (sizes.empty() || marker_counts.empty()) return "need at least one frame size and one marker count";
  for (const auto& [w, h] : sizes)
    if (w < 64 || h < 64 || w > 8192 || h > 8192) return "frame sizes must be within 64..8192 pixels";
  if (repetitions < 1) return "repetitions must be >= 1";
  if (threshold < 1 || threshold > 255) return "threshold must be in [1, 255]";
  return "";
}

std::vector<BlobBenchRow> RunBlobBench(const BlobBenchOptions& o,
                                       const std::function<void(const std::string&)>& progress) {
  std::vector<BlobBenchRow> rows;
  capture::BlobDetectorOptions detector_options;
  detector_options.threshold = o.threshold;
  detector_options.allow_avx2 = o.allow_avx2;
  capture::BlobDetector detector(detector_options);
  // The floor reads with the SIMD width of the detector's scan. With AVX2, the SSE2 scan is timed
  // beside it ("glint_sse2", against the same floor).
  const ScanPath path = ChooseScanPath(detector_options.allow_avx2);
  detector_options.allow_avx2 = false;
  capture::BlobDetector sse2_detector(detector_options);
  const auto simple = BrightBlobDetector(o.threshold);
  for (const auto& [width, height] : o.sizes) {
    for (int count : o.marker_counts) {
      const BlobField field = RenderBlobField(FieldOptions(o, width, height, count));
      const cv::Mat mat(height, width, CV_8UC1, const_cast<uint8_t*>(field.image.pixels.data()));

      // Copies of the frame for the cold condition; copy 0 is the warm frame.
      std::vector<Image8> frames = o.cold ? ColdCopies(field.image, o.cold_bytes) : std::vector<Image8>{field.image};
      const int copies = static_cast<int>(frames.size());
      std::vector<cv::Mat> mats;
      for (const Image8& f : frames) mats.emplace_back(height, width, CV_8UC1, const_cast<uint8_t*>(f.pixels.data()));

      for (const char* cache : {"warm", "cold"}) {
        const bool cold = cache[0] == 'c';
        if (cold && !o.cold) continue;
        int next = 0;
        // The frame a repetition works on: always the first (warm) or the next copy (cold).
        const auto pick = [&] { return cold ? (next = (next + 1) % copies) : 0; };
        volatile uint64_t sink = 0;
        BlobList glint_blobs, sse2_blobs;
        std::vector<Eigen::Vector2d> contours;
        cv::Mat binary, labels, stats, centroids;
        std::vector<Eigen::Vector2d> components;
        const std::vector<double> us = InterleavedMedianMicros(
            o.repetitions,
            {[&] {
               const Image8& f = frames[pick()];
               sink = sink + SumPixels(f.pixels.data(), width, height, width, path);
             },
             [&] { glint_blobs = detector.Detect(frames[pick()].View()); },
             [&] {
               if (path == ScanPath::kAvx2) sse2_blobs = sse2_detector.Detect(frames[pick()].View());
             },
             [&] { contours = ContoursWeighted(mats[pick()], o.threshold); },
             [&] { components = Components(mats[pick()], o.threshold, binary, labels, stats, centroids); }},
            [&] {
              // Warm: the frame back into the caches. Cold: a read of another cold copy, so that every
              // method starts with the memory streaming reads and with no write-back of the previous
              // method's buffers still in flight (which slowed the floor by half, after cv_components).
              sink = sink + SumPixels(frames[cold ? pick() : 0].pixels.data(), width, height, width, path);
            });
        const double floor_us = us[0], glint_us = us[1], sse2_us = us[2], contours_us = us[3], components_us = us[4];
        BlobBenchRow floor_row = Score("read_floor", field, {}, floor_us);
        floor_row.recall = 0;
        std::vector<cv::KeyPoint> keypoints;
        const int simple_reps = std::max(3, o.repetitions / 6);  // it is slow; fewer runs keep the bench short
        const double simple_us = MedianMicros(simple_reps, [&] { simple->detect(mats[pick()], keypoints); });
        std::vector<Eigen::Vector2d> simple_points;
        for (const auto& k : keypoints) simple_points.emplace_back(k.pt.x, k.pt.y);

        std::vector<BlobBenchRow> scored = {floor_row, Score("glint", field, Centroids(glint_blobs), glint_us)};
        if (path == ScanPath::kAvx2) scored.push_back(Score("glint_sse2", field, Centroids(sse2_blobs), sse2_us));
        for (BlobBenchRow row : {Score("cv_contours", field, contours, contours_us),
                                 Score("cv_components", field, components, components_us),
                                 Score("cv_simpleblob", field, simple_points, simple_us)})
          scored.push_back(row);
        for (BlobBenchRow row : scored) {
          row.cache = cache;
          row.ratio_to_floor = floor_us > 0 ? row.time_us / floor_us : 0.0;
          rows.push_back(row);
        }
      }
      if (progress)
        progress(std::to_string(width) + "x" + std::to_string(height) + ", " + std::to_string(count) + " markers done");
    }
  }
  return rows;
}

std::vector<BlobBenchTarget> EvaluateBlobTargets(const std::vector<BlobBenchRow>& rows, int markers) {
  std::vector<BlobBenchTarget> out;
  for (const BlobBenchRow& g : rows) {
    if (g.method != "glint" || g.markers != markers) continue;
    BlobBenchTarget t;
    t.width = g.width;
    t.height = g.height;
    t.markers = g.markers;
    t.cache = g.cache;
    t.glint_us = g.time_us;
    t.ratio_to_floor = g.ratio_to_floor;
    for (const BlobBenchRow& r : rows) {
      if (r.width != g.width || r.height != g.height || r.markers != g.markers || r.cache != g.cache) continue;
      if (r.method == "read_floor") t.floor_us = r.time_us;
      if (r.method.rfind("cv_", 0) == 0 && (t.best_opencv.empty() || r.time_us < t.opencv_us)) {
        t.best_opencv = r.method;
        t.opencv_us = r.time_us;
      }
    }
    t.speedup = t.glint_us > 0 ? t.opencv_us / t.glint_us : 0.0;
    t.floor_met = t.ratio_to_floor > 0 && t.ratio_to_floor <= FloorTarget(t.cache);
    t.opencv_met = t.speedup >= kOpenCvTarget;
    out.push_back(t);
  }
  return out;
}

}  // namespace glint::blobs
