#include "calibration/floor.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/scenes.h"
#include "core/error.h"

namespace glint::calibration {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// A rig in an arbitrary frame (as wand calibration leaves it): truth moved by a rigid transform.
geometry::Similarity3 SomeRigidTransform() {
  geometry::Similarity3 s;
  s.R = Eigen::AngleAxisd(0.7, Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  s.t = Vector3d(0.4, -1.2, 2.0);
  return s;
}

TEST(Floor, AlignPointsRecoversASimilarity) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  geometry::Similarity3 truth = SomeRigidTransform();
  truth.scale = 1.7;
  std::vector<Vector3d> from, to;
  for (int i = 0; i < 10; ++i) {
    from.emplace_back(u(rng), u(rng), u(rng));
    to.push_back(truth * from.back());
  }
  const auto s = geometry::AlignPoints(from, to, true);
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->scale, 1.7, 1e-12);
  EXPECT_LT((s->R - truth.R).norm(), 1e-12);
  EXPECT_LT((s->t - truth.t).norm(), 1e-12);
  EXPECT_FALSE(geometry::AlignPoints({Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(2, 0, 0)},
                                     {Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(2, 0, 0)},
                                     true));
}

TEST(Floor, LFrameSetsZUpAndTheOriginAtItsCorner) {
  synthetic::RingLayoutOptions ring;
  const Rig truth = synthetic::MakeRingRig(ring);
  const std::vector<Vector3d> lframe = GlintLFrameMarkers();
  // The L-frame's blobs in every camera, 0.1 px noise, in shuffled order, one ghost in cam0.
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<std::vector<Vector2d>> blobs(truth.NumCameras());
  for (int c = 0; c < truth.NumCameras(); ++c) {
    for (const auto& X : lframe) {
      Vector2d px;
      ASSERT_TRUE(Project(truth.cameras[c], X, &px));
      blobs[c].push_back(px + Vector2d(noise(rng), noise(rng)));
    }
    std::shuffle(blobs[c].begin(), blobs[c].end(), rng);
  }
  blobs[0].push_back(Vector2d(100, 100));
  const Rig moved = TransformRig(truth, SomeRigidTransform());
  const std::vector<Vector3d> measured = TriangulateStaticMarkers(moved, blobs);
  ASSERT_EQ(measured.size(), 4u);
  const FloorResult r = FloorFromLFrame(moved, measured, lframe);
  EXPECT_LT(r.rms_m, 1e-3);
  // 0.1 px at 4-5 m is about 0.3 mm per marker; over the 0.3-0.4 m arms that tilts the floor by up to
  // ~0.2 deg, which moves cameras 4 m away by about 1 cm.
  for (int c = 0; c < truth.NumCameras(); ++c) {
    EXPECT_LT((r.rig.cameras[c].CentreInWorld() - truth.cameras[c].CentreInWorld()).norm(), 0.025);
    EXPECT_LT(r.rig.cameras[c].cam_from_world.rotation.angularDistance(truth.cameras[c].cam_from_world.rotation), 5e-3);
  }
}

TEST(Floor, FloorMarkersGiveZUp) {
  synthetic::RingLayoutOptions ring;
  const Rig truth = synthetic::MakeRingRig(ring);
  const Rig moved = TransformRig(truth, SomeRigidTransform());
  const double h = 0.007;
  std::vector<Vector3d> floor = {Vector3d(0, 0, h), Vector3d(1, 0, h), Vector3d(0.3, 0.8, h), Vector3d(-0.5, -0.4, h)};
  for (auto& p : floor) p = SomeRigidTransform() * p;
  const FloorResult r = FloorFromPoints(moved, floor, h);
  EXPECT_LT(r.rms_m, 1e-9);
  for (int c = 0; c < truth.NumCameras(); ++c)
    EXPECT_LT((r.rig.cameras[c].CentreInWorld() - truth.cameras[c].CentreInWorld()).norm(), 1e-9);
}

TEST(Floor, TooFewMarkersIsAnError) {
  synthetic::RingLayoutOptions ring;
  const Rig rig = synthetic::MakeRingRig(ring);
  EXPECT_THROW(FloorFromLFrame(rig, {Vector3d(0, 0, 0), Vector3d(1, 0, 0)}, GlintLFrameMarkers()), Error);
  EXPECT_THROW(FloorFromPoints(rig, {Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(2, 0, 0)}), Error);
}

}  // namespace
}  // namespace glint::calibration
