#pragma once
// A scripted CameraSource for the live pipeline's tests: small 8-bit frames with a few bright square
// blobs, delivered as fast as grabbed or paced at a rate, with scripted faults: a failed start, a
// disconnection, a stall (streaming but silent), frames of the wrong size.

#include <chrono>
#include <stdexcept>
#include <thread>

#include "capture/camera_source.h"

namespace glint::live::testing {

struct FakeCameraScript {
  int width = 64, height = 64;
  int frames = 60;           // then the source ends
  double rate_hz = 0.0;      // > 0: pace frames at this rate (host clock); 0: as fast as grabbed
  double first_after = 0.0;  // s from Start() to the first paced frame (with rate_hz)
  bool fail_start = false;
  int disconnect_after = -1;  // >= 0: kDisconnected after this many frames
  int stall_after = -1;       // >= 0: silent (still streaming) after this many frames
  double stall_for = 0.0;     // s: > 0: the stall ends after this long (paced frames then catch up)
  int wrong_size_from = -1;   // frames [from, to) are delivered at half the size
  int wrong_size_to = -1;
  int throw_at = -1;          // >= 0: Grab throws std::runtime_error at this frame (as OpenCV may)
  bool free_running = false;  // streams from Start() on, as a live camera does (CameraSource::free_running)
};

class FakeCamera : public capture::CameraSource {
 public:
  explicit FakeCamera(const FakeCameraScript& script) : script_(script) {}
  std::string Describe() const override { return "fake"; }
  bool free_running() const override { return script_.free_running; }
  bool Start() override {
    if (script_.fail_start) {
      state_ = capture::SourceState::kFailed;
      return false;
    }
    state_ = capture::SourceState::kStreaming;
    start_ = capture::MonotonicNow();
    return true;
  }
  void Stop() override {
    if (state_ == capture::SourceState::kStreaming) state_ = capture::SourceState::kStopped;
  }
  std::optional<capture::Frame> Grab(double timeout_s) override {
    if (state_ != capture::SourceState::kStreaming) return std::nullopt;
    if (next_ == script_.disconnect_after) {
      state_ = capture::SourceState::kDisconnected;
      return std::nullopt;
    }
    if (next_ == script_.throw_at) throw std::runtime_error("scripted exception from the source");
    if (next_ >= script_.frames) {
      state_ = capture::SourceState::kEnded;
      return std::nullopt;
    }
    if (next_ == script_.stall_after && script_.stall_for > 0.0 && stall_began_ == 0.0)
      stall_began_ = capture::MonotonicNow();
    const bool stall_over = stall_began_ > 0.0 && capture::MonotonicNow() - stall_began_ >= script_.stall_for;
    if (next_ == script_.stall_after && !stall_over) {
      std::this_thread::sleep_for(std::chrono::duration<double>(timeout_s));
      ++stats_.timeouts;
      return std::nullopt;
    }
    if (script_.rate_hz > 0.0) {
      const double due = start_ + script_.first_after + next_ / script_.rate_hz;
      const double wait = due - capture::MonotonicNow();
      if (wait > timeout_s) {
        std::this_thread::sleep_for(std::chrono::duration<double>(timeout_s));
        return std::nullopt;
      }
      if (wait > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    }
    const bool wrong = next_ >= script_.wrong_size_from && next_ < script_.wrong_size_to;
    const int w = wrong ? script_.width / 2 : script_.width, h = wrong ? script_.height / 2 : script_.height;
    capture::Frame f;
    f.frame_id = next_;
    f.device_timestamp = next_ / (script_.rate_hz > 0.0 ? script_.rate_hz : 120.0);
    Image8 img;
    img.width = w;
    img.height = h;
    img.pixels.assign(static_cast<size_t>(w) * h, 5);
    // Three 3x3 blobs that move with the frame index.
    for (int b = 0; b < 3; ++b) {
      const int cx = 8 + (b * 17 + next_) % (w - 16), cy = 8 + b * (h - 16) / 3;
      for (int y = cy - 1; y <= cy + 1; ++y)
        for (int x = cx - 1; x <= cx + 1; ++x) img.pixels[static_cast<size_t>(y) * w + x] = 200;
    }
    f.image = std::move(img);
    ++next_;
    ++stats_.frames;
    f.host_timestamp = capture::MonotonicNow();
    return f;
  }
  capture::CameraSourceStats Stats() const override { return stats_; }
  capture::SourceState state() const override { return state_; }
  std::string last_error() const override {
    return state_ == capture::SourceState::kDisconnected
               ? "device unplugged (scripted)"
               : (state_ == capture::SourceState::kFailed ? "no such device (scripted)" : "");
  }

 private:
  FakeCameraScript script_;
  capture::SourceState state_ = capture::SourceState::kStopped;
  capture::CameraSourceStats stats_;
  int next_ = 0;
  double start_ = 0.0;
  double stall_began_ = 0.0;
};

}  // namespace glint::live::testing
