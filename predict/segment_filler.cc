#include "predict/segment_filler.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/options.h"
#include "geometry/align.h"

namespace glint::predict {

namespace {
bool IsMeasured(const Sample& s) { return s.provenance == Provenance::kMeasured; }
}  // namespace

bool SegmentFiller::AnyPartnerLost(const Gap& gap, const std::vector<Sample>& filled) {
  for (int j : gap.partners)
    if (!IsMeasured(filled[j])) return true;
  return false;
}

std::string SegmentFillerOptions::Check() const {
  if (std::string problem = rigid.Check(); !problem.empty()) return problem;
  if (!(segment_range > 0.0)) return "SegmentFillerOptions.segment_range must be > 0 m";
  if (max_members < 3) return "SegmentFillerOptions.max_members must be >= 3 (a segment frame needs 3 markers)";
  if (parent_size < 3) return "SegmentFillerOptions.parent_size must be >= 3 (a parent frame needs 3 markers)";
  if (!(stride > 0.0)) return "SegmentFillerOptions.stride must be > 0 s";
  if (!(joint_window > 0.0)) return "SegmentFillerOptions.joint_window must be > 0 s";
  if (min_fit_frames < 2) return "SegmentFillerOptions.min_fit_frames must be >= 2";
  if (!(max_joint_rms > 0.0)) return "SegmentFillerOptions.max_joint_rms must be > 0 m";
  if (std::string problem = segmentation.Check(); !problem.empty()) return problem;
  if (!(segmentation_interval >= 0.0)) return "SegmentFillerOptions.segmentation_interval must be >= 0 s";
  if (!(joint_validation >= 0.0)) return "SegmentFillerOptions.joint_validation must be >= 0 s";
  if (!(max_link > 0.0)) return "SegmentFillerOptions.max_link must be > 0 m";
  if (max_joints < 0) return "SegmentFillerOptions.max_joints must be >= 0";
  if (!(chained_weight >= 0.0)) return "SegmentFillerOptions.chained_weight must be >= 0";
  if (!(prior_sigma > 0.0) || !(prior_sigma_rate >= 0.0))
    return "SegmentFillerOptions.prior_sigma must be > 0 m and prior_sigma_rate >= 0 m/s";
  if (!(min_sigma > 0.0)) return "SegmentFillerOptions.min_sigma must be > 0 m";
  if (!(distance_range >= 0.0)) return "SegmentFillerOptions.distance_range must be >= 0 m";
  if (!(distance_prior_rate >= 0.0)) return "SegmentFillerOptions.distance_prior_rate must be >= 0 m/s";
  if (!(distance_sigma_ratio > 0.0)) return "SegmentFillerOptions.distance_sigma_ratio must be > 0";
  if (distance_iterations < 0) return "SegmentFillerOptions.distance_iterations must be >= 0";
  return {};
}

SegmentFiller::SegmentFiller(const SegmentFillerOptions& options) : options_(options), rigid_(options.rigid) {
  CheckOptions(options);
}

void SegmentFiller::Reset(int num_markers, double rate_hz) {
  GLINT_CHECK(num_markers >= 0 && rate_hz > 0.0);
  rigid_.Reset(num_markers, rate_hz);
  rate_ = rate_hz;
  n_ = num_markers;
  gaps_.assign(n_, Gap());
  frame_ = 0;
  cliques_frame_ = -1;
  stride_ = std::max(1, static_cast<int>(std::lround(options_.stride * rate_hz)));
}

bool SegmentFiller::CliqueSegment(int i, const uint8_t* measured, const Eigen::Vector3d* positions) {
  const ConstraintMatrix& cm = rigid_.Constraints();
  if (cliques_frame_ < 0 || frame_ - cliques_frame_ >= std::lround(options_.segmentation_interval * rate_)) {
    cliques_ = FindSegments(cm, options_.segmentation);
    cliques_frame_ = frame_;
  }
  const int own = cliques_.segment_of[i];
  if (own < 0) return false;
  // The clique's measured markers, most rigid to `to` first, at most `cap`.
  const auto ranked = [&](int segment, int to, int cap) {
    std::vector<int> out;
    for (int j : cliques_.segments[segment])
      if (j != to && measured[j]) out.push_back(j);
    std::sort(out.begin(), out.end(), [&](int a, int b) { return cm.Range(to, a) < cm.Range(to, b); });
    if (static_cast<int>(out.size()) > cap) out.resize(cap);
    return out;
  };
  const std::vector<int> members = ranked(own, i, options_.max_members - 1);
  if (members.size() < 2) return false;
  Gap& gap = gaps_[i];
  gap.members = members;
  for (int j : members) gap.member_ref.push_back(positions[j]);
  for (int other : NeighbourSegments(cm, cliques_, own, options_.max_link)) {
    if (static_cast<int>(gap.joints.size()) >= options_.max_joints) break;
    Joint joint;
    joint.parents = ranked(other, i, options_.parent_size);
    if (joint.parents.size() < 3) continue;
    for (int j : joint.parents) joint.parent_ref.push_back(positions[j]);
    gap.joints.push_back(std::move(joint));
  }
  return true;
}

void SegmentFiller::StartGap(int i) {
  Gap& gap = gaps_[i];
  gap = Gap();
  gap.active = true;
  // The reference is the frame before this one (the rigid filler's history holds this one at k = 0).
  if (rigid_.HistorySize() < 2 || !rigid_.HistoryMeasured(1)[i]) return;  // none: the prior alone
  const uint8_t* previous_measured = rigid_.HistoryMeasured(1);
  const Eigen::Vector3d* previous = rigid_.HistoryPositions(1);
  const ConstraintMatrix& cm = rigid_.Constraints();
  if (options_.distance_range > 0.0)
    for (int j : cm.RigidNeighbours(i, options_.distance_range)) {
      const double d = previous_measured[j] ? (previous[j] - previous[i]).norm() : 0.5 * (cm.Min(i, j) + cm.Max(i, j));
      const double sigma = std::max(options_.min_sigma, options_.distance_sigma_ratio * cm.Range(i, j));
      gap.partners.push_back(j);
      gap.partner_distance.push_back(d);
      gap.partner_weight.push_back(1.0 / (sigma * sigma));
    }
  gap.member_ref.push_back(previous[i]);
  if (options_.use_cliques && CliqueSegment(i, previous_measured, previous)) {
    gap.clique = true;
    return;
  }
  Joint joint;
  for (int j : cm.RigidNeighbours(i, options_.rigid.max_neighbour_range)) {
    if (!previous_measured[j]) continue;
    if (cm.Range(i, j) <= options_.segment_range && static_cast<int>(gap.members.size()) + 1 < options_.max_members) {
      gap.members.push_back(j);
      gap.member_ref.push_back(previous[j]);
    } else if (cm.Range(i, j) > options_.segment_range &&
               static_cast<int>(joint.parents.size()) < options_.parent_size) {
      joint.parents.push_back(j);
      joint.parent_ref.push_back(previous[j]);
    }
  }
  gap.joints.push_back(std::move(joint));
}

namespace {
// The SCoRE normal equations of a set of frames.
struct ScoreSystem {
  Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
  double btb = 0.0;
  int frames = 0;
  void Add(const Eigen::Matrix<double, 3, 6>& a, const Eigen::Vector3d& b) {
    ata += a.transpose() * a;
    atb += a.transpose() * b;
    btb += b.squaredNorm();
    ++frames;
  }
  // x = [c_s; c_p], a small ridge towards `mid` where the relative rotation does not determine it.
  Eigen::Matrix<double, 6, 1> Solve(const Eigen::Vector3d& mid) const {
    const double lambda = 1e-3 * ata.trace() / 6.0;
    Eigen::Matrix<double, 6, 6> reg = ata;
    reg.diagonal().array() += lambda;
    Eigen::Matrix<double, 6, 1> rhs = atb;
    rhs.head<3>() += lambda * mid;
    rhs.tail<3>() += lambda * mid;
    return reg.ldlt().solve(rhs);
  }
  // Root mean square of |A x - b| over the frames.
  double Rms(const Eigen::Matrix<double, 6, 1>& x) const {
    const double ss = std::max(0.0, static_cast<double>(x.dot(ata * x) - 2.0 * x.dot(atb) + btb));
    return std::sqrt(ss / std::max(1, frames));
  }
};
}  // namespace

void SegmentFiller::FitJoint(int i, Joint* joint) {
  Gap* gap = &gaps_[i];
  // SCoRE (Ehrig et al. 2006) on the history before the gap: A x = b per frame with
  // A = [R_s, -R_p], x = [c_s; c_p], b = t_p - t_s. The joint's skill on the recent past: SCoRE fitted
  // on the frames older than joint_validation s predicts the newer ones (held out), and that residual,
  // not the fit's own, weights the joint (a joint fitted while the limb barely turned fits its frames
  // well and predicts the next motion badly).
  if (joint->parents.size() < 3) return;
  ScoreSystem all, older, recent;
  double segment_ss = 0.0;
  int segment_points = 0;
  const int holdout = static_cast<int>(std::lround(options_.joint_validation * rate_));
  // The last joint_window s (the ring holds more for the second model, rigid_filler.h).
  const int history = std::min(rigid_.HistorySize(), static_cast<int>(std::ceil(options_.joint_window * rate_)) + 1);
  for (int k = 1; k < history; k += stride_) {  // k = 0 is this frame, where i is missing
    const uint8_t* measured = rigid_.HistoryMeasured(k);
    const Eigen::Vector3d* positions = rigid_.HistoryPositions(k);
    bool every = measured[i];
    for (int j : gap->members) every = every && measured[j];
    for (int j : joint->parents) every = every && measured[j];
    if (!every) continue;
    to_.assign(1, positions[i]);
    for (int j : gap->members) to_.push_back(positions[j]);
    to2_.clear();
    for (int j : joint->parents) to2_.push_back(positions[j]);
    const auto s = geometry::AlignPoints(gap->member_ref, to_, false, {}, options_.rigid.model.min_sv_ratio);
    const auto p = geometry::AlignPoints(joint->parent_ref, to2_, false, {}, options_.rigid.model.min_sv_ratio);
    if (!s || !p) continue;
    Eigen::Matrix<double, 3, 6> a;
    a << s->R, -p->R;
    const Eigen::Vector3d b = p->t - s->t;
    all.Add(a, b);
    (k <= holdout ? recent : older).Add(a, b);
    for (size_t m = 0; m < to_.size(); ++m) segment_ss += ((*s) * gap->member_ref[m] - to_[m]).squaredNorm();
    segment_points += static_cast<int>(to_.size());
  }
  if (all.frames < options_.min_fit_frames) return;
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cp = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& q : gap->member_ref) cs += q;
  for (const Eigen::Vector3d& q : joint->parent_ref) cp += q;
  const Eigen::Vector3d mid = 0.5 * (cs / gap->member_ref.size() + cp / joint->parent_ref.size());
  const Eigen::Matrix<double, 6, 1> x = all.Solve(mid);
  if (!x.allFinite()) return;
  joint->rms = all.Rms(x);
  joint->skill_rms = joint->rms;
  if (holdout > 0 && older.frames >= options_.min_fit_frames && recent.frames > 0) {
    const Eigen::Matrix<double, 6, 1> y = older.Solve(mid);
    if (y.allFinite()) joint->skill_rms = std::max(joint->rms, recent.Rms(y));
  }
  // The segment's own residual: from its first fitted joint (the frames where i's members were seen).
  if (gap->segment_rms == 0.0) gap->segment_rms = std::sqrt(segment_ss / std::max(1, segment_points));
  joint->in_segment = x.head<3>();
  joint->in_parent = x.tail<3>();
  joint->ok = joint->rms <= options_.max_joint_rms;
}

