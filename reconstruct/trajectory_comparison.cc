#include "reconstruct/trajectory_comparison.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace glint::reconstruct {

TrajectoryComparison CompareTrajectories(const Trajectories& estimate, const Trajectories& truth) {
  TrajectoryComparison out;
  const int frames = std::min(estimate.NumFrames(), truth.NumFrames());
  out.truth_of_marker.assign(estimate.NumMarkers(), -1);
  for (int m = 0; m < estimate.NumMarkers(); ++m) {
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < truth.NumMarkers(); ++k) {
      double sum = 0.0;
      int n = 0;
      for (int f = 0; f < frames; ++f) {
        if (estimate.At(f, m).provenance != Provenance::kMeasured || !truth.Valid(f, k)) continue;
        sum += (estimate.At(f, m).position - truth.At(f, k).position).norm();
        ++n;
      }
      if (n > 0 && sum / n < best) {
        best = sum / n;
        out.truth_of_marker[m] = k;
      }
    }
  }
  std::vector<int> uses(truth.NumMarkers(), 0);
  for (int k : out.truth_of_marker)
    if (k >= 0 && ++uses[k] > 1) out.one_to_one = false;
  double sq_measured = 0.0, sq_filled = 0.0;
  for (int m = 0; m < estimate.NumMarkers(); ++m) {
    const int k = out.truth_of_marker[m];
    if (k < 0) continue;
    for (int f = 0; f < frames; ++f) {
      if (!truth.Valid(f, k)) continue;
      const Sample& s = estimate.At(f, m);
      if (!s.Valid()) {
        ++out.missing;
        continue;
      }
      const double e = (s.position - truth.At(f, k).position).norm();
      if (s.provenance == Provenance::kMeasured) {
        ++out.measured;
        sq_measured += e * e;
        out.measured_max_m = std::max(out.measured_max_m, e);
      } else {
        ++out.filled;
        sq_filled += e * e;
        out.filled_max_m = std::max(out.filled_max_m, e);
      }
    }
  }
  if (out.measured > 0) out.measured_rmse_m = std::sqrt(sq_measured / out.measured);
  if (out.filled > 0) out.filled_rmse_m = std::sqrt(sq_filled / out.filled);
  return out;
}

}  // namespace glint::reconstruct
