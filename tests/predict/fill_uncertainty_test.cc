// The uncertainty of predicted and filled samples (predict/fill_uncertainty.h): the model fit
// recovers a known growth, the covariance grows with the gap from that of the measurement, and on a
// real recordings with inserted gaps (the protocol of `glint bench fill`, other gaps than the bench's)
// the errors of the best causal and the best offline fill fall inside their 95 % ellipsoids 93-97 %
// of the time.
#include "predict/fill_uncertainty.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "core/c3d.h"
#include "predict/causal_filler.h"
#include "predict/evaluation.h"
#include "tests/test_data.h"

namespace glint::predict {
namespace {

TEST(FillUncertainty, FitRecoversAKnownGrowthAndItsCoverage) {
  std::mt19937 rng(7);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> frames(1, 240);
  std::vector<double> errors, horizons, d2;
  for (int i = 0; i < 20000; ++i) {
    const double h = frames(rng) / 120.0;
    const double sigma = 0.01 * std::pow(h, 0.8);
    const Eigen::Vector3d e(sigma * unit(rng), sigma * unit(rng), sigma * unit(rng));
    errors.push_back(e.norm());
    horizons.push_back(h);
    d2.push_back(PositionCovariance::Isotropic(sigma).Mahalanobis2(e));
  }
  const std::vector<FillErrorKnot> fit = FitFillErrorModel(errors, horizons);
  ASSERT_GE(fit.size(), 6u);
  for (const FillErrorKnot& k : fit) {
    EXPECT_NEAR(k.sigma_m, 0.01 * std::pow(k.horizon_s, 0.8), 0.08 * 0.01 * std::pow(k.horizon_s, 0.8)) << k.horizon_s;
    EXPECT_NEAR(FillSigma(fit, k.horizon_s), k.sigma_m, 1e-12);
  }
  EXPECT_NEAR(FillSigma(fit, 0.5 * fit[0].horizon_s), 0.5 * fit[0].sigma_m, 1e-12);
  EXPECT_GE(FillSigma(fit, 10.0), fit.back().sigma_m);
  EXPECT_NEAR(Coverage95(d2), 0.95, 0.01);
  EXPECT_EQ(Coverage95({-1.0, -1.0}), 0.0);
}

TEST(FillUncertainty, GrowsWithTheGapFromTheMeasurement) {
  const uint8_t rigid = static_cast<uint8_t>(FillMethod::kRigid);
  EXPECT_EQ(FillSigma(rigid, 0.0), 0.0);
  EXPECT_LT(FillSigma(rigid, 0.1), FillSigma(rigid, 0.5));
  const PositionCovariance measured = PositionCovariance::Isotropic(0.001);
  const PositionCovariance at = FillCovariance(rigid, 0.5, measured);
  EXPECT_NEAR(at.RmsError(), std::sqrt(3.0 * (1e-6 + std::pow(FillSigma(rigid, 0.5), 2))), 1e-7);

  // A predicted run after a measured one; a filled interior gap takes the nearer side.
  Trajectories input({"a"}, 10, 100.0);
  for (int f : {0, 1, 8, 9}) {
    input.SetMeasured(f, 0, Eigen::Vector3d(0.1 * f, 0, 0));
    input.At(f, 0).covariance = PositionCovariance::Isotropic(0.001 * (f + 1));
  }
  Trajectories filled = input;
  for (int f = 2; f < 8; ++f) {
    filled.At(f, 0).position = Eigen::Vector3d(0.1 * f, 0, 0);
    filled.At(f, 0).provenance = Provenance::kFilled;
    filled.At(f, 0).method = static_cast<uint8_t>(FillMethod::kRigidOffline);
  }
  AttachFillUncertainty(input, &filled);
  const uint8_t offline = static_cast<uint8_t>(FillMethod::kRigidOffline);
  // A lone marker has none of its rigid neighbours.
  const int none = kSupportNeighbours;
  EXPECT_NEAR(filled.At(2, 0).covariance.RmsError(),
              FillCovariance(offline, 0.01, input.At(1, 0).covariance, none).RmsError(),
              1e-9);
  EXPECT_NEAR(filled.At(7, 0).covariance.RmsError(),
              FillCovariance(offline, 0.01, input.At(8, 0).covariance, none).RmsError(),
              1e-9);
  EXPECT_GT(filled.At(4, 0).covariance.RmsError(), filled.At(2, 0).covariance.RmsError());
}

// A fill whose rigid neighbours are missing too is less certain: four markers of one rigid body, the
// first filled over frames 10-19; its neighbour b is missing over 15-19.
TEST(FillUncertainty, GrowsForEachMissingRigidNeighbour) {
  Trajectories input({"a", "b", "c", "d"}, 30, 100.0);
  const std::vector<Eigen::Vector3d> body = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}};
  for (int f = 0; f < 30; ++f)
    for (int m = 0; m < 4; ++m)
      if (!(m == 0 && f >= 10 && f < 20) && !(m == 1 && f >= 15 && f < 20))
        input.SetMeasured(f, m, body[m] + Eigen::Vector3d(0.01 * f, 0, 0));
  Trajectories filled = input;
  for (int f = 10; f < 20; ++f) {
    filled.At(f, 0).position = body[0] + Eigen::Vector3d(0.01 * f, 0, 0);
    filled.At(f, 0).provenance = Provenance::kFilled;
    filled.At(f, 0).method = static_cast<uint8_t>(FillMethod::kRigidOffline);
  }
  AttachFillUncertainty(input, &filled);
  const uint8_t offline = static_cast<uint8_t>(FillMethod::kRigidOffline);
  const PositionCovariance unknown;
  // Frame 12: all three neighbours measured, 0.03 s from the last measurement; frame 17: b missing,
  // 0.03 s from the next one.
  EXPECT_NEAR(filled.At(12, 0).covariance.RmsError(), FillCovariance(offline, 0.03, unknown, 0).RmsError(), 1e-9);
  EXPECT_NEAR(filled.At(17, 0).covariance.RmsError(), FillCovariance(offline, 0.03, unknown, 1).RmsError(), 1e-9);
  EXPECT_NEAR(filled.At(17, 0).covariance.RmsError() / filled.At(12, 0).covariance.RmsError(),
              NeighbourGrowth(offline, 1),
              1e-6);  // (covariances are kept in float)
  EXPECT_GT(NeighbourGrowth(offline, 1), 1.0);
  EXPECT_EQ(NeighbourGrowth(static_cast<uint8_t>(FillMethod::kKalman), 3), 1.0);  // no neighbours used
}

