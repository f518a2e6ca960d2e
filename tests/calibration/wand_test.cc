#include "calibration/wand.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "calibration/rig_comparison.h"
#include "calibration/wand_simulation.h"
#include "core/error.h"
#include "tests/calibration/ring_rigs.h"

namespace glint::calibration {
namespace {

using Eigen::Vector3d;

// Camera-centre (mm) and rotation (degrees) errors after aligning the estimate's centres to the truth.
struct RigErrors {
  double max_centre_mm = 0.0;
  double max_rotation_deg = 0.0;
};

RigErrors Errors(const Rig& truth, const Rig& estimate, bool with_scale) {
  const RigComparison c = CompareRigs(truth, estimate, with_scale);
  return {1000.0 * c.max_centre_error_m, c.max_rotation_error_rad * 180.0 / M_PI};
}

Rig TruthRig() { return testing::RingRig(4, -0.05); }

// The starting intrinsics a user would have: focal length 3 % off, distortion unknown.
Rig RoughRig(const Rig& truth) {
  Rig rough = truth;
  for (auto& cam : rough.cameras) {
    cam.intrinsics.fx *= 1.03;
    cam.intrinsics.fy *= 1.03;
    cam.intrinsics.dist = {0, 0, 0, 0, 0};
    cam.cam_from_world = Pose::Identity();
  }
  return rough;
}

TEST(Wand, ParsesSpecs) {
  EXPECT_EQ(ParseWandSpec("1").NumMarkers(), 1);
  const WandSpec w = ParseWandSpec("3:0.2,0.5");
  EXPECT_EQ(w.NumMarkers(), 3);
  EXPECT_DOUBLE_EQ(w.Length(), 0.5);
  EXPECT_THROW(ParseWandSpec("3:0.25,0.5"), Error);  // symmetric: ends cannot be told apart
  EXPECT_THROW(ParseWandSpec("2:0.5"), Error);
}

TEST(Wand, ThreeMarkerWandRecoversRingRigWithOutliers) {
  const Rig truth = TruthRig();
  WandSimulationOptions sim;
  sim.frames = 500;
  sim.ghost_rate = 0.03;
  sim.static_reflection = true;
  sim.seed = 7;
  std::vector<WandSequence> seqs = {SimulateWand(sim, truth)};
  WandSimulationOptions sim1 = sim;
  sim1.offsets = {0.0};
  sim1.frames = 800;
  sim1.replace_rate = 0.02;
  sim1.seed = 8;
  seqs.push_back(SimulateWand(sim1, truth));

  WandOptions options;
  const WandResult r = CalibrateWand(options, RoughRig(truth), seqs);
  const RigErrors e = Errors(truth, r.rig, false);
  std::printf(
      "wand (4-camera ring, 3-marker 500 + 1-marker 800 frames, 0.1 px, ghosts): RMS %.4f px, "
      "max centre error %.3f mm (rigid alignment), max rotation error %.4f deg, wand error %.3f +- %.3f mm "
      "(%d), %.2f s\n",
      r.rms_px,
      e.max_centre_mm,
      e.max_rotation_deg,
      r.wand_error_mean_mm,
      r.wand_error_std_mm,
      r.wand_samples,
      r.seconds);
  for (const auto& c : r.cameras)
    std::printf("  %s: %d samples, %d rejected, RMS %.3f px, coverage %.0f %%\n",
                c.name.c_str(),
                c.samples,
                c.rejected,
                c.rms_px,
                100.0 * c.grid.Coverage());
  EXPECT_TRUE(r.scale_known);
  EXPECT_LT(e.max_centre_mm, 5.0);
  EXPECT_LT(e.max_rotation_deg, 0.1);
  EXPECT_LT(r.rms_px, 0.16);  // per-point 2D noise RMS is 0.1 * sqrt(2) = 0.141 px
  EXPECT_GT(r.rms_px, 0.10);
  EXPECT_LT(std::abs(r.wand_error_mean_mm), 0.3);
  EXPECT_LT(r.wand_error_std_mm, 1.0);
  for (int c = 0; c < truth.NumCameras(); ++c) {
    EXPECT_NEAR(r.rig.cameras[c].intrinsics.fx, truth.cameras[c].intrinsics.fx, 0.003 * truth.cameras[c].intrinsics.fx);
    EXPECT_NEAR(r.rig.cameras[c].intrinsics.dist[0], -0.05, 0.01);
    EXPECT_GT(r.cameras[c].samples, 500);
    EXPECT_GT(r.cameras[c].grid.Coverage(), 0.3);
  }
}

// Where the wand was seen (WandResult::wand_path): a row per frame of each sequence, the triangulated
// markers on the true wand's path (after the rigid alignment of the rig to the truth), and as many
// complete three-marker rows as wand_samples; the one-marker sequence's rows follow.
TEST(Wand, TheResultSaysWhereTheWandWasSeen) {
  const Rig truth = TruthRig();
  WandSimulationOptions sim;
  sim.frames = 300;
  sim.seed = 21;
  WandTruth three, one;
  std::vector<WandSequence> seqs = {SimulateWand(sim, truth, &three)};
  sim.offsets = {0.0};
  sim.frames = 200;
  sim.seed = 22;
  seqs.push_back(SimulateWand(sim, truth, &one));
  const WandResult r = CalibrateWand(WandOptions(), RoughRig(truth), seqs);
  const Trajectories& path = r.wand_path;
  ASSERT_EQ(path.NumFrames(), 500);
  ASSERT_EQ(path.NumMarkers(), 3);
  EXPECT_EQ(path.Label(0), "wand0");
  EXPECT_EQ(path.FirstFrame(), 0);
  const geometry::Similarity3 truth_from_estimate = CompareRigs(truth, r.rig, false).reference_from_estimate;
  int complete = 0, valid = 0;
  double worst_mm = 0.0, sum2 = 0.0;
  for (int f = 0; f < path.NumFrames(); ++f) {
    int in_row = 0;
    for (int m = 0; m < 3; ++m) {
      if (!path.Valid(f, m)) continue;
      ASSERT_TRUE(f < 300 || m == 0) << "a one-marker frame has one marker";
      const Vector3d& true_marker = f < 300 ? three[f][m] : one[f - 300][0];
      const double e = 1000.0 * (truth_from_estimate * path.At(f, m).position - true_marker).norm();
      worst_mm = std::max(worst_mm, e);
      sum2 += e * e;
      ++valid;
      ++in_row;
    }
    complete += f < 300 && in_row == 3;
  }
  std::printf(
      "wand path: %d samples, %d complete wand frames (wand_samples %d), %d of %zu points; error %.3f mm RMS, "
      "%.3f mm worst\n",
      valid,
      complete,
      r.wand_samples,
      valid,
      r.points.size(),
      std::sqrt(sum2 / valid),
      worst_mm);
  EXPECT_EQ(complete, r.wand_samples);
  EXPECT_GT(r.wand_samples, 250);
  EXPECT_EQ(valid, static_cast<int>(r.points.size()));
  EXPECT_GT(valid, 3 * 250 + 150);
  EXPECT_LT(worst_mm, 3.0);
}

// The world frame is the frame of the view graph's root, the best connected camera, which need not be
// camera 0; WandResult::world_camera names it (glint calibrate wand prints it without a floor).
TEST(Wand, TheResultNamesTheCameraWhoseFrameIsTheWorld) {
  const Rig truth = TruthRig();
  WandSimulationOptions sim;
  sim.frames = 300;
  sim.seed = 23;
  WandSequence seq = SimulateWand(sim, truth);
  // cam0 sees the wand in every third frame only: it shares the fewest samples and is not the root.
  for (size_t f = 0; f < seq.frames.size(); ++f)
    if (f % 3 != 0) seq.frames[f].cameras[0].blobs.blobs.clear();
  const WandResult r = CalibrateWand(WandOptions(), RoughRig(truth), {seq});
  ASSERT_GE(r.world_camera, 0);
  ASSERT_LT(r.world_camera, truth.NumCameras());
  EXPECT_NE(r.world_camera, 0);
  for (int c = 0; c < truth.NumCameras(); ++c) {
    const Pose& pose = r.rig.cameras[c].cam_from_world;
    const double turn = Eigen::AngleAxisd(pose.rotation).angle(), shift = pose.translation.norm();
    if (c == r.world_camera) {
      EXPECT_LT(turn, 1e-12) << r.rig.cameras[c].name;
      EXPECT_LT(shift, 1e-12) << r.rig.cameras[c].name;
    } else {
      EXPECT_GT(shift, 1.0) << r.rig.cameras[c].name;  // the ring's cameras are metres apart
    }
  }
}

// The coarse solves on a subsample of the frames only save time: the answer is the one of the whole
// problem from the first solve on.
TEST(Wand, CoarseToFineReachesTheSameSolution) {
  const Rig truth = TruthRig();
  WandSimulationOptions sim;
  sim.frames = 200;
  sim.seed = 21;
  std::vector<WandSequence> seqs = {SimulateWand(sim, truth)};
  sim.offsets = {0.0};
  sim.frames = 800;
  sim.replace_rate = 0.03;
  seqs.push_back(SimulateWand(sim, truth));
  WandOptions coarse;
  coarse.coarse_frames = 150;
  WandOptions whole;
  whole.coarse_frames = 0;
  const WandResult a = CalibrateWand(coarse, RoughRig(truth), seqs), b = CalibrateWand(whole, RoughRig(truth), seqs);
  EXPECT_EQ(a.inlier_observations, b.inlier_observations);
  EXPECT_LT(1000.0 * CompareRigs(b.rig, a.rig, true).max_centre_error_m, 1e-3);
  for (int c = 0; c < truth.NumCameras(); ++c)
    EXPECT_NEAR(a.rig.cameras[c].intrinsics.fx, b.rig.cameras[c].intrinsics.fx, 1e-3);
}

TEST(Wand, OneMarkerWandAloneNeedsScaleOrSaysSo) {
  const Rig truth = TruthRig();
  WandSimulationOptions sim;
  sim.offsets = {0.0};
  sim.frames = 600;
  sim.seed = 3;
  const std::vector<WandSequence> seqs = {SimulateWand(sim, truth)};
  EXPECT_THROW(CalibrateWand(WandOptions(), RoughRig(truth), seqs), Error);
  WandOptions options;
  options.allow_unknown_scale = true;
  options.bundle.refine_focal = false;
  options.bundle.refine_distortion = false;
  const WandResult r = CalibrateWand(options, RoughRig(truth), seqs);
  EXPECT_FALSE(r.scale_known);
  // With the rough intrinsics held, the poses are only approximately right; up to scale.
  const RigErrors e = Errors(truth, r.rig, true);
  std::printf(
      "one-marker wand, intrinsics held at focal +3 %%: max centre error %.1f mm, rotation %.3f deg, RMS %.3f px\n",
      e.max_centre_mm,
      e.max_rotation_deg,
      r.rms_px);
  EXPECT_LT(e.max_rotation_deg, 3.0);
}

TEST(Wand, CameraThatNeverSeesTheWandIsNamed) {
  Rig truth = TruthRig();
  WandSimulationOptions sim;
  sim.frames = 200;
  WandSequence seq = SimulateWand(sim, truth);
  for (auto& fs : seq.frames) fs.cameras[2].blobs.blobs.clear();
  try {
    CalibrateWand(WandOptions(), RoughRig(truth), {seq});
    FAIL() << "expected glint::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cam2"), std::string::npos) << e.what();
  }
}

