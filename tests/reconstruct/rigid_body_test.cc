#include "reconstruct/rigid_body.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"

namespace glint::reconstruct {
namespace {

using Eigen::Vector3d;

std::vector<Vector3d> Pattern() {
  // An asymmetric 5-marker tree, as on a commercial rigid body (metres).
  return {Vector3d(0, 0, 0),
          Vector3d(0.08, 0, 0),
          Vector3d(0, 0.11, 0),
          Vector3d(0.05, 0.06, 0.04),
          Vector3d(-0.04, 0.03, 0.07)};
}

Pose RandomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Quaterniond q(Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng)).normalized());
  return Pose(q, Vector3d(u(rng), u(rng), 1.0 + 0.5 * u(rng)));
}

double AngleDeg(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd(a.rotation.conjugate() * b.rotation).angle() * 180.0 / M_PI;
}

TEST(RigidBody, EstimateRigidTransformIsExact) {
  std::mt19937 rng(41);
  const Pose truth = RandomPose(rng);
  std::vector<Vector3d> a = Pattern(), b;
  for (const auto& p : a) b.push_back(truth * p);
  Pose est;
  ASSERT_TRUE(EstimateRigidTransform(a, b, {}, &est));
  EXPECT_LT((est.translation - truth.translation).norm(), 1e-12);
  EXPECT_LT(AngleDeg(est, truth), 1e-9);
  EXPECT_FALSE(EstimateRigidTransform({a[0], a[1]}, {b[0], b[1]}, {}, &est));
  const std::vector<Vector3d> line = {Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(2, 0, 0)};
  EXPECT_FALSE(EstimateRigidTransform(line, line, {}, &est));
}

TEST(RigidBody, PoseWithOneMarkerMissingAndAStrayMarker) {
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 0.00002);  // 0.02 mm
  const RigidBodyDefinition body = DefineRigidBody("tree", Pattern());
  for (int trial = 0; trial < 20; ++trial) {
    const Pose world_from_body = RandomPose(rng);
    std::vector<Vector3d> points;
    const int missing = trial % 5;
    for (int m = 0; m < 5; ++m)
      if (m != missing)
        points.push_back(world_from_body * body.markers_in_body[m] + Vector3d(noise(rng), noise(rng), noise(rng)));
    // A stray marker 1.5 cm from a body marker, and unrelated markers around.
    points.push_back(world_from_body * body.markers_in_body[(missing + 1) % 5] + Vector3d(0.015, 0.0, 0.0));
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    for (int k = 0; k < 30; ++k) points.push_back(Vector3d(u(rng), u(rng), 1.0 + u(rng)));
    std::shuffle(points.begin(), points.end(), rng);
    const auto pose = TrackRigidBody(RigidBodyOptions(), body, points);
    ASSERT_TRUE(pose) << "trial " << trial;
    EXPECT_EQ(pose->num_matched, 4);
    EXPECT_EQ(pose->point_of_marker[missing], -1);
    EXPECT_LT((pose->world_from_body.translation - world_from_body.translation).norm(), 0.0001);
    EXPECT_LT(AngleDeg(pose->world_from_body, world_from_body), 0.1);
    // And from the previous pose, with the search window.
    const auto again = TrackRigidBody(RigidBodyOptions(), body, points, pose->world_from_body);
    ASSERT_TRUE(again);
    EXPECT_LT((again->world_from_body.translation - world_from_body.translation).norm(), 0.0001);
  }
}

TEST(RigidBody, NotFoundIsAnExpectedFailure) {
  const RigidBodyDefinition body = DefineRigidBody("tree", Pattern());
  EXPECT_FALSE(TrackRigidBody(RigidBodyOptions(), body, {Vector3d(0, 0, 1), Vector3d(0.08, 0, 1)}));
  EXPECT_FALSE(TrackRigidBody(RigidBodyOptions(), body, {}));
}

TEST(RigidBody, JsonRoundTripAndErrors) {
  const RigidBodyDefinition body = DefineRigidBody("tree", Pattern());
  const RigidBodyDefinition back = ParseRigidBody(SerializeRigidBody(body), "tree.json");
  EXPECT_EQ(back.name, "tree");
  ASSERT_EQ(back.markers_in_body.size(), 5u);
  for (int m = 0; m < 5; ++m) EXPECT_LT((back.markers_in_body[m] - body.markers_in_body[m]).norm(), 1e-12);
  try {
    ParseRigidBody(R"({"format": "glint-rigid-body", "version": 1, "markers": [[0,0,0],[1,0,0],[2,0,0]]})", "bad.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos);
  }
  EXPECT_THROW(ParseRigidBody(R"({"format": "glint-rigid-body", "version": 1, "markers": [[0,0]]})", "x"), Error);
  EXPECT_THROW(DefineRigidBody("two", {Vector3d(0, 0, 0), Vector3d(1, 0, 0)}), Error);
}

}  // namespace
}  // namespace glint::reconstruct