// The motion before a gap: the spread of the marker's distances to its neighbours over
// kMotionWindowS before its last measurement, less what the samples' covariances explain.
TEST(FillUncertainty, SupportMotionIsTheSpreadOfTheNeighboursDistances) {
  const int frames = 120;  // 1 s at 120 Hz: the window is the last 60
  Trajectories t({"a", "b", "c"}, frames, 120.0);
  for (int f = 0; f < frames; ++f) {
    t.SetMeasured(f, 0, Eigen::Vector3d::Zero());
    // b sways 2 mm along the line to a (std 2/sqrt(2) mm over whole periods of 30 frames); c jitters
    // ±1 mm, all of it explained by its stated covariance of 1 mm per axis.
    t.SetMeasured(f, 1, Eigen::Vector3d(0.1 + 0.002 * std::sin(2 * M_PI * f / 30.0), 0, 0));
    t.SetMeasured(f, 2, Eigen::Vector3d(0, 0.2 + (f % 2 ? 0.001 : -0.001), 0));
    t.At(f, 2).covariance = PositionCovariance::Isotropic(0.001);
  }
  EXPECT_NEAR(SupportMotion(t, 0, {1}, frames - 1), 0.002 / std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(SupportMotion(t, 0, {2}, frames - 1), 0.0, 1e-5);
  EXPECT_NEAR(SupportMotion(t, 0, {1, 2}, frames - 1), 0.001, 1e-5);  // RMS of 1.41 mm and 0
  // Fewer than half the window measured together within kMotionLookBack windows: no motion.
  for (int f = 0; f < frames; ++f)
    if (f % 5 != 0) t.SetMissing(f, 1);
  EXPECT_EQ(SupportMotion(t, 0, {1}, frames - 1), -1.0);
  EXPECT_EQ(SupportMotion(t, 0, {}, frames - 1), -1.0);
}

TEST(FillUncertainty, MotionFactorRisesWithTheMotionWithinItsBounds) {
  const uint8_t offline = static_cast<uint8_t>(FillMethod::kRigidOffline);
  EXPECT_EQ(MotionFactor(offline, -1.0), 1.0);  // unknown
  EXPECT_EQ(MotionFactor(static_cast<uint8_t>(FillMethod::kSpline), 0.005), 1.0);
  EXPECT_EQ(MotionFactor(static_cast<uint8_t>(FillMethod::kRigid), 0.005), 1.0);  // causal: not an interior fill
  EXPECT_LT(MotionFactor(offline, 0.0005), MotionFactor(offline, 0.001));
  EXPECT_LT(MotionFactor(offline, 0.001), MotionFactor(offline, 0.005));
  EXPECT_EQ(MotionFactor(offline, 0.0), kMotionFactorFloor);  // a still body
  EXPECT_GT(MotionFactor(offline, 0.01), 1.3);
  EXPECT_EQ(MotionFactor(offline, 1.0), MotionFactor(offline, 0.1));  // capped
  EXPECT_LE(MotionFactor(offline, 1.0), kMotionFactorCeiling);
}

// An interior gap's fill (a hidden over frames 200-209, its neighbours b, c and e measured): σ scaled
// by the motion before the gap, b still or swaying by 3 mm; d, the most rigid of all over its life
// but a trajectory that ended before the gap, is not a neighbour the fill had, so not counted missing.
TEST(FillUncertainty, AnInteriorFillFollowsTheMotionBeforeItsGap) {
  const uint8_t offline = static_cast<uint8_t>(FillMethod::kRigidOffline);
  std::vector<double> sigma;
  for (const double sway : {0.0, 0.003}) {
    Trajectories input({"a", "b", "c", "d", "e"}, 400, 120.0);
    for (int f = 0; f < 400; ++f) {
      const Eigen::Vector3d walk(0.001 * f, 0, 0);
      input.SetMeasured(f, 1, walk + Eigen::Vector3d(0.1 + sway * std::sin(f / 5.0), 0, 0));
      input.SetMeasured(f, 2, walk + Eigen::Vector3d(0, 0.1, 0));
      if (f < 100) input.SetMeasured(f, 3, walk + Eigen::Vector3d(0, 0, 0.05));
      input.SetMeasured(f, 4, walk + Eigen::Vector3d(0, 0, 0.1 + 2.5e-6 * f));  // drifts 1 mm over the take
      if (f < 200 || f >= 210) input.SetMeasured(f, 0, walk);
    }
    Trajectories filled = input;
    for (int f = 200; f < 210; ++f) {
      filled.At(f, 0).position = input.At(199, 0).position;
      filled.At(f, 0).provenance = Provenance::kFilled;
      filled.At(f, 0).method = offline;
    }
    std::vector<double> motion;
    AttachFillUncertainty(input, &filled, &motion);
    const double m = motion[202 * 5 + 0];
    EXPECT_NEAR(m, SupportMotion(input, 0, {1, 2, 4}, 199), 1e-12);
    EXPECT_EQ(m > 1e-3, sway > 0.0) << m;  // b's distance to a: std 2.1 mm when it sways
    EXPECT_EQ(motion[50 * 5 + 0], -1.0);   // measured
    // b, c and e measured at the gap's start and in it: none missing.
    const double expected =
        FillCovariance(offline, 3 / 120.0, PositionCovariance(), 0, 0.0, MotionFactor(offline, m)).RmsError();
    EXPECT_NEAR(filled.At(202, 0).covariance.RmsError(), expected, 1e-6 * expected);
    sigma.push_back(filled.At(202, 0).covariance.RmsError());
  }
  const double table = FillCovariance(offline, 3 / 120.0, PositionCovariance(), 0).RmsError();
  EXPECT_NEAR(sigma[0], kMotionFactorFloor * table, 1e-6 * table);  // still: the floor
  EXPECT_GT(sigma[1], 2.0 * sigma[0]);
}

// A filled sample of an edge gap (one side measured) is judged by the one-sided tables of
// EdgeGapMethod; an interior one by its own method's.
TEST(FillUncertainty, AnEdgeGapTakesTheOneSidedTables) {
  const uint8_t offline = static_cast<uint8_t>(FillMethod::kRigidOffline);
  EXPECT_EQ(EdgeGapMethod(offline), static_cast<uint8_t>(FillMethod::kRigid));
  EXPECT_EQ(EdgeGapMethod(static_cast<uint8_t>(FillMethod::kSegmentOffline)),
            static_cast<uint8_t>(FillMethod::kSegment));
  EXPECT_EQ(EdgeGapMethod(static_cast<uint8_t>(FillMethod::kSpline)), static_cast<uint8_t>(FillMethod::kHoldLast));
  EXPECT_EQ(EdgeGapMethod(static_cast<uint8_t>(FillMethod::kKalman)), static_cast<uint8_t>(FillMethod::kKalman));
  Trajectories input({"a"}, 20, 100.0);
  for (int f : {0, 1, 2, 3, 10, 11}) input.SetMeasured(f, 0, Eigen::Vector3d(0.1 * f, 0, 0));
  Trajectories filled = input;
  for (int f : {4, 5, 6, 7, 8, 9, 12, 13, 14, 15, 16, 17, 18, 19}) {
    filled.At(f, 0).position = Eigen::Vector3d(0.1 * f, 0, 0);
    filled.At(f, 0).provenance = Provenance::kFilled;
    filled.At(f, 0).method = offline;
  }
  AttachFillUncertainty(input, &filled);
  const PositionCovariance unknown;
  const int none = kSupportNeighbours;  // a lone marker
  // Frame 5: interior, 0.02 s from frame 3; frame 13: edge, 0.02 s from frame 11.
  EXPECT_NEAR(filled.At(5, 0).covariance.RmsError(), FillCovariance(offline, 0.02, unknown, none).RmsError(), 1e-9);
  EXPECT_NEAR(filled.At(13, 0).covariance.RmsError(),
              FillCovariance(EdgeGapMethod(offline), 0.02, unknown, none).RmsError(),
              1e-9);
  EXPECT_NE(filled.At(13, 0).covariance.RmsError(), filled.At(5, 0).covariance.RmsError());
}

// The deformation of a fill's support: none under a rigid motion; a stretch of the support by a
// known amount, with the marker at its centroid (no lever) and then far from it.
TEST(FillUncertainty, SupportDeformationIsTheChangeOfTheNeighboursDistances) {
  const std::vector<Eigen::Vector3d> ref = {{0.1, 0, 0}, {-0.05, 0.0866, 0}, {-0.05, -0.0866, 0}};
  const Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  std::vector<Eigen::Vector3d> moved, stretched;
  for (const Eigen::Vector3d& p : ref) {
    moved.push_back(turn * p + Eigen::Vector3d(0.3, -1.0, 2.0));
    stretched.push_back(1.1 * p);
  }
  EXPECT_NEAR(SupportDeformation(ref, moved, centroid), 0.0, 1e-12);
  // Every pairwise distance (0.1732 m) grows by 10 %: D = 0.01732 m; at the centroid no lever.
  const double d = 0.1 * (ref[0] - ref[1]).norm();
  EXPECT_NEAR(SupportDeformation(ref, stretched, centroid), d, 1e-6);
  // 0.3 m from the centroid of a support of RMS radius 0.1 m: sqrt(1 + 9) times as much.
  EXPECT_NEAR(SupportDeformation(ref, stretched, Eigen::Vector3d(0, 0, 0.3)), d * std::sqrt(10.0), 1e-6);
  EXPECT_EQ(SupportDeformation({ref[0]}, {stretched[0]}, centroid), 0.0);  // one neighbour: no distance
}

// In an edge gap the support's deformation is a floor under σ; in an interior gap (where the tables already
// hold it) it does not. Four markers; b, c, d move apart (the "body" is not rigid) while a is
// filled at the start (an edge gap, 0-9) and in the middle (an interior gap, 20-29).
TEST(FillUncertainty, AnEdgeGapFillGrowsWithItsNeighboursDeformation) {
  Trajectories input({"a", "b", "c", "d"}, 40, 100.0);
  const std::vector<Eigen::Vector3d> body = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}};
  const auto at = [&](int f, int m) { return (m == 0 ? 1.0 : 1.0 + 0.01 * f) * body[m]; };
  for (int f = 0; f < 40; ++f)
    for (int m = 0; m < 4; ++m)
      if (!(m == 0 && (f < 10 || (f >= 20 && f < 30)))) input.SetMeasured(f, m, at(f, m));
  Trajectories filled = input;
  for (int f = 0; f < 40; ++f)
    if (!input.At(f, 0).Valid()) {
      filled.At(f, 0).position = at(f, 0);
      filled.At(f, 0).provenance = Provenance::kFilled;
      filled.At(f, 0).method = static_cast<uint8_t>(FillMethod::kRigidOffline);
    }
  AttachFillUncertainty(input, &filled);
  const uint8_t offline = static_cast<uint8_t>(FillMethod::kRigidOffline);
  const PositionCovariance unknown;
  const auto support = [&](int f) { return std::vector<Eigen::Vector3d>{at(f, 1), at(f, 2), at(f, 3)}; };
  // Frame 4: edge, 0.06 s from frame 10, the support stretched from frame 10 to frame 4.
  const double deformation = SupportDeformation(support(10), support(4), at(10, 0));
  EXPECT_GT(deformation, 2.0 * FillSigma(EdgeGapMethod(offline), 0.06));  // over the table: the floor
  EXPECT_NEAR(filled.At(4, 0).covariance.RmsError(),
              FillCovariance(EdgeGapMethod(offline), 0.06, unknown, 0, deformation).RmsError(),
              1e-6 * filled.At(4, 0).covariance.RmsError());
  EXPECT_GT(filled.At(4, 0).covariance.RmsError(), FillCovariance(EdgeGapMethod(offline), 0.06, unknown, 0).RmsError());
  // Frame 22: interior, 0.03 s from frame 19: the table alone.
  EXPECT_NEAR(filled.At(22, 0).covariance.RmsError(),
              FillCovariance(offline, 0.03, unknown, 0).RmsError(),
              1e-6 * filled.At(22, 0).covariance.RmsError());
}

