#include "live/live_reconstruction.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "tests/live/bumped_take.h"
#include "tests/reconstruct/test_scene.h"

namespace glint::live {
namespace {

using Eigen::Vector3d;

// A 4-marker body moving and turning through the volume, plus two loose markers; one body marker is
// hidden from every camera in frames 40..59.
TEST(LiveReconstruction, TracksFillsAndPosesARigidBody) {
  const Rig rig = reconstruct::testing::TestRig(6);
  const std::vector<Vector3d> body_markers = {{0.0, 0.0, 0.0}, {0.12, 0.0, 0.0}, {0.0, 0.2, 0.0}, {0.05, 0.07, 0.15}};
  LiveReconstructionOptions o;
  o.fill.method = predict::FillMethod::kRigid;
  o.rigid_bodies.push_back(reconstruct::DefineRigidBody("tool", body_markers));
  LiveReconstruction stage(o, rig);
  std::mt19937 rng(17);
  int tracked = 0, predicted = 0;
  for (int f = 0; f < 80; ++f) {
    const double angle = 0.01 * f;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Vector3d::UnitZ()).toRotationMatrix();
    const Vector3d t(0.3 + 0.004 * f, -0.2, 1.0);
    std::vector<Vector3d> points;
    const Vector3d centroid = (body_markers[0] + body_markers[1] + body_markers[2] + body_markers[3]) / 4.0;
    for (const Vector3d& m : body_markers) points.push_back(R * (m - centroid) + t);
    points.push_back(Vector3d(-0.5, 0.4, 0.8 + 0.002 * f));
    points.push_back(Vector3d(-0.2, -0.6, 1.4));
    std::vector<std::vector<int>> truth;
    FrameSet set = reconstruct::testing::ProjectFrame(
        rig, points, 0.05, rng, &truth, [&](int, int k) { return k == 3 && f >= 40 && f < 60; });
    set.index = f;
    const LiveFrame out = stage.Process(set);
    EXPECT_EQ(out.frame_index, f);
    EXPECT_EQ(out.cameras, 6);
    int measured = 0;
    for (const LiveMarker& m : out.markers) {
      EXPECT_TRUE(m.position.allFinite());
      if (m.predicted) {
        ++predicted;
        EXPECT_EQ(m.cameras, 0);
        EXPECT_LT((m.position - points[3]).norm(), 0.005) << "frame " << f;  // carried by the rigid neighbours
      } else {
        ++measured;
        EXPECT_GE(m.cameras, 2);
      }
    }
    EXPECT_EQ(measured, f >= 40 && f < 60 ? 5 : 6) << "frame " << f;
    ASSERT_EQ(out.bodies.size(), 1u);
    const LiveRigidBody& b = out.bodies[0];
    EXPECT_EQ(b.name, "tool");
    if (b.tracked) {
      ++tracked;
      EXPECT_LT((b.world_from_body.translation - t).norm(), 0.002) << "frame " << f;
      EXPECT_LT(b.rms_m, 0.002f);
    }
  }
  EXPECT_EQ(tracked, 80);    // with the hidden marker the body has the other three (or its prediction)
  EXPECT_EQ(predicted, 20);  // every frame of the gap
  EXPECT_EQ(stage.filler_resets(), 0);
}

// A camera bumped during a take (turned 0.5 degrees about its centre): the stage says so, leaves it
// out, re-estimates its pose from the live markers and uses it again.
TEST(LiveReconstruction, LeavesOutAndReestimatesACameraThatMoved) {
  const testing::BumpedTake take = testing::MakeBumpedTake();
  LiveReconstruction stage(LiveReconstructionOptions(), take.calibrated);
  std::vector<std::string> lines;
  bool used_while_moved = false, used_again = false;
  for (const FrameSet& set : take.sets) {
    const LiveFrame out = stage.Process(set);
    for (const std::string& line : stage.TakeMessages()) lines.push_back(line);
    const bool moved = lines.size() == 1;  // said it moved, not yet re-estimated
    for (const LiveMarker& m : out.markers) {
      if (!(m.camera_mask & 2)) continue;
      used_while_moved = used_while_moved || moved;
      used_again = used_again || lines.size() == 2;
    }
  }
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[0].find("cam1 moved"), std::string::npos) << lines[0];
  EXPECT_NE(lines[1].find("cam1: pose re-estimated"), std::string::npos) << lines[1];
  EXPECT_FALSE(used_while_moved);
  EXPECT_TRUE(used_again);
  const Pose& estimated = stage.rig().cameras[1].cam_from_world;
  const Pose& real = take.bumped.cameras[1].cam_from_world;
  EXPECT_LT((estimated.SourceOriginInTarget() - real.SourceOriginInTarget()).norm(), 0.0002);
  EXPECT_LT(Eigen::AngleAxisd(estimated.rotation * real.rotation.conjugate()).angle() * 180.0 / M_PI, 0.01);
}

}  // namespace
}  // namespace glint::live
