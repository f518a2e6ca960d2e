#pragma once
// Extrinsic (and optionally intrinsic) calibration of a camera rig from the 2D blobs of a waved wand:
// a one-marker wand (one bright marker; scale from a three-marker recording) or a three-marker wand
// (markers at known offsets along a rod, the middle one off-centre so that the ends can be told apart).
//
// 1. Wand observations: static blobs (reflections: the same position in many frames) are removed;
//    a camera-frame is used only if it shows exactly the expected blobs (one, or three collinear),
//    so frames with ghosts or two candidates are dropped before anything is estimated.
// 2. Initialisation without prior poses: essential matrices of every camera pair from normalised
//    coordinates (each camera's own intrinsics), the view graph's maximum spanning tree, poses
//    chained along it with each new edge's scale taken from already triangulated samples.
// 3. Global bundle adjustment (calibration/bundle_adjustment.h) under a robust loss, coarse to fine:
//    poses alone on a subsample of the wand frames, scale from the wand length, the same subsample with
//    wand-length terms and the chosen intrinsics (every point triangulated anew after each), then the
//    whole problem; observations off by more than the outlier threshold are rejected, points left
//    without two inliers triangulated anew, and the problem solved again until the inlier set stays.
//
// World frame of the result: the root camera's frame (see floor.h to put z up at the floor); with
// WandOptions::use_initial_poses, the initial rig's world frame (camera 0's pose held).

#include <cstdint>
#include <string>
#include <vector>

#include "calibration/bundle_adjustment.h"
#include "calibration/bundle_covariance.h"
#include "core/frame_set.h"
#include "core/progress.h"
#include "core/rig.h"
#include "core/trajectories.h"

namespace glint::calibration {

struct WandSpec {
  std::vector<double> offsets = {0.0};  // metres along the rod from marker 0, ascending; {0}: one marker

  int NumMarkers() const { return static_cast<int>(offsets.size()); }
  double Length() const { return offsets.back() - offsets.front(); }
  [[nodiscard]] std::string Check() const;  // one marker, or three with the middle one off-centre
};

// Glint's three-marker wand: markers at 0, 0.20 and 0.50 m along the rod (the middle one off-centre so
// that the ends can be told apart). The one definition: the app's default, the renderer's "wand" scene,
// the simulations.
WandSpec GlintWand();

// "1" (one marker) or "3:A,B" (three markers at 0, A and B metres). Throws glint::Error.
WandSpec ParseWandSpec(const std::string& text);

// Samples of a camera's image on a grid of cells: where the wand has been seen.
struct CoverageGrid {
  int cols = 8, rows = 6;
  int width = 0, height = 0;  // image size, pixels
  std::vector<int> counts;    // row-major, cols * rows

