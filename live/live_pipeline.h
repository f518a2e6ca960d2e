#pragma once
// The real-time pipeline: camera frames in, tracked and gap-filled 3D markers out, one LiveFrame per
// instant, within milliseconds of the images' arrival.
//
//   camera c: Grab (CameraSource) -> size check -> BlobDetector -> [Recorder]   one thread per camera
//        │ bounded queue (camera_queue_capacity per camera): full -> the frame is dropped, counted
//        ▼
//   FrameGrouper (by frame id or by timestamp; goes on without a stalled camera)     one thread
//        (blobs of a camera whose rig entry says "mirrored": true flipped back first, capture/
//        mirrored_cameras.h; timestamp grouping on the exposure instants corrected by the rig's
//        "time_offset_s", and the reconstruction moves each camera's blobs to the set's instant:
//        reconstruct/time_alignment.h)
//        │ bounded queue (set_queue_capacity): full -> the whole set is dropped, counted
//        ▼
//   Reconstructor + Tracker (reconstruct/), LiveFiller (causal, predict/), rigid bodies  one thread
//        ▼
//   sinks (streams, viewer; called on that thread) and the trajectories for the file at the end
//
// Queues never grow: when the host falls behind, whole frames are dropped and counted per camera and
// per stage. With `lossless` the queues wait for room instead (back-pressure), so that a replay of
// recorded footage as fast as possible processes every frame and gives exactly the result of the
// offline reconstruction (reconstruct::ReconstructRecording) of the same recording.
//
// Faults keep the pipeline running with what it has and are said in one line each (message
// handler): a camera that fails to start, disconnects (and, for sources that reopen, comes back),
// stalls (no frame for stall_timeout while others deliver), or delivers frames of the wrong size
// (sets stop waiting for a camera that is disconnected, failed, stalled or silent for
// grouper.inactive_after_frames periods, so that its absence adds no latency; it rejoins with its next frame)
// (rejected, counted); a recorder that throws (disk full): recording stops, live processing goes on,
// every frame recorded before stays readable (capture/recorder.h is crash-safe); a sink that throws
// is disabled.
//
// Latency (LiveStats), host CLOCK_MONOTONIC: end to end = the moment a LiveFrame is handed to the
// sinks - the earliest Frame::host_timestamp of its images; per stage: detection = detection done -
// host_timestamp (per camera frame), grouping = set emitted - earliest detection done of its frames
// (includes queue waits), reconstruction = correspondence + triangulation + tracking, fill = gap
// filling + rigid bodies.

#include <atomic>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "capture/blobs/blob_detector.h"
#include "capture/camera_source.h"
#include "capture/frame_grouper.h"
#include "capture/recorder.h"
#include "core/rig.h"
#include "core/trajectories.h"
#include "live/latency_histogram.h"
#include "live/live_filler.h"
#include "live/live_frame.h"
#include "reconstruct/camera_drift.h"
#include "reconstruct/pipeline.h"
#include "reconstruct/rigid_body.h"

namespace glint::live {

struct LivePipelineOptions {
  capture::BlobDetectorOptions detector;  // every camera's detector
  // Grouping (mode, max_delay_frames, inactive_after_frames, ...); num_cameras and frame_rate are set
  // from the rig and frame_rate. Lossless: max_delay_frames is at least lossless_max_delay_frames and
  // inactive_after_frames is 0 (replayed cameras run far apart; none is given up for silence).
  capture::FrameGrouperOptions grouper;
  // Correspondence, tracking, use_prediction and min_track_frames (the file's short tracks).
  reconstruct::ReconstructionOptions reconstruction;
  LiveFillerOptions fill;  // method kNone: no gap filling; rate_hz is set from frame_rate
  std::vector<reconstruct::RigidBodyDefinition> rigid_bodies;
  reconstruct::RigidBodyOptions rigid_body_options;

  double frame_rate = 120.0;  // Hz, nominal rate of every camera (grouping, filler, file)

