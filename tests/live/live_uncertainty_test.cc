// The uncertainty of the live stage's markers on the takes of the offline pipeline's check (issue 19,
// item 1, "for measured samples and, separately, for predicted ones"): every frame set through
// LiveReconstruction as it arrives, the measured markers and the causal filler's predicted ones
// (live/live_filler.h) against the truth, each track ID judged against the truth marker its measured
// samples are nearest to most often.

#include <cstdio>
#include <map>
#include <unordered_map>

#include <gtest/gtest.h>

#include "live/live_reconstruction.h"
#include "tests/reconstruct/uncertainty_take.h"

namespace glint::live {
namespace {

using reconstruct::testing::CoverageCount;

struct LiveCoverage {
  CoverageCount measured, predicted;
  int64_t identity = 0;  // predicted samples whose track's last measurement was gross: another marker's
};

// The truth marker nearest to `p` at frame f (-1: none visible).
int NearestTruth(const Trajectories& truth, int f, const Eigen::Vector3d& p) {
  int best = -1;
  double best_d = 0.0;
  for (int t = 0; t < truth.NumMarkers(); ++t) {
    if (!truth.Valid(f, t)) continue;
    const double d = (truth.At(f, t).position - p).squaredNorm();
    if (best < 0 || d < best_d) {
      best = t;
      best_d = d;
    }
  }
  return best;
}

void LiveTakeCoverage(const std::string& path,
                      uint32_t seed,
                      const reconstruct::testing::ObserveFn& observe,
                      LiveCoverage* c) {
  const reconstruct::testing::HiddenTake take = reconstruct::testing::MakeHiddenTake(path, seed);
  const Trajectories& truth = take.truth;
  std::vector<FrameSet> sets;
  const Rig rig = observe(seed, truth, take.hidden, &sets);
  LiveReconstruction stage(LiveReconstructionOptions(), rig);
  std::vector<LiveFrame> frames;
  std::unordered_map<int, std::map<int, int>> votes;  // per ID: truth marker -> measured frames nearest
  for (FrameSet& set : sets) {
    set.timestamp = set.index / truth.Rate();
    frames.push_back(stage.Process(set));
    for (const LiveMarker& m : frames.back().markers)
      if (!m.predicted) ++votes[m.id][NearestTruth(truth, static_cast<int>(set.index), m.position)];
  }
  std::unordered_map<int, int> truth_of;
  for (const auto& [id, v] : votes) {
    int best = -1, n = 0;
    for (const auto& [t, k] : v)
      if (t >= 0 && k > n) {
        best = t;
        n = k;
      }
    truth_of[id] = best;
  }
  std::unordered_map<int, bool> last_gross;  // per ID: its last measured sample was gross
  for (int f = 0; f < static_cast<int>(frames.size()); ++f)
    for (const LiveMarker& m : frames[f].markers) {
      const int t = truth_of.count(m.id) ? truth_of[m.id] : -1;
      if (t < 0 || !truth.Valid(f, t)) continue;
      const double d2 = m.covariance.Mahalanobis2(m.position - truth.At(f, t).position);
      if (!m.predicted) {
        c->measured.Add(d2);
        last_gross[m.id] = d2 > 1000.0;
      } else if (last_gross[m.id]) {
        ++c->identity;
      } else {
        c->predicted.Add(d2);
      }
    }
}

// Both 120 Hz motions through `observe` (seeds from first_seed): measured and predicted markers
// inside 93-97 %, the predicted ones at least `min_predicted`.
void ExpectLiveCoverage(const char* what,
                        uint32_t first_seed,
                        const reconstruct::testing::ObserveFn& observe,
                        double min_predicted) {
  LiveCoverage c;
  int takes = 0;
  for (const std::string& path : reconstruct::testing::CoverageMotions()) {
    LiveTakeCoverage(path, first_seed + takes, observe, &c);
    ++takes;
  }
  if (takes == 0) GTEST_SKIP() << "no 120 Hz recordings in " << testdata::DataDir();
  std::printf(
      "%s, live: measured %.1f %% of %lld inside the 95 %% ellipsoid (%lld gross left out); predicted %.1f %% of "
      "%lld (%lld gross left out, %lld after a gross measurement: identity)\n",
      what,
      100.0 * c.measured.Share(),
      static_cast<long long>(c.measured.samples),
      static_cast<long long>(c.measured.gross),
      100.0 * c.predicted.Share(),
      static_cast<long long>(c.predicted.samples),
      static_cast<long long>(c.predicted.gross),
      static_cast<long long>(c.identity));
  EXPECT_GT(c.measured.samples, 10000);
  EXPECT_GE(c.measured.Share(), 0.93);
  EXPECT_LE(c.measured.Share(), 0.97);
  EXPECT_GT(c.predicted.samples, 1000);
  EXPECT_LT(c.predicted.gross, c.predicted.samples / 100);
  EXPECT_GE(c.predicted.Share(), min_predicted);
  EXPECT_LE(c.predicted.Share(), 0.97);
}

// Through rendered images and the blob detector, the check: predicted 96.5 % (session 17, with
// the causal motion factor and the young support's drift as a floor, predict::YoungSupportDrift; 96.3 %
// with session 16's young-support deformation under 6 frames; 96.0 % before the tracker's
// re-acquisition contest). At seeds 101, 203, 307: 94.4, 94.1, 94.7 % (session 16: 91.7, 95.7, 94.2 %).
TEST(LiveUncertainty, RenderedPredictedSamplesFollowChiSquared) {
  ExpectLiveCoverage("rendered", 29, reconstruct::testing::RenderedTake, 0.93);
}

// Projected with Gaussian noise: predicted 96.7 % (session 17; 96.5 % with session 16's floor, 94.8 %
// before the contest and a young-support floor, 92.3 % with neighbours ranked on a single frame
// together, 85.1 % without the jump floor). At seeds 101, 203, 307: 93.1, 95.5, 95.0 % (session 16:
// 89.1, 95.5, 94.5 %), checked below.
TEST(LiveUncertainty, PredictedSamplesFollowChiSquared) {
  ExpectLiveCoverage("projected", 19, reconstruct::testing::ProjectedTake, 0.93);
}

// The projected takes at three more seed pairs (0.7 s): 93.1 % (101), 95.5 % (203) and 95.0 % (307);
// with session 16's floor 89.1, 95.5, 94.5 %, before it 85.7, 91.8 and 92.2 %.
TEST(LiveUncertainty, PredictedSamplesFollowChiSquaredAtOtherSeeds) {
  ExpectLiveCoverage("projected, seeds 101", 101, reconstruct::testing::ProjectedTake, 0.93);
  ExpectLiveCoverage("projected, seeds 203", 203, reconstruct::testing::ProjectedTake, 0.93);
  ExpectLiveCoverage("projected, seeds 307", 307, reconstruct::testing::ProjectedTake, 0.93);
}

}  // namespace
}  // namespace glint::live
