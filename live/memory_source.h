#pragma once
// Frames held in memory as a camera source: a replay that costs no decoding, for measuring the live
// pipeline at camera rates (glint bench live) and for tests. Frames come out in order, each a copy
// (as a real source hands over an owned image), paced at their device timestamps or as fast as
// grabbed. host_timestamp is the instant a frame was due when paced (so a late Grab shows in the
// latency), else the moment Grab hands it over.

#include <memory>
#include <string>
#include <vector>

#include "capture/camera_source.h"
#include "live/compact_frames.h"

namespace glint::live {

struct MemorySourceOptions {
  std::string name = "memory";  // for Describe()
  bool realtime = true;         // pace at the device timestamps; false: as fast as grabbed
  // Host time (CLOCK_MONOTONIC, s) at which the first frame's device timestamp is due; several
  // sources given the same start run in step, as triggered cameras do. 0: at the first Grab.
  double start_host_time = 0.0;
  // Plays the frames this many times in a row, as one longer recording: each loop adds the span of
  // the frame ids (last - first + 1) to the ids, and the span of the timestamps plus one frame period
  // (the span over the count less one) to the device timestamps. Cameras replayed together must hold
  // the same ids and times so that they stay in step across the seams. A long replay then needs no
  // more memory than one pass. More than 1 needs at least 2 frames.
  int loops = 1;
};

class MemorySource : public capture::CameraSource {
 public:
  // `frames` in order (device timestamps increasing when realtime).
  MemorySource(const MemorySourceOptions& options, std::shared_ptr<const std::vector<capture::Frame>> frames);
  // The same from frames held compactly (compact_frames.h), each expanded as it is grabbed.
  MemorySource(const MemorySourceOptions& options, std::shared_ptr<const CompactFrames> frames);

  std::string Describe() const override { return "memory " + options_.name; }
  bool Start() override;
  void Stop() override;
  std::optional<capture::Frame> Grab(double timeout_s) override;
  capture::CameraSourceStats Stats() const override { return stats_; }
  capture::SourceState state() const override { return state_; }
  std::string last_error() const override { return ""; }

  // s, how late the latest frame was handed over against its due time (realtime only).
  double last_lateness() const { return last_lateness_; }

  // Takes back a frame of compact footage this source handed over, once the caller is done with it
  // (the camera worker, after detection): its image is reused for a later frame, which then costs
  // writing the two frames' kept runs instead of every pixel (1.3 MB at 1280x1024, more than
  // detecting it; a camera's DMA costs the CPU nothing). Other frames, and images taken by the
  // caller, are ignored. Call on the thread that grabs.
  void Recycle(capture::Frame&& frame);

 private:
  MemorySourceOptions options_;
  void CheckLoops() const;  // throws glint::Error
  size_t Count() const { return frames_ ? frames_->size() : compact_->frames.size(); }
  int64_t FrameId(size_t k) const { return frames_ ? (*frames_)[k].frame_id : compact_->frames[k].frame_id; }
  double DeviceTimestamp(size_t k) const {
    return frames_ ? (*frames_)[k].device_timestamp : compact_->frames[k].device_timestamp;
  }

  void ExpandInto(size_t k, capture::Frame* out);  // frame k of compact_, in a spare image if there is one

  std::shared_ptr<const std::vector<capture::Frame>> frames_;  // one of these two is set
  std::shared_ptr<const CompactFrames> compact_;
  capture::SourceState state_ = capture::SourceState::kStopped;
  capture::CameraSourceStats stats_;
  size_t next_ = 0;  // frames handed over, all loops counted
  double start_ = 0.0;
  double last_lateness_ = 0.0;
  struct Lent {  // an image of compact footage handed over: its pixels and the frame it holds
    const uint8_t* data = nullptr;
    size_t k = 0;
  };
  std::vector<Lent> lent_;  // the latest few
  struct Spare {
    Image8 image;
    size_t k = 0;
  };
  std::vector<Spare> spares_;  // recycled images, each holding frame k expanded
};

}  // namespace glint::live
