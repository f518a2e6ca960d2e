#include "live/camera_worker.h"

#include <sstream>

#include "core/error.h"
#include "live/memory_source.h"

namespace glint::live {

CameraWorker::CameraWorker(int camera,
                           const Camera& rig_camera,
                           std::unique_ptr<capture::CameraSource> source,
                           const capture::BlobDetectorOptions& detector)
    : camera_(camera),
      name_(rig_camera.name),
      width_(rig_camera.intrinsics.width),
      height_(rig_camera.intrinsics.height),
      source_(std::move(source)),
      detector_(detector) {
  GLINT_CHECK(source_ != nullptr);
  memory_source_ = dynamic_cast<MemorySource*>(source_.get());
  counters_.name = name_;
}

CameraWorker::~CameraWorker() { Join(); }

void CameraWorker::Start(const CameraWorkerContext& context) {
  GLINT_CHECK(!thread_.joinable() && context.queue && context.stop && context.message);
  context_ = context;
  thread_ = std::thread([this] { Loop(); });
}

void CameraWorker::Join() {
  if (thread_.joinable()) thread_.join();
}

LiveCameraStats CameraWorker::Snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

capture::SourceState CameraWorker::State(double* last_frame_time) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (last_frame_time) *last_frame_time = last_frame_time_;
  return counters_.state;
}

void CameraWorker::WatchState() {
  const capture::SourceState st = source_->state();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    counters_.state = st;
    const capture::CameraSourceStats stats = source_->Stats();
    counters_.source_dropped = stats.dropped;
    counters_.foreign = stats.foreign;
    counters_.clock_valid = stats.clock_valid;
    counters_.clock_offset = stats.clock_offset;
    counters_.clock_uncertainty = stats.clock_uncertainty;
    counters_.clock_source = stats.clock_source;
    counters_.clock_agrees = stats.clock_agrees;
  }
  CountSourceRejects();
  if (st == reported_) return;
  const std::string who = "camera " + name_ + " (" + source_->Describe() + ")";
  if (st == capture::SourceState::kDisconnected || st == capture::SourceState::kFailed) {
    // Every frame of this camera is queued already: the grouper stops waiting for it after them.
    DetectedFrame gone;
    gone.camera = camera_;
    gone.set_active = false;
    context_.queue->Push(std::move(gone));
  }
  if (st == capture::SourceState::kDisconnected) {
    context_.message(who + ": disconnected: " + source_->last_error() + "; going on with the other cameras");
  } else if (st == capture::SourceState::kFailed) {
    context_.message(who + ": failed: " + source_->last_error() + "; going on with the other cameras");
  } else if (st == capture::SourceState::kStreaming && reported_ == capture::SourceState::kDisconnected) {
    context_.message(who + ": streaming again");
  }
  reported_ = st;
}

// A live camera streams from its Start(), and may begin sending well after it (Aravis's fake camera
// polls for commands every 100 ms): it arrives at the gate with its first frame (or after
// first_frame_timeout), so that the run begins with every camera sending and no set waits for a
// camera that has not begun. Until every camera has, its frames are read and set aside, so that its
// stream never runs out of buffers (opening a GigE camera takes a few hundred ms); they came before
// the run (LiveCameraStats::before_run; the source counts them delivered).
void CameraWorker::DrainUntilAllStarted() {
  const double give_up = capture::MonotonicNow() + context_.first_frame_timeout;
  bool arrived = false;
  while (!context_.gate->open() && !context_.stop->load()) {
    const bool got = source_->Grab(0.005).has_value();
    if (got) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counters_.before_run;
    }
    if (!arrived && (got || capture::MonotonicNow() >= give_up)) {
      context_.gate->Arrive();
      arrived = true;
    }
  }
  if (!arrived) context_.gate->Arrive();  // stopped before: the others must not wait for it
}

void CameraWorker::WarmUp() {
  // A frame of the rig's size with a grid of bright 3x3 spots through the detector: its scratch
  // grows to its working size and this thread's heap holds a frame-sized block, so that the page
  // faults and allocations of a first detection (tens of ms, measured by glint bench live) are paid
  // before the run's clock starts instead of by its first frames.
  if (width_ <= 0 || height_ <= 0) return;
  Image8 image(width_, height_, 5);
  for (int y = 8; y + 1 < height_; y += 32)
    for (int x = 8; x + 1 < width_; x += 32)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) image.At(x + dx, y + dy) = 200;
  try {
    detector_.Detect(image.View());
    Image16 image16(width_, height_, 5);
    detector_.Detect(image16.View());
  } catch (const Error&) {
    // Detection errors are reported for real frames; a warm-up has nothing to say.
  }
}