TEST(FillUncertainty, ExtrapolationDisagreementIsTheJumpTheVelocityDoesNotExplain) {
  const double dt = 1.0 / 120.0;
  const Eigen::Vector3d before(0.0, 0.0, 1.0), last(0.01, 0.0, 1.0);  // 1.2 m/s along x
  const double sigma_v = FillSigma(static_cast<uint8_t>(FillMethod::kConstantVelocity), dt);
  // On the extrapolation, or off it by less than its own error: no jump.
  EXPECT_EQ(ExtrapolationDisagreement(Eigen::Vector3d(0.02, 0.0, 1.0), last, before, dt, dt), 0.0);
  EXPECT_EQ(ExtrapolationDisagreement(Eigen::Vector3d(0.02, sigma_v, 1.0), last, before, dt, dt), 0.0);
  // 0.2 m off it in one frame.
  EXPECT_NEAR(ExtrapolationDisagreement(Eigen::Vector3d(0.02, 0.2, 1.0), last, before, dt, dt),
              std::sqrt(0.04 / 3.0 - sigma_v * sigma_v),
              1e-12);
  EXPECT_EQ(ExtrapolationDisagreement(Eigen::Vector3d(0.02, 0.2, 1.0), last, before, 0.0, dt), 0.0);
}

// A causal fill that jumps keeps at least the jump's σ for the rest of its gap: marker 0 of a rigid
// body moving at 0.6 m/s is predicted on it, then 0.1 m off from frame 12 on.
TEST(FillUncertainty, APredictionThatJumpsKeepsTheJumpsSigma) {
  Trajectories input({"a", "b", "c", "d"}, 30, 120.0);
  const std::vector<Eigen::Vector3d> body = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}};
  const auto at = [&](int f, int m) -> Eigen::Vector3d { return body[m] + Eigen::Vector3d(0.005 * f, 0.0, 1.0); };
  for (int f = 0; f < 30; ++f)
    for (int m = 0; m < 4; ++m)
      if (!(m == 0 && f >= 10 && f < 20)) input.SetMeasured(f, m, at(f, m));
  Trajectories filled = input;
  const uint8_t rigid = static_cast<uint8_t>(FillMethod::kRigid);
  for (int f = 10; f < 20; ++f)
    filled.At(f, 0) = PredictedSample(at(f, 0) + Eigen::Vector3d(0.0, f >= 12 ? 0.1 : 0.0, 0.0), FillMethod::kRigid);
  AttachFillUncertainty(input, &filled);
  const double dt = 1.0 / 120.0;
  const PositionCovariance unknown;
  // Before the jump: the table alone.
  EXPECT_NEAR(filled.At(11, 0).covariance.RmsError(), FillCovariance(rigid, 2 * dt, unknown).RmsError(), 1e-9);
  // At the jump: its disagreement as a floor. The next step disagrees too (the extrapolation carries
  // the jump on, the fill does not); the two in quadrature stay to the gap's end (the later steps agree).
  const double jump = ExtrapolationDisagreement(filled.At(12, 0).position, at(11, 0), at(10, 0), dt, dt);
  const double stop =
      ExtrapolationDisagreement(filled.At(13, 0).position, filled.At(12, 0).position, at(11, 0), dt, dt);
  EXPECT_GT(jump, 10.0 * FillSigma(rigid, 3 * dt));
  EXPECT_NEAR(filled.At(12, 0).covariance.RmsError(), FillCovariance(rigid, 3 * dt, unknown, 0, jump).RmsError(), 1e-9);
  EXPECT_NEAR(filled.At(19, 0).covariance.RmsError(),
              FillCovariance(rigid, 10 * dt, unknown, 0, std::hypot(jump, stop)).RmsError(),
              1e-9);
}