  int camera_queue_capacity = 4;  // detected frames waiting for the grouper, per camera (one shared queue)
  int set_queue_capacity = 4;     // frame sets waiting for reconstruction
  // Wait for room instead of dropping (replays). Replayed cameras run ahead of time at different
  // speeds, so a set then waits up to lossless_max_delay_frames (periods of newer data) for a missing
  // camera: by default until it delivers or ends. A bound lets a replay's other cameras run that far
  // ahead and then loses the late camera's frames: with 600, a camera thread descheduled while five
  // blob-only cameras replayed on lost up to 1305 of 1320 frames as late (41 of 100 runs under two
  // busy loops, LivePipelineRefinedRig, session 17). Unbounded, the grouper holds the sets of the
  // cameras that ran ahead (their blobs), at most the take's.
  bool lossless = false;
  double lossless_max_delay_frames = std::numeric_limits<double>::infinity();

  double duration = 0.0;   // s of running; 0: until stopped or every source has ended
  int64_t max_frames = 0;  // LiveFrames to output; 0: no limit
  // s without a frame from a streaming camera before it is reported stalled; also the longest the run's
  // start waits for a started camera's first frame
  double stall_timeout = 1.0;
  double status_interval = 1.0;  // s between status callbacks
  double grab_timeout = 0.05;    // s, a worker's longest wait in Grab (also how fast it sees a stop)

  // 1..99: run the camera, grouping and reconstruction threads under SCHED_FIFO at this priority
  // (thread_priority.h; refused without the privilege, said in one line); 0: normal scheduling.
  int realtime_priority = 0;

  std::string record_folder;  // non-empty: record frames + blobs there (capture/recorder.h)
  capture::RecordingImageFormat record_format = capture::RecordingImageFormat::kPgm;

  bool collect_trajectories = true;  // keep the output for Collected()

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

struct LiveCameraStats {
  std::string name;
  capture::SourceState state = capture::SourceState::kStopped;
  int64_t frames = 0;            // frames grabbed
  int64_t before_run = 0;        // grabbed and set aside while other cameras were starting
  int64_t source_dropped = 0;    // lost before they reached the host (the source's count)
  int64_t wrong_size = 0;        // rejected: image size differs from the rig's
  int64_t queue_dropped = 0;     // dropped: the grouping queue was full
  int64_t blobs = 0;             // blobs detected in total
  int64_t recorded = 0;          // frames written by the recorder
  double fps = 0.0;              // frames grabbed per second over the last status interval
  double blobs_per_frame = 0.0;  // over the last status interval
  bool stalled = false;          // streaming but silent for stall_timeout
  LatencyHistogram detection;    // s, detection done - host arrival
  // A capture node's camera (nodes/): messages ignored, and the node's clock against the host's.
  int64_t foreign = 0;
  bool clock_valid = false;
  double clock_offset = 0.0;       // s, node clock - host clock
  double clock_uncertainty = 0.0;  // s
  int clock_source = 0;            // capture::CameraSourceStats::clock_source (0 round trips, 1-2 PTP)
  bool clock_agrees = true;        // with PTP: the round trips' estimate agrees
};

struct LiveStats {
  double elapsed = 0.0;  // s since Run started
  std::vector<LiveCameraStats> cameras;
  capture::FrameGrouperStats grouper;
  int64_t sets_dropped = 0;        // sets dropped because reconstruction was behind
  int64_t frames_output = 0;       // LiveFrames handed to the sinks
  int64_t frames_skipped = 0;      // set indices that never reached the output (dropped or no camera)
  int64_t frames_waiting_max = 0;  // most detected frames ever queued for the grouper (<= its capacity)
  int64_t sets_waiting_max = 0;    // most sets ever queued for reconstruction (<= set_queue_capacity)
  int markers = 0;                 // in the last LiveFrame
  int predicted = 0;               // of which predicted
  int64_t filler_resets = 0;
  bool recording = false;       // a recorder is writing
  std::string recording_error;  // why recording stopped (empty while it runs or if none)
  LatencyHistogram grouping, reconstruction, fill, end_to_end;  // s, the whole run
  LatencyHistogram end_to_end_recent;                           // s, since the previous status callback
  LatencyHistogram end_to_end_first_second;  // s, the sets output in the first second after the first
  double first_output_after = -1.0;  // s from the run's start (every source sending) to the first output; -1: none yet
  double first_latency = -1.0;       // s, end to end of the first output set; -1: none yet
  // The first sets grouped once every camera's clock model had settled (capture::kClockSettledFrames
  // frames in its fit): when the first came (s from the run's start; -1: none yet), its latency, and
  // the latency of those output in the second after it.
  double settled_after = -1.0;
  double first_settled_latency = -1.0;
  LatencyHistogram end_to_end_settled_second;
  double frame_period = 0.0;  // s, 1 / LivePipelineOptions::frame_rate
  // Per rig camera, the live camera monitor's state (reconstruct/camera_drift.h): learning, ok,
  // moved (left out, re-estimating), re-estimated (used again); empty when cameras are not watched.
  std::vector<reconstruct::CameraDriftState> watched;
};

using LiveSink = std::function<void(const LiveFrame&)>;
using LiveMessageHandler = std::function<void(const std::string& line)>;
using LiveStatusHandler = std::function<void(const LiveStats& stats)>;
// A look at every camera frame and its blobs, on that camera's worker thread once they are handed to
// the grouper (Frame::camera is the rig index). It must be quick and never block. The worker is done
// with the frame: the tap may take its image (std::swap, no copy) and leave another in its place.
using LiveFrameTap = std::function<void(capture::Frame& frame, const BlobList& blobs)>;

class LivePipeline {
 public:
  // sources[c] feeds rig camera c (Frame::camera is taken from the position). Throws glint::Error for
  // bad options, a rig of fewer than 2 cameras, a source count that differs from the rig's, or a
  // recording folder that cannot be created.
  LivePipeline(const LivePipelineOptions& options,
               const Rig& rig,
               std::vector<std::unique_ptr<capture::CameraSource>> sources);
  ~LivePipeline();
  LivePipeline(const LivePipeline&) = delete;
  LivePipeline& operator=(const LivePipeline&) = delete;

