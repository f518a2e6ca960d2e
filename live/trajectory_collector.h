#pragma once
// Collects the live output (LiveFrame by LiveFrame) into labelled trajectories for the C3D/TRC file
// written at the end of a run. Labelling follows reconstruct::SequenceReconstructor::Finish exactly
// (one marker per track ID, "M000", "M001", ... in ID order, tracks measured in fewer than
// min_track_frames frames left out, residual in metres and the first 7 cameras' mask per measured
// sample), so a lossless replay gives the same file as `glint reconstruct --no-fill`. Predicted
// samples keep their provenance (Provenance::kPredicted, the filler's method id, residual 0, camera
// mask 0: predict/causal_filler.h's convention). Frame k of the output is set index first + k; sets
// that never reached the output (dropped) are missing frames.
//
// Storage is compact (one 40-byte record per output marker), since a live run may be long.

#include <cstdint>
#include <map>
#include <vector>

#include "core/trajectories.h"
#include "live/live_frame.h"
#include "predict/method.h"

namespace glint::live {

class TrajectoryCollector {
 public:
  // `method`: the filler whose predictions the frames hold (kNone when there are none).
  TrajectoryCollector(int min_track_frames, predict::FillMethod method);

  // Frames in increasing frame_index; a frame whose index is not above the last one is ignored.
  void Add(const LiveFrame& frame);

  int64_t frames_added() const { return frames_added_; }
  // The trajectories so far at `rate_hz`; FirstFrame() is the first set index + 1.
  Trajectories Finish(double rate_hz) const;

 private:
  struct Record {
    int32_t id;
    float residual_m;
    PositionCovariance covariance;
    Eigen::Vector3d position;
    uint8_t camera_mask;
    bool predicted;
  };
  int min_track_frames_;
  predict::FillMethod method_;
  int64_t first_index_ = -1, last_index_ = -1;
  int64_t frames_added_ = 0;
  std::vector<int64_t> row_of_frame_;  // [k]: set index - first of the k-th added frame
  std::vector<size_t> begin_;          // [k]: first record of the k-th added frame
  std::vector<Record> records_;
  std::map<int, int> measured_count_;  // per track ID
};

}  // namespace glint::live
