#include "predict/fill_uncertainty.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/error.h"
#include "predict/constraint_matrix.h"
#include "predict/offline.h"

namespace glint::predict {

const std::vector<FillErrorKnot>& FillErrorModelOf(uint8_t method) {
  // `glint bench fill --uncertainty` (25 trials per file and gap length of 0.1, 0.25, 0.5, 1 and 2 s,
  // single markers, 85_02 and HDM_bd_05-01_01_120 pooled): (horizon s, σ m per axis).
  static const std::vector<FillErrorKnot> kNone;
  static const std::vector<FillErrorKnot> kHold = {{0.00833, 0.01151},
                                                   {0.025, 0.03029},
                                                   {0.05, 0.06556},
                                                   {0.0917, 0.13504},
                                                   {0.192, 0.29726},
                                                   {0.392, 0.41606},
                                                   {0.783, 0.43634},
                                                   {1.53, 0.55275}};
  static const std::vector<FillErrorKnot> kVelocity = {{0.00833, 0.00430},
                                                       {0.025, 0.01036},
                                                       {0.05, 0.02796},
                                                       {0.0917, 0.08853},
                                                       {0.192, 0.27543},
                                                       {0.392, 0.55662},
                                                       {0.783, 1.09142},
                                                       {1.53, 1.71483}};
  static const std::vector<FillErrorKnot> kKalman = {{0.00833, 0.00191},
                                                     {0.025, 0.00635},
                                                     {0.05, 0.02153},
                                                     {0.0917, 0.07725},
                                                     {0.192, 0.26611},
                                                     {0.392, 0.53795},
                                                     {0.783, 1.09990},
                                                     {1.53, 1.77641}};
  static const std::vector<FillErrorKnot> kPiazza = {{0.00833, 0.00544},
                                                     {0.025, 0.01469},
                                                     {0.05, 0.03260},
                                                     {0.0917, 0.08779},
                                                     {0.192, 0.26743},
                                                     {0.392, 0.46033},
                                                     {0.783, 0.46594},
                                                     {1.53, 0.56486}};
  static const std::vector<FillErrorKnot> kPiazzaCm = {{0.00833, 0.00452},
                                                       {0.025, 0.01092},
                                                       {0.05, 0.02005},
                                                       {0.0917, 0.03831},
                                                       {0.192, 0.05638},
                                                       {0.392, 0.06076},
                                                       {0.783, 0.06971},
                                                       {1.53, 0.07733}};
  static const std::vector<FillErrorKnot> kRigid = {{0.00833, 0.00042},
                                                    {0.025, 0.00135},
                                                    {0.05, 0.00361},
                                                    {0.0917, 0.00625},
                                                    {0.192, 0.00847},
                                                    {0.392, 0.01099},
                                                    {0.783, 0.01242},
                                                    {1.53, 0.01596}};
  // Session 10: segment's second model (predict/rigid_filler.h) makes its single-marker errors
  // differ from rigid's beyond 0.1 s, so it has its own table.
  static const std::vector<FillErrorKnot> kSegment = {{0.00833, 0.00042},
                                                      {0.025, 0.00135},
                                                      {0.05, 0.00361},
                                                      {0.0917, 0.00615},
                                                      {0.192, 0.00809},
                                                      {0.392, 0.01055},
                                                      {0.783, 0.01188},
                                                      {1.53, 0.01544}};
  static const std::vector<FillErrorKnot> kSpline = {{0.00833, 0.00081},
                                                     {0.025, 0.00414},
                                                     {0.0417, 0.01598},
                                                     {0.1, 0.05818},
                                                     {0.192, 0.19949},
                                                     {0.392, 0.33922},
                                                     {0.767, 0.54620}};
  static const std::vector<FillErrorKnot> kRigidOffline = {{0.00833, 0.00073},
                                                           {0.025, 0.00165},
                                                           {0.0417, 0.00347},
                                                           {0.1, 0.00572},
                                                           {0.192, 0.00781},
                                                           {0.392, 0.01056},
                                                           {0.767, 0.01290}};
  static const std::vector<FillErrorKnot> kSegmentOffline = {{0.00833, 0.00056},
                                                             {0.025, 0.00144},
                                                             {0.0417, 0.00319},
                                                             {0.1, 0.00542},
                                                             {0.192, 0.00790},
                                                             {0.392, 0.00991},
                                                             {0.767, 0.01283}};
  static const std::vector<FillErrorKnot> kPca = {{0.00833, 0.00130},
                                                  {0.025, 0.00299},
                                                  {0.0417, 0.00639},
                                                  {0.1, 0.01391},
                                                  {0.192, 0.02696},
                                                  {0.392, 0.04892},
                                                  {0.767, 0.06486}};
  switch (static_cast<FillMethod>(method)) {
    case FillMethod::kHoldLast:
      return kHold;
    case FillMethod::kConstantVelocity:
      return kVelocity;
    case FillMethod::kKalman:
      return kKalman;
    case FillMethod::kPiazza:
      return kPiazza;
    case FillMethod::kPiazzaConstraint:
      return kPiazzaCm;
    case FillMethod::kRigid:
      return kRigid;
    case FillMethod::kSegment:
      return kSegment;
    case FillMethod::kSpline:
      return kSpline;
    case FillMethod::kRigidOffline:
      return kRigidOffline;
    case FillMethod::kSegmentOffline:
      return kSegmentOffline;
    case FillMethod::kPca:
      return kPca;
    case FillMethod::kNone:
      break;
  }
  return kNone;
}

double FillSigma(const std::vector<FillErrorKnot>& k, double horizon_s) {
  if (k.empty() || !(horizon_s > 0.0)) return 0.0;
  if (horizon_s <= k.front().horizon_s) return k.front().sigma_m * horizon_s / k.front().horizon_s;
  size_t i = 1;
  while (i + 1 < k.size() && horizon_s > k[i].horizon_s) ++i;
  if (k.size() == 1) return k.front().sigma_m;
  const double slope = std::log(k[i].sigma_m / k[i - 1].sigma_m) / std::log(k[i].horizon_s / k[i - 1].horizon_s);
  if (horizon_s > k.back().horizon_s)
    return k.back().sigma_m * std::pow(horizon_s / k.back().horizon_s, std::clamp(slope, 0.0, 1.0));
  return k[i - 1].sigma_m * std::pow(horizon_s / k[i - 1].horizon_s, slope);
}

double FillSigma(uint8_t method, double horizon_s) { return FillSigma(FillErrorModelOf(method), horizon_s); }

double NeighbourGrowth(uint8_t method, int missing) {
  static constexpr double kCausal[kSupportNeighbours + 1] = {1.0, 2.1, 3.2, 27.0};
  static constexpr double kOffline[kSupportNeighbours + 1] = {1.0, 2.33, 3.66, 23.0};
  const int k = std::clamp(missing, 0, kSupportNeighbours);
  switch (static_cast<FillMethod>(method)) {
    case FillMethod::kRigid:
    case FillMethod::kSegment:
      return kCausal[k];
    case FillMethod::kRigidOffline:
    case FillMethod::kSegmentOffline:
      return kOffline[k];
    default:
      return 1.0;
  }
}

uint8_t EdgeGapMethod(uint8_t method) {
  switch (static_cast<FillMethod>(method)) {
    case FillMethod::kRigidOffline:
      return static_cast<uint8_t>(FillMethod::kRigid);
    case FillMethod::kSegmentOffline:
      return static_cast<uint8_t>(FillMethod::kSegment);
    case FillMethod::kSpline:
      return static_cast<uint8_t>(FillMethod::kHoldLast);
    default:
      return method;
  }
}

double SupportDeformation(const std::vector<Eigen::Vector3d>& support_at_ref,
                          const std::vector<Eigen::Vector3d>& support_now,
                          const Eigen::Vector3d& marker_at_ref) {
  GLINT_CHECK(support_at_ref.size() == support_now.size());
  const size_t n = support_at_ref.size();
  if (n < 2) return 0.0;
  double change2 = 0.0;
  for (size_t a = 0; a < n; ++a)
    for (size_t b = a + 1; b < n; ++b) {
      const double d = (support_now[a] - support_now[b]).norm() - (support_at_ref[a] - support_at_ref[b]).norm();
      change2 += d * d;
    }
  const double deformation2 = change2 / static_cast<double>(n * (n - 1) / 2);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : support_at_ref) centroid += p;
  centroid /= static_cast<double>(n);
  double spread2 = 0.0;
  for (const Eigen::Vector3d& p : support_at_ref) spread2 += (p - centroid).squaredNorm();
  spread2 /= static_cast<double>(n);
  if (!(spread2 > 0.0)) return std::sqrt(deformation2);
  return std::sqrt(deformation2 * (1.0 + (marker_at_ref - centroid).squaredNorm() / spread2));
}

