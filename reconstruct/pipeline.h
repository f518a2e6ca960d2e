#pragma once
// The reconstruction pipeline over a sequence: per frame, correspondence and triangulation (seeded by
// the tracker's predictions), then tracking with persistent IDs; at the end, labelled trajectories
// (one marker per track ID, "M000", "M001", ... in order of appearance) with a residual (metres) and
// a camera mask per measured sample. Gap filling is the prediction stage's job (predict/, above this
// layer); the apps chain them.
//
// Cameras whose calibration is clearly wrong (camera_check.h) are excluded once the check window is
// complete: their blobs are ignored from then on, with a one-line message naming each.
//
// ReconstructRecording runs it over a recording folder read by RecordingBlobs (capture/recording_blobs.h:
// the recording's blobs.csv, or blobs detected in its images). It judges the cameras over the first
// frames before the main pass, so that an excluded camera is left out of every frame.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "capture/recording_blobs.h"
#include "core/frame_set.h"
#include "core/huge_page_allocator.h"
#include "core/recording.h"
#include "core/rig.h"
#include "core/trajectories.h"
#include "reconstruct/camera_check.h"
#include "reconstruct/correspondence.h"
#include "reconstruct/time_alignment.h"
#include "reconstruct/track_join.h"
#include "reconstruct/tracker.h"

namespace glint::reconstruct {

// The frame-by-frame part: what SequenceReconstructor::Push and the live pipeline's reconstruction
// stage (live/live_reconstruction.h) both run.
struct ReconstructionOptions {
  CorrespondenceOptions correspondence;  // matching and triangulation
  TrackerOptions tracker;                // IDs
  bool use_prediction = true;            // seed each frame's matching with the tracks' predictions
  int min_track_frames = 5;              // tracks measured in fewer frames are left out of the output
  TimeAlignmentOptions time_alignment;   // blobs moved to the set's instant by the rig's "time_offset_s"

  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

// A recording's reconstruction: the per-frame options plus where the blobs come from, the rate and
// the camera check.
struct PipelineOptions : ReconstructionOptions {
  capture::RecordingBlobsOptions blobs;  // blobs.csv or detection (recordings only)
  double rate_hz = 0.0;                  // frames per second; 0: from timestamps.csv, else 120
  CameraCheckOptions camera_check;       // exclusion of miscalibrated cameras
  TrackJoinOptions track_join;           // broken tracks joined at the end (Finish; the whole take known)

  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

struct CameraSummary {
  std::string name;
  int64_t frames_missing = 0;  // frames of the sequence this camera has no image for
  int64_t blobs = 0;           // blobs detected
  int64_t observations = 0;    // blobs that support a marker
  double mean_error_px = 0.0;  // mean reprojection error of those observations
  CameraVerdict check;         // the calibration check (camera_check.h)
};

struct PipelineSummary {
  int frames = 0;
  int cameras = 0;
  int markers = 0;         // output trajectories (tracks kept)
  int tracks_dropped = 0;  // tracks shorter than min_track_frames
  int tracks_joined = 0;   // tracks continued by a later one (track_join.h)
  int64_t measured_samples = 0;
  int64_t two_view_samples = 0;
  double mean_residual_px = 0.0;  // over the measured samples kept
  double mean_residual_m = 0.0;
  int64_t ghosts_rejected = 0;
  std::vector<double> time_offsets;   // per rig camera, its "time_offset_s" (s) when any is nonzero, else empty
  TimeAlignmentStats time_alignment;  // the blobs moved to their frame's instant by those offsets
  double detect_seconds = 0.0;        // wall time of reading and detection
  double reconstruct_seconds = 0.0;   // wall time of correspondence, triangulation and tracking
  std::vector<CameraSummary> per_camera;
  std::vector<std::string> excluded;  // one line per camera excluded as miscalibrated
  std::vector<std::string> warnings;  // things the user should know (missing frames, a camera that fits badly)
};

// One frame's result.
struct FrameResult {
  std::vector<Marker3D> markers;
  std::vector<int> ids;  // track ID of each marker
  CorrespondenceStats stats;
};

class SequenceReconstructor {
 public:
  // Throws glint::Error for bad options or a rig of fewer than 2 cameras.
  SequenceReconstructor(const PipelineOptions& options, const Rig& rig);

  // Reconstructs and tracks the next frame (frames must come in order), its blobs first moved to its
  // instant where the rig has time offsets (time_alignment.h).
  const FrameResult& Push(const FrameSet& frame);

  // Leaves rig camera `camera` out of every later frame; `message` says why (PipelineSummary::excluded).
  void ExcludeCamera(int camera, const std::string& message);

  // The calibration check's verdicts (rig order), final once its window is complete.
  std::vector<CameraVerdict> CameraVerdicts() const;
  bool CameraCheckComplete() const { return check_.Complete(); }

  // The labelled trajectories of everything pushed so far, at rate_hz, and the summary figures
  // (frames, markers, residuals, ghosts, per-camera fit; detection fields are left as they are).
  // Broken tracks are joined first (options.track_join): a joined trajectory has its first piece's ID.
  Trajectories Finish(double rate_hz, PipelineSummary* summary) const;

 private:
  struct Stored {
    Eigen::Vector3d position;
    PositionCovariance covariance;
    int id;
    float residual_m;
    float residual_px;
    uint8_t camera_mask;
    bool two_view;
  };
  // Frame f's markers: stored_[frame_end_[f - 1], frame_end_[f]) (from 0 for f = 0).
  size_t FrameBegin(size_t f) const { return f == 0 ? 0 : frame_end_[f - 1]; }
  PipelineOptions options_;
  TimeAligner aligner_;
  Reconstructor reconstructor_;
  Tracker tracker_;
  FrameResult last_;
  std::vector<Eigen::Vector3d> predicted_, positions_;     // scratch of Push (the tracker's predictions, the markers)
  std::vector<Stored, HugePageAllocator<Stored>> stored_;  // every frame's markers, frame after frame
  std::vector<size_t> frame_end_;
  int64_t ghosts_ = 0;
  std::vector<CameraSummary> cameras_;
  CameraCheck check_;
  bool check_decided_ = false;
  std::vector<CameraVerdict> verdicts_;      // as decided at the end of the check window
  std::vector<char> excluded_;               // per rig camera
  std::vector<std::string> exclusions_;      // messages
  std::vector<std::string> check_warnings_;  // suspects kept
};

// Reads (RecordingBlobs), reconstructs and tracks a whole recording folder with `rig`. Throws
// glint::Error for a mismatch (CheckRigMatchesRecording) or an unreadable image (naming the file).
Trajectories ReconstructRecording(const PipelineOptions& options,
                                  const Rig& rig,
                                  const std::string& folder,
                                  PipelineSummary* summary,
                                  const Progress& progress = nullptr);

}  // namespace glint::reconstruct