  // Before Run. Sinks are called in order on the reconstruction thread, one LiveFrame at a time.
  void AddSink(LiveSink sink);
  // One-line reports of faults and state changes (default: "glint live: <line>" on stderr).
  void SetMessageHandler(LiveMessageHandler handler);
  // Called from Run's thread every status_interval (default: nothing).
  void SetStatusHandler(LiveStatusHandler handler);

  // Before Run: a tap on every camera's frames (viewers).
  void SetFrameTap(LiveFrameTap tap);
  // Thread-safe, also during Run: rig camera `camera`'s detector uses `options` from its next frame
  // on. Throws glint::Error naming what is wrong when they fail Check() or the camera does not exist.
  void SetDetectorOptions(int camera, const capture::BlobDetectorOptions& options);
  // Thread-safe, also during Run: rig camera `camera` detects with a copy of `detector` (its options
  // and its static-reflection mask) from its next frame on.
  void SetDetector(int camera, const capture::BlobDetector& detector);
  // Thread-safe, during Run: sets a device control of rig camera `camera` (exposure, gain, frame
  // rate: capture/camera_controls.h) on its worker's thread between two grabs, and returns what the
  // device reads back. Throws glint::Error naming the camera and why (recorded footage has no
  // controls, the device refused, the camera is not running: no answer within timeout_s).
  capture::CameraControlReading SetCameraControl(int camera,
                                                 capture::CameraControl control,
                                                 double value,
                                                 double timeout_s = 2.0);

  // Runs until *stop becomes true, the duration or max_frames is reached, or every source has ended
  // or failed; then drains the queues and stops the sources. Returns the final figures. Once only.
  LiveStats Run(const std::atomic<bool>* stop = nullptr);

  // Thread-safe, also during Run: the rig with the final pose of every camera the live camera monitor
  // re-estimated after it moved (live_reconstruction.h; the calibrated rig if none was), and in
  // `refined` (optional) one line per such camera.
  Rig RefinedRig(std::vector<std::string>* refined = nullptr) const;
  // Thread-safe, also during Run: LiveStats::watched now. A message handler called for the monitor's
  // lines sees the state that made them.
  std::vector<reconstruct::CameraDriftState> WatchedCameras() const;

  // After Run: the output collected (trajectory_collector.h), at frame_rate.
  glint::Trajectories Collected() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// "12.3 s  cam0 120.0 fps 0 drop 7.0 blobs | ... | 7 markers (1 predicted)  latency 1.21 / 2.40 ms
// (median / p99)  drops: 0 sets"; the one-line status shown once a second.
std::string FormatStatusLine(const LiveStats& stats);

// The figures of a whole run, several lines: per camera frames, fps, drops, wrong sizes and blobs;
// sets output, dropped and skipped; latency median / p99 / max per stage and end to end (ms).
std::string FormatRunSummary(const LiveStats& stats);

}  // namespace glint::live