double YoungSupportDrift(const ConstraintMatrix& cm,
                         int marker,
                         const std::vector<int>& support,
                         int64_t horizon_frames) {
  double drift = 0.0;
  for (const int j : support) {
    const int n = cm.Count(marker, j);
    if (n < 1 || horizon_frames <= n) continue;
    drift = std::max(drift, cm.Range(marker, j) * static_cast<double>(horizon_frames - n) / n);
  }
  return drift;
}

double ExtrapolationDisagreement(const Eigen::Vector3d& fill,
                                 const Eigen::Vector3d& last,
                                 const Eigen::Vector3d& before_last,
                                 double step_s,
                                 double horizon_s) {
  if (!(step_s > 0.0)) return 0.0;
  const Eigen::Vector3d extrapolated = last + (last - before_last) * (horizon_s / step_s);
  const double sigma_v = FillSigma(static_cast<uint8_t>(FillMethod::kConstantVelocity), horizon_s);
  return std::sqrt(std::max(0.0, (fill - extrapolated).squaredNorm() / 3.0 - sigma_v * sigma_v));
}

double SupportMotion(const Trajectories& t, int marker, const std::vector<int>& support, int last_measured) {
  return SupportMotionOf([&](int64_t f, int j) -> const Sample& { return t.At(static_cast<int>(f), j); },
                         t.Rate(),
                         marker,
                         support,
                         last_measured);
}

