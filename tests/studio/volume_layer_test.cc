#include "studio/volume_layer.h"

#include <cmath>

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

// The "wand_samples" message: every valid finite sample (missing and non-finite ones left out), the
// frames with any, positions in metres to 0.1 mm; beyond max_wand_points an even subsample, the count
// still every sample's.
TEST(WandSamples, TheMessageCarriesEverySampleOfTheFile) {
  Trajectories t({"wand0", "wand1", "wand2"}, 4, 30.0);
  t.SetMeasured(0, 0, Eigen::Vector3d(0.123456, -1.0, 2.5));
  t.SetMeasured(0, 2, Eigen::Vector3d(0.5, 0.25, 1.0));
  t.SetMeasured(2, 1, Eigen::Vector3d(-0.3, 0.0, 0.75));
  t.SetMeasured(3, 0, Eigen::Vector3d(std::nan(""), 0.0, 1.0));  // not finite: left out
  const nlohmann::json w = nlohmann::json::parse(WandSamplesJson(t, "/take/rig.wand.trc", VolumeLayerOptions()));
  EXPECT_EQ(w["type"], "wand_samples");
  EXPECT_EQ(w["file"], "/take/rig.wand.trc");
  EXPECT_EQ(w["count"], 3);
  EXPECT_EQ(w["frames"], 2);
  ASSERT_EQ(w["positions"].size(), 9u);
  EXPECT_DOUBLE_EQ(w["positions"][0].get<double>(), 0.1235);
  EXPECT_DOUBLE_EQ(w["positions"][1].get<double>(), -1.0);
  EXPECT_DOUBLE_EQ(w["positions"][5].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(w["positions"][6].get<double>(), -0.3);

  Trajectories many({"wand0"}, 1000, 0.0);
  for (int f = 0; f < 1000; ++f) many.SetMeasured(f, 0, Eigen::Vector3d(0.001 * f, 0.0, 1.0));
  VolumeLayerOptions few;
  few.max_wand_points = 100;
  const nlohmann::json s = nlohmann::json::parse(WandSamplesJson(many, "m.trc", few));
  EXPECT_EQ(s["count"], 1000);
  ASSERT_EQ(s["positions"].size(), 300u);
  EXPECT_DOUBLE_EQ(s["positions"][3].get<double>(), 0.01);  // every 10th: evenly through the take
  few.max_wand_points = 0;
  EXPECT_NE(few.Check().find("max_wand_points"), std::string::npos);
}

}  // namespace
}  // namespace glint::studio
