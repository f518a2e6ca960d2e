#include "studio/picture_encoder.h"

#include <algorithm>
#include <chrono>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "core/error.h"

namespace glint::studio {
std::string PictureEncoderOptions::Check() const {
  if (!(rate_hz > 0.0 && rate_hz <= 120.0)) return "rate_hz: expected (0, 120] pictures per second";
  if (tile_width < 32 || tile_width > 4096) return "tile_width: expected 32..4096 pixels";
  if (full_width < tile_width || full_width > 8192) return "full_width: expected tile_width..8192 pixels";
  if (jpeg_quality < 1 || jpeg_quality > 100) return "jpeg_quality: expected 1..100";
  if (nice < 0 || nice > 19) return "nice: expected 0..19";
  return "";
}

PictureEncoder::PictureEncoder(const PictureEncoderOptions& options,
                               std::vector<std::string> camera_names,
                               Output output)
    : options_(options), names_(std::move(camera_names)), output_(std::move(output)) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("picture encoder: " + why);
  for (size_t c = 0; c < names_.size(); ++c) slots_.push_back(std::make_unique<Slot>());
  thread_ = std::thread([this] { Loop(); });
}

PictureEncoder::~PictureEncoder() {
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void PictureEncoder::Offer(capture::Frame& frame, const BlobList& blobs) {
  if (!active_.load(std::memory_order_relaxed)) return;
  if (frame.camera < 0 || frame.camera >= static_cast<int>(slots_.size())) return;
  Slot& s = *slots_[frame.camera];
  const double now = capture::MonotonicNow();
  const bool made = frame.picture != nullptr;  // a node's picture, paced by the node
  if (!made && (frame.width() == 0 || now < s.next_due.load(std::memory_order_relaxed))) return;
  std::unique_lock<std::mutex> lock(s.mutex, std::try_to_lock);
  if (!lock.owns_lock() || s.ready) {
    ++skipped_;
    return;
  }
  std::swap(s.frame.image, frame.image);  // the worker is done with it (live::LiveFrameTap)
  s.frame.camera = frame.camera;
  s.frame.frame_id = frame.frame_id;
  s.frame.device_timestamp = frame.device_timestamp;
  s.frame.host_timestamp = frame.host_timestamp;
  s.frame.bit_depth = frame.bit_depth;
  s.frame.picture = std::move(frame.picture);
  s.blobs = blobs;
  s.ready = true;
  s.next_due = now + 1.0 / options_.rate_hz;
  lock.unlock();
  wake_.notify_one();
}

PictureStats PictureEncoder::Stats() const {
  PictureStats s;
  s.encoded = encoded_.load();
  s.skipped = skipped_.load();
  s.encode_ms = s.encoded > 0 ? 1e3 * encode_seconds_.load() / static_cast<double>(s.encoded) : 0.0;
  return s;
}

void PictureEncoder::Redraw(int camera, const capture::BlobDetector& detector) {
  if (camera < 0 || camera >= static_cast<int>(slots_.size())) return;
  {
    std::lock_guard<std::mutex> lock(slots_[camera]->mutex);
    slots_[camera]->redraw = std::make_unique<capture::BlobDetector>(detector);
  }
  wake_.notify_one();
}

void PictureEncoder::Emit(int c, const capture::Frame& frame, const BlobList& blobs, capture::Frame* reduced) {
  const double start = capture::MonotonicNow();
  const bool full = full_view_.load() == c;
  const int width = full ? options_.full_width : options_.tile_width;
  const int k = full ? 1 : std::max(1, frame.width() / options_.tile_width);
  PictureHeader h;
  h.camera = c;
  h.name = names_[c];
  h.frame = frame.frame_id;
  h.width = frame.width();
  h.height = frame.height();
  const capture::Frame* source = &frame;
  if (k > 1) {
    capture::ReduceBrightest(frame, k, reduced);
    source = reduced;
  }
  const std::vector<uint8_t> jpeg = capture::EncodePicture(*source, width, options_.jpeg_quality, &h.scale);
  h.scale /= k;  // picture pixels per camera image pixel
  std::string message = PictureMessage(h, blobs, jpeg);
  encode_seconds_ = encode_seconds_.load() + (capture::MonotonicNow() - start);
  ++encoded_;
  output_(std::move(message));
}

// A picture made elsewhere (a capture node's), sent as it came with the blobs of its image.
void PictureEncoder::EmitMade(int c, const capture::EncodedPicture& picture) {
  PictureHeader h;
  h.camera = c;
  h.name = names_[c];
  h.frame = picture.frame_id;
  h.width = picture.width;
  h.height = picture.height;
  h.scale = picture.scale;
  ++encoded_;
  output_(PictureMessage(h, picture.blobs, picture.jpeg));
}

void PictureEncoder::Loop() {
  // Lower priority than the pipeline: on Linux, setpriority on a thread id sets that thread's nice.
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), options_.nice);
  capture::Frame frame;
  BlobList blobs;
  capture::Frame reduced;
  bool worked = false;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(wake_mutex_);
      if (!worked) wake_.wait_for(lock, std::chrono::milliseconds(20));
      if (stop_) return;
    }
    worked = false;
    for (size_t c = 0; c < slots_.size(); ++c) {
      Slot& s = *slots_[c];
      std::unique_ptr<capture::BlobDetector> redraw;
      bool ready = false;
      {
        std::lock_guard<std::mutex> lock(s.mutex);
        redraw = std::move(s.redraw);
        if (s.ready) {
          std::swap(frame, s.frame);  // buffers change hands: neither side allocates again
          std::swap(blobs, s.blobs);
          s.ready = false;
          ready = true;
        }
      }
      if (ready && frame.picture) {
        worked = true;
        EmitMade(static_cast<int>(c), *frame.picture);
        frame.picture.reset();
        ready = false;
      }
      if (ready) {
        worked = true;
        if (observer_) {
          try {
            observer_(static_cast<int>(c), frame);
          } catch (const std::exception&) {
            // the observer reports its own errors; the pictures go on
          }
        }
        if (!redraw) Emit(static_cast<int>(c), frame, blobs, &reduced);
        std::swap(frame, s.last);  // kept for a redraw; the older buffer goes back to the camera
        s.has_last = true;
      }
      if (redraw && s.has_last) {
        worked = true;
        try {
          const BlobList again =
              s.last.Is16Bit() ? redraw->Detect(s.last.image16().View()) : redraw->Detect(s.last.image8().View());
          Emit(static_cast<int>(c), s.last, again, &reduced);
        } catch (const std::exception&) {
          // an image the detector cannot read was already reported by the camera's worker
        }
      }
    }
  }
}

}  // namespace glint::studio