double MotionFactor(uint8_t method, double motion_m) {
  struct Fit {
    double a = 0.0, b = 0.0;  // factor exp(b) motion_mm^a
    double hi = 1.0;          // its top over the fit's bins (their bottom is under kMotionFactorFloor)
  };
  // Session 14, `glint bench fill --limb 6 --uncertainty --repeats 1` ("motion factor" lines): the
  // factor the single-marker gaps need rises from ×0.01-0.02 at 0.025 mm of motion (a still body: the
  // HDM take's first seconds) to ×1.6-1.7 at 7.7 mm; with these, 1 marker 95.0 %.
  static constexpr Fit kRigidOffline = {0.621, -0.687, 1.782};
  static constexpr Fit kSegmentOffline = {0.573, -0.638, 1.696};
  // Session 17, the same bench, the causal segment's predictions (SupportMotion before the gap, as a
  // live filler has it): ×0.05 at 0.025 mm to ×1.56 at 7.2 mm; with it 1 marker 95.0 %, 3 markers
  // 94.1 %, limb 94.7 % (95.3 / 96.1 / 95.2 % without). Not rigid: its 3 markers fell to 92.4 % with
  // its own fit ({0.325, -0.309, 1.398}), the causal NeighbourGrowth being shared with segment.
  static constexpr Fit kSegment = {0.317, -0.303, 1.383};
  const Fit* fit = nullptr;
  switch (static_cast<FillMethod>(method)) {
    case FillMethod::kSegment:
      fit = &kSegment;
      break;
    case FillMethod::kRigidOffline:
      fit = &kRigidOffline;
      break;
    case FillMethod::kSegmentOffline:
      fit = &kSegmentOffline;
      break;
    default:
      return 1.0;
  }
  if (!(motion_m >= 0.0)) return 1.0;
  const double factor = std::exp(fit->b) * std::pow(std::max(1e-3, 1e3 * motion_m), fit->a);
  return std::clamp(std::min(factor, fit->hi), kMotionFactorFloor, kMotionFactorCeiling);
}

