#include "live/live_filler.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "predict/constraint_matrix.h"
#include "predict/fill_uncertainty.h"

namespace glint::live {

std::string LiveFillerOptions::Check() const {
  std::ostringstream os;
  if (method != predict::FillMethod::kNone) {
    const predict::MethodInfo* info = predict::FindMethod(method);
    if (!info)
      os << "method: unknown id " << static_cast<int>(method) << "; ";
    else if (!info->causal)
      os << "method: " << info->name << " is not causal (a live stream needs a causal filler); ";
  }
  if (slots < 1) os << "slots must be >= 1 (got " << slots << "); ";
  if (!(rate_hz > 0.0)) os << "rate_hz must be > 0 (got " << rate_hz << "); ";
  return os.str();
}

LiveFiller::LiveFiller(const LiveFillerOptions& options) : options_(options) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("live filler options: " + why);
  if (options_.method != predict::FillMethod::kNone) {
    filler_ = predict::MakeCausalFiller(options_.method);
    GLINT_CHECK(filler_ != nullptr);
    filler_->Reset(options_.slots, options_.rate_hz);
  }
  id_of_slot_.assign(options_.slots, -1);
  frame_.resize(options_.slots);
  last_measured_.assign(options_.slots, Measurement());
  output_.assign(options_.slots, Output());
  const int window = std::max(2, static_cast<int>(std::lround(predict::kMotionWindowS * options_.rate_hz)));
  history_frames_ = predict::kMotionLookBack * window + 1;
  history_.assign(static_cast<size_t>(history_frames_) * options_.slots, Sample());
}

void LiveFiller::ResetSlots(const std::vector<int>& keep_ids) {
  ++resets_;
  filler_->Reset(options_.slots, options_.rate_hz);
  slot_of_id_.clear();
  last_measured_.assign(options_.slots, Measurement());
  output_.assign(options_.slots, Output());
  id_of_slot_.assign(options_.slots, -1);
  history_since_ = frames_;
  next_slot_ = 0;
  for (int id : keep_ids) {
    if (next_slot_ >= options_.slots) break;
    slot_of_id_[id] = next_slot_;
    id_of_slot_[next_slot_++] = id;
  }
}

void LiveFiller::RecordOutput(int slot, const Eigen::Vector3d& position) {
  Output& o = output_[slot];
  o.has_previous = o.frame >= 0 && o.frame == frames_ - 1;
  o.previous = o.position;
  o.position = position;
  o.frame = frames_;
}

