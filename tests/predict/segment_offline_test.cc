#include "predict/segment_offline.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "capture/synthetic/motion.h"
#include "predict/causal_filler.h"

namespace glint::predict {
namespace {

// A rigid body spinning and wobbling (capture/synthetic/motion.h): every method is exact on it, so
// the test looks at what the two-sided blend adds: samples marked as filled by it, and a fill that
// knows both ends, unlike the causal filler it runs in each direction.
TEST(SegmentOffline, FillsInteriorAndEdgeGapsMarkedAsItsOwn) {
  synthetic::RigidBodyMotion motion;
  motion.body_points = {{0.1, 0, 0}, {0, 0.12, 0}, {-0.1, 0, 0.05}, {0, -0.1, 0.1}, {0.05, 0.05, 0.2}};
  motion.spin_rate = 2.0;
  motion.wobble = 0.4;
  const Trajectories truth = synthetic::MakeRigidBodyTrajectories(motion, 600, 120.0);
  Trajectories input = truth;
  for (int f = 300; f < 360; ++f)
    for (int m : {0, 1}) input.SetMissing(f, m);        // two markers, 0.5 s, interior
  for (int f = 0; f < 20; ++f) input.SetMissing(f, 4);  // an edge gap: the backward side only
  const Trajectories out = FillSegmentOffline(SegmentOfflineOptions(), input);
  for (int m : {0, 1})
    for (int f = 300; f < 360; ++f) {
      ASSERT_EQ(out.At(f, m).provenance, Provenance::kFilled) << f;
      EXPECT_EQ(out.At(f, m).method, static_cast<uint8_t>(FillMethod::kSegmentOffline));
      EXPECT_LT((out.At(f, m).position - truth.At(f, m).position).norm(), 1e-6) << m << " " << f;
    }
  for (int f = 0; f < 20; ++f) {
    ASSERT_EQ(out.At(f, 4).provenance, Provenance::kFilled) << f;
    EXPECT_LT((out.At(f, 4).position - truth.At(f, 4).position).norm(), 1e-6) << f;
  }
  for (int f = 400; f < 600; ++f) EXPECT_EQ(out.At(f, 2).position, input.At(f, 2).position);
}

// The blend: with rigid_weight 0, a gap between measured frames a and b is (1 - w) times the causal
// segment fill run forward plus w times the one run on the reversed recording, w = (f - a) / (b - a).
TEST(SegmentOffline, BlendsTheForwardAndBackwardFills) {
  synthetic::RigidBodyMotion motion;
  motion.body_points = {{0.1, 0, 0}, {0, 0.12, 0}, {-0.1, 0, 0.05}, {0, -0.1, 0.1}, {0.05, 0.05, 0.2}};
  motion.spin_rate = 2.0;
  const Trajectories truth = synthetic::MakeRigidBodyTrajectories(motion, 480, 120.0);
  Trajectories input = truth;
  for (int f = 240; f < 300; ++f)
    for (int m : {0, 1, 2}) input.SetMissing(f, m);  // only two neighbours left: the fallbacks, not exact
  SegmentOfflineOptions options;
  options.rigid_weight = 0.0;
  const Trajectories out = FillSegmentOffline(options, input);
  SegmentFiller forward_filler(options.segment), backward_filler(options.segment);
  const Trajectories forward = FillCausal(forward_filler, input);
  Trajectories reversed = input;
  for (int f = 0; f < 480; ++f)
    for (int m = 0; m < 5; ++m) reversed.At(f, m) = input.At(479 - f, m);
  const Trajectories backward = FillCausal(backward_filler, reversed);
  double spread = 0.0;
  for (int f = 240; f < 300; ++f) {
    const double w = (f - 239) / 61.0;
    const Eigen::Vector3d want = (1.0 - w) * forward.At(f, 0).position + w * backward.At(479 - f, 0).position;
    EXPECT_LT((out.At(f, 0).position - want).norm(), 1e-12) << f;
    spread = std::max(spread, (forward.At(f, 0).position - backward.At(479 - f, 0).position).norm());
  }
  EXPECT_GT(spread, 1e-4) << "the two directions must differ for the blend to be seen";
}

TEST(SegmentOfflineOptions, Check) {
  SegmentOfflineOptions o;
  EXPECT_EQ(o.Check(), "");
  o.rigid_weight = 1.5;
  EXPECT_NE(o.Check().find("rigid_weight"), std::string::npos);
}

}  // namespace
}  // namespace glint::predict
