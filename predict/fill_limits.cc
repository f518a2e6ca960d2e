#include "predict/fill_limits.h"

#include <vector>

#include "core/error.h"
#include "core/options.h"
#include "predict/constraint_matrix.h"

namespace glint::predict {

namespace {
bool IsMeasured(const Sample& s) { return s.provenance == Provenance::kMeasured; }
}  // namespace

std::string FillLimitsOptions::Check() const {
  if (!(max_edge >= 0.0)) return "FillLimitsOptions.max_edge must be >= 0 s";
  if (!(max_unsupported >= 0.0)) return "FillLimitsOptions.max_unsupported must be >= 0 s";
  if (min_neighbours < 1) return "FillLimitsOptions.min_neighbours must be >= 1";
  if (!(neighbour_range > 0.0)) return "FillLimitsOptions.neighbour_range must be > 0 m";
  return {};
}

FillLimitsOptions DefaultFillLimits(FillMethod method) {
  FillLimitsOptions o;
  o.neighbours_count = method == FillMethod::kRigid || method == FillMethod::kSegment ||
                       method == FillMethod::kRigidOffline || method == FillMethod::kSegmentOffline ||
                       method == FillMethod::kPca;
  return o;
}

FillLimitCounts ApplyFillLimits(const FillLimitsOptions& options,
                                bool causal,
                                const Trajectories& input,
                                Trajectories* filled) {
  CheckOptions(options);
  GLINT_CHECK(filled->NumFrames() == input.NumFrames() && filled->NumMarkers() == input.NumMarkers());
  GLINT_CHECK_MSG(input.Rate() > 0.0, "ApplyFillLimits needs a frame rate > 0, got " << input.Rate());
  FillLimitCounts counts;
  if (!options.enabled) return counts;
  const int n = input.NumMarkers(), frames = input.NumFrames();
  ConstraintMatrixOptions cm_options;
  cm_options.max_range = options.neighbour_range;
  const ConstraintMatrix cm = MeasuredConstraints(input, cm_options);
  const double rate = input.Rate();
  std::vector<int> next(frames);
  for (int i = 0; i < n; ++i) {
    const std::vector<int> neighbours = options.neighbours_count ? cm.RigidNeighbours(i) : std::vector<int>();
    int after = -1;  // the first measured frame at or after f
    for (int f = frames - 1; f >= 0; --f) {
      if (IsMeasured(input.At(f, i))) after = f;
      next[f] = after;
    }
    int before = -1;  // the last measured frame at or before f
    for (int f = 0; f < frames; ++f) {
      if (IsMeasured(input.At(f, i))) {
        before = f;
        continue;
      }
      Sample& s = filled->At(f, i);
      if (!s.Valid()) continue;
      int support = 0;
      for (int j : neighbours) support += IsMeasured(input.At(f, j)) ? 1 : 0;
      if (support >= options.min_neighbours) continue;
      const bool edge = causal || before < 0 || next[f] < 0;
      bool keep;
      if (edge) {
        const int nearest = causal || next[f] < 0 ? before : (before < 0 ? next[f] : -1);
        keep = nearest >= 0 && std::abs(f - nearest) / rate <= options.max_edge;
      } else {
        keep = std::min(f - before, next[f] - f) / rate <= 0.5 * options.max_unsupported;
      }
      if (keep) continue;
      s = Sample();
      ++(edge ? counts.edge : counts.unsupported);
    }
  }
  return counts;
}

}  // namespace glint::predict