void LiveFiller::Push(const std::vector<LiveMarker>& measured,
                      const std::vector<int>& held_ids,
                      std::vector<LiveMarker>* predicted) {
  if (!filler_) return;
  // Slots for new IDs; a reset when none is left keeps the IDs measured now first.
  bool need_reset = false;
  int unassigned = 0;
  for (const LiveMarker& m : measured)
    if (slot_of_id_.count(m.id) == 0) ++unassigned;
  if (unassigned > options_.slots - next_slot_) need_reset = true;
  if (need_reset) {
    std::vector<int> keep;
    keep.reserve(measured.size());
    for (const LiveMarker& m : measured) keep.push_back(m.id);
    ResetSlots(keep);
  } else {
    for (const LiveMarker& m : measured) {
      if (slot_of_id_.count(m.id)) continue;
      slot_of_id_[m.id] = next_slot_;
      id_of_slot_[next_slot_++] = m.id;
    }
  }
  // IDs the tracker retired free nothing (their slots are not reused) but are forgotten here.
  if (slot_of_id_.size() > held_ids.size()) {
    std::unordered_map<int, int> kept;
    for (int id : held_ids) {
      const auto it = slot_of_id_.find(id);
      if (it != slot_of_id_.end()) kept.emplace(id, it->second);
    }
    slot_of_id_.swap(kept);
  }

  for (Sample& s : frame_) s = Sample();
  for (const LiveMarker& m : measured) {
    const auto it = slot_of_id_.find(m.id);
    if (it == slot_of_id_.end()) continue;  // more measured markers than slots
    Sample& s = frame_[it->second];
    s.position = m.position;
    s.residual = m.residual_m;
    s.camera_mask = static_cast<uint8_t>(m.camera_mask & 0x7f);
    s.provenance = Provenance::kMeasured;
    Measurement& last = last_measured_[it->second];
    last = Measurement();  // a new JumpFloor, support and motion factor
    last.frame = frames_;
    last.covariance = m.covariance;
    RecordOutput(it->second, m.position);
  }
  Sample* row = &history_[static_cast<size_t>(frames_ % history_frames_) * options_.slots];
  std::copy(frame_.begin(), frame_.end(), row);
  for (size_t k = 0; k < frame_.size(); ++k)  // with the covariance the filler's input leaves out
    if (frame_[k].provenance == Provenance::kMeasured) row[k].covariance = last_measured_[k].covariance;
  filler_->Push(frame_, &filled_);
  // The filler's own ranking of the neighbours (rigid, segment), as offline for the same method.
  const predict::ConstraintMatrix* ranking = filler_->NeighbourRanking();
  const bool grows = ranking != nullptr &&
                     predict::NeighbourGrowth(static_cast<uint8_t>(options_.method), predict::kSupportNeighbours) > 1.0;

  for (int id : held_ids) {
    const auto it = slot_of_id_.find(id);
    if (it == slot_of_id_.end()) continue;
    if (frame_[it->second].provenance == Provenance::kMeasured) continue;
    const Sample& s = filled_[it->second];
    if (!s.Valid() || !s.position.allFinite()) continue;
    LiveMarker p;
    p.id = id;
    p.position = s.position;
    p.predicted = true;
    // The filler's uncertainty since the slot's last measurement, grown for the missing neighbours
    // and with the fill's jumps against its own motion as a floor (predict/fill_uncertainty.h).
    Measurement& last = last_measured_[it->second];
    const int missing =
        grows ? predict::MissingSupport(predict::SupportNeighbours(*ranking, it->second),
                                        [&](int j) { return frame_[j].provenance == Provenance::kMeasured; })
              : 0;
    const double horizon_s = static_cast<double>(frames_ - last.frame) / options_.rate_hz;
    const Output& out = output_[it->second];
    if (grows && out.frame == frames_ - 1 && out.has_previous)
      last.jump.Step(s.position, out.position, out.previous, 1.0 / options_.rate_hz);
    RecordOutput(it->second, s.position);
    if (last.frame >= 0) {
      if (grows) TakeSupport(it->second, *ranking);
      const double young = grows ? YoungSupportFloor(it->second, *ranking) : 0.0;
      p.covariance = predict::FillCovariance(
          s.method, horizon_s, last.covariance, missing, std::max(last.jump.Sigma(), young), last.motion_factor);
    }
    predicted->push_back(p);
  }
  ++frames_;
}

void LiveFiller::TakeSupport(int slot, const predict::ConstraintMatrix& ranking) {
  Measurement& last = last_measured_[slot];
  if (last.support_taken) return;
  last.support_taken = true;
  const int64_t oldest = std::max(history_since_, frames_ - history_frames_ + 1);
  static const Sample kNone;
  const auto at = [&](int64_t f, int j) -> const Sample& {
    return f < oldest || f > frames_ ? kNone : history_[static_cast<size_t>(f % history_frames_) * options_.slots + j];
  };
  for (int j : ranking.RigidNeighbours(slot))
    if (at(last.frame, j).provenance == Provenance::kMeasured) last.support.push_back(j);
  // As offline (predict::AttachFillUncertainty): the motion of the most rigid of them before the gap.
  const std::vector<int> first(
      last.support.begin(), last.support.begin() + std::min<size_t>(last.support.size(), predict::kSupportNeighbours));
  last.motion_factor = predict::MotionFactor(static_cast<uint8_t>(options_.method),
                                             predict::SupportMotionOf(at, options_.rate_hz, slot, first, last.frame));
}

double LiveFiller::YoungSupportFloor(int slot, const predict::ConstraintMatrix& ranking) {
  const Measurement& last = last_measured_[slot];
  std::vector<int> used;
  for (size_t k = 0; k < last.support.size() && used.size() < predict::kSupportNeighbours; ++k)
    if (frame_[last.support[k]].provenance == Provenance::kMeasured) used.push_back(last.support[k]);
  return predict::YoungSupportDrift(ranking, slot, used, frames_ - last.frame);
}

}  // namespace glint::live