bool SegmentFiller::FitSegment(int i,
                               const std::vector<Sample>& frame,
                               const std::vector<Sample>& current,
                               Eigen::Vector3d* out) {
  Gap& gap = gaps_[i];
  if (gap.members.size() < 2 || !prior_[i].Valid()) return false;
  // A segment that lost only i keeps the rigid fill, which its visible members already carry.
  bool any_lost = false;
  for (int j : gap.members) any_lost = any_lost || !IsMeasured(frame[j]);
  if (!any_lost) return false;
  if (!gap.joint_fitted) {
    gap.joint_fitted = true;
    for (Joint& joint : gap.joints) FitJoint(i, &joint);
  }
  const double t = gap.frames / rate_;
  const double sp = options_.prior_sigma + options_.prior_sigma_rate * t;
  const double ss = std::max(options_.min_sigma, gap.segment_rms);
  const double w_prior = 1.0 / (sp * sp), w_visible = 1.0 / (ss * ss);
  from_.assign(1, gap.member_ref[0]);
  to_.assign(1, prior_[i].position);
  weights_.assign(1, w_prior);
  int anchors = 0, lost = 0;  // visible members and the joints; missing members
  for (size_t m = 0; m < gap.members.size(); ++m) {
    const int j = gap.members[m];
    if (IsMeasured(frame[j])) {
      to_.push_back(frame[j].position);
      weights_.push_back(w_visible);
      ++anchors;
    } else if (prior_[j].Valid()) {
      to_.push_back(prior_[j].position);
      weights_.push_back(w_prior);
      ++lost;
    } else {
      continue;
    }
    from_.push_back(gap.member_ref[m + 1]);
  }
  for (const Joint& joint : gap.joints) {
    if (!joint.ok) continue;
    // The parent's markers as they stand: measured, or this frame's fill of the parent (the chain;
    // a parent not filled yet in this frame has no joint).
    bool parents_valid = true, parents_measured = true;
    to2_.clear();
    for (int j : joint.parents) {
      parents_valid = parents_valid && current[j].Valid() && done_[j];
      parents_measured = parents_measured && IsMeasured(frame[j]);
      to2_.push_back(current[j].position);
    }
    if (!parents_valid || (!parents_measured && !gap.clique)) continue;
    const auto p = geometry::AlignPoints(joint.parent_ref, to2_, false, {}, options_.rigid.model.min_sv_ratio);
    if (!p) continue;
    from_.push_back(joint.in_segment);
    to_.push_back((*p) * joint.in_parent);
    const double sj = std::max(options_.min_sigma, std::hypot(joint.skill_rms, gap.segment_rms));
    weights_.push_back((parents_measured ? 1.0 : options_.chained_weight) / (sj * sj));
    ++anchors;
  }
  if (anchors == 0 || lost == 0) return false;
  const auto s = geometry::AlignPoints(from_, to_, false, weights_, options_.rigid.model.min_sv_ratio);
  if (!s) return false;
  const Eigen::Vector3d p = (*s) * gap.member_ref[0];
  if (!p.allFinite()) return false;
  *out = p;
  return true;
}

