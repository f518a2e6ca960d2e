#pragma once
// Multi-view correspondence: which blobs of which cameras are the same marker, and where it is.
//
// Per frame (a FrameSet):
//  1. every blob is undistorted (core's UndistortToNormalized) to an ideal pixel and a world ray;
//  2. seeds: each predicted 3D point (from the tracker, optional) is projected into every camera and
//     takes the nearest blob within seed_gate_px; two or more views make a hypothesis;
//  3. pairs: for every camera pair (i, j) the fundamental matrix of the ideal pixels,
//     F = K_j⁻ᵀ [t]ₓ R K_i⁻¹ with (R, t) = cam_j_from_cam_i (Hartley & Zisserman, section 9.2.2), is
//     precomputed once. Every epipolar line in camera j passes through the epipole of camera i, so the
//     blobs of j are sorted by their angle about that epipole (or by their offset across the lines
//     when the epipole is at infinity); a blob of i queries only the blobs whose angle lies within
//     the window that the gate allows, then the exact symmetric epipolar distance is gated in px.
//     Prediction-guided matching (epipolar index with skip_explained_pairs): a blob of i that already
//     supports a hypothesis of 3 or more views queries only the blobs of j that no seed of step 2
//     explains in 3 or more views, so markers found from predictions skip the pairwise search;
//  4. each candidate pair is triangulated (ray midpoint), projected into every other camera in whose
//     image it falls, and takes the nearest blob within reprojection_gate_px there; the support is
//     refined by Gauss–Newton (triangulation.h) and views whose error exceeds the gate are dropped;
//  5. conflict resolution, greedy: hypotheses by support (most views first), then by residual; one is
//     accepted when none of its blobs is taken, otherwise it loses the taken blobs, is refined again
//     and goes back into the queue if min_views remain. So each blob supports at most one marker;
//  6. ghost rejection: two-view hypotheses exist only where a pair of rays happens to meet; step 5
//     removes those whose blobs are better explained by markers seen in more views, and a two-view
//     point is also rejected where more than max_unexplained_views_two_view other cameras should see
//     it and have no blob there, not counting cameras whose view is plausibly blocked by a marker
//     accepted in front of the point (occluder_* options; the markers of a body sit on the surface
//     that hides it). Points seeded by a prediction (continuing a track) skip this test.
//
// Every output marker carries its residual (px and m), its cameras and blobs, and a 3×3 covariance
// ((Σ_i J_iᵀ J_i / σ_i²)⁻¹ with σ_i the centroid noise of view i (per_view_noise), plus the rig's
// calibration uncertainty propagated to the point (calibration_noise, geometry/calibration_noise.h)).
// Units: metres, pixels.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/frame_set.h"
#include "core/rig.h"
#include "reconstruct/triangulation.h"

