#include "capture/mirrored_cameras.h"

#include <gtest/gtest.h>

#include "capture/synthetic/rig_layouts.h"
#include "core/error.h"

namespace glint::capture {
namespace {

TEST(MirroredCameras, ReadsTheRigFieldAndUnmirrorsThatCamerasBlobs) {
  synthetic::RingLayoutOptions ring;
  ring.num_cameras = 3;
  ring.width = 640;
  Rig rig = synthetic::MakeRingRig(ring);
  rig.cameras[1].extra["mirrored"] = "true";
  rig.cameras[2].extra["mirrored"] = "false";
  EXPECT_EQ(MirroredCameras(rig), std::vector<char>({0, 1, 0}));
  FrameSet set;
  set.cameras.resize(3);
  for (int c = 0; c < 3; ++c) {
    set.cameras[c].camera = c;
    set.cameras[c].present = true;
    Blob2D b;
    b.x = 10.25;
    b.y = 7.0;
    set.cameras[c].blobs.blobs = {b};
  }
  UnmirrorBlobs(rig, MirroredCameras(rig), &set);
  EXPECT_EQ(set.cameras[0].blobs.blobs[0].x, 10.25);
  EXPECT_EQ(set.cameras[1].blobs.blobs[0].x, 639.0 - 10.25);  // pixel centres at integers: 0 <-> 639
  EXPECT_EQ(set.cameras[1].blobs.blobs[0].y, 7.0);
  EXPECT_EQ(set.cameras[2].blobs.blobs[0].x, 10.25);

  rig.cameras[2].extra["mirrored"] = "\"yes\"";
  try {
    MirroredCameras(rig);
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("\"cam2\""), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("expected true"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace glint::capture
