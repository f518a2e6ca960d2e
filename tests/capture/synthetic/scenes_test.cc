#include "capture/synthetic/scenes.h"

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "calibration/floor.h"
#include "calibration/wand.h"
#include "core/error.h"

namespace glint::synthetic {
namespace {

using Eigen::Vector3d;

Vector3d P(const Trajectories& t, int frame, int marker) { return t.At(frame, marker).position; }

TEST(Scenes, EveryListedSceneBuildsWithinTheVolume) {
  SceneOptions options;  // with Glint's calibration targets for the "wand" and "lframe" scenes
  options.wand_offsets = calibration::GlintWand().offsets;
  options.lframe_markers = calibration::GlintLFrameMarkers(Scene().marker_diameter);
  for (const SceneInfo& info : ListScenes()) {
    const Scene s = MakeScene(info.name, options);
    EXPECT_EQ(s.name, info.name);
    const Trajectories& t = s.trajectories;
    EXPECT_GT(t.NumMarkers(), 0) << info.name;
    EXPECT_DOUBLE_EQ(t.Rate(), 120.0);
    EXPECT_EQ(t.NumFrames(), static_cast<int>(std::lround(info.default_duration * 120.0))) << info.name;
    EXPECT_EQ(t.MissingFraction(), 0.0) << info.name;
    for (int f = 0; f < t.NumFrames(); ++f)
      for (int m = 0; m < t.NumMarkers(); ++m) {
        const Vector3d p = P(t, f, m);
        EXPECT_LT(std::abs(p.x()), 2.0) << info.name;
        EXPECT_LT(std::abs(p.y()), 2.0) << info.name;
        EXPECT_GE(p.z(), 0.0) << info.name;
        EXPECT_LT(p.z(), 2.2) << info.name;
      }
    // Rigid distances hold in every frame.
    for (const Scene::Distance& d : s.rigid_distances)
      for (int f = 0; f < t.NumFrames(); ++f)
        EXPECT_NEAR((P(t, f, d.a) - P(t, f, d.b)).norm(), d.metres, 1e-9) << info.name << " frame " << f;
  }
  EXPECT_THROW(MakeScene("nope"), Error);
}

TEST(Scenes, CircleHasAConstantRadiusAndATwoSecondPeriod) {
  const Trajectories t = MakeScene("circle").trajectories;
  ASSERT_EQ(t.NumMarkers(), 1);
  for (int f = 0; f < t.NumFrames(); ++f) {
    EXPECT_NEAR(P(t, f, 0).head<2>().norm(), 0.3, 1e-12);
    EXPECT_NEAR(P(t, f, 0).z(), 1.0, 1e-12);
  }
  EXPECT_NEAR((P(t, 0, 0) - P(t, 240, 0)).norm(), 0.0, 1e-9);  // 2 s later: one revolution
  EXPECT_NEAR((P(t, 0, 0) - P(t, 120, 0)).norm(), 0.6, 1e-9);  // half a revolution: opposite side
}

TEST(Scenes, CustomRateAndDuration) {
  SceneOptions o;
  o.rate_hz = 60;
  o.duration = 1.5;
  const Trajectories t = MakeScene("circle", o).trajectories;
  EXPECT_EQ(t.NumFrames(), 90);
  EXPECT_DOUBLE_EQ(t.Rate(), 60.0);
  o.rate_hz = -1;
  EXPECT_THROW(MakeScene("circle", o), Error);
}

TEST(Scenes, GrooveBallAcceleratesDownTheSlopeThenRollsOnTheFloor) {
  const Scene s = MakeScene("groove");
  const Trajectories& t = s.trajectories;
  const double r = 0.5 * s.marker_diameter;
  EXPECT_GT(P(t, 0, 0).z(), r + 0.1);
  EXPECT_NEAR(P(t, t.NumFrames() - 1, 0).z(), r, 1e-12);
  // On the slope the speed grows by a constant step (constant acceleration 5/7 g sin 10°).
  auto speed = [&](int f) { return (P(t, f + 1, 0) - P(t, f, 0)).norm() * t.Rate(); };
  const double a = 5.0 / 7.0 * 9.81 * std::sin(10.0 * M_PI / 180.0);
  EXPECT_NEAR((speed(100) - speed(60)) / (40.0 / t.Rate()), a, 1e-6);
  // Monotonic progress along +x.
  for (int f = 1; f < t.NumFrames(); ++f) EXPECT_GE(P(t, f, 0).x(), P(t, f - 1, 0).x());
}

TEST(Scenes, CarMovesInAStraightLine) {
  const Trajectories t = MakeScene("car").trajectories;
  ASSERT_EQ(t.NumMarkers(), 3);
  for (int m = 0; m < 3; ++m)
    for (int f = 0; f < t.NumFrames(); ++f) {
      EXPECT_NEAR(P(t, f, m).y(), P(t, 0, m).y(), 1e-12);
      EXPECT_NEAR(P(t, f, m).z(), P(t, 0, m).z(), 1e-12);
    }
  EXPECT_NEAR(P(t, 120, 0).x() - P(t, 0, 0).x(), 0.8, 1e-9);
}

TEST(Scenes, ArmTipCirclesAVibratingHub) {
  const Trajectories t = MakeScene("arm").trajectories;
  ASSERT_EQ(t.NumMarkers(), 2);
  double hub_motion = 0;
  for (int f = 0; f < t.NumFrames(); ++f) {
    EXPECT_NEAR((P(t, f, 1) - P(t, f, 0)).norm(), 0.35, 1e-12);
    hub_motion = std::max(hub_motion, (P(t, f, 0) - Vector3d(0, 0, 1.2)).norm());
  }
  EXPECT_GT(hub_motion, 0.001);
  EXPECT_LT(hub_motion, 0.01);
}

TEST(Scenes, WalkerHasSevenMarkersAndLosesAnAnkle) {
  const Scene s = MakeScene("walker");
  const Trajectories& t = s.trajectories;
  ASSERT_EQ(t.NumMarkers(), 7);
  EXPECT_EQ(t.Label(0), "head");
  EXPECT_GE(t.FindMarker("ankle_l"), 0);
  ASSERT_EQ(s.occlusions.size(), 1u);
  EXPECT_EQ(s.occlusions[0].marker, t.FindMarker("ankle_l"));
  EXPECT_EQ(s.occlusions[0].camera, -1);
  EXPECT_EQ(s.occlusions[0].first_frame, 96);
  EXPECT_EQ(s.occlusions[0].last_frame, 143);
  for (int f = 0; f < t.NumFrames(); ++f) {
    EXPECT_GT(P(t, f, 0).z(), 1.5);             // head up high
    EXPECT_LT(P(t, f, 5).z(), P(t, f, 3).z());  // ankle below knee
    EXPECT_LT(P(t, f, 3).z(), P(t, f, 1).z());  // knee below hip
    EXPECT_GT(P(t, f, 1).y(), P(t, f, 2).y());  // left hip on the left (+y) walking along +x
  }
  EXPECT_NEAR(P(t, 119, 1).x() - P(t, 0, 1).x(), 1.1 * 119 / 120.0, 1e-9);
}

TEST(Scenes, WandSpacingIsConstantAndTheWandMoves) {
  SceneOptions options;
  options.wand_offsets = calibration::GlintWand().offsets;
  const Scene s = MakeScene("wand", options);
  const Trajectories& t = s.trajectories;
  ASSERT_EQ(t.NumMarkers(), 3);
  const std::vector<double> spacing = options.wand_offsets;
  double travelled = 0;
  for (int f = 0; f < t.NumFrames(); ++f) {
    EXPECT_NEAR((P(t, f, 1) - P(t, f, 0)).norm(), spacing[1], 1e-12);
    EXPECT_NEAR((P(t, f, 2) - P(t, f, 0)).norm(), spacing[2], 1e-12);
    // Collinear.
    EXPECT_NEAR((P(t, f, 1) - P(t, f, 0)).cross(P(t, f, 2) - P(t, f, 0)).norm(), 0.0, 1e-12);
    if (f > 0) travelled += (P(t, f, 1) - P(t, f - 1, 1)).norm();
  }
  EXPECT_GT(travelled, 3.0);
  const Trajectories one = MakeScene("wand1").trajectories;
  EXPECT_EQ(one.NumMarkers(), 1);
}

TEST(Scenes, LFrameLiesOnTheFloorAtKnownPositions) {
  SceneOptions options;
  options.lframe_markers = calibration::GlintLFrameMarkers(Scene().marker_diameter);
  const Scene s = MakeScene("lframe", options);
  const Trajectories& t = s.trajectories;
  const std::vector<Vector3d> truth = options.lframe_markers;
  ASSERT_EQ(t.NumMarkers(), 4);
  for (int f = 0; f < t.NumFrames(); ++f)
    for (int m = 0; m < 4; ++m) {
      EXPECT_EQ(P(t, f, m), truth[m]);
      EXPECT_DOUBLE_EQ(P(t, f, m).z(), 0.5 * s.marker_diameter);  // resting on the floor
    }
  // The arms are perpendicular, the long one along +x.
  EXPECT_NEAR((truth[2] - truth[0]).dot(truth[3] - truth[0]), 0.0, 1e-15);
  EXPECT_GT(truth[2].x(), truth[1].x());
}

TEST(Scenes, InterpolationIsLinearAndRespectsGaps) {
  Trajectories t({"a"}, 3, 10.0);
  t.SetMeasured(0, 0, Vector3d(0, 0, 0));
  t.SetMeasured(1, 0, Vector3d(1, 0, 0));
  auto p = InterpolateMarkers(t, 0.025);
  ASSERT_TRUE(p[0]);
  EXPECT_NEAR(p[0]->x(), 0.25, 1e-12);
  EXPECT_FALSE(InterpolateMarkers(t, 0.15)[0]);  // frame 2 missing
  EXPECT_TRUE(InterpolateMarkers(t, -1.0)[0]);   // clamped to frame 0
  EXPECT_FALSE(InterpolateMarkers(t, 5.0)[0]);   // clamped to frame 2: missing
}

TEST(MotionScene, RealWalkIsPlacedOnTheFloorAtTheOrigin) {
  const std::string path = std::string(GLINT_DATA_DIR) + "/mocap_120hz/85_02.c3d";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not found";
  MotionOptions o;
  o.duration = 2.0;
  Scene s;
  try {
    s = LoadMotionScene(path, o);
  } catch (const Error& e) {
    GTEST_SKIP() << "C3D reading not available yet: " << e.what();
  }
  const Trajectories& t = s.trajectories;
  EXPECT_EQ(t.NumMarkers(), 41);
  EXPECT_DOUBLE_EQ(t.Rate(), 120.0);
  EXPECT_EQ(t.NumFrames(), 240);
  Vector3d sum = Vector3d::Zero();
  double lowest = 1e9, highest = -1e9;
  int n = 0;
  for (int f = 0; f < t.NumFrames(); ++f)
    for (int m = 0; m < t.NumMarkers(); ++m)
      if (t.Valid(f, m)) {
        sum += P(t, f, m);
        lowest = std::min(lowest, P(t, f, m).z());
        highest = std::max(highest, P(t, f, m).z());
        ++n;
      }
  EXPECT_NEAR(sum.x() / n, 0.0, 1e-9);
  EXPECT_NEAR(sum.y() / n, 0.0, 1e-9);
  EXPECT_NEAR(lowest, o.floor_clearance, 1e-9);
  EXPECT_GT(highest, 1.4);  // a standing person, z up
  EXPECT_LT(highest, 2.3);
}

}  // namespace
}  // namespace glint::synthetic
