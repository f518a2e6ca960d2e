#include "live/memory_source.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>

#include "capture/pacing.h"
#include "core/error.h"

namespace glint::live {

MemorySource::MemorySource(const MemorySourceOptions& options,
                           std::shared_ptr<const std::vector<capture::Frame>> frames)
    : options_(options), frames_(std::move(frames)) {
  GLINT_CHECK(frames_ != nullptr);
  CheckLoops();
}

MemorySource::MemorySource(const MemorySourceOptions& options, std::shared_ptr<const CompactFrames> frames)
    : options_(options), compact_(std::move(frames)) {
  GLINT_CHECK(compact_ != nullptr);
  CheckLoops();
}

void MemorySource::CheckLoops() const {
  if (options_.loops < 1) throw Error("memory source " + options_.name + ": loops must be >= 1");
  if (options_.loops > 1 && Count() < 2)
    throw Error("memory source " + options_.name + ": looping needs at least 2 frames, has " + std::to_string(Count()));
}

bool MemorySource::Start() {
  stats_ = capture::CameraSourceStats{};
  next_ = 0;
  start_ = options_.start_host_time;
  state_ = capture::SourceState::kStreaming;
  return true;
}

void MemorySource::Stop() {
  if (state_ == capture::SourceState::kStreaming || state_ == capture::SourceState::kEnded)
    state_ = capture::SourceState::kStopped;
}

std::optional<capture::Frame> MemorySource::Grab(double timeout_s) {
  if (state_ != capture::SourceState::kStreaming) return std::nullopt;
  const size_t n = Count();
  if (next_ >= n * static_cast<size_t>(options_.loops)) {
    state_ = capture::SourceState::kEnded;
    return std::nullopt;
  }
  const size_t loop = next_ / n;
  const size_t k = next_ % n;
  // Each further loop starts one frame period after the last frame of the previous one.
  const double first = DeviceTimestamp(0);
  const double period = n > 1 ? (DeviceTimestamp(n - 1) - first) / static_cast<double>(n - 1) : 0.0;
  const double loop_shift = static_cast<double>(loop) * period * static_cast<double>(n);
  const double device_timestamp = DeviceTimestamp(k) + loop_shift;
  double due = 0.0;
  if (options_.realtime) {
    if (start_ <= 0.0) start_ = capture::MonotonicNow();
    due = start_ + (device_timestamp - first);
    if (!capture::WaitUntilDue(due, timeout_s, &stats_)) return std::nullopt;
  }
  // The frame reached the host when it was due (a worker that grabs late does not hide its delay
  // from the latency figures), or now when not paced; the copy below counts as the pipeline's time.
  const double now = capture::MonotonicNow();
  std::optional<capture::Frame> out(std::in_place);
  if (frames_) {
    const capture::Frame& src = (*frames_)[k];
    out->camera = src.camera;
    out->frame_id = src.frame_id;
    out->bit_depth = src.bit_depth;
    if (src.Is16Bit())
      out->image.emplace<Image16>(src.image16());
    else
      out->image.emplace<Image8>(src.image8());
  } else {
    ExpandInto(k, &*out);
  }
  out->frame_id += static_cast<int64_t>(loop) * (FrameId(n - 1) - FrameId(0) + 1);
  out->device_timestamp = device_timestamp;
  ++next_;
  ++stats_.frames;
  out->host_timestamp = options_.realtime ? due : now;
  if (options_.realtime) last_lateness_ = now - due;
  return out;
}

namespace {
constexpr size_t kMaxLent = 8, kMaxSpares = 2;  // images remembered / kept for reuse per source
}  // namespace

void MemorySource::ExpandInto(size_t k, capture::Frame* out) {
  if (spares_.empty()) {
    ExpandFrame(*compact_, k, out);
  } else {
    Spare spare = std::move(spares_.back());
    spares_.pop_back();
    ReplacePixels(*compact_, spare.k, k, &spare.image);
    const CompactFrame& c = compact_->frames[k];
    out->camera = c.camera;
    out->frame_id = c.frame_id;
    out->device_timestamp = c.device_timestamp;
    out->bit_depth = c.bit_depth;
    out->image = std::move(spare.image);
  }
  // An image freed by its taker may have left its address to this one: the newer entry counts.
  const uint8_t* data = out->image8().pixels.data();
  lent_.erase(std::remove_if(lent_.begin(), lent_.end(), [&](const Lent& l) { return l.data == data; }), lent_.end());
  if (lent_.size() == kMaxLent) lent_.erase(lent_.begin());
  lent_.push_back({data, k});
}

void MemorySource::Recycle(capture::Frame&& frame) {
  if (!compact_ || frame.Is16Bit() || spares_.size() >= kMaxSpares) return;
  Image8& image = std::get<Image8>(frame.image);
  if (image.width != compact_->width || image.height != compact_->height ||
      image.pixels.size() != static_cast<size_t>(image.width) * image.height)
    return;
  for (size_t i = 0; i < lent_.size(); ++i) {
    if (lent_[i].data != image.pixels.data()) continue;
    spares_.push_back({std::move(image), lent_[i].k});
    lent_.erase(lent_.begin() + static_cast<std::ptrdiff_t>(i));
    return;
  }
}

}  // namespace glint::live
