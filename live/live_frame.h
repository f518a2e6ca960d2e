#pragma once
// What the live pipeline puts out for one instant: the tracked (and gap-filled) 3D markers and the
// rigid bodies, with the times needed to measure latency. The streams (live/stream_*.h) send it; the
// C3D/TRC writer at the end of a live run collects it.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/pose.h"
#include "core/trajectories.h"

namespace glint::live {

struct LiveMarker {
  int id = 0;                                          // persistent track ID
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m, world frame of the rig
  float residual_m = 0.0f;                             // m, triangulation residual; 0 when predicted
  int cameras = 0;                                     // cameras that saw it; 0 when predicted
  uint64_t camera_mask = 0;                            // bit c: rig camera c saw it; 0 when predicted
  bool predicted = false;                              // true: estimated by the causal gap filler
  PositionCovariance covariance;                       // m²: of the triangulation, or the filler's (unknown: zeros)
};

struct LiveRigidBody {
  int id = 0;  // index of the body in the run's definitions
  std::string name;
  bool tracked = false;  // false: the pose is the last known one (or identity) and must not be used
  Pose world_from_body;
  float rms_m = 0.0f;  // m, fit error of the pose
  int markers = 0;     // body markers matched this frame
};

struct LiveFrame {
  int64_t frame_index = 0;         // consecutive set index from the frame grouper
  double timestamp = 0.0;          // s, the instant on the reference camera's clock
  double capture_host_time = 0.0;  // s, CLOCK_MONOTONIC: earliest host arrival of the frame's images
                                   // (end-to-end latency = output time - this)
  int cameras = 0;                 // cameras that delivered a frame for this instant
  std::vector<LiveMarker> markers;
  std::vector<LiveRigidBody> bodies;
};

}  // namespace glint::live
