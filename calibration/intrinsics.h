#pragma once
// Camera intrinsics from views of a calibration board: Zhang's method as OpenCV implements it
// (cv::calibrateCamera; Z. Zhang, "A flexible new technique for camera calibration", IEEE TPAMI 22(11),
// 2000), with a per-view error list and rejection of views whose error is far above the median.

#include <string>
#include <vector>

#include "calibration/board.h"
#include "core/camera.h"
#include "core/pose.h"

namespace glint::calibration {

struct IntrinsicsOptions {
  bool fix_aspect_ratio = false;     // CALIB_FIX_ASPECT_RATIO: fy / fx held (at 1)
  bool zero_tangential = false;      // CALIB_ZERO_TANGENT_DIST: p1 = p2 = 0
  bool fix_k3 = false;               // CALIB_FIX_K3: k3 = 0 (advisable for narrow lenses and few views)
  bool fix_principal_point = false;  // CALIB_FIX_PRINCIPAL_POINT: (cx, cy) at the image centre
  double reject_factor = 3.0;        // a view whose RMS exceeds this times the median is dropped; 0: keep all
  double reject_floor_px = 0.5;      // ... but never a view whose RMS is below this (pixels)
  int max_rejection_rounds = 3;      // re-calibrations after dropping views
  int min_views = 3;                 // fewer usable views: glint::Error
  int min_points_per_view = 6;       // views with fewer corners are not used
  int max_iterations = 30;           // Levenberg-Marquardt iterations per calibration (OpenCV's default)
  // ... and its stop on the relative change of the parameter vector (OpenCV's default: DBL_EPSILON,
  // which runs every iteration; each costs a dense solve over 6 x views + 14 parameters).
  double epsilon = 1e-9;

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

struct ViewError {
  std::string source;   // image or video file
  int64_t frame = -1;   // frame (video) or list position (images)
  int points = 0;       // corners in the view
  double rms_px = 0.0;  // RMS reprojection error of this view under the final calibration, pixels
  bool used = false;    // kept in the final calibration
};

struct IntrinsicsResult {
  CameraIntrinsics intrinsics;
  double rms_px = 0.0;            // RMS over the used views' corners (as cv::calibrateCamera returns it)
  double rms_all_views_px = 0.0;  // RMS of the first calibration, before any view was rejected
  int views_used = 0;
  std::vector<ViewError> views;      // every view given, in input order
  std::vector<Pose> cam_from_board;  // per view (input order) under the final intrinsics; identity if unused
};

// Calibrates one camera from its board views. Throws glint::Error naming the camera when there are
// fewer than min_views usable views or the calibration fails.
IntrinsicsResult CalibrateIntrinsics(const IntrinsicsOptions& options, const BoardSpec& board, const BoardViews& views);

// The board pose in one view for known intrinsics (cv::solvePnP, iterative, from the planar
// homography), and its RMS reprojection error in pixels. false if the pose cannot be found. A mirrored
// view's corners are on the board's back face (BoardSpec::CornerOnFace).
bool EstimateBoardPose(const CameraIntrinsics& intrinsics,
                       const BoardSpec& board,
                       const BoardDetection& view,
                       Pose* cam_from_board,
                       double* rms_px);

}  // namespace glint::calibration
