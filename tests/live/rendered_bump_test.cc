// The live camera monitor on rendered footage: a 4-camera ring (1280 x 1024, f 1100) rendered by
// capture/synthetic with sensor noise, 30 markers moving through the volume, one camera turned about
// its centre mid-take (SequenceOptions::bumps, as `glint synth --bump` renders it); the images go
// through the blob detector and the live reconstruction stage (LiveReconstruction), which must find
// the camera within 5 s, leave it out, and re-estimate its pose to within 0.2 mm and 0.01 degrees of
// the bumped truth. The same on one person's recorded motion (41 markers, a compact crowd in the
// image) at 640 x 512, where every other camera's residuals move with the body's pose.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "capture/blobs/blob_detector.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/sequence.h"
#include "core/trc.h"
#include "live/live_reconstruction.h"
#include "tests/test_data.h"

namespace glint::live {
namespace {

constexpr double kRate = 30.0;  // Hz: the monitor judges at most 30 frames a second in any case

// 30 markers on slow loops through the volume (as tests/live/bumped_take.h moves them), sampled at
// 60 Hz for `seconds`.
Trajectories Cloud(double seconds) {
  std::vector<std::string> labels;
  for (int k = 0; k < 30; ++k) labels.push_back("m" + std::to_string(k));
  const int frames = static_cast<int>(seconds * 60.0) + 2;
  Trajectories t(labels, frames, 60.0);
  for (int f = 0; f < frames; ++f) {
    const double s = f / 60.0;
    for (int k = 0; k < 30; ++k)
      t.SetMeasured(f,
                    k,
                    Eigen::Vector3d(1.1 * std::sin(0.5 * s + 0.4 * k),
                                    1.1 * std::cos(0.37 * s + 0.9 * k),
                                    1.0 + 0.6 * std::sin(0.3 * s + 1.3 * k)));
  }
  return t;
}

struct Outcome {
  std::optional<double> detected_s, recovered_s;
  int false_alarms = 0;  // frames in which another camera was left out
  double centre_mm = 0.0, rotation_deg = 0.0;
  double render_s = 0.0;  // wall time of rendering and detection
};

// Renders `motion` for `seconds` with camera `bumped` turned by `degrees` from bump_s on, detects
// every image's blobs, and runs the frames through LiveReconstruction.
Outcome RunRenderedTake(
    const Rig& rig, const Trajectories& motion, double seconds, double bump_s, int bumped, double degrees) {
  synthetic::SequenceOptions seq;
  seq.rate_hz = kRate;
  seq.num_frames = static_cast<int>(seconds * kRate);
  const Pose turned =
      synthetic::TurnedAboutCentre(rig.cameras[bumped].cam_from_world, Eigen::Vector3d(1.0, 0.2, -0.4), degrees);
  seq.bumps = {{bumped, static_cast<int64_t>(std::ceil(bump_s * kRate)), turned}};
  synthetic::RenderTruthOptions truth;
  synthetic::RenderNoiseOptions noise;
  noise.read_noise = 6.0;
  noise.seed = 7;
  std::vector<BlobList> blobs(static_cast<size_t>(seq.num_frames) * rig.NumCameras());
  const auto start = std::chrono::steady_clock::now();
  synthetic::RenderSequence(seq, truth, noise, rig, motion, [&](const synthetic::RenderedFrame& f) {
    thread_local std::optional<capture::BlobDetector> detector;
    if (!detector) detector.emplace(capture::BlobDetectorOptions());
    blobs[static_cast<size_t>(f.frame) * rig.NumCameras() + f.camera] = detector->Detect(f.image->View());
  });
  Outcome out;
  out.render_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  LiveReconstructionOptions o;
  o.fill.method = predict::FillMethod::kNone;
  LiveReconstruction stage(o, rig);
  reconstruct::DriftStatus last = reconstruct::DriftStatus::kLearning;
  for (int f = 0; f < seq.num_frames; ++f) {
    FrameSet set;
    set.index = f;
    set.timestamp = f / kRate;
    for (int c = 0; c < rig.NumCameras(); ++c) {
      CameraObservation obs;
      obs.camera = c;
      obs.frame_id = f;
      obs.timestamp = set.timestamp;
      obs.present = true;
      obs.blobs = std::move(blobs[static_cast<size_t>(f) * rig.NumCameras() + c]);
      set.cameras.push_back(std::move(obs));
    }
    stage.Process(set);
    for (const std::string& line : stage.TakeMessages())
      std::printf("  t = %6.2f s: %s\n", set.timestamp, line.c_str());
    const std::vector<reconstruct::CameraDriftState>& w = stage.watched();
    for (int c = 0; c < rig.NumCameras(); ++c)
      if (c != bumped && w[c].status == reconstruct::DriftStatus::kDrifted) ++out.false_alarms;
    const reconstruct::DriftStatus now = w[bumped].status;
    if (now == reconstruct::DriftStatus::kDrifted && last != now && !out.detected_s) out.detected_s = set.timestamp;
    if (now == reconstruct::DriftStatus::kRecovered && last != now) out.recovered_s = set.timestamp;
    last = now;
  }
  const Pose estimated = stage.RefinedRig().cameras[bumped].cam_from_world;  // a copy: the rig is a temporary
  out.centre_mm = 1e3 * (estimated.SourceOriginInTarget() - turned.SourceOriginInTarget()).norm();
  out.rotation_deg = Eigen::AngleAxisd(estimated.rotation * turned.rotation.conjugate()).angle() * 180.0 / M_PI;
  return out;
}

void ExpectFoundAndReestimated(const char* what, const Outcome& o, double bump_s, double degrees) {
  ASSERT_TRUE(o.detected_s.has_value()) << what << ", " << degrees << " deg";
  std::printf(
      "%s, %.2f deg: found %.2f s after the bump, used again after %.2f s (-1: not); pose off by %.4f mm, %.5f deg; "
      "%d frames with another camera left out (rendering and detection %.1f s)\n",
      what,
      degrees,
      *o.detected_s - bump_s,
      o.recovered_s ? *o.recovered_s - bump_s : -1.0,
      o.centre_mm,
      o.rotation_deg,
      o.false_alarms,
      o.render_s);
  EXPECT_GE(*o.detected_s, bump_s);
  EXPECT_LE(*o.detected_s - bump_s, 5.0);
  EXPECT_EQ(o.false_alarms, 0);
  ASSERT_TRUE(o.recovered_s.has_value());
  EXPECT_LT(o.centre_mm, 0.2);
  EXPECT_LT(o.rotation_deg, 0.01);
}

class RenderedBump : public ::testing::TestWithParam<double> {};

TEST_P(RenderedBump, IsFoundWithin5sAndItsPoseReestimatedFromTheDetectedBlobs) {
  const double degrees = GetParam(), bump_s = 4.3;
  const Rig rig = synthetic::MakeRingRig(synthetic::RingLayoutOptions());
  ExpectFoundAndReestimated(
      "30 markers rendered", RunRenderedTake(rig, Cloud(19.0), 19.0, bump_s, 2, degrees), bump_s, degrees);
}

// One person at 640 x 512: markers 5-15 px apart, so a turned camera's blobs are matched ambiguously
// and the others' residual level moves with the pose (a few wrong matches each window). Judged on the
// window's better half of pairs, only the turned camera is found (it once was a false alarm on cam3).
TEST(RenderedBumpOnePerson, At640x512IsFoundWithoutAFalseAlarm) {
  const std::string path = testdata::DataPath("mocap_120hz/HDM_bd_05-01_01_120.c3d");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  synthetic::RingLayoutOptions ring;
  ring.width = 640;
  ring.height = 512;
  ring.focal_length = 550.0;
  const double bump_s = 4.3, degrees = 0.5;
  ExpectFoundAndReestimated(
      "one person rendered at 640x512",
      RunRenderedTake(synthetic::MakeRingRig(ring), ReadTrajectories(path), 17.0, bump_s, 1, degrees),
      bump_s,
      degrees);
}

INSTANTIATE_TEST_SUITE_P(Degrees, RenderedBump, ::testing::Values(0.05, 1.0));

}  // namespace
}  // namespace glint::live
