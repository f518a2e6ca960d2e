#include "live/live_filler.h"

#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "predict/fill_uncertainty.h"

namespace glint::live {
namespace {

LiveMarker Measured(int id, const Eigen::Vector3d& p) {
  LiveMarker m;
  m.id = id;
  m.position = p;
  m.cameras = 3;
  m.camera_mask = 7;
  return m;
}

Eigen::Vector3d PositionOf(int id, int frame) { return Eigen::Vector3d(0.01 * frame, 0.1 * id, 1.0); }

LiveFiller MakeFiller(predict::FillMethod method, int slots) {
  LiveFillerOptions o;
  o.method = method;
  o.slots = slots;
  return LiveFiller(o);
}

TEST(LiveFiller, PredictsHeldTracksOnlyAndStopsWhenTheTrackEnds) {
  LiveFiller filler = MakeFiller(predict::FillMethod::kConstantVelocity, 8);
  std::vector<LiveMarker> predicted;
  for (int f = 0; f < 20; ++f) {
    std::vector<LiveMarker> measured;
    for (int id = 0; id < 3; ++id)
      if (!(id == 1 && f >= 10)) measured.push_back(Measured(id, PositionOf(id, f)));
    // The tracker holds ID 1 until frame 14, then retires it.
    const std::vector<int> held = f < 15 ? std::vector<int>{0, 1, 2} : std::vector<int>{0, 2};
    predicted.clear();
    filler.Push(measured, held, &predicted);
    if (f < 10 || f >= 15) {
      EXPECT_TRUE(predicted.empty()) << "frame " << f;
      continue;
    }
    ASSERT_EQ(predicted.size(), 1u) << "frame " << f;
    EXPECT_EQ(predicted[0].id, 1);
    EXPECT_TRUE(predicted[0].predicted);
    EXPECT_EQ(predicted[0].camera_mask, 0u);
    EXPECT_LT((predicted[0].position - PositionOf(1, f)).norm(), 1e-6) << "frame " << f;  // linear motion
  }
  EXPECT_EQ(filler.resets(), 0);
}

// A predicted marker's covariance is its last measurement's plus the filler's, growing with the gap
// (predict/fill_uncertainty.h), frame by frame at the stream's rate.
TEST(LiveFiller, PredictedMarkersCarryAGrowingCovariance) {
  LiveFiller filler = MakeFiller(predict::FillMethod::kConstantVelocity, 8);
  const PositionCovariance measured_cov = PositionCovariance::Isotropic(0.0002);
  double last_rms = 0.0;
  for (int f = 0; f < 20; ++f) {
    std::vector<LiveMarker> measured;
    if (f < 10) {
      measured.push_back(Measured(0, PositionOf(0, f)));
      measured.back().covariance = measured_cov;
    }
    std::vector<LiveMarker> predicted;
    filler.Push(measured, {0}, &predicted);
    if (f < 10) continue;
    ASSERT_EQ(predicted.size(), 1u) << "frame " << f;
    const double horizon = (f - 9) / 120.0;
    const uint8_t method = static_cast<uint8_t>(predict::FillMethod::kConstantVelocity);
    EXPECT_NEAR(
        predicted[0].covariance.RmsError(), predict::FillCovariance(method, horizon, measured_cov).RmsError(), 1e-9)
        << "frame " << f;
    EXPECT_GT(predicted[0].covariance.RmsError(), last_rms);
    last_rms = predicted[0].covariance.RmsError();
  }
}

TEST(LiveFiller, NewIdsBeyondTheSlotsResetTheFillerAndNeverReuseASlot) {
  LiveFiller filler = MakeFiller(predict::FillMethod::kHoldLast, 4);
  std::vector<LiveMarker> predicted;
  // IDs 0..3 take every slot; ID 0 then ends and ID 4 appears: no slot is free, so the filler resets.
  for (int f = 0; f < 5; ++f) {
    std::vector<LiveMarker> measured;
    for (int id = 0; id < 4; ++id) measured.push_back(Measured(id, PositionOf(id, f)));
    filler.Push(measured, {0, 1, 2, 3}, &predicted);
  }
  EXPECT_EQ(filler.resets(), 0);
  predicted.clear();
  // ID 3 is missing (held), ID 4 is new: after the reset ID 3 has no history, so nothing is predicted.
  filler.Push({Measured(1, PositionOf(1, 5)), Measured(2, PositionOf(2, 5)), Measured(4, PositionOf(4, 5))},
              {1, 2, 3, 4},
              &predicted);
  EXPECT_EQ(filler.resets(), 1);
  EXPECT_TRUE(predicted.empty());
  // ID 4 measured after the reset is predicted when it goes missing, at its own last position.
  filler.Push({Measured(1, PositionOf(1, 6)), Measured(4, PositionOf(4, 6))}, {1, 2, 4}, &predicted);
  ASSERT_EQ(predicted.size(), 1u);
  EXPECT_EQ(predicted[0].id, 2);
  EXPECT_LT((predicted[0].position - PositionOf(2, 5)).norm(), 1e-12);
}

TEST(LiveFiller, NoFillAndOfflineMethods) {
  LiveFillerOptions o;
  o.method = predict::FillMethod::kNone;
  LiveFiller none(o);
  std::vector<LiveMarker> predicted;
  none.Push({Measured(0, PositionOf(0, 0))}, {0, 1}, &predicted);
  EXPECT_TRUE(predicted.empty());
  o.method = predict::FillMethod::kSpline;
  EXPECT_NE(o.Check().find("not causal"), std::string::npos);
  EXPECT_THROW(LiveFiller{o}, Error);
}

}  // namespace
}  // namespace glint::live
