#include "predict/segments.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace glint::predict {
namespace {

// A planar-free three-segment limb: thigh (markers 0-2) turning about a fixed hip, shank (3-5) about
// the knee, foot (6-8) about the ankle, plus marker 9 on the knee's centre: its distance to every
// thigh and to every shank marker is fixed (range 0 to both), while thigh and shank markers are not
// rigid with one another. Metres, 120 Hz, 4 s.
ConstraintMatrix LimbConstraints() {
  const std::vector<Eigen::Vector3d> thigh = {{0.05, 0.0, -0.1}, {-0.04, 0.04, -0.25}, {0.0, -0.05, -0.35}};
  const std::vector<Eigen::Vector3d> shank = {{0.04, 0.02, -0.1}, {-0.05, 0.0, -0.2}, {0.02, -0.04, -0.33}};
  const std::vector<Eigen::Vector3d> foot = {{0.03, 0.05, -0.04}, {-0.03, 0.12, -0.05}, {0.0, -0.04, -0.06}};
  const Eigen::Vector3d knee(0, 0, -0.42), ankle(0, 0, -0.4);
  ConstraintMatrix cm(10);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.001);
  std::vector<Eigen::Vector3d> p(10);
  const std::vector<uint8_t> measured(10, 1);
  for (int f = 0; f < 480; ++f) {
    const double t = f / 120.0;
    const Eigen::Matrix3d hip = (Eigen::AngleAxisd(0.7 * std::sin(2.0 * t), Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(0.3 * std::sin(1.3 * t), Eigen::Vector3d::UnitY()))
                                    .toRotationMatrix();
    const Eigen::Matrix3d kr = hip * Eigen::AngleAxisd(-0.8 - 0.6 * std::sin(2.0 * t + 1.0), Eigen::Vector3d::UnitX());
    const Eigen::Matrix3d ar = kr * Eigen::AngleAxisd(0.4 * std::sin(2.7 * t), Eigen::Vector3d::UnitX());
    const Eigen::Vector3d origin(0.1 * t, 0, 1.0), k = origin + hip * knee, a = k + kr * ankle;
    const auto n = [&] { return Eigen::Vector3d(noise(rng), noise(rng), noise(rng)); };
    for (int m = 0; m < 3; ++m) {
      p[m] = origin + hip * thigh[m] + n();
      p[3 + m] = k + kr * shank[m] + n();
      p[6 + m] = a + ar * foot[m] + n();
    }
    p[9] = k + n();
    cm.Update(p, measured);
  }
  return cm;
}

TEST(Segments, CliquesAreTheLimbsSegmentsAndAJointMarkerJoinsOnlyOne) {
  const ConstraintMatrix cm = LimbConstraints();
  const Segmentation s = FindSegments(cm);
  ASSERT_EQ(s.segments.size(), 3u);
  // Each segment's three markers together, the knee marker with the thigh or the shank, never a
  // segment across the knee (what "the markers within a range of i" gives: session 10's RKNE).
  const auto same = [&](int a, int b) { return s.segment_of[a] >= 0 && s.segment_of[a] == s.segment_of[b]; };
  for (int base : {0, 3, 6}) {
    EXPECT_TRUE(same(base, base + 1) && same(base, base + 2)) << base;
  }
  EXPECT_FALSE(same(0, 3));
  EXPECT_FALSE(same(3, 6));
  EXPECT_TRUE(same(9, 0) != same(9, 3)) << "the knee marker joins exactly one of thigh and shank";
  for (const auto& segment : s.segments)
    for (int i : segment)
      for (int j : segment)
        if (i != j) {
          EXPECT_LE(cm.Range(i, j), SegmentationOptions().max_range) << i << " " << j;
        }
  // The range fallback would put thigh and shank markers into one segment through the knee marker.
  EXPECT_LE(cm.Range(9, 0), 0.01);
  EXPECT_LE(cm.Range(9, 3), 0.01);
  EXPECT_GT(cm.Range(0, 3), 0.05);
  // Neighbours: the shank's are the thigh and the foot (through the knee and ankle); their links are
  // far tighter than thigh-foot's.
  const int shank = s.segment_of[4], thigh = s.segment_of[1], foot = s.segment_of[7];
  const std::vector<int> next = NeighbourSegments(cm, s, shank, 1.0);
  ASSERT_EQ(next.size(), 2u);
  EXPECT_TRUE((next[0] == thigh || next[0] == foot) && (next[1] == thigh || next[1] == foot));
  EXPECT_LT(SegmentLink(cm, s, shank, foot), SegmentLink(cm, s, thigh, foot));
}

// Two segments never measured together but for one frame: that pair's range (0 after one frame)
// is no evidence of a joint, so the segments are not linked.
TEST(Segments, APairSeenTogetherInFewerThanMinFramesDoesNotLink) {
  ConstraintMatrix cm(4);
  const auto at = [](int m, int f) { return Eigen::Vector3d(0.01 * f + 0.1 * m, 0.0, 1.0); };
  std::vector<Eigen::Vector3d> p(4);
  for (int f = 0; f < 121; ++f) {
    std::vector<uint8_t> measured(4, 0);
    for (int m = 0; m < 4; ++m) {
      const bool a = m < 2 ? f < 60 : f >= 60 && f < 120;  // 0-1 first, then 2-3
      measured[m] = a || (f == 120 && (m == 1 || m == 2)) ? 1 : 0;
      p[m] = at(m, f);
    }
    cm.Update(p, measured);
  }
  const Segmentation s = FindSegments(cm);
  ASSERT_EQ(s.segments.size(), 2u);
  ASSERT_EQ(cm.Count(1, 2), 1);
  EXPECT_EQ(SegmentLink(cm, s, 0, 1), std::numeric_limits<double>::infinity());
  EXPECT_TRUE(NeighbourSegments(cm, s, 0, 1.0).empty());
}

TEST(Segments, UnseenPairsAndOptions) {
  ConstraintMatrix cm(3);
  const Segmentation s = FindSegments(cm);  // nothing measured yet: no segment
  EXPECT_TRUE(s.segments.empty());
  EXPECT_EQ(s.segment_of, std::vector<int>(3, -1));
  SegmentationOptions o;
  EXPECT_EQ(o.Check(), "");
  o.max_range = 0.0;
  EXPECT_NE(o.Check().find("max_range"), std::string::npos);
  o = SegmentationOptions();
  o.min_frames = 0;
  EXPECT_NE(o.Check().find("min_frames"), std::string::npos);
}

}  // namespace
}  // namespace glint::predict
