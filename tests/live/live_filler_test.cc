#include "live/live_filler.h"

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "predict/constraint_matrix.h"
#include "predict/fill_uncertainty.h"
#include "predict/offline.h"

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

// Two rigid bodies of 6 markers, turning and moving, each marker also swaying by its own few mm
// with a period of 60 frames (so that every pair's distance range, the neighbours' ranking, is the
// same after the first 60 frames as over the whole take).
Eigen::Vector3d BodyMarker(int m, int f) {
  const int body = m / 6, k = m % 6;
  const double t = f / 120.0, a = 0.8 * t + body;
  const Eigen::Vector3d local(0.1 * std::cos(1.1 * k), 0.1 * std::sin(1.1 * k), 0.03 * k);
  const Eigen::Vector3d sway = 0.001 * (1 + m) * std::sin(2.0 * M_PI * f / 60.0 + m) * Eigen::Vector3d(0.3, 1, 0.5);
  return Eigen::Vector3d(0.5 * body + 0.2 * t, 0.3 * std::sin(t), 1.0) +
         Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix() * local + sway;
}

// The live filler's covariance of a predicted marker grows with its rigid neighbours that are
// missing too (predict::NeighbourGrowth), and is the offline one (AttachFillUncertainty through
// FillWithMethod) for the same causal method: marker 0 hidden over frames 240-299 alone, then with
// its two most rigid neighbours over 480-539. Rigid: segment's σ also has the motion factor of its
// support (below), and its causal ranking orders this body's third and fourth neighbours otherwise
// than the whole take's.
TEST(LiveFiller, PredictedCovarianceGrowsWithMissingNeighboursAsOffline) {
  const predict::FillMethod method = predict::FillMethod::kRigid;
  const int markers = 12, frames = 600;
  const PositionCovariance measured_cov = PositionCovariance::Isotropic(0.0003);
  Trajectories input(std::vector<std::string>(markers, "m"), frames, 120.0);
  for (int m = 0; m < markers; ++m) input.SetLabel(m, "m" + std::to_string(m));
  // Marker 0's two most rigid neighbours over the whole take (the ones hidden with it).
  std::vector<int> neighbours;
  {
    Trajectories complete = input;
    for (int f = 0; f < frames; ++f)
      for (int m = 0; m < markers; ++m) complete.SetMeasured(f, m, BodyMarker(m, f));
    neighbours = predict::MeasuredConstraints(complete).RigidNeighbours(0);
    ASSERT_GE(neighbours.size(), 3u);
    neighbours.resize(2);
  }
  auto hidden = [&](int f, int m) {
    if (f >= 240 && f < 300) return m == 0;
    return f >= 480 && f < 540 && (m == 0 || m == neighbours[0] || m == neighbours[1]);
  };
  LiveFillerOptions o;
  o.method = method;
  o.slots = 16;
  LiveFiller filler(o);
  std::vector<int> held(markers);
  for (int m = 0; m < markers; ++m) held[m] = m;
  std::vector<std::vector<double>> live_rms(frames, std::vector<double>(markers, -1.0));
  for (int f = 0; f < frames; ++f) {
    std::vector<LiveMarker> measured;
    for (int m = 0; m < markers; ++m) {
      if (hidden(f, m)) continue;
      input.SetMeasured(f, m, BodyMarker(m, f));
      input.At(f, m).covariance = measured_cov;
      measured.push_back(Measured(m, BodyMarker(m, f)));
      measured.back().covariance = measured_cov;
    }
    std::vector<LiveMarker> predicted;
    filler.Push(measured, held, &predicted);
    for (const LiveMarker& p : predicted) live_rms[f][p.id] = p.covariance.RmsError();
  }
  const Trajectories offline = predict::FillWithMethod(method, input);
  int compared = 0;
  for (int f = 0; f < frames; ++f)
    for (int m = 0; m < markers; ++m) {
      if (!hidden(f, m)) continue;
      ASSERT_GT(live_rms[f][m], 0.0) << "frame " << f << " marker " << m;
      const Sample& s = offline.At(f, m);
      ASSERT_EQ(s.provenance, Provenance::kPredicted);
      EXPECT_NEAR(live_rms[f][m], s.covariance.RmsError(), 1e-6 * s.covariance.RmsError() + 1e-9)
          << "frame " << f << " marker " << m;
      ++compared;
    }
  EXPECT_EQ(compared, 60 + 3 * 60);
  // The same horizon alone and with both neighbours missing: σ grows by NeighbourGrowth(2) (plus the
  // measurement's covariance, the same in both).
  const uint8_t id = static_cast<uint8_t>(offline.At(250, 0).method);
  ASSERT_EQ(offline.At(490, 0).method, id);
  for (int k : {0, 10, 30, 59}) {
    const double alone = live_rms[240 + k][0], with = live_rms[480 + k][0];
    const double h = (k + 1) / 120.0;
    EXPECT_NEAR(alone, predict::FillCovariance(id, h, measured_cov, 0).RmsError(), 1e-6 * alone) << k;
    EXPECT_NEAR(with, predict::FillCovariance(id, h, measured_cov, 2).RmsError(), 1e-6 * with) << k;
    EXPECT_GT(with, 1.5 * alone) << k;
  }
  EXPECT_GT(predict::NeighbourGrowth(id, 2), 1.0);
}

