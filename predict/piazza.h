#pragma once
// The missing-marker predictor of T. Piazza, J. Lundström, A. Kunz, M. Fjeld, "Predicting Missing
// Markers in Real-Time Optical Motion Capture", 3DPH 2009, LNCS 5903, pp. 125-136: a causal
// extrapolation of one marker from its own recent past, blending a linear and a circular estimate
// through a matching factor alpha. No statistics, no skeleton. Positions in metres, time in seconds.
//
// The equations, as implemented (where the paper leaves a choice open, the choice is written here
// and tested in tests/predict/piazza_test.cc):
//
//  Backlog. The latest N = 30 positions of the marker (measured, or predicted: predictions are
//   pushed back, so the predictor is recursive). CHOICE: four samples are taken at an even spacing
//   s = floor((N-1)/3) frames (s = 9 for N = 30): P1 (newest), P2 = P1 s frames back, P3 = 2s back,
//   and a fourth P4 = 3s back, which the paper's three velocities need. The velocities are the
//   chord velocities over that spacing: v1 = (P1-P2)/(s*h), v2 = (P2-P3)/(s*h), v3 = (P3-P4)/(s*h),
//   h = 1/rate the frame period.
//  (2)  P0 = (P1+P2+P3)/3.
//  (3)  The line P0 + v1*t.
//  (4)  n1 = v1 x v2, n2 = v2 x v3: normals of the plane of motion (v1 is the newest velocity, so n1
//       points against the right-handed axis of the turn; only its line matters).
//  (5)  d1 = v1 x n1, d2 = v2 x n2: in the plane, perpendicular to the velocity, towards the centre.
//       CHOICE: the line along d1 passes through the chord midpoint M1 = (P1+P2)/2 and the line along
//       d2 through M2 = (P2+P3)/2. With chord velocities these are the perpendicular bisectors of the
//       chords, so on an exact circle both pass through the centre and the construction is exact
//       (lines through P1, P2 themselves would be off by half a chord angle).
//  (6)  H on line 1 and Q on line 2 are the mutually closest points; the centre C = (H+Q)/2.
//  (7)  r = |P1 - C|.
//  (8-9) Line error. CHOICE: eL = mean over P1, P2, P3 of the distance of Pi to the line (3).
//  (10) Circle error. CHOICE: eC = mean over P1, P2, P3 of | |Pi - C| - r |.
//  (11-12) alpha = eL / (eL + eC), in [0, 1]; alpha = 0 (pure line) when eL + eC = 0 or the circle
//       is degenerate (see below).
//  (13) Linear estimate L' = P1 + v1*dt. CHOICE: dt = h, one frame ahead (the estimate then enters
//       the backlog and the next frame is predicted from it).
//  (14-19) Angular velocity. c1 = P1 - C, c2 = P2 - C; the rotation axis n = n1/|n1|; the angle from
//       c2 to c1 is signed by the sign rule sign((c2 x c1) . n), computed as
//       phi = atan2((c2 x c1) . n, c2 . c1) (the same angle as the paper's arccos of the normalised dot
//       product, with its sign, and well conditioned near 0 and pi); omega = phi / (s*h).
//  (20) Circular estimate C' = C + q (P1 - C) q^-1 with q the unit quaternion of the rotation by
//       omega*dt about n.
//  (21) P' = L' (1 - alpha) + C' alpha.
//
// Degenerate cases, all without NaN: a marker at rest (v1 = 0: L' = P1, no circle); parallel
// velocities or |n1| too small (pure line, alpha = 0); lines (5) parallel (alpha = 0); eL + eC = 0
// (alpha = 0); a backlog shorter than N: with k >= 4 samples the spacing is floor((k-1)/3); with
// k = 2 or 3 a linear step from the oldest to the newest; with k = 1 the position is held; with
// k = 0 there is no prediction.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace glint::predict {

struct PiazzaOptions {
  int backlog_frames = 30;      // N, frames kept per marker (the paper uses 30)
  double rest_speed = 1e-6;     // m/s; |v1| below this: the marker is at rest, no circle
  double parallel_sine = 1e-6;  // |v1 x v2| < parallel_sine*|v1||v2|: velocities parallel, pure line
  double max_radius = 1e3;      // m; a larger fitted circle is treated as a line (alpha = 0)

  std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// The intermediate terms of one prediction, for tests, plots and diagnostics.
struct PiazzaTerms {
  int spacing = 0;                                     // s, frames between P1, P2, P3, P4 (0: fewer than 4 samples)
  bool circle_valid = false;                           // false: degenerate circle, alpha forced to 0
  Eigen::Vector3d linear = Eigen::Vector3d::Zero();    // L' (13)
  Eigen::Vector3d circular = Eigen::Vector3d::Zero();  // C' (20); equals L' if !circle_valid
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();    // C (6)
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();      // n, unit (14-19)
  double radius = 0.0;                                 // r (7), m
  double omega = 0.0;                                  // rad/s, signed about axis (14-19)
  double line_error = 0.0;                             // eL (8-9), m
  double circle_error = 0.0;                           // eC (10), m
  double alpha = 0.0;                                  // (11-12)
};

// Predicts the marker's position one frame period `dt` (seconds) after the newest backlog sample.
// `backlog` holds consecutive frames, oldest first, newest last, 1/`rate_hz` seconds apart (only
// the last options.backlog_frames are used). Returns nullopt only for an empty backlog. Never NaN
// for finite input.
std::optional<Eigen::Vector3d> PiazzaPredict(const PiazzaOptions& options,
                                             const std::vector<Eigen::Vector3d>& backlog,
                                             double rate_hz,
                                             PiazzaTerms* terms = nullptr);

// A fixed-capacity history of one marker's positions, oldest first (a ring buffer).
class Backlog {
 public:
  explicit Backlog(int capacity = 30);
  void Push(const Eigen::Vector3d& position);
  void Clear() { size_ = 0; }
  int Size() const { return size_; }
  int Capacity() const { return static_cast<int>(ring_.size()); }
  // i = 0 is the oldest kept sample, Size()-1 the newest.
  const Eigen::Vector3d& operator[](int i) const;
  const Eigen::Vector3d& Newest() const { return (*this)[size_ - 1]; }
  // Copies oldest first into *out (resized).
  void CopyTo(std::vector<Eigen::Vector3d>* out) const;

 private:
  std::vector<Eigen::Vector3d> ring_;
  int head_ = 0;  // index of the oldest sample in ring_
  int size_ = 0;
};

}  // namespace glint::predict
