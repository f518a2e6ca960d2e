#include "capture/synthetic/rig_layouts.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/options.h"

namespace glint::synthetic {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

bool Sees(const Camera& cam, const Vector3d& p) {
  Vector2d px;
  if (!Project(cam, p, &px)) return false;
  return px.x() >= 0 && px.y() >= 0 && px.x() <= cam.intrinsics.width - 1 && px.y() <= cam.intrinsics.height - 1;
}

class RingLayout : public ::testing::TestWithParam<int> {};

TEST_P(RingLayout, CamerasStandOnTheRingAndLookAtTheCentre) {
  RingLayoutOptions options;
  options.num_cameras = GetParam();
  const Rig rig = MakeRingRig(options);
  ASSERT_EQ(rig.NumCameras(), GetParam());
  const Vector3d target(0, 0, options.target_height);
  for (int i = 0; i < rig.NumCameras(); ++i) {
    const Camera& cam = rig.cameras[i];
    EXPECT_EQ(cam.name, "cam" + std::to_string(i));
    const Vector3d c = cam.CentreInWorld();
    EXPECT_NEAR(c.head<2>().norm(), options.ring_radius, 1e-9);
    EXPECT_NEAR(c.z(), options.camera_height, 1e-9);
    // The volume centre projects to the principal point.
    Vector2d px;
    ASSERT_TRUE(Project(cam, target, &px));
    EXPECT_NEAR(px.x(), cam.intrinsics.cx, 1e-6);
    EXPECT_NEAR(px.y(), cam.intrinsics.cy, 1e-6);
    // Image "down" points down in the world.
    const Vector3d down = cam.cam_from_world.rotation.conjugate() * Vector3d::UnitY();
    EXPECT_LT(down.z(), 0.0);
  }
  // Evenly spaced in azimuth.
  for (int i = 0; i < rig.NumCameras(); ++i) {
    const Vector3d a = rig.cameras[i].CentreInWorld(), b = rig.cameras[(i + 1) % rig.NumCameras()].CentreInWorld();
    const double angle = std::acos(a.head<2>().normalized().dot(b.head<2>().normalized()));
    EXPECT_NEAR(angle, 2 * M_PI / rig.NumCameras(), 1e-9);
  }
}

TEST_P(RingLayout, EveryCameraSeesTheCentralVolume) {
  RingLayoutOptions options;
  options.num_cameras = GetParam();
  const Rig rig = MakeRingRig(options);
  // A cylinder of radius 1.2 m from the floor to 2 m: every point seen by every camera.
  for (double z : {0.0, 0.5, 1.0, 1.5, 2.0})
    for (int k = 0; k < 16; ++k)
      for (double r : {0.0, 0.6, 1.2}) {
        const Vector3d p(r * std::cos(k * M_PI / 8), r * std::sin(k * M_PI / 8), z);
        for (const Camera& cam : rig.cameras) EXPECT_TRUE(Sees(cam, p)) << cam.name << " at " << p.transpose();
      }
  // All of the 4 m x 4 m x 2 m volume is seen by at least two cameras (for triangulation).
  for (double x = -1.9; x <= 1.91; x += 0.2)
    for (double y = -1.9; y <= 1.91; y += 0.2)
      for (double z = 0.0; z <= 2.01; z += 0.5) {
        int seen = 0;
        for (const Camera& cam : rig.cameras) seen += Sees(cam, Vector3d(x, y, z));
        EXPECT_GE(seen, 2) << "point " << x << ", " << y << ", " << z;
      }
}

INSTANTIATE_TEST_SUITE_P(FourSixEight, RingLayout, ::testing::Values(4, 6, 8));

TEST(RingLayoutOptions, OptionalDistortionAndChecks) {
  RingLayoutOptions options;
  options.k1 = -0.05;
  const Rig rig = MakeRingRig(options);
  EXPECT_DOUBLE_EQ(rig.cameras[0].intrinsics.dist[0], -0.05);
  EXPECT_EQ(rig.cameras[0].intrinsics.width, 1280);
  EXPECT_EQ(rig.cameras[0].intrinsics.height, 1024);
  options.num_cameras = 0;
  EXPECT_THROW(MakeRingRig(options), Error);
  options = RingLayoutOptions();
  options.focal_length = -1;
  try {
    CheckOptions(options);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("focal_length"), std::string::npos);
  }
  Rig named;
  EXPECT_TRUE(MakeNamedRig("ring6", &named));
  EXPECT_EQ(named.NumCameras(), 6);
  EXPECT_FALSE(MakeNamedRig("ring5", &named));
}

}  // namespace
}  // namespace glint::synthetic