// Segment's σ is scaled by the motion factor of the support's motion before the gap
// (predict::MotionFactor of SupportMotionOf over the filler's ring of past frames): a rigid body that
// only turns and moves (no sway) has none, so its predictions take the factor's floor.
TEST(LiveFiller, ASegmentPredictionOfAStillSupportTakesTheMotionFactorsFloor) {
  const int markers = 6, frames = 300;
  const PositionCovariance measured_cov = PositionCovariance::Isotropic(1e-8);
  LiveFillerOptions o;
  o.method = predict::FillMethod::kSegment;
  o.slots = 8;
  LiveFiller filler(o);
  std::vector<int> held(markers);
  for (int m = 0; m < markers; ++m) held[m] = m;
  const auto rigid = [](int m, int f) -> Eigen::Vector3d {
    const double t = f / 120.0;
    const Eigen::Vector3d local(0.1 * std::cos(1.1 * m), 0.1 * std::sin(1.1 * m), 0.03 * m);
    return Eigen::Vector3d(0.2 * t, 0.0, 1.0) + Eigen::AngleAxisd(0.8 * t, Eigen::Vector3d::UnitZ()) * local;
  };
  int checked = 0;
  for (int f = 0; f < frames; ++f) {
    std::vector<LiveMarker> measured;
    for (int m = 0; m < markers; ++m) {
      if (m == 0 && f >= 240) continue;
      measured.push_back(Measured(m, rigid(m, f)));
      measured.back().covariance = measured_cov;
    }
    std::vector<LiveMarker> predicted;
    filler.Push(measured, held, &predicted);
    if (f < 240) continue;
    ASSERT_EQ(predicted.size(), 1u) << "frame " << f;
    const double h = (f - 239) / 120.0;
    const uint8_t id = static_cast<uint8_t>(predict::FillMethod::kSegment);
    const double expected =
        predict::FillCovariance(id, h, measured_cov, 0, 0.0, predict::kMotionFactorFloor).RmsError();
    EXPECT_NEAR(predicted[0].covariance.RmsError(), expected, 1e-3 * expected) << "frame " << f;
    ++checked;
  }
  EXPECT_EQ(checked, 60);
}

// A marker measured in the stream's first frame and predicted in its second has no earlier output:
// its σ has no jump floor from an extrapolation of a position it never had (the slot's empty state,
// at the origin, a metre from these markers).
TEST(LiveFiller, APredictionInTheSecondFrameHasNoJumpFromBeforeTheStream) {
  const int markers = 12;
  LiveFillerOptions o;
  o.method = predict::kBestCausal;
  o.slots = 16;
  LiveFiller filler(o);
  std::vector<int> held(markers);
  for (int m = 0; m < markers; ++m) held[m] = m;
  std::vector<LiveMarker> predicted;
  for (int f = 0; f < 2; ++f) {
    std::vector<LiveMarker> measured;
    for (int m = 0; m < markers; ++m)
      if (f == 0 || m != 0) {
        measured.push_back(Measured(m, BodyMarker(m, f)));
        measured.back().covariance = PositionCovariance::Isotropic(0.0003);
      }
    predicted.clear();
    filler.Push(measured, held, &predicted);
  }
  ASSERT_EQ(predicted.size(), 1u);
  ASSERT_GT(BodyMarker(0, 0).norm(), 0.5);
  EXPECT_LT(predicted[0].covariance.RmsError(), 0.05);  // a jump floor from the origin: ~0.6 m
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
