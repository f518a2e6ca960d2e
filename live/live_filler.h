#pragma once
// Causal gap filling for a live stream whose markers are track IDs that keep growing (a new ID for
// every new track, never reused), on top of predict/'s fillers, which follow a fixed number of
// markers per Reset (predict/causal_filler.h).
//
// Every track ID gets a slot of the filler when it is first measured. A slot's history belongs to
// one marker, so a slot is never handed to another ID: when every slot has been used and a new ID
// needs one, the filler is reset and the IDs the tracker still holds get the first slots again (their
// history is lost; a marker missing at that instant is not predicted until it is measured again).
// Each reset is counted. A missing marker is predicted while the tracker still holds its ID
// (reconstruct/tracker.h: up to max_coast_frames), so a predicted marker ends when its track does.
// A predicted marker carries the filler's covariance (predict/fill_uncertainty.h), grown from that of
// its last measurement and, for the methods that carry a marker with its neighbours, for each of its
// three most rigid neighbours not measured now (NeighbourGrowth), ranked by the filler's own
// constraint matrix of the slots' measured frames since the last reset (CausalFiller::NeighbourRanking):
// as offline (AttachFillUncertainty) for the same causal method, with the ranking of the past instead
// of the whole take; and, for those methods, with the fill's jumps against its own motion since that
// measurement as a floor under σ (predict::ExtrapolationDisagreement), as offline. Where the gap is
// longer than its support has been seen with it (a young support: the tracks of a stream are as old
// as their last re-acquisition), the support's ranges carried on over the rest of the gap are a floor
// too (predict::YoungSupportDrift). σ is scaled by the motion factor of the support's motion before
// the gap (predict::MotionFactor of predict::SupportMotionOf over the slots' last frames), as offline.

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "live/live_frame.h"
#include "predict/causal_filler.h"
#include "predict/fill_uncertainty.h"
#include "predict/method.h"

namespace glint::live {

struct LiveFillerOptions {
  predict::FillMethod method = predict::kBestCausal;  // a causal method; kNone: no filling
  int slots = 96;                                     // markers the filler follows at once (track IDs per reset)
  double rate_hz = 120.0;                             // frames per second of the stream

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

class LiveFiller {
 public:
  explicit LiveFiller(const LiveFillerOptions& options);  // throws glint::Error if !Check().empty()

  // One instant: `measured` are this frame's markers (IDs distinct), `held_ids` every ID the tracker
  // still holds (measured or coasting). Appends a predicted marker to *predicted for each held ID
  // that is not measured and that the filler can estimate (finite positions only).
  void Push(const std::vector<LiveMarker>& measured,
            const std::vector<int>& held_ids,
            std::vector<LiveMarker>* predicted);

  int64_t resets() const { return resets_; }
  int slots_in_use() const { return static_cast<int>(slot_of_id_.size()); }

 private:
  void ResetSlots(const std::vector<int>& keep_ids);

  LiveFillerOptions options_;
  std::unique_ptr<predict::CausalFiller> filler_;
  std::unordered_map<int, int> slot_of_id_;
  std::vector<int> id_of_slot_;  // -1: never used since the last reset
  int next_slot_ = 0;            // slots below this have been handed out since the last reset
  int64_t resets_ = 0;
  std::vector<Sample> frame_, filled_;  // scratch
  struct Measurement {
    int64_t frame = -1;  // Push count at the slot's last measurement (-1: none since the reset)
    PositionCovariance covariance;
    predict::JumpFloor jump;  // of the predictions since
    // Taken at the gap's first prediction: the slot's rigid neighbours (most rigid first) measured at
    // that measurement (for predict::YoungSupportDrift), and the motion factor of the first
    // kSupportNeighbours of them (predict::MotionFactor).
    bool support_taken = false;
    std::vector<int> support;
    double motion_factor = 1.0;
  };
  // Takes slot `slot`'s support and motion factor at its gap's first prediction (Measurement).
  void TakeSupport(int slot, const predict::ConstraintMatrix& ranking);
  // The young support's drift of slot `slot` now (0 where it does not apply).
  double YoungSupportFloor(int slot, const predict::ConstraintMatrix& ranking);
  // The slots' measured samples (with their covariance) of the last history_frames_ Push calls, a
  // ring (frame f at row f % history_frames_): SupportMotionOf's look-back and one frame.
  int history_frames_ = 0;
  std::vector<Sample> history_;
  int64_t history_since_ = 0;  // Push count at the last reset: no history before it
  // Per slot, its outputs (measured or predicted) of the last two frames, for the JumpFloor.
  struct Output {
    int64_t frame = -1;  // Push count of the slot's last output (-1: none since the reset)
    Eigen::Vector3d position = Eigen::Vector3d::Zero(), previous = Eigen::Vector3d::Zero();
    bool has_previous = false;  // `previous` is the output of frame - 1
  };
  void RecordOutput(int slot, const Eigen::Vector3d& position);
  std::vector<Output> output_;
  std::vector<Measurement> last_measured_;  // per slot, for the predicted markers' covariance
  int64_t frames_ = 0;                      // Push calls so far
};

}  // namespace glint::live
