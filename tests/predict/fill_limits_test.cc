#include "predict/fill_limits.h"

#include <gtest/gtest.h>

#include "capture/synthetic/motion.h"
#include "predict/offline.h"

namespace glint::predict {
namespace {

Trajectories Body(int frames) {
  synthetic::RigidBodyMotion motion;
  motion.body_points = {{0.05, 0, 0}, {0, 0.06, 0}, {-0.05, 0, 0.03}, {0, -0.05, 0.05}, {0.03, 0.03, 0.08}};
  return synthetic::MakeRigidBodyTrajectories(motion, frames, 100.0);
}

int Filled(const Trajectories& t, int marker, int from, int to) {
  int n = 0;
  for (int f = from; f < to; ++f) n += t.At(f, marker).Valid() ? 1 : 0;
  return n;
}

TEST(FillLimits, EveryMarkerLeavingTheVolumeIsNotExtrapolatedFar) {
  Trajectories input = Body(600);
  for (int f = 300; f < 600; ++f)  // all markers gone for the last 3 s: an edge gap, no support
    for (int m = 0; m < input.NumMarkers(); ++m) input.SetMissing(f, m);
  Trajectories out = FillWithMethod(FillMethod::kRigidOffline, input);
  ASSERT_EQ(Filled(out, 0, 300, 600), 300);  // the filler alone fills everything
  const FillLimitCounts cut = ApplyFillLimits(DefaultFillLimits(FillMethod::kRigidOffline), false, input, &out);
  for (int m = 0; m < input.NumMarkers(); ++m) EXPECT_EQ(Filled(out, m, 300, 600), 10) << m;  // 0.1 s at 100 Hz
  EXPECT_EQ(cut.edge, 5 * 290);
  EXPECT_EQ(cut.unsupported, 0);
  for (int f = 0; f < 300; ++f) EXPECT_EQ(out.At(f, 0).provenance, Provenance::kMeasured);
}

TEST(FillLimits, NeighbourSupportKeepsALongGapAndItsAbsenceCutsIt) {
  Trajectories input = Body(600);
  for (int f = 100; f < 300; ++f) input.SetMissing(f, 0);  // 2 s, the other 4 measured: supported
  for (int f = 400; f < 500; ++f)                          // 1 s, every marker: unsupported
    for (int m = 0; m < input.NumMarkers(); ++m) input.SetMissing(f, m);
  Trajectories out = FillWithMethod(FillMethod::kRigidOffline, input);
  const FillLimitCounts cut = ApplyFillLimits(DefaultFillLimits(FillMethod::kRigidOffline), false, input, &out);
  EXPECT_EQ(Filled(out, 0, 100, 300), 200);
  // 0.25 s gaps are filled whole: 0.125 s (12 frames at 100 Hz, rounded down) kept from each end.
  EXPECT_EQ(Filled(out, 1, 400, 500), 24);
  EXPECT_EQ(cut.unsupported, 5 * 76);
  // A method that does not use neighbours gets no support from them.
  Trajectories spline = FillWithMethod(FillMethod::kSpline, input);
  ApplyFillLimits(DefaultFillLimits(FillMethod::kSpline), false, input, &spline);
  EXPECT_EQ(Filled(spline, 0, 100, 300), 24);
}

TEST(FillLimits, CausalFillsCountFromThePastOnlyAndCanBeDisabled) {
  Trajectories input = Body(400);
  for (int f = 100; f < 200; ++f)
    for (int m = 0; m < input.NumMarkers(); ++m) input.SetMissing(f, m);
  Trajectories out = FillWithMethod(FillMethod::kKalman, input);
  Trajectories kept = out;
  FillLimitsOptions o = DefaultFillLimits(FillMethod::kKalman);
  const FillLimitCounts cut = ApplyFillLimits(o, true, input, &out);
  EXPECT_EQ(Filled(out, 2, 100, 200), 10);
  EXPECT_EQ(cut.edge, 5 * 90);
  o.enabled = false;
  EXPECT_EQ(ApplyFillLimits(o, true, input, &kept).Total(), 0);
  EXPECT_EQ(Filled(kept, 2, 100, 200), 100);
  o.max_edge = -1.0;
  EXPECT_NE(o.Check().find("max_edge"), std::string::npos);
}

TEST(FillLimits, NeighbourMethodsCountTheirNeighbours) {
  for (const FillMethod m : {FillMethod::kRigid,
                             FillMethod::kSegment,
                             FillMethod::kRigidOffline,
                             FillMethod::kSegmentOffline,
                             FillMethod::kPca})
    EXPECT_TRUE(DefaultFillLimits(m).neighbours_count) << MethodName(static_cast<uint8_t>(m));
  for (const FillMethod m : {FillMethod::kHoldLast, FillMethod::kKalman, FillMethod::kPiazza, FillMethod::kSpline})
    EXPECT_FALSE(DefaultFillLimits(m).neighbours_count) << MethodName(static_cast<uint8_t>(m));
}

}  // namespace
}  // namespace glint::predict
