#pragma once
// A camera that moved: the most common silent failure of a rig (someone bumps a camera, a mount
// sags). The monitor watches each camera's reprojection residuals against the markers the *other*
// cameras agree on: every reconstructed marker that at least min_other_views other cameras see is
// re-triangulated from them alone, projected into the camera, and matched to its nearest blob there.
//
//   - excess: sqrt(max(0, level² - baseline²)) over the last window_s, where the level is the mean
//     |r|² of the window's better kept_share of pairs (a few wrong matches do not move it; a shift
//     moves every pair) and the baseline is the camera's own level learnt while it was normal (noise
//     of its centroids and of the others' triangulation); a shift of the whole image by s px gives an
//     excess of about s;
//   - drifted: excess >= alarm_px in two windows in a row (window_s apart: the shift was sustained);
//     of several such cameras only the worst (a moved camera spoils the markers the others are judged
//     against until it is left out). The caller then leaves it out of the reconstruction (Excluded());
//   - re-estimated: while drifted, the camera is judged in every frame and its pose is solved from the
//     window's marker / blob pairs (Gauss-Newton on the 6 pose parameters, core's Project Jacobian,
//     Huber weights), the next window's pairs matched with that pose. Once the residuals against it are
//     back at the baseline, clean pairs are collected until there are min_pose_pairs, the pose is solved
//     from them, the camera is "recovered" and rig() carries it.
//
// One line per event in TakeMessages(). Times are the frames' own (seconds).
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/frame_set.h"
#include "core/pose.h"
#include "core/rig.h"
#include "reconstruct/correspondence.h"

namespace glint::reconstruct {

struct DriftOptions {
  double window_s = 2.0;         // s, residuals are judged over windows this long
  double alarm_px = 0.5;         // px, excess residual that makes a camera drifted (two windows in a row)
  double recovered_px = 0.2;     // px, excess under which a re-estimated camera is back to normal
  int min_other_views = 2;       // a marker counts for camera c when this many other cameras see it
  double search_radius_px = 60;  // px, how far from a marker's projection its blob may be
  double ambiguity_ratio = 2.0;  // the nearest blob must be this much nearer than the second nearest
  // Cost: each frame judges one camera (in turn) against at most markers_per_frame of the markers (a
  // different subset each time); frames closer than min_interval_s to the last judged one are skipped.
  int markers_per_frame = 10;
  double min_interval_s = 0.0;    // s
  int min_pairs_per_window = 50;  // a window with fewer marker / blob pairs is not judged
  int min_pose_pairs = 1500;      // clean pairs (against a re-estimated pose) the final pose is solved from
  int max_pairs = 20000;          // pairs kept for a pose re-estimation (the most recent)
  double huber_px = 1.0;          // px, Huber threshold of the pose re-estimation
  // A window's residual level is the mean |r|² of its pairs' smallest `kept_share`: a few wrong
  // matches (a marker hidden in the camera and another's blob near its projection, merged blobs) must
  // not look like a shift, which moves every pair.
  double kept_share = 0.5;
  // A bumped camera turns on its mount: its pose is re-estimated as a turn about its centre first, and
  // as a full pose (centre too) only where the turn leaves residuals recovered_px or more above normal.
  // (A compact cloud of markers, such as one person, hardly tells a small shift of the centre from a
  // turn: the full pose then strays by millimetres.) false: always the full pose.
  bool prefer_turn = true;

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

enum class DriftStatus { kLearning, kOk, kDrifted, kRecovered };
const char* DriftStatusName(DriftStatus status);

struct CameraDriftState {
  DriftStatus status = DriftStatus::kLearning;
  double baseline_px = 0.0;  // residual level while normal (root of the better kept_share's mean |r|²)
  double excess_px = 0.0;    // of the last judged window
  int window_pairs = 0;      // marker / blob pairs of the last window (judged when >= min_pairs_per_window)
  double since_s = 0.0;      // time of the last status change
  int windows_over = 0;      // consecutive windows with excess >= alarm_px
  bool reestimated = false;  // its pose was re-estimated at least once since it moved
  double moved_mm = 0.0;     // re-estimated: how far the camera centre is from the calibrated one
  double turned_deg = 0.0;   // re-estimated: how far it is turned from the calibrated rotation
  // Drifted, with residuals normal against the re-estimated pose: clean pairs are being collected
  // for the final pose (pose_pairs of min_pose_pairs).
  bool confirming = false;
  int pose_pairs = 0;
};

class CameraDriftMonitor {
 public:
  // Throws glint::Error for options that fail Check() or a rig with fewer than 3 cameras.
  CameraDriftMonitor(const DriftOptions& options, const Rig& rig);

  // One frame: its blobs (one entry per rig camera) and the markers reconstructed from it.
  void Add(const FrameSet& frame, const std::vector<Marker3D>& markers);

  // True while camera c should be left out of the reconstruction (drifted, not yet recovered).
  bool Excluded(int camera) const { return state_[camera].status == DriftStatus::kDrifted; }
  const std::vector<CameraDriftState>& cameras() const { return state_; }
  // The rig with every recovered camera's re-estimated pose (the calibrated one elsewhere).
  const Rig& rig() const { return rig_; }
  // The event lines since the last call ("cam2 moved: residuals 1.9 px above normal for 4.0 s; left
  // out of the reconstruction, re-estimating its pose from the live markers").
  std::vector<std::string> TakeMessages();

 private:
  struct Pair {
    Eigen::Vector3d point;  // from the other cameras, world
    Eigen::Vector2d blob;   // the matched blob, pixels
  };
  struct Window {
    std::vector<double> sq;  // |r|² of each marker / blob pair, px²
    int tried = 0;           // markers projected into the image (sq: those matched to a blob)
  };
  void Judge(int camera, const FrameSet& frame, const std::vector<Marker3D>& markers);
  void Match(int camera, const FrameSet& frame, const std::vector<Eigen::Vector3d>& points);
  bool CloseWindow(int camera, double now_s);
  void CloseWindows(double now_s);
  void Reestimate(int camera);

  DriftOptions options_;
  Rig rig_;
  Rig calibrated_;  // as given: the centre a turn is about, and what moved_mm / turned_deg are against
  std::vector<CameraDriftState> state_;
  std::vector<Window> windows_;
  std::vector<std::vector<Pair>> pairs_;  // per camera, collected while drifted
  std::vector<std::string> messages_;
  double last_used_s_ = -1e300;
  double window_start_s_ = 0.0;  // every camera's window starts and ends together
  bool started_ = false;
  int next_camera_ = 0;    // judged by the next frame
  uint64_t rotation_ = 0;  // where the next frame's subset of markers starts
};

// The pose of `camera` that best explains the pairs' blobs (pixels) as projections of their points,
// from `initial`: Gauss-Newton with Huber weights (threshold huber_px). Returns the number of pairs
// within 3 huber_px at the end in *inliers (optional). keep_centre: only a turn about initial's
// camera centre (3 parameters: the rotation; t = -R C).
Pose SolveCameraPose(const Camera& camera,
                     const Pose& initial,
                     const std::vector<Eigen::Vector3d>& points,
                     const std::vector<Eigen::Vector2d>& blobs,
                     double huber_px,
                     int* inliers = nullptr,
                     bool keep_centre = false);

}  // namespace glint::reconstruct