// Whether i can go now: it has no joint, or one of its joints' parents are all measured or filled
// already in this frame.
bool SegmentFiller::ParentsReady(int i, const std::vector<uint8_t>& done) const {
  if (gaps_[i].joints.empty()) return true;
  for (const Joint& joint : gaps_[i].joints) {
    bool all = true;
    for (int j : joint.parents) all = all && done[j];
    if (all) return true;
  }
  return false;
}

void SegmentFiller::Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) {
  GLINT_CHECK(static_cast<int>(frame.size()) == n_);
  rigid_.Push(frame, &prior_);
  ++frame_;
  filled->assign(prior_.begin(), prior_.end());
  missing_.clear();
  done_.assign(n_, 1);
  for (int i = 0; i < n_; ++i) {
    Gap& gap = gaps_[i];
    if (IsMeasured(frame[i])) {
      gap.active = false;
      continue;
    }
    if (!prior_[i].Valid()) continue;  // never seen: stays missing
    if (!gap.active) StartGap(i);
    missing_.push_back(i);
    done_[i] = 0;
  }
  // The chain: a segment whose parents are measured or filled goes first, so that a child lost with
  // its parent is placed through the parent's fill; after kPasses the rest with the parents' priors.
  constexpr int kPasses = 3;
  for (int pass = 0; pass <= kPasses; ++pass)
    for (int i : missing_) {
      if (done_[i] || (pass < kPasses && !ParentsReady(i, done_))) continue;
      Gap& gap = gaps_[i];
      Eigen::Vector3d p = prior_[i].position;
      gap.segment_fit = FitSegment(i, frame, *filled, &p);
      (*filled)[i] = PredictedSample(p, Method());
      ++gap.frames;
      done_[i] = 1;
    }
  if (options_.distance_range > 0.0) RefineDistances(filled);
}