namespace glint::reconstruct {

struct CorrespondenceOptions {
  double epipolar_gate_px = 1.5;           // px, largest distance of a blob from the other blob's epipolar line
  double reprojection_gate_px = 2.0;       // px, largest reprojection error of a supporting view
  double seed_gate_px = 6.0;               // px, how far from a predicted point's projection a blob may be
  int min_views = 2;                       // views a marker needs (>= 2)
  double min_ray_angle_deg = 2.0;          // two-view hypotheses whose rays meet at a smaller angle are dropped
  int max_unexplained_views_two_view = 1;  // a two-view point is a ghost if more cameras than this should
                                           // see it (in front, inside the image) and have no blob there
  // Occluder reasoning for the two-view test (step 6): a camera with no blob where a two-view point
  // projects does not count as unexplained when a marker it sees (accepted in this frame) lies in front
  // of the point: within occluder_radius_m of the line of sight, at least occluder_min_gap_m nearer the
  // camera and within occluder_max_distance_m of the point (on a body the markers sit on the surface
  // that blocks the view). Only a point that fits within occluder_max_residual_px and whose rays meet
  // at occluder_min_ray_angle_deg or more is let through this way. 0 in radius or distance: off.
  double occluder_radius_m = 0.10;           // m, blocker distance from the line of sight
  double occluder_max_distance_m = 0.3;      // m, blocker distance from the point
  double occluder_min_gap_m = 0.1;           // m, how much nearer the camera the blocker must be
  double occluder_max_residual_px = 0.5;     // px, RMS fit of a point let through this way
  double occluder_min_ray_angle_deg = 60.0;  // degrees, its two rays meet at this angle or more
  double image_margin_px = 2.0;              // a point "should be seen" when it projects this far inside the image
  double min_depth = 0.05;                   // m, points closer to a camera (or behind it) are not seen by it
  bool use_epipolar_index = true;            // false: test every blob pair (brute force, for benchmarks)
  // Skip a candidate pair whose two blobs both already support hypotheses of 3 or more views (such
  // a pair could only form a ghost that conflict resolution would reject).
  bool skip_explained_pairs = true;
  RefineOptions refine;  // Gauss–Newton and the centroid noise for the covariance
  // Each output marker's covariance (Marker3D::covariance) from each view's own centroid noise
  // (geometry/point_covariance.h): the camera's from the rig (wand_rms_px / sqrt 2, else
  // refine.pixel_sigma), grown for blobs whose centroid is biased by a neighbour or the border.
  // false: the fit's refine.pixel_sigma² (JᵀJ)⁻¹ for every view alike.
  bool per_view_noise = true;
  // Measured on rendered blobs at 6 DN sensor noise (tests/calibration/blob_flag_noise_test.cc).
  double merged_noise_factor = 2.9;   // × the noise of a blob split from touching markers (Blob2D::kSplit)
  double clipped_noise_factor = 5.6;  // × the noise of a blob touching the image border (kTouchesBorder)
  // With per_view_noise: add the calibration's own uncertainty (the rig's "calibration_covariance",
  // with the cameras' cross blocks), propagated to first order (geometry/calibration_noise.h).
  bool calibration_noise = true;

  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

// One reconstructed 3D marker.
struct Marker3D {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();    // world, metres
  double residual_px = 0.0;                              // RMS reprojection error over its views, pixels
  double residual_m = 0.0;                               // RMS distance to its rays, metres
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // m²
  std::vector<Observation> observations;                 // the supporting blobs' centroids, one per camera
  std::vector<int> blobs;                                // blob index in its camera's BlobList (same order)
  std::vector<double> errors_px;                         // reprojection error of each observation, px (same order;
                                                         // may be empty)
  uint64_t camera_mask = 0;                              // bit c: rig camera c supports the marker (first 64)
  bool seeded = false;                                   // found from a predicted point

  int NumViews() const { return static_cast<int>(observations.size()); }
};

// What a frame's correspondence did.
struct CorrespondenceStats {
  int64_t pair_tests = 0;       // blob pairs whose epipolar distance was computed
  int64_t pair_candidates = 0;  // pairs within the epipolar gate
  int64_t pairs_explained = 0;  // candidates skipped because both blobs were explained (skip_explained_pairs;
                                // pairs that prediction-guided matching never tests are not counted)
  int hypotheses = 0;           // hypotheses formed (after support search and refinement)
  int seeded = 0;               // hypotheses from predicted points
  int accepted = 0;             // markers output
  int two_view = 0;             // of which seen by exactly two cameras
  int ghosts_rejected = 0;      // rejected hypotheses that share at most one blob with any accepted marker
};

// Correspondence and triangulation for one rig. Holds the per-pair epipolar geometry and scratch
// buffers: one per thread.
class Reconstructor {
 public:
  // Throws glint::Error if options.Check() is not empty or the rig has fewer than 2 cameras.
  Reconstructor(const CorrespondenceOptions& options, const Rig& rig);
  ~Reconstructor();
  Reconstructor(Reconstructor&&) noexcept;
  Reconstructor& operator=(Reconstructor&&) noexcept;

  const CorrespondenceOptions& options() const;
  const Rig& rig() const;

  // The markers of one frame. frame.cameras must have one entry per rig camera (in rig order; absent
  // cameras have present = false); GLINT_CHECK fails otherwise. `predicted` (may be empty) are 3D
  // points expected in this frame, e.g. from the tracker.
  std::vector<Marker3D> Reconstruct(const FrameSet& frame,
                                    const std::vector<Eigen::Vector3d>& predicted = {},
                                    CorrespondenceStats* stats = nullptr);

  // The same into *markers, whose elements' buffers are reused (no allocation per marker for a
  // caller that keeps the vector from frame to frame).
  void Reconstruct(const FrameSet& frame,
                   const std::vector<Eigen::Vector3d>& predicted,
                   CorrespondenceStats* stats,
                   std::vector<Marker3D>* markers);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace glint::reconstruct
