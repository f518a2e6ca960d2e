#pragma once
// The uncertainty of a predicted or filled sample (issue 19, item 1): the position covariance of the
// measurement it was carried from plus the filler's own error, isotropic and growing with the time h
// from the nearest measurement of the marker the method could use (the last one for a causal method;
// the nearer side of the gap offline):
//
//   Σ = Σ_measured + σ(h)² I   (σ in m per axis)
//
// σ(h) per method is a table of knots measured by `glint bench fill --uncertainty` on the 120 Hz
// files: the horizons binned by octaves, in each bin the 95th percentile of the fill errors turned
// into σ (an error e lies inside the 95 % ellipsoid of an isotropic 3D Gaussian when
// |e| < sqrt(7.815) σ = 2.795 σ). Between knots σ is interpolated in log h / log σ; before the first
// it falls in proportion to h, after the last it grows with the slope of the last segment (0 to 1).
// Fill errors are not Gaussian (heavy tails, and they grow fast then level off), so the table is
// fitted to the 95 % quantile, the number the coverage check reads, not to the mean.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/trajectories.h"
#include "predict/constraint_matrix.h"
#include "predict/method.h"

namespace glint::predict {

struct FillErrorKnot {
  double horizon_s = 0.0;  // s from the measurement
  double sigma_m = 0.0;    // m per axis
};

// The table of `method` (FillMethod id as in Sample::method); empty for kNone or an unknown id.
const std::vector<FillErrorKnot>& FillErrorModelOf(uint8_t method);

// σ per axis (m) of a sample of `method` `horizon_s` seconds from the nearest measurement it used.
double FillSigma(uint8_t method, double horizon_s);
// The same for a given table (empty: 0).
double FillSigma(const std::vector<FillErrorKnot>& knots, double horizon_s);

// How many times σ grows for a sample with `missing` (0-3) of the marker's three most rigid
// neighbours not measured at its frame, for the methods that carry a marker with its neighbours (1
// for the others). The tables are of single markers with their neighbours measured; a fill whose
// neighbours are missing too is worse. Fitted, as the tables are, to the 95 % coverage of `glint
// bench fill --limb 6 --uncertainty` (the 120 Hz files, gaps of 0.1-2 s, pooled): two missing from
// the "3 markers" condition (the marker and its two most rigid neighbours hidden), three from "limb 6"
// (a whole limb hidden), one halfway to two. Session 11: rigid/segment ×2.1/3.2/27, offline
// ×1.85/2.7/23 put 3 markers at 94.5-95.3 % and limb 6 at 94.8-95.4 % (another seed, 777: 94.5-95.9 %);
// session 10's ×2.0/3.0/13.5 and ×1.8/2.6/11.8, the mean ratios of 95th-percentile errors to
// "1 marker", left the limb at 90 % (91.7-92.0 % at seed 777): the ratio varies with the gap length and
// the coverage of the pooled errors is set by the worst lengths. Session 14: the offline factors refitted
// with MotionFactor (×2.33/3.66/23, from ×1.85/2.7/23): 3 markers 94.5-95.1 %, limb 95.8-96.1 %.
double NeighbourGrowth(uint8_t method, int missing);
inline constexpr int kSupportNeighbours = 3;  // the most rigid neighbours counted for NeighbourGrowth

// The kSupportNeighbours most rigid neighbours of `marker` in `cm` (its valid constraints,
// predict/constraint_matrix.h; fewer where it has fewer): the ones NeighbourGrowth counts. Offline `cm`
// is that of the whole input's measured frames (AttachFillUncertainty), live that of the frames
// measured so far (live/live_filler.h).
std::vector<int> SupportNeighbours(const ConstraintMatrix& cm, int marker);
// How many of `support` (SupportNeighbours) are not measured now (is_measured(j) false), counting
// the ones it lacks: the `missing` of NeighbourGrowth.
template <class IsMeasured>
int MissingSupport(const std::vector<int>& support, const IsMeasured& is_measured) {
  int missing = kSupportNeighbours - static_cast<int>(support.size());
  for (const int j : support) missing += is_measured(j) ? 0 : 1;
  return missing;
}

// σ per axis (m) that a step of a causal fill, to `fill` `horizon_s` after its output at `last`
// (measured or predicted), needs to be consistent with the constant-velocity extrapolation of its
// last two outputs (`before_last`, `step_s` earlier): with Δ the difference between the two and σ_v
// the constant-velocity table's σ at that horizon (FillSigma(kConstantVelocity)), sqrt(max(0, |Δ|²/3
// − σ_v²)): the part of the disagreement the extrapolation's own error does not explain is a jump
// of the fill. 0 when step_s <= 0. Summed in quadrature over the frames of a gap (a jump's offset
// stays), it is a floor under the σ of the methods that carry a marker with its neighbours
// (FillCovariance's deformation_m; the predicted samples of AttachFillUncertainty and of
// live/live_filler.h): in a live stream their neighbours are ranked over the tracks' lives since the
// stream began, and a fill whose most rigid neighbours are gone can move a marker 0.1-0.6 m in one
// frame, where the tables say 11 mm (session 15, tests/live/live_uncertainty_test.cc: 28 of 157
// predicted gaps of the rendered take, 81 % covered). On `glint bench fill` (stable neighbours, whole
// pasts) it changes rigid / segment coverage by at most 0.4 points; evaluated once per gap at its
// first frame it missed the jumps that come later, as the neighbours leave.
double ExtrapolationDisagreement(const Eigen::Vector3d& fill,
                                 const Eigen::Vector3d& last,
                                 const Eigen::Vector3d& before_last,
                                 double step_s,
                                 double horizon_s);

// That floor for one gap's predictions: the ExtrapolationDisagreement of each step (one frame,
// step_s, after the outputs `last` and `before_last`) summed in quadrature since the measurement
// they are carried from (a new one starts a new JumpFloor). AttachFillUncertainty and
// live/live_filler.h alike.
class JumpFloor {
 public:
  void Step(const Eigen::Vector3d& fill,
            const Eigen::Vector3d& last,
            const Eigen::Vector3d& before_last,
            double step_s) {
    const double d = ExtrapolationDisagreement(fill, last, before_last, step_s, step_s);
    sum2_ += d * d;
  }
  double Sigma() const { return std::sqrt(sum2_); }  // m

