// A one-marker wand alone on a small ring leaves the focal lengths weakly determined, and with them
// the rig's depth and scale (s18 walk: `glint synth --scene wand1 --rig small4.json --frames 300 --rate
// 30`, detect, `glint calibrate wand ... --wand 1 --focal 560 --lframe ...` gave f 541.9 for 550 and
// the ring 5 % small with RMS 0.018 px, i.e. the data fit as well as the truth does). The same take
// here as projected centroids: the calibration must say so (WandResult::focal_weak, each camera's
// focal_sigma_px, with the truth inside its 3 sigma), and with the true focal length held the L-frame
// must give the cameras where they are. The camera layout itself is right up to a similarity (the
// rendered take: 0.6 mm); what the focal length's error moves is the scale the L-frame gives (it is
// triangulated with these focal lengths: the rendered take's 1.5 % low focal made it 5 % large).

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "calibration/calibration_session.h"
#include "calibration/floor.h"
#include "calibration/rig_comparison.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/scenes.h"
#include "tests/calibration/projected_frames.h"

namespace glint::calibration {
namespace {

constexpr double kNoisePx = 0.02;  // the rendered take's RMS (0.018 px)

// small4.json: data/rigs/ring4.json at 640 x 512, f 550.
Rig SmallRing() {
  synthetic::RingLayoutOptions ring;
  ring.width = 640;
  ring.height = 512;
  ring.focal_length = 550.0;
  return synthetic::MakeRingRig(ring);
}

// The renderer's "wand1" scene, 10 s at 30 Hz (300 frames, as the walk's take).
std::vector<std::vector<Eigen::Vector3d>> Wand1Path() {
  synthetic::SceneOptions so;
  so.rate_hz = 30.0;
  const synthetic::Scene scene = synthetic::MakeScene("wand1", so);
  std::vector<std::vector<Eigen::Vector3d>> out;
  for (int f = 0; f < scene.trajectories.NumFrames(); ++f)
    if (scene.trajectories.Valid(f, 0)) out.push_back({scene.trajectories.At(f, 0).position});
  return out;
}

RigCalibration Calibrate(const RigCalibrationOptions& options, double start_focal) {
  const Rig truth = SmallRing();
  const std::vector<std::vector<Eigen::Vector3d>> lframe(30, GlintLFrameMarkers());
  WandSequence wand;
  wand.frames = testing::ProjectedFrames(truth, Wand1Path(), kNoisePx, 3);
  return CalibrateRig(options,
                      NominalRig(truth, start_focal),
                      {wand},
                      testing::ProjectedFrames(truth, lframe, kNoisePx, 4),
                      GlintLFrameMarkers());
}

double MaxCentreError(const Rig& truth, const Rig& rig) {
  double worst = 0.0;
  for (int c = 0; c < truth.NumCameras(); ++c)
    worst = std::max(worst, (truth.cameras[c].CentreInWorld() - rig.cameras[c].CentreInWorld()).norm());
  return worst;
}

TEST(OneMarkerFocal, SmallRingSaysTheFocalLengthIsWeaklyDetermined) {
  const Rig truth = SmallRing();
  const RigCalibration r = Calibrate(RigCalibrationOptions(), 560.0);  // focal, k1, k2 refined
  const double error_m = MaxCentreError(truth, r.rig);
  const RigComparison similar = CompareRigs(truth, r.rig, true);
  std::printf(
      "one-marker wand, 4-camera 640x512 ring, focal free: centres up to %.3f m off, %.4f m after a similarity "
      "(scale %.4f), RMS %.3f px\n",
      error_m,
      similar.max_centre_error_m,
      similar.reference_from_estimate.scale,
      r.wand.rms_px);
  EXPECT_LT(similar.max_centre_error_m, 0.005);  // the layout is right; its scale is not pinned down
  EXPECT_EQ(r.scale, ScaleSource::kLFrame);
  EXPECT_TRUE(r.wand.focal_weak);
  for (int c = 0; c < truth.NumCameras(); ++c) {
    const double f = r.rig.cameras[c].intrinsics.fx, sd = r.wand.cameras[c].focal_sigma_px;
    std::printf("  %s f %.1f px (truth 550), sd %.2f px\n", r.rig.cameras[c].name.c_str(), f, sd);
    EXPECT_GT(sd, 0.01 * f) << c;                   // measured: 15 px (the rendered take: 25.5)
    EXPECT_LT(std::abs(f - 550.0), 3.0 * sd) << c;  // the truth is inside what it says
  }
}

TEST(OneMarkerFocal, SmallRingWithTheTrueFocalHeldIsRight) {
  const Rig truth = SmallRing();
  RigCalibrationOptions options;
  options.wand.bundle.refine_focal = false;
  options.wand.bundle.refine_distortion = false;
  const RigCalibration r = Calibrate(options, 550.0);
  const double error_m = MaxCentreError(truth, r.rig);
  std::printf("one-marker wand, 4-camera 640x512 ring, true focal held: centres up to %.4f m off\n", error_m);
  EXPECT_FALSE(r.wand.focal_weak);
  EXPECT_EQ(r.wand.cameras[0].focal_sigma_px, 0.0);
  EXPECT_LT(error_m, 0.01);
}

}  // namespace
}  // namespace glint::calibration
