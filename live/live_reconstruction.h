#pragma once
// The reconstruction stage of the live pipeline, one frame set at a time: correspondence and
// triangulation seeded by the tracker's predictions, tracking with persistent IDs (the same steps as
// reconstruct::SequenceReconstructor::Push, so a live run and the offline one agree exactly), causal
// gap filling of the tracks the tracker still holds (live_filler.h), and rigid-body poses
// (reconstruct/rigid_body.h) among the measured and predicted markers.

#include <optional>
#include <string>
#include <vector>

#include "core/frame_set.h"
#include "core/rig.h"
#include "live/live_filler.h"
#include "live/live_frame.h"
#include "reconstruct/camera_drift.h"
#include "reconstruct/correspondence.h"
#include "reconstruct/pipeline.h"
#include "reconstruct/rigid_body.h"
#include "reconstruct/time_alignment.h"
#include "reconstruct/tracker.h"

namespace glint::live {

struct LiveReconstructionOptions {
  reconstruct::ReconstructionOptions reconstruction;  // correspondence, tracker, use_prediction
  LiveFillerOptions fill;
  std::vector<reconstruct::RigidBodyDefinition> rigid_bodies;
  reconstruct::RigidBodyOptions rigid_body_options;
  // Watch every camera against the others and leave out (and re-estimate) one that moved
  // (reconstruct/camera_drift.h); rigs of 3 or more cameras.
  bool watch_cameras = true;
  reconstruct::DriftOptions drift;
};

// Wall time of the two halves of Process, seconds.
struct LiveReconstructionTiming {
  double reconstruction = 0.0;  // correspondence, triangulation, tracking
  double fill = 0.0;            // gap filling and rigid bodies
};

class LiveReconstruction {
 public:
  // Throws glint::Error for bad options or a rig of fewer than 2 cameras.
  LiveReconstruction(const LiveReconstructionOptions& options, const Rig& rig);

  // The output for the next set (sets in order; frame_index = set.index, timestamp = set.timestamp,
  // cameras = cameras present; capture_host_time is left 0 for the caller).
  LiveFrame Process(const FrameSet& set, LiveReconstructionTiming* timing = nullptr);

  int64_t filler_resets() const { return filler_.resets(); }
  // The camera monitor's event lines since the last call (one line per camera that moved or was
  // re-estimated); empty when cameras are not watched.
  std::vector<std::string> TakeMessages();
  // Per rig camera, the camera monitor's state as of the last frame (empty when cameras are not watched).
  const std::vector<reconstruct::CameraDriftState>& watched() const;
  // The rig with the poses of the cameras re-estimated so far (the calibrated rig if none was).
  const Rig& rig() const { return drift_ ? drift_->rig() : rig_; }
  // The calibrated rig with the final pose of every camera the monitor re-estimated and found back
  // to normal (a camera still drifted keeps its calibrated pose); `refined` (optional) gets one line
  // per such camera: "cam1 (moved 0.31 mm, turned 0.50 deg)".
  Rig RefinedRig(std::vector<std::string>* refined = nullptr) const;

 private:
  const FrameSet& WithoutMovedCameras(const FrameSet& set);
  void Watch(const FrameSet& set, const std::vector<reconstruct::Marker3D>& markers);

  LiveReconstructionOptions options_;
  Rig rig_;
  reconstruct::TimeAligner aligner_;  // the rig's time offsets (reconstruct/time_alignment.h)
  reconstruct::Reconstructor reconstructor_;
  std::optional<reconstruct::CameraDriftMonitor> drift_;
  std::vector<reconstruct::DriftStatus> drift_status_;  // per camera, as of the last frame
  FrameSet without_moved_;                              // scratch: the set without the moved cameras
  reconstruct::Tracker tracker_;
  LiveFiller filler_;
  std::vector<std::optional<Pose>> previous_pose_;  // per rigid body, while tracked
  std::vector<Pose> last_pose_;                     // per rigid body, the last tracked pose (identity before)
  std::vector<int> held_;                           // scratch: the tracker's IDs
};

}  // namespace glint::live
