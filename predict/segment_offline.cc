#include "predict/segment_offline.h"

#include "core/error.h"
#include "core/options.h"

namespace glint::predict {

namespace {
// `t` with its frames in reverse order (frame k becomes NumFrames() - 1 - k).
Trajectories Reversed(const Trajectories& t) {
  Trajectories out = t;
  const int n = t.NumFrames();
  for (int f = 0; f < n; ++f)
    for (int m = 0; m < t.NumMarkers(); ++m) out.At(f, m) = t.At(n - 1 - f, m);
  return out;
}
}  // namespace

std::string SegmentOfflineOptions::Check() const {
  if (std::string problem = segment.Check(); !problem.empty()) return problem;
  if (std::string problem = rigid.Check(); !problem.empty()) return problem;
  if (!(rigid_weight >= 0.0 && rigid_weight <= 1.0)) return "SegmentOfflineOptions.rigid_weight must be in [0, 1]";
  return {};
}

Trajectories FillSegmentOffline(const SegmentOfflineOptions& options, const Trajectories& input) {
  CheckOptions(options);
  GLINT_CHECK_MSG(input.Rate() > 0.0, "FillSegmentOffline needs a frame rate > 0, got " << input.Rate());
  SegmentFiller filler(options.segment);
  const Trajectories forward = FillCausal(filler, input);
  const Trajectories backward = Reversed(FillCausal(filler, Reversed(input)));
  const double rigid_weight = options.rigid_weight;
  const Trajectories rigid = rigid_weight > 0.0 ? FillRigidOffline(options.rigid, input) : Trajectories();
  Trajectories out = input;
  for (int i = 0; i < input.NumMarkers(); ++i) {
    for (const GapRun& gap : FindGaps(input, i)) {
      const int a = gap.begin - 1, b = gap.end;  // the measured frames around the gap (if any)
      for (int f = gap.begin; f < gap.end; ++f) {
        const Sample& ahead = forward.At(f, i);
        const Sample& behind = backward.At(f, i);
        const bool use_forward = gap.has_before && ahead.Valid(), use_backward = gap.has_after && behind.Valid();
        Eigen::Vector3d p;
        if (use_forward && use_backward) {
          const double w = static_cast<double>(f - a) / (b - a);
          p = (1.0 - w) * ahead.position + w * behind.position;
        } else if (use_forward) {
          p = ahead.position;
        } else if (use_backward) {
          p = behind.position;
        } else {
          continue;
        }
        if (rigid_weight > 0.0 && rigid.At(f, i).Valid())
          p = (1.0 - rigid_weight) * p + rigid_weight * rigid.At(f, i).position;
        out.At(f, i) = FilledSample(p, FillMethod::kSegmentOffline);
      }
    }
  }
  return out;
}

}  // namespace glint::predict
