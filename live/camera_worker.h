#pragma once
// One camera of the live pipeline on its own thread: Grab from its CameraSource, reject frames whose
// size differs from the rig camera's, detect blobs with its own BlobDetector, record frame + blobs
// (optional, shared crash-safe Recorder), and hand the blobs on through the bounded grouping queue
// (a full queue drops the frame, counted; `lossless` waits instead). Faults are reported in one line
// each through the message callback (thread-safe by contract): failed start, disconnection and
// return, wrong frame size, a recorder that throws (recording then stops for every camera).

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "capture/blobs/blob_detector.h"
#include "capture/camera_source.h"
#include "capture/recorder.h"
#include "core/blob.h"
#include "core/camera.h"
#include "live/bounded_queue.h"
#include "live/latency_histogram.h"
#include "live/live_pipeline.h"

namespace glint::live {

class MemorySource;

// What a camera worker hands to the grouper: a frame's blobs, or (set_active) news that the camera
// is gone or back, in order with its frames.
struct DetectedFrame {
  int camera = 0;
  std::optional<bool> set_active;  // set: not a frame; FrameGrouper::SetActive(camera, *set_active)
  int64_t frame_id = -1;
  double device_timestamp = 0.0;  // s, the camera's clock
  double host_timestamp = 0.0;    // s, CLOCK_MONOTONIC arrival of the image
  double detected_time = 0.0;     // s, CLOCK_MONOTONIC when detection (and recording) finished
  BlobList blobs;
};

// Lets every worker start its source (which may take long: opening a device, preloading footage)
// before any grabs, so that replays and triggered cameras begin in step.
class StartGate {
 public:
  explicit StartGate(int workers) : remaining_(workers) {}
  // Called once per worker after its Start(); returns when every worker has called it or `stop` is set.
  void ArriveAndWait(const std::atomic<bool>& stop) {
    Arrive();
    std::unique_lock<std::mutex> lock(mutex_);
    while (remaining_ > 0 && !stop.load()) all_.wait_for(lock, std::chrono::milliseconds(20));
  }
  // Called once per worker after its Start(), which then polls open() itself.
  void Arrive() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (--remaining_ == 0) {
      open_time_ = capture::MonotonicNow();
      all_.notify_all();
    }
  }
  bool open() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return remaining_ <= 0;
  }
  // CLOCK_MONOTONIC when the last worker arrived (0 while closed).
  double open_time() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return open_time_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable all_;
  int remaining_;
  double open_time_ = 0.0;
};

// What the workers share: the queue, the recorder and the run's flags.
struct CameraWorkerContext {
  BoundedQueue<DetectedFrame>* queue = nullptr;
  bool lossless = false;
  double grab_timeout = 0.05;                                // s
  capture::Recorder* recorder = nullptr;                     // null: not recording
  std::atomic<bool>* recording = nullptr;                    // cleared by the first worker whose Write throws
  std::function<void(const std::string&)> message;           // thread-safe
  std::function<void(const std::string&)> recording_failed;  // called once, with the error
  const std::atomic<bool>* stop = nullptr;
  StartGate* gate = nullptr;  // null: grab at once
  // s a free-running camera waits at the gate for its first frame before it counts as started (a
  // camera may begin sending well after its acquisition started: Aravis's fake, up to 100 ms).
  double first_frame_timeout = 1.0;
  std::function<void()> on_thread_start;  // called first on the worker's thread (may be empty)
  // Called on the worker's thread with every frame and its blobs once they are queued for the
  // grouper (may be empty); must be quick and never block; may take the frame's image (the worker
  // is done with it).
  std::function<void(capture::Frame&, const BlobList&)> tap;
};

class CameraWorker {
 public:
  CameraWorker(int camera,
               const Camera& rig_camera,
               std::unique_ptr<capture::CameraSource> source,
               const capture::BlobDetectorOptions& detector);
  ~CameraWorker();
  CameraWorker(const CameraWorker&) = delete;
  CameraWorker& operator=(const CameraWorker&) = delete;

  void Start(const CameraWorkerContext& context);  // starts the thread (once)
  void Join();
  bool finished() const { return finished_.load(); }  // the source ended or failed
  // The counters (name, state, frames, drops, wrong sizes, blobs, recorded, detection latency); the
  // rates and `stalled` are the pipeline's to fill in.
  LiveCameraStats Snapshot() const;
  // The source's state and the host time of the last frame grabbed (0: none yet), cheaply.
  capture::SourceState State(double* last_frame_time = nullptr) const;
  const std::string& name() const { return name_; }
  // Thread-safe: the detector uses `options` (already checked) from the next frame on.
  void SetDetectorOptions(const capture::BlobDetectorOptions& options);
  // Thread-safe: the worker detects with a copy of `detector` (options and reflection mask) from the
  // next frame on.
  void SetDetector(const capture::BlobDetector& detector);
  std::string Describe() const { return source_->Describe(); }
  // Thread-safe: sets a device control on the worker's thread between two grabs
  // (CameraSource::SetControl) and returns what the device reads back. Throws glint::Error when the
  // source refuses, or when the worker does not take the request within timeout_s (not running).
  capture::CameraControlReading SetControl(capture::CameraControl control, double value, double timeout_s);

 private:
  void Loop();  // Run, with every exception caught and reported
  void Run();
  void CountSourceRejects();
  void WarmUp();                // before the start gate: first-touch costs of detection (camera_worker.cc)
  void DrainUntilAllStarted();  // a live camera's frames read and set aside until every camera started
  void Handle(capture::Frame& frame);
  void HandleDetected(capture::Frame& frame);
  void HandOver(capture::Frame& frame, DetectedFrame out, bool recorded);
  void WatchState();
  void ApplyControl();  // the pending SetControl request, on the worker's thread

  const int camera_;
  const std::string name_;
  const int width_, height_;
  std::unique_ptr<capture::CameraSource> source_;
  MemorySource* memory_source_ = nullptr;  // source_ if it is a replay from memory: frames go back to it
  capture::BlobDetector detector_;
  std::atomic<bool> options_pending_{false};
  capture::BlobDetectorOptions pending_options_;             // under mutex_ while options_pending_
  std::unique_ptr<capture::BlobDetector> pending_detector_;  // under mutex_: replaces pending_options_ when set
  CameraWorkerContext context_;
  struct ControlRequest {
    capture::CameraControl control = capture::CameraControl::kExposure;
    double value = 0.0;
    bool done = false;
    capture::CameraControlReading reading;
    std::string error;  // empty: applied
  };
  std::atomic<bool> control_pending_{false};
  std::mutex control_mutex_;
  std::condition_variable control_done_;
  ControlRequest* control_ = nullptr;  // under control_mutex_: the request waiting to be applied
  std::thread thread_;
  std::atomic<bool> finished_{false};
  mutable std::mutex mutex_;
  LiveCameraStats counters_;      // under mutex_
  double last_frame_time_ = 0.0;  // under mutex_: CLOCK_MONOTONIC of the last frame grabbed (0: none)
  capture::SourceState reported_ = capture::SourceState::kStopped;  // worker thread only
  bool reported_wrong_size_ = false;                                // worker thread only
  double last_watch_ = 0.0;      // worker thread: CLOCK_MONOTONIC of the last WatchState
  int64_t source_rejected_ = 0;  // the source's Stats().incomplete counted so far (worker thread)
};

}  // namespace glint::live