PositionCovariance FillCovariance(uint8_t method,
                                  double horizon_s,
                                  const PositionCovariance& from,
                                  int missing_neighbours,
                                  double deformation_m,
                                  double motion_factor) {
  const double sigma = std::max(
      FillSigma(method, horizon_s) * NeighbourGrowth(method, missing_neighbours) * motion_factor, deformation_m);
  Eigen::Matrix3d m = sigma * sigma * Eigen::Matrix3d::Identity();
  if (from.Known()) m += from.Matrix();
  return PositionCovariance::From(m);
}

namespace {

// For each frame, the nearest measured frame of `marker` at or before it (-1: none).
std::vector<int> LastMeasured(const Trajectories& t, int marker) {
  std::vector<int> last(t.NumFrames(), -1);
  int seen = -1;
  for (int f = 0; f < t.NumFrames(); ++f) {
    if (t.At(f, marker).provenance == Provenance::kMeasured) seen = f;
    last[f] = seen;
  }
  return last;
}

// The same after it (-1: none).
std::vector<int> NextMeasured(const Trajectories& t, int marker) {
  std::vector<int> next(t.NumFrames(), -1);
  int seen = -1;
  for (int f = t.NumFrames() - 1; f >= 0; --f) {
    if (t.At(f, marker).provenance == Provenance::kMeasured) seen = f;
    next[f] = seen;
  }
  return next;
}

bool Measured(const Trajectories& t, int f, int m) {
  return t.At(f, m).Valid() && t.At(f, m).provenance == Provenance::kMeasured;
}

// SupportDeformation of the kSupportNeighbours first of `candidates` (most rigid first) measured at
// both `from` and `f`: the neighbours a rigid fill carries marker m with there (scratch in *at_ref,
// *now).
double EdgeDeformation(const Trajectories& input,
                       const std::vector<int>& candidates,
                       int m,
                       int from,
                       int f,
                       std::vector<Eigen::Vector3d>* at_ref,
                       std::vector<Eigen::Vector3d>* now) {
  at_ref->clear();
  now->clear();
  for (const int j : candidates) {
    if (static_cast<int>(at_ref->size()) == kSupportNeighbours) break;
    if (!Measured(input, from, j) || !Measured(input, f, j)) continue;
    at_ref->push_back(input.At(from, j).position);
    now->push_back(input.At(f, j).position);
  }
  return SupportDeformation(*at_ref, *now, input.At(from, m).position);
}

}  // namespace

std::vector<int> SupportNeighbours(const ConstraintMatrix& cm, int marker) {
  std::vector<int> out = cm.RigidNeighbours(marker);
  if (out.size() > kSupportNeighbours) out.resize(kSupportNeighbours);
  return out;
}