  CoverageGrid() = default;
  CoverageGrid(int cols, int rows, int width, int height);
  void Add(double x, double y);
  double Coverage() const;  // fraction of cells with at least one sample
};

// The wand markers one camera saw in one frame: pixels per marker, in WandSpec order.
struct WandObservation {
  int64_t frame = 0;
  int camera = 0;
  std::vector<Eigen::Vector2d> markers;
};

// BundleOptions' defaults with focal length and k1, k2 refined: what a wand calibration starts from
// (nominal intrinsics).
BundleOptions WandBundleOptions();

struct WandOptions {
  // The bundle adjustments: which intrinsics are refined, the robust loss, the wand-length terms'
  // sigma (distance_sigma_m), the solver, iterations and threads. The gauge (fixed_poses,
  // scale_camera) and the trust region are set by the calibration itself.
  BundleOptions bundle = WandBundleOptions();
  double ransac_threshold_px = 3.0;  // essential-matrix RANSAC threshold, pixels
  double init_outlier_px = 15.0;     // triangulation threshold while initialising, pixels
  double outlier_px = 2.0;           // final rejection threshold on reprojection errors, pixels
  double collinearity_px = 4.0;      // three-marker wand: middle blob within this of the end-to-end line
  double end_ratio_margin = 0.06;    // ... and its position ratio this far from 0.5 (else ambiguous)
  double static_radius_px = 1.5;     // blobs this close to a static position are reflections
  double static_fraction = 0.2;      // a position seen in more than this fraction of frames is static
  int min_samples_per_camera = 30;   // fewer usable observations: glint::Error naming the camera
  int min_pair_samples = 30;         // camera pairs with fewer common samples get no edge
  int max_pair_samples = 300;        // common samples used for a pair's RANSAC (evenly subsampled)
  int grid_cols = 8, grid_rows = 6;  // coverage grid
  bool allow_unknown_scale = false;  // with only one-marker data: accept an arbitrary scale
  // Start from `initial`'s poses (e.g. a known or the true rig) instead of the essential-matrix
  // initialisation; the refinement that follows is the same. Camera 0 then holds the gauge.
  bool use_initial_poses = false;
  int coarse_frames = 500;  // the first solves use at most this many wand frames (0: all)
  int max_rounds = 4;       // solves of the whole problem, outliers rejected between
  // Cameras without a common trigger (webcams) expose at different instants: a time offset per
  // camera estimated from the wand's image motion (each blob's velocity from the same camera's
  // neighbouring frames; the closed-form shift of board_timing.h fitted to the residuals), the blobs
  // corrected by offset x velocity and the problem solved again, alternating (each solve lets the
  // poses take up part of the offsets: the 4-camera test converges by ~0.55 per round, to 1e-3 frames
  // in 9). Camera 0 is the reference.
  bool estimate_time_offsets = false;
  int time_offset_rounds = 15;          // estimate-correct-solve rounds at most
  double time_offset_tolerance = 1e-3;  // frames: the rounds stop once no offset changes by more
  double max_time_offset = 0.5;         // frames: |offset| is clamped to this
  // The calibration's own uncertainty: each camera's pose and refined intrinsics covariance from the
  // last bundle adjustment (bundle_covariance.h), written into the rig ("calibration_covariance").
  bool covariance = true;
  // A camera's focal length counts as weakly determined (WandResult::focal_weak) when its standard
  // deviation exceeds this fraction of it. A one-marker wand alone with the focal lengths free can
  // leave them coupled to the scene's depth: on a rendered 4-camera ring (300 frames, 21-25 % of each
  // image covered) sigma 25.5 px of 550 (4.6 %), the result 8 px low and the camera ring 5 % small
  // once the L-frame sets the scale; a three-marker wand on the same ring: 0.06 px.
  double weak_focal_fraction = 0.005;

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// One recording of a wand: the blobs of every rig camera per instant.
struct WandSequence {
  WandSpec wand;
  std::vector<FrameSet> frames;
};

// Step 1 alone (also what a live collector shows): the usable observations of a sequence.
std::vector<WandObservation> ExtractWandObservations(const WandOptions& options,
                                                     const WandSequence& sequence,
                                                     int num_cameras);

// Where those observations fall in each camera's image: one grid (options.grid_cols x grid_rows)
// per rig camera, a sample per marker. What `glint calibrate wand` reports before solving and what
// `glint studio`'s wizard fills in live.
std::vector<CoverageGrid> WandCoverage(const WandOptions& options,
                                       const Rig& rig,
                                       const std::vector<WandObservation>& observations);

struct CameraStats {
  std::string name;
  int samples = 0;             // inlier observations (markers) in the final solution
  int rejected = 0;            // observations rejected as outliers
  double rms_px = 0.0;         // RMS reprojection error of the inliers, pixels
  CoverageGrid grid;           // inlier samples over the image
  double time_offset_s = 0.0;  // WandOptions::estimate_time_offsets: exposes this long after camera 0, s
  // The standard deviation of the calibrated fx from the covariance (WandOptions::covariance), px; 0
  // when the focal length was held or there is no covariance.
  double focal_sigma_px = 0.0;
};

struct WandResult {
  Rig rig;                   // intrinsics and cam_from_world of every camera
  bool scale_known = false;  // a three-marker wand fixed the scale
  double rms_px = 0.0;       // RMS over all inlier observations, pixels
  std::vector<CameraStats> cameras;
  int wand_samples = 0;             // three-marker frames triangulated
  double wand_error_mean_mm = 0.0;  // end-to-end length error of the bundle's points (which the
  double wand_error_std_mm = 0.0;   // wand-length terms pull towards zero): mean, std, millimetres
  // The same length with each end triangulated anew (geometry::TriangulateDlt over its inlier
  // observations) with the final rig and no length terms: how well the rig measures a known length. Millimetres.
  int wand_check_samples = 0;
  double wand_check_mean_mm = 0.0, wand_check_std_mm = 0.0;
  std::vector<Eigen::Vector3d> points;  // the triangulated marker positions (world, metres)
  // Where the wand was seen: the same positions as trajectories, a marker per wand marker ("wand0",
  // "wand1", "wand2" in WandSpec order) and a row per frame of each sequence (FrameSet::index from
  // the sequence's first to its last, the sequences one after another; FirstFrame: the first
  // sequence's first index; rate: 1 / frame_period_s, 0 where unknown). A marker is missing where it
  // was not triangulated (no usable observation in two cameras, or rejected as an outlier), so the
  // rows with all three markers of a three-marker wand are the wand_samples.
  Trajectories wand_path;
  std::vector<std::pair<int, int>> tree;  // view-graph edges used to chain the poses (parent, child);
                                          // empty with use_initial_poses
  BundleSummary bundle;                   // the last solve
  BundleCovariance covariance;            // its covariance (WandOptions::covariance)
  int time_offset_rounds = 0;             // estimate-correct-solve rounds run (estimate_time_offsets)
  double frame_period_s = 0.0;            // the recordings' frame period (from their timestamps), s
  int inlier_observations = 0;            // marker observations in the last solve (2 residuals each)
  int free_parameters = 0;                // parameters refined in the last solve (points, poses, intrinsics)
  int distance_terms = 0;                 // wand-length terms in the last solve
  double init_seconds = 0.0;              // observations, pairwise poses, view graph, chaining
  double bundle_seconds = 0.0;            // every bundle adjustment with the outlier rounds between
  double seconds = 0.0;                   // the whole calibration
  // The camera whose frame is the world frame: the tree's root, the best connected camera (not always
  // camera 0); -1 with use_initial_poses (the initial rig's world frame).
  int world_camera = -1;
  // Some camera's focal_sigma_px exceeds WandOptions::weak_focal_fraction of its focal length: the
  // recording does not pin the focal lengths down, and with them the rig's depth and scale.
  bool focal_weak = false;
};

// Calibrates the rig. `initial` gives the cameras' names, image sizes and starting intrinsics (its
// poses are ignored). Throws glint::Error naming the camera for a camera without enough samples or
// not connected to the others, and for a degenerate wand path (all samples of a camera on a line, or in
// one small spot: the wand held still). `progress` (may be empty) is told each step: stage
// "calibrate wand", done 0..5 of 5 (samples, initial poses, coarse solves, outlier rounds, results).
WandResult CalibrateWand(const WandOptions& options,
                         const Rig& initial,
                         const std::vector<WandSequence>& sequences,
                         const Progress& progress = nullptr);

}  // namespace glint::calibration
