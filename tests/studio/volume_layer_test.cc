#include "studio/volume_layer.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "capture/synthetic/rig_layouts.h"

namespace glint::studio {
namespace {

TEST(VolumeLayer, TheMapOfARingFitsTheMessageAndMarksWhatIsNotTriangulable) {
  synthetic::RingLayoutOptions ring;
  ring.num_cameras = 4;
  const Rig rig = synthetic::MakeRingRig(ring);
  std::string why;
  const std::optional<std::string> text = VolumeLayerJson(rig, VolumeLayerOptions(), &why);
  ASSERT_TRUE(text) << why;
  const nlohmann::json v = nlohmann::json::parse(*text);
  EXPECT_EQ(v["type"], "volume");
  const size_t n = v["nx"].get<size_t>() * v["ny"].get<size_t>() * v["nz"].get<size_t>();
  EXPECT_LE(n, 20000u);                        // the ring's 8 x 8 x 2.5 m box at 0.2 m would be 21853 points
  EXPECT_GT(v["spacing"].get<double>(), 0.2);  // so the spacing grew
  ASSERT_EQ(v["cameras"].size(), n);
  ASSERT_EQ(v["rms_mm"].size(), n);
  int triangulable = 0;
  for (size_t i = 0; i < n; ++i) {
    const int cameras = v["cameras"][i];
    if (cameras < 2) {
      EXPECT_TRUE(v["rms_mm"][i].is_null()) << i;  // one camera cannot triangulate
      continue;
    }
    ASSERT_TRUE(v["rms_mm"][i].is_number()) << i;
    EXPECT_GT(v["rms_mm"][i].get<double>(), 0.0);
    ++triangulable;
  }
  EXPECT_GT(triangulable, static_cast<int>(n / 4));
  EXPECT_EQ(v["noise_px"].size(), 4u);
}

TEST(VolumeLayer, ARigWhoseCamerasShareOneCentreHasNoMap) {
  synthetic::RingLayoutOptions ring;
  Rig rig = synthetic::MakeRingRig(ring);
  for (Camera& c : rig.cameras) c.cam_from_world = Pose();  // uncalibrated: every camera at the origin
  std::string why;
  EXPECT_FALSE(VolumeLayerJson(rig, VolumeLayerOptions(), &why));
  EXPECT_NE(why.find("the volume is empty"), std::string::npos) << why;
}

}  // namespace
}  // namespace glint::studio