void AttachFillUncertainty(const Trajectories& input, Trajectories* filled, std::vector<double>* motion) {
  GLINT_CHECK(filled->NumMarkers() == input.NumMarkers() && filled->NumFrames() == input.NumFrames());
  GLINT_CHECK_MSG(input.Rate() > 0.0, "AttachFillUncertainty needs a frame rate > 0, got " << input.Rate());
  const double dt = 1.0 / input.Rate();
  if (motion) motion->assign(static_cast<size_t>(input.NumFrames()) * input.NumMarkers(), -1.0);
  ConstraintMatrix cm;  // built when a sample of a neighbour method needs it
  std::vector<Eigen::Vector3d> at_ref, now;
  for (int m = 0; m < input.NumMarkers(); ++m) {
    std::vector<int> last, next, support, candidates;
    bool support_known = false;
    int motion_of = -1;  // the last measurement before the gap whose SupportMotion is gap_motion
    double gap_motion = -1.0;
    int jump_of = -1;  // the measurement the predictions of `jump` were carried from
    JumpFloor jump;
    std::vector<int> gap_support, ranked;
    for (int f = 0; f < input.NumFrames(); ++f) {
      Sample& s = filled->At(f, m);
      if (!s.Valid() || s.provenance == Provenance::kMeasured || input.At(f, m).Valid()) continue;
      if (last.empty()) {
        last = LastMeasured(input, m);
        next = NextMeasured(input, m);
      }
      int from = last[f];
      if (s.provenance == Provenance::kFilled && next[f] >= 0 && (from < 0 || next[f] - f < f - from)) from = next[f];
      if (from < 0) {
        s.covariance = PositionCovariance();
        continue;
      }
      const bool edge = s.provenance == Provenance::kFilled && (last[f] < 0 || next[f] < 0);
      const uint8_t method = edge ? EdgeGapMethod(s.method) : s.method;
      int missing = 0;
      double deformation = 0.0, factor = 1.0;
      if (NeighbourGrowth(method, kSupportNeighbours) > 1.0) {
        if (cm.NumMarkers() == 0) cm = MeasuredConstraints(input);
        if (!support_known) {
          support = SupportNeighbours(cm, m);
          candidates = cm.RigidNeighbours(m, RigidOfflineOptions().max_neighbour_range);
        }
        support_known = true;
        if (!edge && last[f] >= 0) {
          if (last[f] != motion_of) {
            gap_support.clear();
            if (ranked.empty()) ranked = cm.RigidNeighbours(m);
            for (const int j : ranked)
              if (static_cast<int>(gap_support.size()) < kSupportNeighbours && Measured(input, last[f], j))
                gap_support.push_back(j);
            gap_motion = SupportMotion(input, m, gap_support, last[f]);
          }
          motion_of = last[f];
          factor = MotionFactor(method, gap_motion);
          if (motion) (*motion)[static_cast<size_t>(f) * input.NumMarkers() + m] = gap_motion;
        }
        if (s.provenance == Provenance::kFilled && !edge) {
          missing = MissingSupport(gap_support, [&](int j) { return Measured(input, f, j); });
        } else {
          missing = MissingSupport(support, [&](int j) { return Measured(input, f, j); });
          if (edge) deformation = EdgeDeformation(input, candidates, m, from, f, &at_ref, &now);
          if (s.provenance == Provenance::kPredicted) {
            if (from != jump_of) jump = JumpFloor();
            jump_of = from;
            if (f >= 2 && filled->At(f - 1, m).Valid() && filled->At(f - 2, m).Valid())
              jump.Step(s.position, filled->At(f - 1, m).position, filled->At(f - 2, m).position, dt);
            deformation = jump.Sigma();
          }
        }
      }
      s.covariance =
          FillCovariance(method, std::abs(f - from) * dt, input.At(from, m).covariance, missing, deformation, factor);
    }
  }
}

std::vector<FillErrorKnot> FitFillErrorModel(const std::vector<double>& errors, const std::vector<double>& horizons_s) {
  GLINT_CHECK(errors.size() == horizons_s.size());
  std::vector<std::vector<double>> by_bin, horizons_by_bin;
  for (size_t i = 0; i < errors.size(); ++i) {
    if (!(horizons_s[i] > 0.0) || !std::isfinite(errors[i])) continue;
    const int b = std::max(0, static_cast<int>(std::floor(std::log2(horizons_s[i] * 120.0 + 1e-9))));
    if (b >= static_cast<int>(by_bin.size())) {
      by_bin.resize(b + 1);
      horizons_by_bin.resize(b + 1);
    }
    by_bin[b].push_back(errors[i]);
    horizons_by_bin[b].push_back(horizons_s[i]);
  }
  std::vector<FillErrorKnot> knots;
  for (size_t b = 0; b < by_bin.size(); ++b) {
    std::vector<double>& e = by_bin[b];
    std::vector<double>& h = horizons_by_bin[b];
    if (e.size() < 20) continue;
    const size_t q = static_cast<size_t>(0.95 * static_cast<double>(e.size() - 1));
    std::nth_element(e.begin(), e.begin() + static_cast<long>(q), e.end());
    std::nth_element(h.begin(), h.begin() + static_cast<long>(h.size() / 2), h.end());
    const double sigma = e[q] / std::sqrt(kChi2Dof3Quantile95);
    if (sigma > 0.0) knots.push_back({h[h.size() / 2], sigma});
  }
  return knots;
}

double Coverage95(const std::vector<double>& mahalanobis2) {
  int64_t known = 0, inside = 0;
  for (double d2 : mahalanobis2) {
    if (d2 < 0.0) continue;
    ++known;
    inside += d2 < kChi2Dof3Quantile95 ? 1 : 0;
  }
  return known ? static_cast<double>(inside) / known : 0.0;
}

}  // namespace glint::predict
