#pragma once
// Camera pictures for the browser, off the pipeline's hot path: Offer() is called by every camera
// worker with each frame and its blobs (live::LiveFrameTap, after the frame was handed on) and
// costs an atomic load unless that camera's picture is due; then, if the encoder is not busy with
// that camera (try-lock: the worker never waits), it takes the frame's image by swapping buffers (no
// copy). A thread at lower priority (nice) reduces it to tile size keeping the brightest pixel of
// each k x k block (markers of a pixel or two stay visible; the camera viewed at full size keeps its
// size), scales the rest of the way (cv::INTER_AREA), encodes JPEG (OpenCV) and hands the picture
// message (protocol.h) on. The encoder keeps each camera's last frame (by swapping buffers again, no
// copy), so that a picture can be redrawn with blobs detected anew (a threshold or mask changed while
// no new frame arrives: a stalled camera, a paused replay), and offers each frame it takes to an
// observer (the reflection-mask learner), on its own thread. A frame that carries a picture made
// elsewhere (Frame::picture: a capture node's camera, which has no image here) is shown as it came,
// whenever it comes (the node paces its pictures).

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture/blobs/blob_detector.h"
#include "capture/camera_source.h"
#include "capture/picture.h"
#include "core/blob.h"
#include "studio/protocol.h"

namespace glint::studio {

struct PictureEncoderOptions {
  double rate_hz = 15.0;  // pictures per second per camera, at most
  int tile_width = 320;   // px, width of the pictures of every camera
  int full_width = 1280;  // px, at most, for the camera viewed at full size
  int jpeg_quality = 75;  // 1..100
  int nice = 10;          // added to the encoder thread's nice value (lower priority)

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

class PictureEncoder {
 public:
  using Output = std::function<void(std::string message)>;  // a picture message, on the encoder thread
  // Sees every frame the encoder takes (rig camera index, the frame at full size), on its thread.
  using Observer = std::function<void(int camera, const capture::Frame& frame)>;

  PictureEncoder(const PictureEncoderOptions& options, std::vector<std::string> camera_names, Output output);
  ~PictureEncoder();  // stops the thread
  PictureEncoder(const PictureEncoder&) = delete;
  PictureEncoder& operator=(const PictureEncoder&) = delete;

  // From any camera worker thread (Frame::camera is the rig index). Never blocks; may take the
  // frame's image, leaving an earlier buffer (or an empty image) in its place.
  void Offer(capture::Frame& frame, const BlobList& blobs);
  // The camera shown at full size (-1: none).
  void SetFullView(int camera) { full_view_ = camera; }
  // Sends camera `camera`'s last picture again with its blobs detected by `detector` (soon, on the
  // encoder thread; nothing if no frame of it was taken yet).
  void Redraw(int camera, const capture::BlobDetector& detector);
  // Set before frames flow (not thread-safe against Offer).
  void SetObserver(Observer observer) { observer_ = std::move(observer); }
  // Pictures are encoded only while someone watches.
  void SetActive(bool active) { active_ = active; }

  PictureStats Stats() const;

 private:
  struct Slot {
    std::mutex mutex;
    bool ready = false;  // under mutex: frame and blobs wait to be encoded
    capture::Frame frame;
    BlobList blobs;
    std::atomic<double> next_due{0.0};              // CLOCK_MONOTONIC when the next picture may be taken
    std::unique_ptr<capture::BlobDetector> redraw;  // under mutex: a redraw asked for, with this detector
    capture::Frame last;                            // encoder thread only: the last frame taken
    bool has_last = false;                          // encoder thread only
  };
  void Loop();
  void Emit(int camera, const capture::Frame& frame, const BlobList& blobs, capture::Frame* reduced);
  void EmitMade(int camera, const capture::EncodedPicture& picture);

  const PictureEncoderOptions options_;
  const std::vector<std::string> names_;
  Output output_;
  Observer observer_;
  std::vector<std::unique_ptr<Slot>> slots_;
  std::atomic<int> full_view_{-1};
  std::atomic<bool> active_{true};
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  bool stop_ = false;  // under wake_mutex_
  std::atomic<int64_t> encoded_{0}, skipped_{0};
  std::atomic<double> encode_seconds_{0.0};
  std::thread thread_;
};

}  // namespace glint::studio
