#include "predict/piazza_filler.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/options.h"

namespace glint::predict {

std::string PiazzaFillerOptions::Check() const {
  if (std::string problem = predictor.Check(); !problem.empty()) return problem;
  if (!(constraint_rate >= 0.0)) return "PiazzaFillerOptions.constraint_rate must be >= 0 Hz";
  return constraints.Check();
}

PiazzaFiller::PiazzaFiller(const PiazzaFillerOptions& options) : options_(options) { CheckOptions(options); }

void PiazzaFiller::Reset(int num_markers, double rate_hz) {
  GLINT_CHECK(num_markers >= 0 && rate_hz > 0.0);
  rate_hz_ = rate_hz;
  backlogs_.assign(num_markers, Backlog(options_.predictor.backlog_frames));
  constraints_ = ConstraintMatrix(options_.use_constraint_matrix ? num_markers : 0, options_.constraints);
  update_every_ = options_.constraint_rate > 0.0
                      ? std::max(1, static_cast<int>(std::lround(rate_hz / options_.constraint_rate)))
                      : 1;
  frames_ = 0;
  positions_.assign(num_markers, Eigen::Vector3d::Zero());
  measured_.assign(num_markers, 0);
  available_.assign(num_markers, 0);
}

void PiazzaFiller::Estimate(const std::vector<Sample>& frame,
                            std::vector<Sample>* filled,
                            const std::vector<uint8_t>* wanted) {
  const int n = static_cast<int>(backlogs_.size());
  GLINT_CHECK(static_cast<int>(frame.size()) == n);
  GLINT_CHECK(wanted == nullptr || static_cast<int>(wanted->size()) == n);
  filled->resize(n);
  bool any_predicted = false;
  for (int i = 0; i < n; ++i) {
    measured_[i] = frame[i].provenance == Provenance::kMeasured;
    available_[i] = measured_[i];
    if (measured_[i]) {
      positions_[i] = frame[i].position;
      (*filled)[i] = frame[i];
      continue;
    }
    if (backlogs_[i].Size() == 0 || (wanted && !(*wanted)[i])) {
      (*filled)[i] = Sample();
      continue;
    }
    backlogs_[i].CopyTo(&scratch_backlog_);
    const std::optional<Eigen::Vector3d> p = PiazzaPredict(options_.predictor, scratch_backlog_, rate_hz_);
    positions_[i] = *p;  // a non-empty backlog always gives a prediction
    available_[i] = 1;
    any_predicted = true;
    (*filled)[i] = PredictedSample(*p, Method());
  }
  if (!options_.use_constraint_matrix) return;
  if (frames_++ % update_every_ == 0) constraints_.Update(positions_, measured_);
  if (!any_predicted) return;
  for (int i = 0; i < n; ++i) {
    if (measured_[i] || !available_[i]) continue;
    (*filled)[i].position = constraints_.Adjust(i, positions_[i], positions_, available_, measured_);
  }
}

void PiazzaFiller::Commit(const std::vector<Sample>& final_frame) {
  GLINT_CHECK(final_frame.size() == backlogs_.size());
  for (size_t i = 0; i < final_frame.size(); ++i)
    if (final_frame[i].Valid()) backlogs_[i].Push(final_frame[i].position);
}

void PiazzaFiller::Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) {
  Estimate(frame, filled);
  Commit(*filled);
}

}  // namespace glint::predict
