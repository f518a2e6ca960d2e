#include "capture/recording_blobs.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <filesystem>
#include <limits>
#include <mutex>
#include <thread>
#include <utility>

#include "capture/image_io.h"
#include "capture/mirrored_cameras.h"
#include "core/error.h"
#include "geometry/statistics.h"

namespace glint::capture {

std::string RecordingBlobsOptions::Check() const {
  if (threads < 0) return "threads: expected 0 (automatic) or more";
  const std::string why = detector.Check();
  return why.empty() ? why : "detector: " + why;
}

namespace {

std::string SizeMismatch(const std::string& path, int width, int height, const Camera& cam) {
  return path + ": image is " + std::to_string(width) + "x" + std::to_string(height) + " but the rig says camera \"" +
         cam.name + "\" is " + std::to_string(cam.intrinsics.width) + "x" + std::to_string(cam.intrinsics.height);
}

GrayImage ReadCameraImage(const std::string& path, const Camera& cam) {
  GrayImage image = ReadGrayImage(path);
  if (image.Width() != cam.intrinsics.width || image.Height() != cam.intrinsics.height)
    throw Error(SizeMismatch(path, image.Width(), image.Height(), cam));
  return image;
}

// Runs job(i) for i in [0, count) on `threads` threads; the first exception is rethrown.
template <typename Job>
void ParallelFor(int count, int threads, const Job& job) {
  std::atomic<int> next{0};
  std::mutex mutex;
  std::exception_ptr error;
  auto worker = [&] {
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= count) return;
      try {
        job(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
        next = count;
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

int ThreadCount(int requested, int limit) {
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  return std::clamp(requested > 0 ? requested : std::min(hw, 8), 1, std::max(1, limit));
}

}  // namespace

void CheckRigMatchesRecording(const Rig& rig, const RecordingIndex& recording) {
  for (const Camera& cam : rig.cameras) {
    const int k = recording.FindCamera(cam.name);
    if (k < 0) {
      std::string have;
      for (const auto& c : recording.cameras) have += (have.empty() ? "" : ", ") + c.name;
      throw Error("rig camera \"" + cam.name + "\" has no images in recording " + recording.folder +
                  " (it has: " + have + ")");
    }
    const auto& files = recording.cameras[k];
    if (!files.video.empty())
      throw Error("camera \"" + cam.name + "\": video input (" + files.video +
                  ") is not supported here yet; use an image sequence");
    if (files.frames.empty()) throw Error("camera \"" + cam.name + "\": no images in " + recording.folder);
    if (recording.blobs_only) continue;  // no images to check the size of
    ReadCameraImage(FrameImagePath(recording.folder, cam.name, files.frames.front(), files.extension), cam);
  }
}

std::vector<FrameSet> RecordingBlobs(const RecordingBlobsOptions& options,
                                     const Rig& rig,
                                     const std::string& folder,
                                     bool* from_csv,
                                     const Progress& progress) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("recording blobs: " + why);
  const RecordingIndex rec = ReadRecordingIndex(folder);
  CheckRigMatchesRecording(rig, rec);
  const std::vector<char> mirrored = MirroredCameras(rig);
  const int nc = rig.NumCameras();
  std::vector<const RecordingIndex::CameraFiles*> files(nc);
  int64_t first = std::numeric_limits<int64_t>::max(), last = std::numeric_limits<int64_t>::min();
  for (int c = 0; c < nc; ++c) {
    files[c] = &rec.cameras[rec.FindCamera(rig.cameras[c].name)];
    first = std::min(first, files[c]->frames.front());
    last = std::max(last, files[c]->frames.back());
  }
  const int num_frames = static_cast<int>(last - first + 1);
  std::vector<FrameSet> frames(num_frames);
  for (int f = 0; f < num_frames; ++f) {
    frames[f].index = f;
    frames[f].cameras.resize(nc);
    for (int c = 0; c < nc; ++c) {
      frames[f].cameras[c].camera = c;
      frames[f].cameras[c].frame_id = first + f;
    }
  }
  for (int c = 0; c < nc; ++c)
    for (int64_t f : files[c]->frames) frames[f - first].cameras[c].present = true;

  if (rec.blobs_only && !options.use_recorded)
    throw Error(folder +
                ": a blob-only recording (blobs.csv, no images): there are no images to detect blobs in; "
                "use its blobs.csv (drop --detect)");
  const bool csv = options.use_recorded && rec.has_blobs;
  if (from_csv) *from_csv = csv;
  if (csv) {
    const std::string path = (std::filesystem::path(folder) / kRecordingBlobsFile).string();
    if (progress) progress("read blobs", 0, 1);
    std::vector<BlobRow> rows = ReadBlobsCsv(path);
    for (BlobRow& r : rows) {
      const int c = rig.FindCamera(r.camera);
      if (c < 0 || r.frame < first || r.frame > last) continue;
      CameraObservation& o = frames[r.frame - first].cameras[c];
      if (!o.present)
        throw Error(path + ": camera \"" + r.camera + "\" has blobs in frame " + std::to_string(r.frame) +
                    (rec.blobs_only ? " but timestamps.csv has no row for that frame" : " but no image of that frame"));
      o.blobs.blobs.push_back(r.blob);
    }
    if (progress) progress("read blobs", 1, 1);
    for (FrameSet& fs : frames) UnmirrorBlobs(rig, mirrored, &fs);
    return frames;
  }

  // Each camera's frames in order on one thread (one detector per camera).
  std::atomic<int> done{0};
  int64_t total64 = 0;
  for (int c = 0; c < nc; ++c) total64 += static_cast<int64_t>(files[c]->frames.size());
  const int total = static_cast<int>(total64);
  std::mutex progress_mutex;
  ParallelFor(nc, ThreadCount(options.threads, nc), [&](int c) {
    BlobDetector detector(options.detector);
    for (int64_t f : files[c]->frames) {
      const GrayImage image =
          ReadCameraImage(FrameImagePath(folder, rig.cameras[c].name, f, files[c]->extension), rig.cameras[c]);
      frames[f - first].cameras[c].blobs =
          image.bits == 8 ? detector.Detect(image.image8.View()) : detector.Detect(image.image16.View());
      const int d = ++done;
      if (progress && (d % 100 == 0 || d == total)) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress("detect", d, total);
      }
    }
  });
  for (FrameSet& fs : frames) UnmirrorBlobs(rig, mirrored, &fs);
  return frames;
}

double RecordingRateHz(const RecordingIndex& recording, const std::string& camera) {
  std::vector<std::pair<int64_t, double>> rows;
  for (const FrameTimestamp& t : recording.timestamps)
    if (t.camera == camera) rows.emplace_back(t.frame, t.t);
  std::sort(rows.begin(), rows.end());
  std::vector<double> periods;
  for (size_t i = 1; i < rows.size(); ++i) {
    const int64_t df = rows[i].first - rows[i - 1].first;
    if (df > 0) periods.push_back((rows[i].second - rows[i - 1].second) / static_cast<double>(df));
  }
  if (periods.empty()) return 0.0;
  const double p = geometry::Median(std::move(periods));
  // Clock stamps are rounded (to ns in timestamps.csv): report the rate to 1 mHz.
  return p > 0.0 ? std::round(1000.0 / p) / 1000.0 : 0.0;
}

}  // namespace glint::capture
