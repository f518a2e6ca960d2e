#pragma once
// The streaming interface of every real-time gap filler: push the measured markers of one instant,
// get the filled frame back. A filler holds only what it has been pushed, so the output for frame k
// depends on frames 0..k alone: causality holds by construction (tests/predict/causal_filler_test.cc
// checks it for every causal method by cutting the input).
//
// Conventions for every causal filler:
//  - A sample with Provenance::kMeasured is a measurement; any other sample (missing, or predicted
//    or filled by an earlier pass) counts as missing and is estimated again.
//  - Measured samples pass through unchanged.
//  - An estimated sample has Provenance::kPredicted, Sample::method = the filler's FillMethod,
//    residual 0 and camera mask 0 (the C3D convention for a computed point).
//  - A marker never measured so far stays missing (nothing to predict from).
//  - Positions in metres; never NaN for finite input.

#include <memory>
#include <vector>

#include "core/trajectories.h"
#include "predict/method.h"

namespace glint::predict {

class ConstraintMatrix;

class CausalFiller {
 public:
  virtual ~CausalFiller() = default;

  virtual FillMethod Method() const = 0;
  // Starts a new stream of `num_markers` markers sampled at `rate_hz` (> 0); forgets all history.
  virtual void Reset(int num_markers, double rate_hz) = 0;
  // Consumes the next instant: frame.size() == num_markers. Writes the filled frame to *filled.
  virtual void Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) = 0;
  // The constraint matrix of the frames pushed so far by which the filler ranks a marker's neighbours
  // (predict/constraint_matrix.h), for the fillers that keep one; nullptr for the others.
  virtual const ConstraintMatrix* NeighbourRanking() const { return nullptr; }
};

// A new filler for a causal method; nullptr for an offline or unknown method.
std::unique_ptr<CausalFiller> MakeCausalFiller(FillMethod method);

// Runs `filler` over every frame of `input` in order (after Reset) and returns the filled copy.
// input.Rate() must be > 0.
Trajectories FillCausal(CausalFiller& filler, const Trajectories& input);

// A sample estimated by `method` at `position` (the convention above).
Sample PredictedSample(const Eigen::Vector3d& position, FillMethod method);

}  // namespace glint::predict