TEST(Wand, WandMovedAlongALineIsRejected) {
  const Rig truth = TruthRig();
  WandSequence seq;
  seq.wand.offsets = {0.0};
  for (int f = 0; f < 200; ++f) {
    const Vector3d X(-1.0 + 0.01 * f, 0.3, 1.0);
    FrameSet fs;
    fs.index = f;
    for (int c = 0; c < truth.NumCameras(); ++c) {
      CameraObservation co;
      co.camera = c;
      co.present = true;
      Eigen::Vector2d px;
      if (Project(truth.cameras[c], X, &px)) co.blobs.blobs.push_back(Blob2D{px.x(), px.y()});
      fs.cameras.push_back(co);
    }
    seq.frames.push_back(fs);
  }
  WandOptions options;
  options.allow_unknown_scale = true;
  try {
    CalibrateWand(options, RoughRig(truth), {seq});
    FAIL() << "expected glint::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("line"), std::string::npos) << e.what();
  }
}

// Bad input (issue 4): every failure is a glint::Error that names the camera and says what to do,
// never a rig with NaN in it.
void ExpectErrorNaming(const std::vector<WandSequence>& seqs,
                       const WandOptions& options,
                       const Rig& rough,
                       const std::string& camera,
                       const std::string& what) {
  try {
    const WandResult r = CalibrateWand(options, rough, seqs);
    ADD_FAILURE() << "expected glint::Error, got a rig with RMS " << r.rms_px;
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("\"" + camera + "\""), std::string::npos) << message;
    EXPECT_NE(message.find(what), std::string::npos) << message;
  }
}

