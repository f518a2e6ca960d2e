#pragma once
// The gap-filling methods of predict/, each with the id stored in Sample::method of the samples it
// fills (so that the output says which method produced every non-measured sample), its name on the
// command line (`glint fill --method NAME`) and whether it is causal (uses only the past of the
// missing marker, and the current and past frames of the other markers).

#include <cstdint>
#include <string>
#include <vector>

namespace glint::predict {

enum class FillMethod : uint8_t {
  kNone = 0,
  // Causal (real time); they mark samples Provenance::kPredicted.
  kHoldLast = 1,          // hold the last known position
  kConstantVelocity = 2,  // least-squares velocity over the last 5 frames
  kKalman = 3,            // constant-velocity Kalman filter
  kPiazza = 4,            // Piazza et al. 2009 without the constraint matrix (WOM)
  kPiazzaConstraint = 5,  // Piazza et al. 2009 with the constraint matrix (WM)
  kRigid = 6,             // rigid-neighbour fill (Kabsch), Piazza WM as fallback
  kSegment = 7,           // lost-segment fill: joint centre + visible members + the rigid fill as prior
  // Offline (both sides of the gap); they mark samples Provenance::kFilled.
  kSpline = 16,          // cubic spline through the samples on both sides
  kRigidOffline = 17,    // two-sided rigid-neighbour fill, blended across the gap
  kPca = 18,             // PCA over marker intercorrelations (Gløersen & Federolf 2016)
  kSegmentOffline = 19,  // the segment filler forward and backward, blended, with the two-sided rigid fill
};

struct MethodInfo {
  FillMethod method = FillMethod::kNone;
  const char* name = "";  // command-line name
  bool causal = false;
  const char* description = "";  // one line
};

// Every method, causal ones first.
const std::vector<MethodInfo>& AllMethods();
// By command-line name; also the fixed aliases "causal" (the best causal method) and "offline"
// (the best offline one). nullptr if unknown.
const MethodInfo* FindMethod(const std::string& name);
// By id; nullptr for kNone or an unknown id.
const MethodInfo* FindMethod(FillMethod method);
const char* MethodName(uint8_t method_id);  // "none" or "unknown" where there is no such method

// The best causal and the best offline method, as measured by `glint bench fill` (segment: equal to
// rigid where one marker is lost, better where a segment loses several; docs/prediction.md).
constexpr FillMethod kBestCausal = FillMethod::kSegment;
constexpr FillMethod kBestOffline = FillMethod::kRigidOffline;

}  // namespace glint::predict