 private:
  double sum2_ = 0.0;  // m²
};

// σ per axis (m) of a fill that carries a marker with its support from the reference frame (the
// measurement it was carried from) to now, from how much the support itself deformed meanwhile: the
// rigid-body assumption of the fill, tested by the neighbours that are measured at both frames.
// D = the RMS change of their pairwise distances; the marker moves against them as much (D), and
// the frame they define turns by about D / s (s: their RMS distance from their centroid), which moves
// a marker L from that centroid by L D / s, after the target registration error of Fitzpatrick, West
// and Maurer 1998 (the target's error grows with its distance from the fiducials' centroid):
//   σ_d = D sqrt(1 + L² / s²).
// Used for edge-gap fills only (AttachFillUncertainty): there the marker was never measured beyond
// the gap's one side, so its neighbours were ranked over that stretch alone (a trajectory the
// tracker began late or ended early: often under 2 s) and can look rigid there and not be; only their
// deformation says so (session 14, tests/reconstruct/pipeline_test.cc: such fills with all three
// neighbours measured were 25-66 % inside their 95 % ellipsoid without this term). Elsewhere the
// tables already hold the deformation of neighbours ranked over whole takes: added to every fill of
// `glint bench fill` (no edge gaps there) it put "1 marker" at 97.8-99 % covered. 0 with fewer than
// 2 neighbours. support_at_ref[k] and support_now[k] are the same neighbour.
double SupportDeformation(const std::vector<Eigen::Vector3d>& support_at_ref,
                          const std::vector<Eigen::Vector3d>& support_now,
                          const Eigen::Vector3d& marker_at_ref);

// σ per axis (m) of a live prediction `horizon_frames` after the marker's last measurement, from how
// briefly its support has been seen with it: for each neighbour j of `support`, seen with `marker`
// on n_j frames (cm.Count) over which their distance ranged r_j (cm.Range), that range carried on at
// its rate over the frames of the gap beyond n_j, r_j (h − n_j) / n_j (0 where h <= n_j); the largest
// over the support. A floor under the σ of a live prediction (live/live_filler.h): a stream's tracks
// are as old as their last re-acquisition, and the tables' σ is that of neighbours ranked on whole
// pasts. The ranking vouches for a pair's rigidity over as many frames as it has seen them together
// (the change over n_j frames is within r_j, which is what it ranked); a gap longer than that goes
// where the ranking has not looked, and a pair that changed by r_j in n_j frames changes by about
// as much again in every n_j frames more. No constant: the extrapolated change is taken as σ per
// axis. Replaces session 16's floor (the support's deformation since the measurement where a
// neighbour was seen with the marker on under 6 frames, a threshold chosen by a sweep and sharp:
// 5 frames put 2 of 8 runs inside, 7 put the projected tests' seed over 97 %). Session 17, with the
// causal motion factor (MotionFactor) and this floor instead: live predicted samples (rendered /
// projected) inside 93-97 % at all 4 seed sets (docs/accuracy.md, session 17); scaled ×0.7-1.4
// (simulated on per-sample prints) it keeps 7 of the 8 runs inside. The largest, not the RMS: one
// neighbour on another segment carries the marker off (the RMS: seed 101 projected 91.5 %, simulated).
double YoungSupportDrift(const ConstraintMatrix& cm,
                         int marker,
                         const std::vector<int>& support,
                         int64_t horizon_frames);

// How much the body moves against the marker's rigid fill near a gap, from the measured frames
// before it alone (so a live filler has it when the gap begins: live/live_filler.h; MotionFactor is
// for interior fills and causal predictions): the RMS over `support` (its most rigid neighbours) of the
// standard deviation of the marker's distance to each over the last kMotionWindowS worth of frames
// up to `last_measured` (the marker's last measurement before the gap) where both are measured,
// searched back kMotionLookBack windows, the neighbours with at least half a window so; the part of each variance the
// samples' own covariances explain (uᵀ(Σ_marker + Σ_neighbour)u along the line between them, averaged; unknown counts
// 0) taken out, since noise is not motion. m; -1 when no neighbour qualifies. A rigid fill carries the marker as if
// these distances were fixed: on a still body they nearly are and the fill errs far less than the tables' σ (the
// average over the bench's recordings), on a fast one more.
inline constexpr double kMotionWindowS = 0.5;
inline constexpr int kMotionLookBack = 4;  // windows back from the last measurement searched for them
double SupportMotion(const Trajectories& t, int marker, const std::vector<int>& support, int last_measured);
// The same over any store of samples: at(f, j) is the Sample of marker j at frame f, for every frame
// from max(0, last_measured - kMotionLookBack windows + 1) to last_measured; `rate_hz` its frame rate.
// Live (live/live_filler.h) a ring of the slots' last frames.
template <class At>
double SupportMotionOf(
    const At& at, double rate_hz, int marker, const std::vector<int>& support, int64_t last_measured);

// How many times σ of an interior-gap fill or a causal prediction of `method` grows (or shrinks) for a
// SupportMotion of `motion_m` (-1, unknown: 1): exp(b) (motion in mm)^a, clamped to
// [kMotionFactorFloor, kMotionFactorCeiling] and to the top of the range the fit saw, for the offline
// methods that carry a marker with its neighbours and for segment (1 for the others). Fitted with
// NeighbourGrowth by `glint bench fill --limb 6 --uncertainty` ("motion factor" lines).
double MotionFactor(uint8_t method, double motion_m);
// The bounds of MotionFactor. The floor: the bench's still stretches want ×0.01-0.13, a σ of a few µm
// that would make any unmodelled error (a reconstruction bias, a neighbour's slip) look impossible
// (at ×0.1 the pipeline tests' interior fills fell to 89.8-92.6 % at seed 101, at ×0.25 91.3-92.8 %);
// the ceiling: the tables were measured on fast motion already.
inline constexpr double kMotionFactorFloor = 0.25;
inline constexpr double kMotionFactorCeiling = 2.0;

// Σ of such a sample carried from a measurement whose covariance is `from` (unknown: the fill's
// alone), with `missing_neighbours` of its kSupportNeighbours most rigid neighbours not measured
// (NeighbourGrowth), σ scaled by `motion_factor` (MotionFactor) and its support deformed by
// `deformation_m` (SupportDeformation: a floor under the table's σ, which already holds the
// deformation of a support that stays rigid as its ranking says; added in quadrature instead, edge
// gaps of the pipeline tests were 95-98 % covered).
PositionCovariance FillCovariance(uint8_t method,
                                  double horizon_s,
                                  const PositionCovariance& from,
                                  int missing_neighbours = 0,
                                  double deformation_m = 0.0,
                                  double motion_factor = 1.0);

// The method whose tables describe a sample that `method` filled in an edge gap (a gap that reaches
// the first or last frame, so only one side was measured): an offline method fills it from that side
// alone, as a causal one extrapolates, not between two measurements as its own tables were measured.
// rigid-offline: rigid; segment-offline: segment; spline: hold-last (it holds the nearest sample,
// predict/offline.h); the others: `method` itself. Measured on the pipeline's fills
// (tests/reconstruct/pipeline_test.cc, session 11): edge-gap samples judged by the two-sided tables
// fell 73-90 % inside their 95 % ellipsoid while the interior ones fell 99 %.
uint8_t EdgeGapMethod(uint8_t method);

// Sets the covariance of every predicted or filled sample of *filled that `input` (the trajectories
// before filling, same shape) did not have: from the measured samples of `input` around it, the last
// one before for a predicted sample (Provenance::kPredicted) and the nearer one for a filled sample,
// grown for the marker's most rigid neighbours missing at that frame (NeighbourGrowth; the
// neighbours ranked by a constraint matrix of `input`'s measured frames) and, in an edge gap, for the
// deformation (SupportDeformation) of its kSupportNeighbours most rigid neighbours measured both there
// and at the measurement it was carried from (ranked as the rigid fillers rank them, range up to
// RigidOfflineOptions::max_neighbour_range: the neighbours such a fill carries the marker with).
// An interior-gap fill's σ, and a predicted sample's (session 17), is scaled by the MotionFactor of its
// SupportMotion before the gap over the kSupportNeighbours most rigid neighbours measured at the gap's
// last measured frame, and an interior fill counts its missing neighbours among the same ones (the
// ones the fill can carry it with: in a tracked take the most rigid by the whole take are often
// trajectories that ended or began elsewhere; counted missing, they grew σ of the pipeline tests'
// own interior gaps ×23 and the factor could not be measured on them).
// input.Rate() > 0; samples with no measurement on the used side keep an unknown covariance.
// `motion`: if given, set to the SupportMotion of every sample MotionFactor applies to, at
// f * NumMarkers() + m (-1 elsewhere or where unknown), for `glint bench fill`'s fit.
void AttachFillUncertainty(const Trajectories& input, Trajectories* filled, std::vector<double>* motion = nullptr);

// The table that fits fill errors (m, Euclidean) at their horizons (s): the horizons binned by octaves
// from 1/120 s, and per bin of 20 or more errors a knot at the median horizon with σ = the 95th
// percentile of the errors / 2.795.
std::vector<FillErrorKnot> FitFillErrorModel(const std::vector<double>& errors, const std::vector<double>& horizons_s);

// The 95 % quantile of χ² with 3 degrees of freedom: an error e is inside a covariance Σ's 95 %
// ellipsoid when eᵀ Σ⁻¹ e is below it.
inline constexpr double kChi2Dof3Quantile95 = 7.8147;

// The share of squared Mahalanobis distances (negative ones, unknown, are not counted) below
// kChi2Dof3Quantile95; 0 when none is known.
double Coverage95(const std::vector<double>& mahalanobis2);

template <class At>
double SupportMotionOf(
    const At& at, double rate_hz, int marker, const std::vector<int>& support, int64_t last_measured) {
  const int window = std::max(2, static_cast<int>(std::lround(kMotionWindowS * rate_hz)));
  const int64_t first = std::max<int64_t>(0, last_measured - kMotionLookBack * window + 1);
  double sum_var = 0.0;
  int used = 0;
  for (const int j : support) {
    double sum = 0.0, sum2 = 0.0, noise = 0.0;
    int n = 0;
    for (int64_t f = last_measured; f >= first && n < window; --f) {
      const Sample& p = at(f, marker);
      const Sample& q = at(f, j);
      if (p.provenance != Provenance::kMeasured || q.provenance != Provenance::kMeasured) continue;
      const Eigen::Vector3d v = p.position - q.position;
      const double d = v.norm();
      sum += d;
      sum2 += d * d;
      for (const Sample* s : {&p, &q})
        if (d > 0.0 && s->covariance.Known()) noise += v.dot(s->covariance.Matrix() * v) / (d * d);
      ++n;
    }
    if (2 * n < window) continue;
    const double mean = sum / n;
    sum_var += std::max(0.0, sum2 / n - mean * mean - noise / n);
    ++used;
  }
  return used ? std::sqrt(sum_var / used) : -1.0;
}

}  // namespace glint::predict
