#pragma once
// Offline gap filling by principal component analysis over marker intercorrelations, after
// Ø. Gløersen, P. Federolf, "Predicting Missing Marker Trajectories in Human Motion Data Using
// Marker Intercorrelations", PLOS ONE 11(3): e0152616, 2016 (building on P. Federolf, PLOS ONE
// 8(10): e78689, 2013). Metres.
//
// For every gap of marker i (filled one gap at a time, the paper's per-marker reconstruction):
//  1. Frames: those within `context` seconds on either side of the gap. Markers: i and every other
//     marker measured in all frames of the gap; training frames are the frames of the window where i
//     and all of them are measured. CHOICE: markers measured in fewer than `min_presence` of the
//     window frames where i is measured are left out, so that one rarely seen marker does not empty
//     the training set.
//  2. The mean trajectory (the per-frame centroid of the markers other than i) is subtracted from every
//     coordinate, removing the translation of the whole body.
//  3. Each coordinate column is normalised to zero mean and unit variance over the training frames.
//  4. Distance weighting (the paper's weighting): the columns of marker j are multiplied by
//     w_j = exp(-d_ij^2 / (2 sigma^2)), d_ij the mean distance between i and j over the training
//     frames; the columns of i itself get the small weight `missing_weight`, so that the principal
//     components describe mostly the markers that are there.
//  5. PCA of the weighted training matrix (eigenvectors of its covariance); the components kept are
//     the fewest that explain `variance_kept` of the variance (at most the number of known
//     coordinates minus one).
//  6. In every gap frame the scores of the kept components are the least-squares solution from the
//     known (weighted, normalised) coordinates alone: s = argmin |V_known s - x_known|^2; i's
//     coordinates are V_i s, un-weighted, de-normalised and with the mean trajectory added back.
//  7. CHOICE (not in the paper): the reconstruction's error at the measured frames just before and
//     after the gap is subtracted, blended linearly across the gap (`match_ends`), so that the fill
//     joins the measurements without a jump.
// Edge gaps get step 7 from their one side. With fewer than `min_training_frames` training frames or
// no other marker, the gap is filled by the cubic spline (predict/offline.h).

#include <string>

#include "core/trajectories.h"
#include "predict/offline.h"

namespace glint::predict {

struct PcaFillOptions {
  double context = 5.0;            // s of data used on each side of a gap
  double sigma = 0.2;              // m, distance scale of the weighting (4)
  double missing_weight = 0.02;    // weight of the missing marker's own columns (4)
  double variance_kept = 0.99999;  // fraction of the variance of the kept components (5)
  double min_presence = 0.9;       // a marker must be measured in this fraction of the window (1)
  int min_training_frames = 10;    // fewer: the spline fill
  bool match_ends = true;          // (7)
  SplineFillOptions spline;        // the fallback

  std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

Trajectories FillPca(const PcaFillOptions& options, const Trajectories& input);

}  // namespace glint::predict
