#pragma once
// Lost-segment fill, causal (issue 21): a segment whose markers vanish together (a forearm behind the
// torso, a head turned away) has no rigid partner left, so the rigid-neighbour fill carries it with
// markers across a joint and loses its rotation about that joint. What still constrains it:
//  - the joint it hangs from: a point fixed both in the segment and in its parent's frame, found from
//    the measured history by the symmetrical centre-of-rotation estimate (SCoRE: R. Ehrig, W. Taylor,
//    G. Duda, M. Heller, "A survey of formal methods for determining the centre of rotation of ball
//    joints", J. Biomech. 39(15), 2006): min over c_s, c_p of sum_k |R_s,k c_s + t_s,k - R_p,k c_p - t_p,k|^2
//    with (R, t)_s,k and (R, t)_p,k the segment's and the parent's poses at history frame k;
//  - the body's recent correlation structure, learnt causally: the rigid filler's estimate of every
//    missing marker (predict/rigid_filler.h: its neighbours' Kabsch frame plus a ridge regression of the
//    marker on the neighbours' deformation learnt on the last seconds, the causal counterpart of the
//    intercorrelation model of Gloersen & Federolf 2016, predict/pca_filler.h), which is the prior here;
//  - the segment's markers still visible, if any.
// In every gap frame the segment's reference configuration is fitted (weighted Kabsch,
// geometry/align.h) to: its visible markers, the joint centre carried by the parent, and the prior
// positions of its missing markers. Each is weighted by its variance: the segment's own Kabsch residual
// over the history (the rigid filler's, rigid.train_window long) for the visible markers, that plus the joint's SCoRE
// residual for the joint (how well each predicted the recent past), and for the prior a variance that grows with the
// time into the gap
// (`prior_sigma` + `prior_sigma_rate` t, from the rigid fill's error-vs-horizon curve of
// `glint bench fill`). The first frames of a gap are the motion model's: the prior continues the
// measured motion there and the other terms agree with it.
// Segments come from the constraint matrix (predict/constraint_matrix.h: the distance range of every
// pair since the stream began), not from label names: the segment of missing marker i is i and the
// markers whose range to i stays within `segment_range`; its parent frame the most rigid other ones.
// A marker without a usable segment (fewer than 3 markers, no other member missing, or no joint and no
// visible member) keeps the rigid filler's estimate: where only i is lost, its visible members already
// carry it (measured: fitting those segments too made single-marker gaps 0.4-1.2 mm worse). Causal: the segment's joint
// is fitted on frames before the gap only.

#include <vector>

#include "predict/causal_filler.h"
#include "predict/rigid_filler.h"

namespace glint::predict {

struct SegmentFillerOptions {
  // The prior, and the fill where no segment applies: `rigid` with a second, 5 s model weighted by a
  // 0.5 s pseudo-gap (predict/rigid_filler.h; measured in docs/prediction.md, session 10).
  RigidFillerOptions rigid = [] {
    RigidFillerOptions o;
    o.second_window = 5.0;
    o.validation = 0.5;
    return o;
  }();
  double segment_range = 0.05;  // m; markers within this distance range of i share its segment
  int max_members = 4;          // markers of a segment (with i), most rigid first
  int parent_size = 4;          // markers of the parent frame (most rigid non-members)
  double stride = 1.0 / 15.0;   // s between the history frames used for the fit
  // s of history the joint is fitted on (at most what the rigid filler keeps). CHOICE (measured,
  // session 10): 5 s made 3-marker 2 s gaps 0.5 mm better than 2 s but costs 2.5x the Kabsch fits at
  // the gap onset, too much for 0.1 s gaps of a whole limb (issue 21 item 3: <= 10 µs).
  double joint_window = 2.0;
  int min_fit_frames = 10;          // fewer usable history frames: no joint
  double max_joint_rms = 0.02;      // m; a joint whose SCoRE residual is larger is not used
  double prior_sigma = 0.001;       // m; uncertainty of the prior at the gap onset
  double prior_sigma_rate = 0.005;  // m/s; its growth with the time into the gap
  double min_sigma = 0.001;         // m; floor of every standard deviation
  // Distance refinement, after the segment fit, of every estimate whose segment was fitted or one of
  // whose partners is lost too: its partners (markers, measured or estimated, whose distance range to
  // it is <= distance_range) hold their distance at the reference frame with a standard deviation of
  // distance_sigma_ratio * range (at least min_sigma), against the estimate with the prior's
  // (prior_sigma + prior_sigma_rate t). 0: off. Measured (docs/prediction.md): 3-marker gaps 0.1-0.9
  // mm better at 0.1-2 s; single-marker gaps refined too got worse, so they are not.
  double distance_range = 0.05;  // m
  double distance_sigma_ratio = 0.5;
  int distance_iterations = 3;   // Gauss-Newton sweeps over the estimated markers (Jacobi)
  bool distance_single = false;  // also a lone lost marker whose partners are all measured

  std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

class SegmentFiller : public CausalFiller {
 public:
  explicit SegmentFiller(const SegmentFillerOptions& options = {});
  FillMethod Method() const override { return FillMethod::kSegment; }
  void Reset(int num_markers, double rate_hz) override;
  void Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) override;
  const ConstraintMatrix* NeighbourRanking() const override { return rigid_.NeighbourRanking(); }

 private:
  struct Gap {
    bool active = false;
    int frames = 0;                           // gap frames so far
    std::vector<int> members;                 // segment markers other than i
    std::vector<int> parents;                 // the parent frame's markers
    std::vector<Eigen::Vector3d> member_ref;  // i, then members, at the reference frame
    std::vector<Eigen::Vector3d> parent_ref;
    bool joint_fitted = false;  // FitJoint ran (lazily: the first frame another member is missing too)
    bool joint_ok = false;
    Eigen::Vector3d joint_segment = Eigen::Vector3d::Zero(), joint_parent = Eigen::Vector3d::Zero();
    double joint_rms = 0.0, segment_rms = 0.0;  // m
    bool segment_fit = false;                   // this frame's estimate came from FitSegment
    // The distance refinement's partners: marker, distance at the reference frame, weight (1/m^2).
    std::vector<int> partners;
    std::vector<double> partner_distance, partner_weight;
  };
  void RefineDistances(std::vector<Sample>* filled);
  static bool AnyPartnerLost(const Gap& gap, const std::vector<Sample>& filled);
  void StartGap(int i);
  void FitJoint(int i);  // gaps_[i]'s joint from the history
  // i's estimate in this frame from its segment; false to keep the prior.
  bool FitSegment(int i, const std::vector<Sample>& frame, const std::vector<Sample>& prior, Eigen::Vector3d* out);

  SegmentFillerOptions options_;
  RigidFiller rigid_;
  double rate_ = 0.0;
  int n_ = 0;
  std::vector<Gap> gaps_;
  int stride_ = 1;  // history frames between the frames of the joint fit
  std::vector<Sample> prior_;
  std::vector<Eigen::Vector3d> from_, to_, from2_, to2_;
  std::vector<double> weights_;
  std::vector<int> missing_;                      // this frame's estimated markers
  std::vector<Eigen::Vector3d> refined_, start_;  // scratch of RefineDistances
};

}  // namespace glint::predict
