#pragma once
// Timing errors of untriggered cameras in a moving-board calibration. When cameras are not exposed
// together, a camera's view of "instant k" shows the board at k + dt, and every corner is displaced by
// about dt times its image velocity: a shift along the board's motion that no rigid camera pose can
// explain. Here the image velocity of every corner comes from the same camera's neighbouring frames
// (central difference where both neighbours saw the corner), and dt is estimated in closed form from
// the bundle-adjustment residuals r_i (observed - projected):
//   dt = sum_i r_i . v_i / (sum_i |v_i|^2 + lambda),   lambda = (noise_px / prior_sigma)^2,
// a linear least-squares fit of r_i = dt v_i under a zero-mean Gaussian prior on dt (the ridge term
// keeps dt at 0 when the board is still). The observations are then corrected to p_i - dt v_i and the
// adjustment is solved again (alternation; the rolling-shutter/unsynchronised-camera model of
// e.g. Furgale, Rehder, Siegwart, "Unified temporal and spatial calibration for multi-sensor
// systems", IROS 2013, reduced to a first-order shift in the image). Instants and velocities are in
// the caller's instant unit (sync index), pixels per instant.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "calibration/board.h"

namespace glint::calibration {

// Image velocity (pixels per instant) of every corner of every view of one camera; zero where neither
// neighbouring frame (frame - 1, frame + 1 of the same camera) saw that corner. `instant_of_frame` maps
// a frame to its instant (empty: the frame index). speed[v] is the median corner speed of view v
// (pixels per instant), or -1 when no corner's velocity is known.
struct CornerVelocities {
  std::vector<std::vector<Eigen::Vector2d>> velocity;  // [view][corner], as BoardDetection::ids
  std::vector<double> speed;                           // [view]
};
CornerVelocities EstimateCornerVelocities(const BoardViews& views, const std::vector<int64_t>& instant_of_frame);

// Accumulates the fit of one time shift (the closed form above).
struct TimeShiftFit {
  double rv = 0.0;  // sum r . v
  double vv = 0.0;  // sum |v|^2
  void Add(const Eigen::Vector2d& residual, const Eigen::Vector2d& velocity) {
    rv += residual.dot(velocity);
    vv += velocity.squaredNorm();
  }
  // The shift (instants), clamped to [-max_shift, max_shift].
  double Shift(double lambda, double max_shift) const;
};

}  // namespace glint::calibration
