#pragma once
// Multi-camera calibration from one moving calibration board (ChArUco or chessboard) filmed by every
// camera at once:
//  1. intrinsics of each camera from its own views (calibration/intrinsics.h), unless given;
//  2. the board pose in each view (solvePnP with those intrinsics);
//  3. relative poses of camera pairs from instants where both see the board (cam_b_from_board *
//     board_from_cam_a; the most central of the candidates, as a robust mean), joined through the
//     view graph's maximum spanning tree (calibration/view_graph.h);
//  4. bundle adjustment over camera poses, board poses and optionally intrinsics under a robust loss,
//     with outlier rejection and a second solve;
//  5. optionally, for cameras that were not exposed together, a time shift per camera or per view
//     (the board seen a fraction of an instant early or late) estimated from the residuals and the
//     corners' image velocity, the corners corrected, and the adjustment solved again
//     (calibration/board_timing.h);
//  6. optionally, the covariance of the solution (calibration/bundle_covariance.h) into the rig.
// World frame of the result: the root camera's frame (see floor.h to change it). Metres.

#include <optional>
#include <string>
#include <vector>

#include "calibration/board.h"
#include "calibration/bundle_adjustment.h"
#include "calibration/bundle_covariance.h"
#include "calibration/intrinsics.h"
#include "core/rig.h"

namespace glint::calibration {

struct BoardRigOptions {
  IntrinsicsOptions intrinsics;        // per-camera intrinsics
  int min_corners = 6;                 // views with fewer corners give no board pose
  double max_view_rms_px = 3.0;        // views whose PnP error is larger are not used
  bool refine_intrinsics = true;       // also refine fx, fy, cx, cy, k1, k2 in the bundle adjustment
  bool refine_principal_point = true;  // ... cx, cy among them (with refine_intrinsics)
  double loss_scale_px = 1.0;          // Huber loss scale, pixels
  double outlier_px = 3.0;             // corners off by more than this (or 4x the RMS) are rejected
  int min_pair_instants = 2;           // pairs that see the board together fewer times get no edge
  int num_threads = 2;
  // Exposure timing of untriggered cameras (board_timing.h). kPerCamera: one shift per camera (a
  // constant clock offset); kPerView: one per camera and instant (jittery frame times). The root
  // camera's shifts are 0 (the gauge).
  enum class TimeShift { kNone, kPerCamera, kPerView };
  TimeShift time_shift = TimeShift::kNone;
  double time_shift_sigma = 0.15;    // prior standard deviation of a shift, instants
  double time_shift_noise_px = 0.5;  // corner noise assumed by that prior, pixels
  double max_time_shift = 0.5;       // |shift| is clamped to this, instants
  // Estimate-correct-solve rounds: the alternation converges slowly (each solve lets the board poses
  // take up part of the shifts; board_timing_test's synthetic sessions need 34 rounds for 60
  // instants, 40+ for 40). It stops earlier once no shift changes by more than time_shift_tolerance
  // (instants).
  int time_shift_rounds = 40;
  double time_shift_tolerance = 1e-3;
  // Views whose median corner speed (pixels per instant, from neighbouring frames) exceeds this give
  // no board pose (a fast board magnifies timing errors and blurs); 0: no limit. Intrinsics still use
  // every view.
  double max_board_speed_px = 0.0;
  // The calibration's own uncertainty: each camera's pose and refined intrinsics covariance from the
  // last bundle adjustment (bundle_covariance.h), written into the rig ("calibration_covariance").
  bool covariance = true;

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// One camera's board detections and, per detection frame, the common instant it belongs to.
struct BoardRigCamera {
  std::string name;
  BoardViews views;
  std::vector<int64_t> instant_of_frame;  // indexed by BoardDetection::frame; empty: the frame index itself
  // Intrinsics known from an earlier calibration (e.g. a dedicated close-up recording): used instead
  // of calibrating them from `views`, which a board moved through the rig's volume often covers too
  // sparsely to pin down focal length and distortion. The bundle adjustment still refines them if
  // BoardRigOptions::refine_intrinsics is set.
  std::optional<CameraIntrinsics> intrinsics;
  // Its driver mirrors its images and `views` were detected on them mirrored back
  // (BoardDetectionOptions::image_mirrored; "mirrored": true in its rig entry).
  bool image_mirrored = false;
};

struct BoardRigCameraStats {
  std::string name;
  int views = 0;                   // board views used
  int corners = 0;                 // inlier corners in the bundle adjustment
  double rms_px = 0.0;             // their RMS reprojection error
  double intrinsics_rms_px = 0.0;  // the single-camera calibration's RMS (0 for given intrinsics)
  int fast_views = 0;              // views left out for board speed (max_board_speed_px)
  double rms_time_shift = 0.0;     // RMS of the estimated time shifts over its inlier corners, instants
  std::vector<std::pair<int64_t, double>> time_shifts;  // (instant, shift in instants) per view; empty
                                                        // without BoardRigOptions::time_shift
};

struct BoardRigResult {
  Rig rig;
  std::vector<IntrinsicsResult> intrinsics;  // per camera
  std::vector<BoardRigCameraStats> cameras;
  std::vector<std::pair<int, int>> tree;  // (parent, child) edges the poses were chained along
  int board_poses = 0;                    // instants in the bundle adjustment
  double rms_px = 0.0;                    // global RMS over inlier corners, pixels
  double initial_rms_px = 0.0;            // before the bundle adjustment
  int time_shift_rounds = 0;              // estimate-correct-solve rounds run (BoardRigOptions::time_shift)
  BundleSummary bundle;
  BundleCovariance covariance;  // its covariance (BoardRigOptions::covariance); gauge: the root camera held
};

// Throws glint::Error naming the camera when its intrinsics cannot be calibrated or it never sees the
// board together with a camera already placed, and when a camera sees every board mirrored and its
// views agree with another camera's only as a mirrored image (a driver that flips the picture; see
// board.h), naming it with how to turn the flip off or to declare it.
BoardRigResult CalibrateBoardRig(const BoardRigOptions& options,
                                 const BoardSpec& board,
                                 const std::vector<BoardRigCamera>& cameras);

}  // namespace glint::calibration
