#include "reconstruct/body_occlusion.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace glint::reconstruct {
namespace {

using Eigen::Vector3d;

TEST(BodyOcclusion, SegmentDistanceMatchesTheGeometry) {
  // Crossing segments, 0.3 apart in z.
  EXPECT_NEAR(
      SegmentSegmentDistanceSquared(Vector3d(-1, 0, 0), Vector3d(1, 0, 0), Vector3d(0, -1, 0.3), Vector3d(0, 1, 0.3)),
      0.09,
      1e-12);
  // Parallel, overlapping.
  EXPECT_NEAR(
      SegmentSegmentDistanceSquared(Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0.5, 0.2, 0), Vector3d(2, 0.2, 0)),
      0.04,
      1e-12);
  // Closest at the end points.
  EXPECT_NEAR(SegmentSegmentDistanceSquared(Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(2, 1, 0), Vector3d(3, 1, 0)),
              2.0,
              1e-12);
  // A point and a segment.
  EXPECT_NEAR(
      SegmentSegmentDistanceSquared(Vector3d(0.5, 0.5, 0), Vector3d(0.5, 0.5, 0), Vector3d(0, 0, 0), Vector3d(1, 0, 0)),
      0.25,
      1e-12);
}

// A standing torso: pelvis markers at z = 1, C7/CLAV at z = 1.5, a forearm marker in front of the belly.
struct Figure {
  std::vector<std::string> labels = {
      "Sub:LFWT", "Sub:RFWT", "Sub:LBWT", "Sub:RBWT", "Sub:C7", "Sub:CLAV", "Sub:STRN", "Sub:T10"};
  std::vector<std::optional<Vector3d>> markers = {Vector3d(0.12, 0.08, 1.0),
                                                  Vector3d(-0.12, 0.08, 1.0),
                                                  Vector3d(0.10, -0.08, 1.0),
                                                  Vector3d(-0.10, -0.08, 1.0),
                                                  Vector3d(0.0, -0.10, 1.5),
                                                  Vector3d(0.0, 0.10, 1.5),
                                                  Vector3d(0.0, 0.12, 1.3),
                                                  Vector3d(0.0, -0.12, 1.3)};
};

TEST(BodyOcclusion, TorsoHidesTheMarkersOnItsFarSide) {
  const Figure fig;
  const BodyOcclusion body(BodyOcclusionOptions(), fig.labels);
  EXPECT_EQ(body.NumParts(), 1);  // the torso only: no head or limb markers
  const auto occ = body.Occluders(fig.markers);
  ASSERT_EQ(occ.size(), 1u);
  EXPECT_GT(occ[0].radius, 0.05);
  EXPECT_LT(occ[0].radius, 0.12);
  const Vector3d front(0.0, 4.0, 1.3), back(0.0, -4.0, 1.3);
  const Vector3d strn = *fig.markers[6], t10 = *fig.markers[7];
  EXPECT_FALSE(BodyOcclusion::Hidden(occ, front, strn));  // the sternum faces the front camera
  EXPECT_TRUE(BodyOcclusion::Hidden(occ, back, strn));    // and is behind the chest for the back one
  EXPECT_TRUE(BodyOcclusion::Hidden(occ, front, t10));
  EXPECT_FALSE(BodyOcclusion::Hidden(occ, back, t10));
  // A camera above sees both.
  EXPECT_FALSE(BodyOcclusion::Hidden(occ, Vector3d(0.0, 0.5, 4.0), strn));
}

TEST(BodyOcclusion, LimbHidesWhatIsBehindItButNotItsOwnMarkers) {
  const std::vector<std::string> labels = {"LSHO", "LELB", "LWRA", "LWRB", "LFIN", "X"};
  const std::vector<std::optional<Vector3d>> markers = {Vector3d(0.2, 0, 1.4),
                                                        Vector3d(0.2, 0, 1.1),
                                                        Vector3d(0.2, 0.02, 0.85),
                                                        Vector3d(0.2, -0.02, 0.85),
                                                        Vector3d(0.2, 0, 0.75),
                                                        Vector3d(0.2, -0.3, 1.25)};
  const BodyOcclusion body(BodyOcclusionOptions(), labels);
  EXPECT_EQ(body.NumParts(), 3);  // upper arm, forearm, hand
  const auto occ = body.Occluders(markers);
  const Vector3d cam(0.2, 4.0, 1.25);
  EXPECT_TRUE(BodyOcclusion::Hidden(occ, cam, *markers[5]));  // X is behind the upper arm
  EXPECT_FALSE(BodyOcclusion::Hidden(occ, Vector3d(3.0, -0.3, 1.25), *markers[5]));
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(BodyOcclusion::Hidden(occ, cam, *markers[i])) << labels[i];
  // A missing elbow removes the two capsules that need it.
  auto without = markers;
  without[1].reset();
  EXPECT_EQ(body.Occluders(without).size(), 1u);
}

TEST(BodyOcclusion, UnknownNamesGiveNoBodyAndBadOptionsThrow) {
  EXPECT_EQ(BodyOcclusion(BodyOcclusionOptions(), {"A", "B", "C"}).NumParts(), 0);
  BodyOcclusionOptions bad;
  bad.thigh_radius = 0.0;
  EXPECT_THROW(BodyOcclusion(bad, {"A"}), Error);
}

}  // namespace
}  // namespace glint::reconstruct
