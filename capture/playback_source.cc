#include "capture/playback_source.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "capture/pacing.h"
#include "core/error.h"

namespace glint::capture {
namespace {

// Converts a decoded OpenCV image (gray or BGR, 8 or 16 bit) into a frame's owned image.
bool MatToFrame(const cv::Mat& decoded, Frame* frame) {
  if (decoded.empty()) return false;
  cv::Mat gray = decoded;
  if (decoded.channels() == 3)
    cv::cvtColor(decoded, gray, cv::COLOR_BGR2GRAY);
  else if (decoded.channels() == 4)
    cv::cvtColor(decoded, gray, cv::COLOR_BGRA2GRAY);
  if (gray.channels() != 1) return false;
  if (gray.depth() == CV_8U) {
    Image8 img(gray.cols, gray.rows);
    for (int y = 0; y < gray.rows; ++y)
      std::memcpy(&img.pixels[static_cast<size_t>(y) * gray.cols], gray.ptr(y), gray.cols);
    frame->image = std::move(img);
    frame->bit_depth = 8;
    return true;
  }
  if (gray.depth() == CV_16U) {
    Image16 img(gray.cols, gray.rows);
    for (int y = 0; y < gray.rows; ++y)
      std::memcpy(&img.pixels[static_cast<size_t>(y) * gray.cols], gray.ptr(y), 2 * static_cast<size_t>(gray.cols));
    frame->image = std::move(img);
    frame->bit_depth = 16;
    return true;
  }
  return false;
}

}  // namespace

std::string PlaybackSourceOptions::Check() const {
  if (folder.empty()) return "folder: empty";
  if (camera.empty()) return "camera: empty (a camera name of the recording, e.g. cam0)";
  if (camera_index < 0) return "camera_index: must be >= 0";
  if (!(speed > 0.0)) return "speed: must be > 0";
  if (!(rate_hz > 0.0)) return "rate_hz: must be > 0";
  if (width < 0 || height < 0 || (width == 0) != (height == 0)) return "width/height: both > 0, or both 0";
  return "";
}

struct PlaybackSource::Impl {
  PlaybackSourceOptions options;
  bool have_index = false;
  RecordingIndex index;
  RecordingIndex::CameraFiles files;
  std::map<int64_t, double> times;  // frame -> t from timestamps.csv
  std::vector<int64_t> frames;      // frame indices to deliver
  cv::VideoCapture video;
  std::vector<Frame> preloaded;
  // A blob-only recording (RecordingIndex::blobs_only): each frame's blobs from blobs.csv, delivered
  // as detected upstream (Frame::blobs, no image).
  std::map<int64_t, std::shared_ptr<BlobList>> recorded_blobs;
  size_t next = 0;
  double start_host = 0.0, first_t = 0.0;
  double start_at = 0.0;  // SetStartTime
  Frame pending;          // read, not yet delivered, when has_pending
  bool has_pending = false;
  int width = 0, height = 0;  // the camera's frame size (options, else the first frame's)
  int64_t wrong_size = 0;
  CameraSourceStats stats;
  SourceState st = SourceState::kStopped;
  std::string error;

  double TimeOf(int64_t frame) const {
    auto it = times.find(frame);
    return it != times.end() ? it->second : static_cast<double>(frame) / options.rate_hz;
  }

  bool Fail(const std::string& m) {
    error = m;
    st = SourceState::kFailed;
    video.release();
    return false;
  }

  // The file (and frame) that frame number `i` of `frames` comes from, for messages.
  std::string FrameName(size_t i) const {
    if (!files.video.empty()) return files.video + " frame " + std::to_string(frames[i]);
    return FrameImagePath(index.folder, files.name, frames[i], files.extension);
  }

  // Decodes frame number `i` of `frames`.
  bool Read(size_t i, Frame* frame) {
    const int64_t id = frames[i];
    frame->camera = options.camera_index;
    frame->frame_id = id;
    frame->device_timestamp = TimeOf(id);
    if (index.blobs_only) {
      const auto it = recorded_blobs.find(id);
      frame->blobs = it != recorded_blobs.end() ? it->second : std::make_shared<BlobList>();
      return true;
    }
    cv::Mat m;
    const std::string what = FrameName(i);
    if (!files.video.empty()) {
      if (!video.read(m)) return false;
    } else {
      try {
        m = cv::imread(what, cv::IMREAD_UNCHANGED);
      } catch (const cv::Exception& e) {  // e.g. a header declaring 100000x100000 pixels
        error = what + ": cannot decode (" + e.err + ")";
        return false;
      }
    }
    if (!MatToFrame(m, frame)) {
      error = what + ": cannot decode (expected an 8- or 16-bit grayscale image)";
      return false;
    }
    return true;
  }