// min over p_i of w_prior |p_i - e_i|^2 + sum_j w_ij (|p_i - q_j| - d_ij)^2 for every estimated i,
// e_i its estimate, q_j the partner's measurement or current estimate: Gauss-Newton, one 3x3 system
// per marker and sweep, the other markers held at the previous sweep (Jacobi).
void SegmentFiller::RefineDistances(std::vector<Sample>* filled) {
  missing_.clear();
  for (int i = 0; i < n_; ++i)
    if ((*filled)[i].provenance == Provenance::kPredicted && gaps_[i].active && !gaps_[i].partners.empty() &&
        (options_.distance_single || gaps_[i].segment_fit || AnyPartnerLost(gaps_[i], *filled)))
      missing_.push_back(i);
  if (missing_.empty()) return;
  refined_.resize(missing_.size());
  start_.resize(missing_.size());
  for (size_t m = 0; m < missing_.size(); ++m) start_[m] = (*filled)[missing_[m]].position;
  for (int sweep = 0; sweep < options_.distance_iterations; ++sweep) {
    for (size_t m = 0; m < missing_.size(); ++m) {
      const int i = missing_[m];
      const Gap& gap = gaps_[i];
      const double t = (gap.frames - 1) / rate_;
      const double sp = options_.prior_sigma + options_.distance_prior_rate * t;
      const double w_prior = 1.0 / (sp * sp);
      const Eigen::Vector3d p = (*filled)[i].position, e = start_[m];
      Eigen::Matrix3d a = w_prior * Eigen::Matrix3d::Identity();
      Eigen::Vector3d b = -w_prior * (p - e);
      for (size_t k = 0; k < gap.partners.size(); ++k) {
        const Sample& q = (*filled)[gap.partners[k]];
        if (!q.Valid()) continue;
        const Eigen::Vector3d offset = p - q.position;
        const double d = offset.norm();
        if (d < 1e-9) continue;
        const Eigen::Vector3d u = offset / d;
        const double w = gap.partner_weight[k];
        a += w * u * u.transpose();
        b -= w * (d - gap.partner_distance[k]) * u;
      }
      const Eigen::Vector3d step = a.ldlt().solve(b);
      refined_[m] = step.allFinite() ? Eigen::Vector3d(p + step) : p;
    }
    for (size_t m = 0; m < missing_.size(); ++m) (*filled)[missing_[m]].position = refined_[m];
  }
}

}  // namespace glint::predict