TEST(Wand, TooFewSamplesNameTheCameraAndTheNeed) {
  const Rig truth = TruthRig();
  WandSimulationOptions sim;
  sim.frames = 300;
  std::vector<WandSequence> seqs = {SimulateWand(sim, truth)};
  // cam3 sees the wand in 20 frames only.
  for (size_t f = 20; f < seqs[0].frames.size(); ++f) seqs[0].frames[f].cameras[3].blobs.blobs.clear();
  ExpectErrorNaming(seqs, WandOptions(), RoughRig(truth), "cam3", "at least 30");
  // Too short a recording: every camera is short of samples; the first is named.
  sim.frames = 12;
  ExpectErrorNaming({SimulateWand(sim, truth)}, WandOptions(), RoughRig(truth), "cam0", "usable wand samples");
}

TEST(Wand, WandHeldStillIsRejected) {
  const Rig truth = TruthRig();
  WandSimulationOptions sim;
  sim.frames = 200;
  sim.offsets = {0.0};
  WandOptions options;
  options.allow_unknown_scale = true;
  // Not moved at all: its blobs are static, i.e. reflections.
  sim.box_min = sim.box_max = Vector3d(0.1, 0.2, 1.0);
  ExpectErrorNaming({SimulateWand(sim, truth)}, options, RoughRig(truth), "cam0", "stay in place");
  // Moved within a 12 cm cube only, a spot of about 30 px in every image.
  sim.box_max = sim.box_min + Vector3d(0.12, 0.12, 0.12);
  ExpectErrorNaming({SimulateWand(sim, truth)}, options, RoughRig(truth), "cam0", "held still");
}