// The coverage of the 95 % ellipsoid for `method` on gaps of 0.1 to 1 s in the 120 Hz recordings the
// tables were measured on, at other gaps (another seed) than those of the bench.
double RealCoverage(FillMethod method, const std::vector<Trajectories>& files, int64_t* samples) {
  GapProtocolOptions protocol;
  protocol.trials = 25;
  protocol.timing_repeats = 1;
  GapErrors errors;
  uint64_t seed = 190701;
  for (const Trajectories& complete : files)
    for (double length : {0.1, 0.25, 0.5, 1.0})
      EvaluateGaps(protocol, method, complete, MakeGapTrials(protocol, complete, length, false, ++seed), &errors);
  *samples = static_cast<int64_t>(errors.mahalanobis2.size());
  return Coverage95(errors.mahalanobis2);
}

TEST(FillUncertainty, RealGapsFallInsideThe95PercentEllipsoid) {
  std::vector<Trajectories> files;
  for (const char* name : {"85_02.c3d", "HDM_bd_05-01_01_120.c3d"}) {
    const std::string path = testdata::DataDir() + "/mocap_120hz/" + name;
    if (!std::filesystem::exists(path)) GTEST_SKIP() << "no data file " << path;
    files.push_back(ReadC3d(path));
  }
  for (FillMethod method : {kBestCausal, kBestOffline}) {
    int64_t samples = 0;
    const double coverage = RealCoverage(method, files, &samples);
    std::printf("%s: %.1f %% of %lld filled samples inside the 95 %% ellipsoid\n",
                FindMethod(method)->name,
                100.0 * coverage,
                static_cast<long long>(samples));
    EXPECT_GT(samples, 1000);
    EXPECT_GE(coverage, 0.93) << FindMethod(method)->name;
    EXPECT_LE(coverage, 0.97) << FindMethod(method)->name;
  }
}

}  // namespace