  bool Open() {
    try {
      if (!have_index) index = ReadRecordingIndex(options.folder);
    } catch (const Error& e) {
      return Fail(e.what());
    }
    const int c = index.FindCamera(options.camera);
    if (c < 0) return Fail(options.folder + ": no camera '" + options.camera + "' in the recording");
    files = index.cameras[c];
    times.clear();
    for (const auto& row : index.timestamps)
      if (row.camera == options.camera) times[row.frame] = row.t;
    frames = files.frames;
    recorded_blobs.clear();
    if (index.blobs_only) {
      try {
        for (BlobRow& row : ReadBlobsCsv(options.folder + "/" + kRecordingBlobsFile)) {
          if (row.camera != options.camera) continue;
          std::shared_ptr<BlobList>& list = recorded_blobs[row.frame];
          if (!list) list = std::make_shared<BlobList>();
          list->blobs.push_back(row.blob);
        }
      } catch (const Error& e) {
        return Fail(e.what());
      }
    }
    if (!files.video.empty()) {
      if (!video.open(files.video)) return Fail(files.video + ": OpenCV cannot open the video");
      const auto n = static_cast<int64_t>(video.get(cv::CAP_PROP_FRAME_COUNT));
      frames.clear();
      for (int64_t k = 0; k < n; ++k) frames.push_back(k);
    }
    preloaded.clear();
    if (options.preload) {
      for (size_t i = 0; i < frames.size(); ++i) {
        Frame f;
        if (!Read(i, &f)) return Fail(error);
        preloaded.push_back(std::move(f));
      }
    }
    next = 0;
    has_pending = false;
    width = options.width;
    height = options.height;
    wrong_size = 0;
    start_host = MonotonicNow();
    first_t = frames.empty() ? 0.0 : TimeOf(frames[0]);
    st = SourceState::kStreaming;
    error.clear();
    return true;
  }

  // False (counted, and said in `error`) if frame number `i` is not of the camera's size.
  bool HasExpectedSize(size_t i, const Frame& frame) {
    if (frame.blobs) return true;  // blobs without an image: no size to check
    if (width == 0) {
      width = frame.width();
      height = frame.height();
    }
    if (frame.width() == width && frame.height() == height) return true;
    ++wrong_size;
    ++stats.incomplete;
    std::ostringstream os;
    os << FrameName(i) << ": " << frame.width() << "x" << frame.height() << ", expected " << width << "x" << height
       << " (frame skipped; " << wrong_size << " so far)";
    error = os.str();
    return false;
  }

  std::optional<Frame> Grab(double timeout_s) {
    if (st != SourceState::kStreaming) return std::nullopt;
    // Read (decode) first, then wait until the frame is due, so decoding does not delay delivery.
    while (!has_pending) {
      if (next >= frames.size()) {
        st = SourceState::kEnded;
        return std::nullopt;
      }
      if (options.preload) {
        pending = preloaded[next];
      } else if (!Read(next, &pending)) {
        st = SourceState::kFailed;
        return std::nullopt;
      }
      if (!HasExpectedSize(next, pending)) {
        ++next;
        continue;
      }
      has_pending = true;
    }
    if (options.realtime) {
      // The clock starts with the first frame delivered, not at Start(): a slow first read or a
      // late first Grab must not make the following frames come out at once.
      if (next == 0) start_host = start_at > 0.0 ? start_at : MonotonicNow();
      const double due = start_host + (TimeOf(frames[next]) - first_t) / options.speed;
      if (!WaitUntilDue(due, timeout_s, &stats)) return std::nullopt;
    }
    Frame f;
    std::swap(f, pending);
    has_pending = false;
    ++next;
    f.host_timestamp = MonotonicNow();
    ++stats.frames;
    return f;
  }
};

PlaybackSource::PlaybackSource(const PlaybackSourceOptions& options) : impl_(std::make_unique<Impl>()) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("playback options: " + why);
  impl_->options = options;
}

PlaybackSource::PlaybackSource(const PlaybackSourceOptions& options, const RecordingIndex& index)
    : PlaybackSource(options) {
  impl_->index = index;
  impl_->have_index = true;
}

PlaybackSource::~PlaybackSource() = default;

std::string PlaybackSource::Describe() const {
  return "playback " + impl_->options.folder + " " + impl_->options.camera;
}

bool PlaybackSource::Start() {
  impl_->stats = CameraSourceStats{};
  impl_->start_at = 0.0;
  return impl_->Open();
}

void PlaybackSource::Stop() {
  impl_->video.release();
  impl_->preloaded.clear();
  if (impl_->st == SourceState::kStreaming || impl_->st == SourceState::kEnded) impl_->st = SourceState::kStopped;
}

std::optional<Frame> PlaybackSource::Grab(double timeout_s) { return impl_->Grab(timeout_s); }
CameraSourceStats PlaybackSource::Stats() const { return impl_->stats; }
SourceState PlaybackSource::state() const { return impl_->st; }
std::string PlaybackSource::last_error() const { return impl_->error; }
void PlaybackSource::SetStartTime(double monotonic) { impl_->start_at = monotonic; }
int64_t PlaybackSource::num_frames() const { return static_cast<int64_t>(impl_->frames.size()); }
int64_t PlaybackSource::wrong_size_frames() const { return impl_->wrong_size; }

}  // namespace glint::capture