void CameraWorker::Loop() {
  // Nothing a camera does may take the process down: an exception that escapes the source or the
  // detector (an OpenCV error on a corrupt image, bad_alloc on an absurd header) ends this camera
  // with one line, and the pipeline goes on with the others.
  try {
    Run();
  } catch (const std::exception& e) {
    context_.message("camera " + name_ + ": failed: " + e.what() + "; going on with the other cameras");
    try {
      source_->Stop();
    } catch (const std::exception&) {
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      counters_.state = capture::SourceState::kFailed;
    }
    reported_ = capture::SourceState::kFailed;
    // As for a camera that failed: the grouper stops waiting for it after what it queued.
    DetectedFrame gone;
    gone.camera = camera_;
    gone.set_active = false;
    context_.queue->Push(std::move(gone));
    finished_ = true;
  }
}

void CameraWorker::Run() {
  if (context_.on_thread_start) context_.on_thread_start();
  // The detector warms up before the source starts: a live camera streams from its Start(), and its
  // first frames would wait in the stream's buffers for the warm-up (100 ms at start measured against
  // arv-fake-gv-camera, tests/capture/aravis_standalone_test.py).
  WarmUp();
  const bool started = source_->Start();
  WatchState();
  if (context_.gate && started && source_->free_running()) {
    DrainUntilAllStarted();
  } else if (context_.gate) {
    context_.gate->ArriveAndWait(*context_.stop);
  }
  if (!started) {
    finished_ = true;
    return;
  }
  while (!context_.stop->load()) {
    if (control_pending_.load(std::memory_order_relaxed)) ApplyControl();
    std::optional<capture::Frame> frame = source_->Grab(context_.grab_timeout);
    if (!frame) {
      WatchState();
      const capture::SourceState st = source_->state();
      if (st == capture::SourceState::kEnded || st == capture::SourceState::kFailed ||
          st == capture::SourceState::kStopped)
        break;
      continue;
    }
    const double now = capture::MonotonicNow();
    if (reported_ != capture::SourceState::kStreaming || now - last_watch_ > 0.5) {  // counters twice a second
      WatchState();
      last_watch_ = now;
    }
    Handle(*frame);
    if (memory_source_) memory_source_->Recycle(std::move(*frame));  // its image for a later frame
  }
  source_->Stop();
  WatchState();
  // Its stream has ended (or the run stops): every frame of it is queued, and the sets after them
  // do not wait for it (a camera that stops first costs them nothing).
  DetectedFrame gone;
  gone.camera = camera_;
  gone.set_active = false;
  context_.queue->Push(std::move(gone));
  finished_ = true;
}

// Frames the source itself rejected (a recorded image of another size, an incomplete buffer) are
// counted with the worker's own wrong-size frames and reported once, naming the file or frame.
void CameraWorker::CountSourceRejects() {
  const int64_t rejected = source_->Stats().incomplete;
  if (rejected == source_rejected_) return;
  if (source_rejected_ == 0)
    context_.message("camera " + name_ + ": frame rejected by the source: " + source_->last_error() +
                     " (counted as wrong size)");
  std::lock_guard<std::mutex> lock(mutex_);
  counters_.wrong_size += rejected - source_rejected_;
  source_rejected_ = rejected;
}

capture::CameraControlReading CameraWorker::SetControl(capture::CameraControl control, double value, double timeout_s) {
  ControlRequest request;
  request.control = control;
  request.value = value;
  std::unique_lock<std::mutex> lock(control_mutex_);
  if (control_ != nullptr) throw Error("camera " + name_ + ": another control is being set");
  control_ = &request;
  control_pending_ = true;
  const bool done =
      control_done_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return request.done; });
  if (!done) {
    control_ = nullptr;
    control_pending_ = false;
    throw Error("camera " + name_ + ": " + capture::CameraControlName(control) + ": the camera is not running");
  }
  if (!request.error.empty()) throw Error(request.error);
  return request.reading;
}