// A support seen with the marker on n frames over which their distance ranged r: 0 while the gap is
// no longer than n, then r per n frames beyond; the largest over the support; a support seen on as
// many frames as the gap is long or more gives nothing.
TEST(FillUncertainty, YoungSupportDriftCarriesTheRangeOnBeyondTheFramesSeen) {
  // Marker 0 with neighbours 1 (still: range 0), 2 (moving away 1 mm per frame on its 10 frames with
  // the marker) and 3 (seen on 40 frames, range 4 mm).
  ConstraintMatrix moving(4);
  for (int f = 0; f < 40; ++f) {
    const double d2 = 0.1 + 0.001 * std::min(f, 9);
    const double d3 = 0.2 + (f % 2 == 0 ? 0.0 : 0.004);
    const std::vector<Eigen::Vector3d> p = {{0, 0, 0}, {0.1, 0, 0}, {0, d2, 0}, {0, 0, d3}};
    const std::vector<uint8_t> valid = {1, 1, static_cast<uint8_t>(f < 10 ? 1 : 0), 1};
    moving.Update(p, valid);
  }
  ASSERT_EQ(moving.Count(0, 2), 10);
  const double r2 = moving.Range(0, 2), r3 = moving.Range(0, 3);
  ASSERT_NEAR(r2, 0.009, 1e-5);
  ASSERT_NEAR(r3, 0.004, 1e-5);
  EXPECT_EQ(YoungSupportDrift(moving, 0, {1, 2, 3}, 10), 0.0);  // the gap no longer than any support's age
  EXPECT_NEAR(YoungSupportDrift(moving, 0, {1, 2, 3}, 30), r2 * 20 / 10, 1e-12);
  EXPECT_NEAR(YoungSupportDrift(moving, 0, {1, 3}, 60), r3 * 20 / 40, 1e-12);  // neighbour 1 ranges 0
  EXPECT_EQ(YoungSupportDrift(moving, 0, {1, 3}, 40), 0.0);
  EXPECT_EQ(YoungSupportDrift(moving, 0, {}, 100), 0.0);
}

}  // namespace glint::predict
