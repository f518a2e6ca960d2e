#include "predict/segment_filler.h"

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace glint::predict {
namespace {

// An articulated pair: a parent body of 4 markers (turning and translating) and a child segment of
// 3 markers that swings about a ball joint fixed in the parent (two flexion angles, incommensurate
// rates), the way a forearm hangs from the elbow. Markers 0-3 parent, 4-6 child. Metres.
constexpr int kFrames = 720;
constexpr double kRate = 120.0;
const Eigen::Vector3d kJointInParent(0.0, 0.0, -0.25);

Eigen::Isometry3d ParentPose(double t) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.rotate(Eigen::AngleAxisd(0.6 * std::sin(0.9 * t), Eigen::Vector3d::UnitZ()));
  pose.pretranslate(Eigen::Vector3d(0.4 * t, 0.1 * std::sin(1.3 * t), 1.0));
  return pose;
}

Eigen::Matrix3d ChildRotation(double t) {
  return (Eigen::AngleAxisd(0.9 * std::sin(2.1 * t), Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(0.5 * std::sin(1.37 * t + 0.4), Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

Trajectories ArticulatedPair() {
  const std::vector<Eigen::Vector3d> parent = {{0.08, 0, 0}, {-0.06, 0.07, 0.02}, {0, -0.08, -0.05}, {0.03, 0.04, 0.1}};
  const std::vector<Eigen::Vector3d> child = {{0.04, 0, -0.12}, {-0.03, 0.04, -0.2}, {0.0, -0.04, -0.27}};
  Trajectories t(std::vector<std::string>{"P0", "P1", "P2", "P3", "C0", "C1", "C2"}, kFrames, kRate);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.0005);  // 0.5 mm, as measured markers have
  const auto noisy = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  };
  for (int f = 0; f < kFrames; ++f) {
    const double time = f / kRate;
    const Eigen::Isometry3d p = ParentPose(time);
    const Eigen::Matrix3d r = ChildRotation(time);
    for (int m = 0; m < 4; ++m) t.SetMeasured(f, m, noisy(p * parent[m]));
    for (int m = 0; m < 3; ++m) t.SetMeasured(f, 4 + m, noisy(p * (kJointInParent + r * child[m])));
  }
  return t;
}

TEST(SegmentFiller, LostSegmentFollowsItsJointBetterThanTheRigidFill) {
  const Trajectories truth = ArticulatedPair();
  Trajectories input = truth;
  const int from = 360, to = 420;  // 0.5 s, the whole child segment
  for (int f = from; f < to; ++f)
    for (int m = 4; m < 7; ++m) input.SetMissing(f, m);
  // The joint term alone: the distance refinement moves the three estimates (each from its own
  // weighted fit) towards one another's distances, and so slightly off the sphere here (0.81 of the
  // rigid fill's distance from it with it, measured); it is tested below.
  SegmentFillerOptions options;
  options.distance_range = 0.0;
  SegmentFiller segment(options);
  RigidFiller rigid(SegmentFillerOptions().rigid);  // the segment filler's prior
  const Trajectories out = FillCausal(segment, input);
  const Trajectories prior = FillCausal(rigid, input);
  // How far each fill strays from the joint's sphere (the marker's true distance to the joint centre).
  double off_segment = 0.0, off_rigid = 0.0;
  for (int f = from; f < to; ++f) {
    const Eigen::Vector3d joint = ParentPose(f / kRate) * kJointInParent;
    for (int m = 4; m < 7; ++m) {
      ASSERT_EQ(out.At(f, m).provenance, Provenance::kPredicted);
      ASSERT_TRUE(out.At(f, m).position.allFinite());
      EXPECT_EQ(out.At(f, m).method, static_cast<uint8_t>(FillMethod::kSegment));
      const double want = (truth.At(f, m).position - joint).norm();
      off_segment += std::abs((out.At(f, m).position - joint).norm() - want);
      off_rigid += std::abs((prior.At(f, m).position - joint).norm() - want);
    }
  }
  // (The error against the truth is measured on real recordings by `glint bench fill`; this swing is
  // too fast for either filler to follow it.)
  EXPECT_LT(off_segment, 0.8 * off_rigid) << "segment " << off_segment << ", rigid " << off_rigid;
}

TEST(SegmentFiller, SingleLostMarkerKeepsTheRigidFill) {
  const Trajectories truth = ArticulatedPair();
  Trajectories input = truth;
  for (int f = 300; f < 360; ++f) input.SetMissing(f, 5);
  SegmentFiller segment;
  RigidFiller rigid(SegmentFillerOptions().rigid);  // the segment filler's prior
  const Trajectories a = FillCausal(segment, input), b = FillCausal(rigid, input);
  for (int f = 300; f < 360; ++f) EXPECT_EQ(a.At(f, 5).position, b.At(f, 5).position) << f;
}

// A segment lost whole with no usable joint keeps the rigid estimates, each carried by its own
// neighbours; the distance refinement makes them hold the distances they had with one another.
TEST(SegmentFiller, DistanceRefinementHoldsTheLostMarkersDistances) {
  const Trajectories truth = ArticulatedPair();
  Trajectories input = truth;
  const int from = 360, to = 420;
  for (int f = from; f < to; ++f)
    for (int m = 4; m < 7; ++m) input.SetMissing(f, m);
  SegmentFillerOptions refined;
  refined.max_joint_rms = 1e-9;  // no joint: FitSegment keeps the rigid estimates
  SegmentFillerOptions plain = refined;
  plain.distance_range = 0.0;
  SegmentFiller a(refined), b(plain);
  const Trajectories out = FillCausal(a, input), prior = FillCausal(b, input);
  double off_refined = 0.0, off_plain = 0.0;  // |error| of the three pair distances in the child
  for (int f = from; f < to; ++f)
    for (int m = 4; m < 7; ++m) {
      const int n = m == 6 ? 4 : m + 1;
      ASSERT_TRUE(out.At(f, m).position.allFinite());
      const double want = (truth.At(f, m).position - truth.At(f, n).position).norm();
      off_refined += std::abs((out.At(f, m).position - out.At(f, n).position).norm() - want);
      off_plain += std::abs((prior.At(f, m).position - prior.At(f, n).position).norm() - want);
    }
  EXPECT_LT(off_refined, 0.5 * off_plain) << "refined " << off_refined << ", plain " << off_plain;
}

// A leg: pelvis (markers 0-3, walking forward and turning), thigh (4-6) about the hip, shank (7-9)
// about the knee, foot (10-12) about the ankle, each segment rigid (0.5 mm noise). Metres, 120 Hz.
Trajectories Leg() {
  const std::vector<Eigen::Vector3d> pelvis = {
      {0.12, 0.05, 0}, {-0.12, 0.05, 0}, {0.1, -0.1, 0.03}, {-0.1, -0.1, 0.03}};
  const std::vector<Eigen::Vector3d> thigh = {{0.05, 0.0, -0.12}, {-0.04, 0.05, -0.25}, {0.01, -0.05, -0.36}};
  const std::vector<Eigen::Vector3d> shank = {{0.05, 0.02, -0.08}, {-0.05, 0.01, -0.2}, {0.02, -0.05, -0.32}};
  const std::vector<Eigen::Vector3d> foot = {{0.04, 0.06, -0.05}, {-0.03, 0.14, -0.06}, {0.0, -0.05, -0.07}};
  const Eigen::Vector3d hip(0.09, 0, -0.08), knee(0, 0, -0.42), ankle(0, 0, -0.4);
  std::vector<std::string> labels;
  for (int m = 0; m < 13; ++m) labels.push_back("M" + std::to_string(m));
  Trajectories t(labels, kFrames, kRate);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.0005);
  const auto n = [&] { return Eigen::Vector3d(noise(rng), noise(rng), noise(rng)); };
  for (int f = 0; f < kFrames; ++f) {
    const double time = f / kRate;
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.rotate(Eigen::AngleAxisd(0.3 * std::sin(0.7 * time), Eigen::Vector3d::UnitZ()));
    p.pretranslate(Eigen::Vector3d(0.5 * time, 0.05 * std::sin(1.1 * time), 0.9));
    const Eigen::Matrix3d rt =
        p.linear() * (Eigen::AngleAxisd(0.6 * std::sin(2.3 * time), Eigen::Vector3d::UnitX()) *
                      Eigen::AngleAxisd(0.25 * std::sin(1.4 * time + 0.3), Eigen::Vector3d::UnitY()))
                         .toRotationMatrix();
    const Eigen::Matrix3d rs =
        rt * Eigen::AngleAxisd(-0.7 - 0.5 * std::sin(2.3 * time + 1.2), Eigen::Vector3d::UnitX());
    const Eigen::Matrix3d rf = rs * Eigen::AngleAxisd(0.35 * std::sin(3.1 * time), Eigen::Vector3d::UnitX());
    const Eigen::Vector3d h = p * hip, k = h + rt * knee, a = k + rs * ankle;
    for (int m = 0; m < 4; ++m) t.SetMeasured(f, m, p * pelvis[m] + n());
    for (int m = 0; m < 3; ++m) {
      t.SetMeasured(f, 4 + m, h + rt * thigh[m] + n());
      t.SetMeasured(f, 7 + m, k + rs * shank[m] + n());
      t.SetMeasured(f, 10 + m, a + rf * foot[m] + n());
    }
  }
  return t;
}

// The joint chain (session 12): shank and foot lost together for 0.5 s; their cliques are found from the
// constraint matrix, the shank is placed through the knee from the measured thigh, the foot through the
// ankle from the shank's fill. Against the same filler with session 6's range segments (the knee and
// the ankle unused: its segment of a shank marker mixes in thigh and foot markers).
TEST(SegmentFiller, HiddenShankAndFootArePlacedThroughTheKneeAndAnkle) {
  const Trajectories truth = Leg();
  Trajectories input = truth;
  const int from = 480, to = 540;
  for (int f = from; f < to; ++f)
    for (int m = 7; m < 13; ++m) input.SetMissing(f, m);
  SegmentFillerOptions ranges, unchained;
  ranges.use_cliques = false;
  unchained.chained_weight = 0.0;  // the foot's ankle unused: its parent, the shank, is lost too
  SegmentFiller chain, plain(ranges), alone(unchained);
  const Trajectories out[3] = {FillCausal(chain, input), FillCausal(plain, input), FillCausal(alone, input)};
  double error[3][2] = {};  // filler, then shank / foot: mean error (m)
  for (int k = 0; k < 3; ++k)
    for (int f = from; f < to; ++f)
      for (int m = 7; m < 13; ++m) {
        ASSERT_EQ(out[k].At(f, m).provenance, Provenance::kPredicted);
        ASSERT_TRUE(out[k].At(f, m).position.allFinite());
        error[k][m / 10] += (out[k].At(f, m).position - truth.At(f, m).position).norm() / (3.0 * (to - from));
      }
  // Measured: shank 11.1 mm (range segments 16.6), foot 27.9 mm (36.0; without the chain 35.8). The
  // rotation of a lost segment about its joint is still the prior's, hence the foot's larger error.
  EXPECT_LT(error[0][0], 0.015);
  EXPECT_LT(error[0][0], 0.75 * error[1][0]) << "chain " << error[0][0] << ", ranges " << error[1][0];
  EXPECT_LT(error[0][1], 0.85 * error[1][1]) << "chain " << error[0][1] << ", ranges " << error[1][1];
  EXPECT_LT(error[0][1], 0.85 * error[2][1]) << "chain " << error[0][1] << ", unchained " << error[2][1];
}

TEST(SegmentFiller, OptionsAreChecked) {
  SegmentFillerOptions o;
  EXPECT_EQ(o.Check(), "");
  o.parent_size = 2;
  EXPECT_NE(o.Check().find("parent_size"), std::string::npos);
  o = SegmentFillerOptions();
  o.segment_range = 0.0;
  EXPECT_NE(o.Check().find("segment_range"), std::string::npos);
  o = SegmentFillerOptions();
  o.distance_sigma_ratio = 0.0;
  EXPECT_NE(o.Check().find("distance_sigma_ratio"), std::string::npos);
  o = SegmentFillerOptions();
  o.joint_window = 0.0;
  EXPECT_NE(o.Check().find("joint_window"), std::string::npos);
  o = SegmentFillerOptions();
  o.max_link = 0.0;
  EXPECT_NE(o.Check().find("max_link"), std::string::npos);
  o = SegmentFillerOptions();
  o.joint_validation = -1.0;
  EXPECT_NE(o.Check().find("joint_validation"), std::string::npos);
  o = SegmentFillerOptions();
  o.segmentation.max_range = 0.0;
  EXPECT_NE(o.Check().find("SegmentationOptions.max_range"), std::string::npos);
}

}  // namespace
}  // namespace glint::predict
