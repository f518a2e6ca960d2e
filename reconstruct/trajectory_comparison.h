#pragma once
// Reconstructed trajectories against a (synthetic) truth: which truth marker each estimated marker
// follows and the errors of its measured and of its filled samples (the demo, the end-to-end test).
// Metres, same frame indices and world frame on both sides.

#include <cstdint>
#include <vector>

#include "core/trajectories.h"

namespace glint::reconstruct {

struct TrajectoryComparison {
  std::vector<int> truth_of_marker;  // per estimated marker: the truth marker it follows (-1: none)
  bool one_to_one = true;            // no truth marker is followed by two estimated markers
  int64_t measured = 0;              // samples compared, by provenance
  int64_t filled = 0;                // predicted or filled
  int64_t missing = 0;               // estimated samples left missing where the truth has a marker
  double measured_rmse_m = 0.0, measured_max_m = 0.0;
  double filled_rmse_m = 0.0, filled_max_m = 0.0;
};

// Matches every estimated marker to the truth marker nearest on average over its measured samples
// (same frame indices, same world frame) and compares the samples.
TrajectoryComparison CompareTrajectories(const Trajectories& estimate, const Trajectories& truth);

}  // namespace glint::reconstruct
