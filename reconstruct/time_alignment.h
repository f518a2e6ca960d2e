#pragma once
// Cameras that expose at different instants (webcams without a common trigger): each camera's blobs
// moved to the frame set's common instant before correspondence and triangulation.
//
// Camera c exposes time_offset_s[c] after the set's instant (the rig camera's "time_offset_s", which
// `glint calibrate wand --time-offsets` estimates from the wand's motion, relative to the camera whose
// offset is 0). An offset below half a frame period never changes which frames form a set, but a
// marker moving at v px/s is seen v * offset px off where the other cameras see it: at 60 Hz, 8 ms
// and 1.5 m/s at 3 m (f = 1100 px) that is 4 px, centimetres in 3D. Each blob is moved back along
// its own track in that camera: its position at the set's instant is interpolated (or, for a negative
// offset, extrapolated) through the camera's last two or three frames,
//   x(t_k - o) = sum_i L_i(t_k - o) x_i      (Lagrange weights over the frames' instants t_i),
// which for two frames is x_k - o * v with v = (x_k - x_{k-1}) / (t_k - t_{k-1}), the backward
// difference (the bias of the linear one is a * o * (dt - o) / 2 for an image acceleration a).
//
// Why the camera's own previous frames and not the tracked 3D marker's velocity projected into the
// camera: the alignment runs before correspondence (it is what makes the views agree), when a blob
// is not yet any marker's; it needs no calibration (a camera's own pixels, not a projection through
// a pose the offsets distort), no tracker state (new and two-view markers are aligned from their
// second frame on) and no feedback from the 3D estimate it is meant to correct. The association is
// the nearest blob of the previous frame (moved on by its own last step where it has one: constant
// velocity, so that a match is within the noise rather than within the motion) within a gate, kept
// only when it is mutual and unambiguous (the second nearest is ratio times farther); a blob
// without one is left where it was seen.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/frame_set.h"
#include "core/rig.h"

namespace glint::reconstruct {

struct TimeAlignmentOptions {
  bool enabled = true;    // use the rig's "time_offset_s"; false: blobs as seen (the rig's offsets ignored)
  int order = 2;          // 1: linear through the last two frames; 2: quadratic through the last three
  double gate_px = 30.0;  // a blob's match in the camera's previous frame is at most this far, pixels
  double ratio = 2.0;     // ... and the second nearest at least this many times farther (unambiguous)

  std::string Check() const;  // empty if usable, else what is wrong, naming the field
};

// Each rig camera's "time_offset_s" (seconds; 0 where the field is absent). Throws glint::Error naming
// the camera when the field is not a finite number or is a second or more.
std::vector<double> RigTimeOffsets(const Rig& rig);

struct TimeAlignmentStats {
  int64_t blobs = 0;           // blobs of cameras with a nonzero offset
  int64_t moved = 0;           // of which moved to the set's instant
  int64_t unmatched = 0;       // left as seen: no unambiguous match in the camera's previous frame
  double mean_shift_px = 0.0;  // mean distance the moved blobs were moved
};

// Aligns the sets of one sequence, in order (it keeps each camera's last frames).
class TimeAligner {
 public:
  // Throws glint::Error for bad options or a bad "time_offset_s" (RigTimeOffsets).
  TimeAligner(const TimeAlignmentOptions& options, const Rig& rig);

  // False when disabled or every offset is 0: Align then returns its input.
  bool active() const { return active_; }
  const std::vector<double>& offsets() const { return offsets_; }

  // The set with each present camera's blobs moved to the set's instant (set.timestamp, with the
  // instants of earlier sets for the velocities); the input itself when !active(). The reference is
  // valid until the next call.
  const FrameSet& Align(const FrameSet& set);

  const TimeAlignmentStats& stats() const { return stats_; }

 private:
  struct Past {  // one earlier frame of one camera
    int64_t index = 0;
    double timestamp = 0.0;
    std::vector<Eigen::Vector2d> blobs;  // as seen
    std::vector<int> previous;           // per blob, its match in the frame before (-1: none)
  };
  void AlignCamera(int64_t index, double timestamp, CameraObservation* camera);

  TimeAlignmentOptions options_;
  std::vector<double> offsets_;
  bool active_ = false;
  std::vector<std::vector<Past>> past_;  // per camera, newest first, at most `order` frames
  FrameSet aligned_;
  TimeAlignmentStats stats_;
  double shift_sum_ = 0.0;
};

}  // namespace glint::reconstruct