TEST(Wand, CameraSeeingOnlyWhatNoOtherSeesIsNamed) {
  const Rig truth = TruthRig();
  WandSimulationOptions sim;
  sim.frames = 400;
  WandSequence seq = SimulateWand(sim, truth);
  // cam1 sees the wand only in the frames the others miss: no common samples.
  for (size_t f = 0; f < seq.frames.size(); ++f)
    for (int c = 0; c < truth.NumCameras(); ++c)
      if ((c == 1) != (f % 2 == 0)) seq.frames[f].cameras[c].blobs.blobs.clear();
  ExpectErrorNaming({seq}, WandOptions(), RoughRig(truth), "cam1", "share too few");
}

TEST(Wand, ResultIsFiniteOrAnError) {
  const Rig truth = TruthRig();
  for (unsigned seed = 1; seed <= 3; ++seed) {
    WandSimulationOptions sim;
    sim.frames = 120;
    sim.noise_px = 3.0;
    sim.replace_rate = 0.2;
    sim.seed = seed;
    try {
      const WandResult r = CalibrateWand(WandOptions(), RoughRig(truth), {SimulateWand(sim, truth)});
      for (const Camera& cam : r.rig.cameras) {
        EXPECT_TRUE(cam.intrinsics.Params().allFinite());
        EXPECT_TRUE(cam.cam_from_world.translation.allFinite());
        EXPECT_TRUE(cam.cam_from_world.rotation.coeffs().allFinite());
      }
      EXPECT_TRUE(std::isfinite(r.rms_px));
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("wand calibration"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace glint::calibration
