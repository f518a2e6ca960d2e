#pragma once
// The Piazza et al. 2009 predictor (predict/piazza.h) as a streaming filler: every marker keeps a
// backlog of its latest positions, measured or predicted (the prediction is recursive); a missing
// marker is extrapolated one frame with eqs. (2)-(21). With the constraint matrix (the paper's "WM";
// without it "WOM") the estimates are then adjusted so that their distances to the valid reference
// markers fall into the [min, max] seen so far (predict/constraint_matrix.h), the references being
// the measured markers of this frame (full weight) and the other predicted ones (half weight, their
// unadjusted estimates).

#include <vector>

#include "predict/causal_filler.h"
#include "predict/constraint_matrix.h"
#include "predict/piazza.h"

namespace glint::predict {

struct PiazzaFillerOptions {
  PiazzaOptions predictor;              // eqs. (2)-(21)
  bool use_constraint_matrix = false;   // WM (true) or WOM (false)
  ConstraintMatrixOptions constraints;  // WM only
  // Hz at which the constraint matrix learns (every k-th frame, k = round(rate / this), at least 1;
  // 0: every frame). Issue 20: the pair update is most of a causal fill's time per frame; missing a
  // distance extreme between two updates narrows [min, max] by the motion of 1/this s at most.
  double constraint_rate = 0.0;

  std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

class PiazzaFiller : public CausalFiller {
 public:
  explicit PiazzaFiller(const PiazzaFillerOptions& options = {});
  FillMethod Method() const override {
    return options_.use_constraint_matrix ? FillMethod::kPiazzaConstraint : FillMethod::kPiazza;
  }
  void Reset(int num_markers, double rate_hz) override;
  void Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) override;

  // Push in two steps, for fillers built on this one: Estimate() updates the constraint matrix with
  // the measured markers and writes the estimates to *filled without touching the backlogs; Commit()
  // then appends the final positions (possibly replaced by the caller) to the backlogs. Samples of
  // `final_frame` that are missing leave their backlog untouched. With `wanted`, only the missing
  // markers with wanted[i] != 0 are predicted (the others come out missing and are no reference of
  // the constraint adjustment), to save the time of estimates the caller replaces anyway.
  void Estimate(const std::vector<Sample>& frame,
                std::vector<Sample>* filled,
                const std::vector<uint8_t>* wanted = nullptr);
  void Commit(const std::vector<Sample>& final_frame);

  const ConstraintMatrix& Constraints() const { return constraints_; }
  const Backlog& History(int marker) const { return backlogs_.at(marker); }

 private:
  PiazzaFillerOptions options_;
  double rate_hz_ = 0.0;
  std::vector<Backlog> backlogs_;
  ConstraintMatrix constraints_;
  int update_every_ = 1, frames_ = 0;  // the constraint matrix learns when frames_ % update_every_ == 0
  // Scratch, kept to avoid allocations per frame.
  std::vector<Eigen::Vector3d> scratch_backlog_, positions_;
  std::vector<uint8_t> measured_, available_;
};

}  // namespace glint::predict
