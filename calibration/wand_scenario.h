#pragma once
// The measured wand-calibration scenario of issue 4 (`glint bench calibrate` and its test): a rig whose
// intrinsics are only roughly known films a one-marker wand and a three-marker wand (projected 2D
// observations with Gaussian centroid noise, calibration/wand_simulation.h, not rendered images);
// the rig is calibrated from Glint's own initialisation and, on the same observations, by the same
// refinement started from the true rig; both are compared with each other and with the truth.

#include <string>
#include <vector>

#include "calibration/rig_comparison.h"
#include "calibration/wand.h"
#include "core/rig.h"

namespace glint::calibration {

struct WandScenarioOptions {
  int one_marker_frames = 2000;                    // one-marker wand frames
  int three_marker_frames = 500;                   // three-marker wand frames (scale)
  std::vector<double> wand = GlintWand().offsets;  // the three-marker wand, metres
  double noise_px = 0.1;                           // centroid noise per image axis, pixels
  double outlier_rate = 0.0;                       // per blob: replaced by a ghost or a reflection
  double focal_error = 0.05;                       // the starting focal length is the true one times (1 + this)
  double principal_point_offset_px = 6.0;          // truth: principal points up to this far from the image centre
  unsigned seed = 1;

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

struct WandScenario {
  Rig truth;                            // the true rig (`base` with moved principal points)
  Rig rough;                            // what the solver is told: focal off, centred principal point,
                                        // no distortion, identity poses
  std::vector<WandSequence> sequences;  // the three-marker recording, then the one-marker one
};

// `base` holds the true poses, focal lengths and distortion (e.g. a ring rig with k1, k2 != 0).
WandScenario MakeWandScenario(const WandScenarioOptions& options, const Rig& base);

struct WandScenarioResult {
  WandResult own;                   // from Glint's own initialisation (scenario.rough)
  WandResult from_truth;            // the same refinement started from scenario.truth
  RigComparison own_vs_from_truth;  // similarity-aligned
  RigComparison own_vs_truth;       // similarity-aligned
  // Reprojection RMS of the final solve per image axis: sqrt(sum (ex^2 + ey^2) / (2 n)) over the n
  // inlier observations, pixels; and its expectation for Gaussian noise of `noise_px` per axis after a
  // least-squares fit of p free parameters, sigma sqrt(1 - p_eff / 2n), with p_eff = p - distance
  // terms (each wand-length term taken as a constraint).
  double rms_axis_px = 0.0;
  double expected_rms_axis_px = 0.0;
};

// Runs both calibrations with `options` (use_initial_poses is set as needed) and compares them.
WandScenarioResult RunWandScenario(const WandOptions& options, const WandScenario& scenario, double noise_px);

// sigma sqrt(1 - (p - distances) / 2n) for a result (see WandScenarioResult), pixels.
double ExpectedRmsPerAxis(const WandResult& result, double noise_px);

}  // namespace glint::calibration
