#include "predict/method.h"

namespace glint::predict {

const std::vector<MethodInfo>& AllMethods() {
  static const std::vector<MethodInfo> kMethods = {
      {FillMethod::kHoldLast, "hold", true, "hold the last known position"},
      {FillMethod::kConstantVelocity, "velocity", true, "constant velocity fitted to the last 5 frames"},
      {FillMethod::kKalman, "kalman", true, "constant-velocity Kalman filter (white-noise acceleration)"},
      {FillMethod::kPiazza, "piazza", true, "Piazza et al. 2009 linear/circular extrapolation (WOM)"},
      {FillMethod::kPiazzaConstraint, "piazza-cm", true, "Piazza et al. 2009 with the constraint matrix (WM)"},
      {FillMethod::kRigid,
       "rigid",
       true,
       "carried along by its most rigid visible neighbours (Kabsch + deformation model); piazza-cm fallback"},
      {FillMethod::kSegment,
       "segment",
       true,
       "rigid, then each lost segment fitted to its joint centre (SCoRE), visible markers and the rigid estimates"},
      {FillMethod::kSpline, "spline", false, "cubic spline through the samples on both sides of the gap"},
      {FillMethod::kRigidOffline,
       "rigid-offline",
       false,
       "two-sided rigid-neighbour fill with a deformation model, blended across the gap"},
      {FillMethod::kSegmentOffline,
       "segment-offline",
       false,
       "the segment filler run forward and backward, blended across the gap, averaged with rigid-offline"},
      {FillMethod::kPca,
       "pca",
       false,
       "PCA over marker intercorrelations with distance weights (Gloersen & Federolf 2016)"},
  };
  return kMethods;
}

const MethodInfo* FindMethod(FillMethod method) {
  for (const MethodInfo& m : AllMethods())
    if (m.method == method) return &m;
  return nullptr;
}

const MethodInfo* FindMethod(const std::string& name) {
  if (name == "causal") return FindMethod(kBestCausal);
  if (name == "offline") return FindMethod(kBestOffline);
  for (const MethodInfo& m : AllMethods())
    if (name == m.name) return &m;
  return nullptr;
}

const char* MethodName(uint8_t method_id) {
  if (method_id == 0) return "none";
  const MethodInfo* m = FindMethod(static_cast<FillMethod>(method_id));
  return m ? m->name : "unknown";
}

}  // namespace glint::predict