void CameraWorker::ApplyControl() {
  std::lock_guard<std::mutex> lock(control_mutex_);
  control_pending_ = false;
  if (control_ == nullptr) return;
  try {
    control_->reading = source_->SetControl(control_->control, control_->value);
  } catch (const std::exception& e) {
    control_->error = e.what();
  }
  control_->done = true;
  control_ = nullptr;
  control_done_.notify_all();
}

void CameraWorker::SetDetectorOptions(const capture::BlobDetectorOptions& options) {
  std::lock_guard<std::mutex> lock(mutex_);
  pending_options_ = options;
  pending_detector_.reset();
  options_pending_ = true;
}

void CameraWorker::SetDetector(const capture::BlobDetector& detector) {
  auto copy = std::make_unique<capture::BlobDetector>(detector);
  std::lock_guard<std::mutex> lock(mutex_);
  pending_detector_ = std::move(copy);
  options_pending_ = true;
}

void CameraWorker::Handle(capture::Frame& frame) {
  frame.camera = camera_;
  CountSourceRejects();
  if (options_pending_.load(std::memory_order_relaxed)) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pending_detector_)
      detector_ = std::move(*pending_detector_);
    else
      detector_ = capture::BlobDetector(pending_options_);
    pending_detector_.reset();
    options_pending_ = false;
  }
  const double grabbed = capture::MonotonicNow();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++counters_.frames;
    last_frame_time_ = grabbed;
  }
  if (frame.blobs) {
    HandleDetected(frame);
    return;
  }
  if (frame.width() != width_ || frame.height() != height_) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counters_.wrong_size;
    }
    if (!reported_wrong_size_) {
      std::ostringstream os;
      os << "camera " << name_ << ": frame " << frame.frame_id << " is " << frame.width() << "x" << frame.height()
         << " but the rig says " << width_ << "x" << height_ << "; frames of the wrong size are rejected (counted)";
      context_.message(os.str());
      reported_wrong_size_ = true;
    }
    return;
  }
  DetectedFrame out;
  out.camera = camera_;
  out.frame_id = frame.frame_id;
  out.device_timestamp = frame.device_timestamp;
  out.host_timestamp = frame.host_timestamp;
  try {
    out.blobs = frame.Is16Bit() ? detector_.Detect(frame.image16().View()) : detector_.Detect(frame.image8().View());
  } catch (const std::exception& e) {
    context_.message("camera " + name_ + ": frame " + std::to_string(frame.frame_id) + " skipped: " + e.what());
    return;
  }
  bool recorded = false;
  if (context_.recorder && context_.recording->load()) {
    try {
      context_.recorder->Write(frame, &out.blobs);
      recorded = true;
    } catch (const Error& e) {
      if (context_.recording->exchange(false) && context_.recording_failed) context_.recording_failed(e.what());
    }
  }
  HandOver(frame, std::move(out), recorded);
}

// The detected frame into the queue (counted), then to the tap.
void CameraWorker::HandOver(capture::Frame& frame, DetectedFrame out, bool recorded) {
  BlobList tapped;
  if (context_.tap) tapped = out.blobs;  // the tap runs after the hand-over, off this frame's latency
  out.detected_time = capture::MonotonicNow();
  const int64_t blobs = static_cast<int64_t>(out.blobs.blobs.size());
  const double detection = out.detected_time - out.host_timestamp;
  const bool queued =
      context_.lossless ? context_.queue->Push(std::move(out)) : context_.queue->TryPush(std::move(out));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    counters_.blobs += blobs;
    counters_.recorded += recorded ? 1 : 0;
    counters_.queue_dropped += queued ? 0 : 1;
    counters_.detection.Add(detection);
  }
  if (context_.tap) context_.tap(frame, tapped);
}

// A frame whose blobs a capture node detected: no image to check, detect or record; handed on as is.
void CameraWorker::HandleDetected(capture::Frame& frame) {
  DetectedFrame out;
  out.camera = camera_;
  out.frame_id = frame.frame_id;
  out.device_timestamp = frame.device_timestamp;
  out.host_timestamp = frame.host_timestamp;
  out.blobs = std::move(*frame.blobs);
  HandOver(frame, std::move(out), false);
}

}  // namespace glint::live
