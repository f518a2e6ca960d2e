#pragma once
// Recorded footage for scrubbing in glint studio: the recording folder's frames, each camera's image
// with its blobs (detected anew with the camera's current threshold), and the reconstructed markers
// of that frame with their provenance (measured, predicted, filled). The trajectories come from the
// offline reconstruction (reconstruct::ReconstructRecording, as `glint reconstruct`) and the best
// offline gap filler (predict::FillWithMethod), computed on a background thread at start-up.

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/recording.h"
#include "core/rig.h"
#include "core/trajectories.h"
#include "predict/method.h"

namespace glint::studio {

struct ReviewOptions {
  predict::FillMethod fill = predict::kBestOffline;  // gap filling of the reviewed trajectories
  int picture_width = 480;                           // px, width of every camera's picture
  int full_width = 1280;                             // px, at most, for the camera viewed at full size
  int jpeg_quality = 80;                             // 1..100
};

class RecordingReview {
 public:
  // Reads the folder's index and starts the reconstruction. Throws glint::Error naming the folder or
  // camera when the rig does not match the recording.
  RecordingReview(const ReviewOptions& options, const Rig& rig, const std::string& folder);
  ~RecordingReview();
  RecordingReview(const RecordingReview&) = delete;
  RecordingReview& operator=(const RecordingReview&) = delete;

  int64_t NumFrames() const { return num_frames_; }    // frames to scrub: 0..NumFrames()-1
  int64_t FirstFrame() const { return first_frame_; }  // recording frame index of frame 0
  // "reconstructing", "ready: N markers, M measured / F filled samples" or "failed: why".
  std::string State() const;
  bool Ready() const { return ready_.load(); }

  // The picture messages (protocol.h, review: true) of every camera's image of frame `k`, its blobs
  // detected with thresholds[camera]; `full_view` (rig index, -1: none) at full size. Throws
  // glint::Error naming the file when an image cannot be read.
  std::vector<std::string> Pictures(int64_t k, const std::vector<int>& thresholds, int full_view) const;
  // The review message (protocol.h) of frame `k`: its reconstructed markers (none while not ready).
  std::string Markers(int64_t k) const;

 private:
  void Reconstruct();

  const ReviewOptions options_;
  const Rig rig_;
  const std::string folder_;
  RecordingIndex index_;
  int64_t first_frame_ = 0;
  int64_t num_frames_ = 0;
  std::atomic<bool> ready_{false};
  mutable std::mutex mutex_;
  std::string state_ = "reconstructing";  // under mutex_
  Trajectories trajectories_;             // under mutex_, set once ready
  std::thread thread_;
};

}  // namespace glint::studio
