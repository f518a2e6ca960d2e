// Unsynchronised cameras in the wand calibration (WandOptions::estimate_time_offsets): a one-marker
// wand moved smoothly through a 4-camera ring whose cameras expose 0, 2, 5 and 8 ms after the nominal
// instants; the offsets come out of the bundle adjustment and the rig is as close to the truth as a
// synchronised take's.

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "calibration/rig_comparison.h"
#include "calibration/wand.h"
#include "core/error.h"
#include "tests/calibration/ring_rigs.h"

namespace glint::calibration {
namespace {

constexpr double kRate = 60.0;

// The marker at time t: a Lissajous curve filling most of the volume (about 1.5 m/s).
Eigen::Vector3d Marker(double t) {
  return Eigen::Vector3d(1.2 * std::sin(0.9 * t), 1.1 * std::sin(1.3 * t + 0.4), 1.1 + 0.6 * std::sin(0.7 * t + 1.0));
}

// Camera c's frame k shows the marker at k / kRate + offsets[c], with 0.1 px of centroid noise.
WandSequence Recording(const Rig& rig, const std::vector<double>& offsets, int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.1);
  WandSequence seq;
  seq.wand.offsets = {0.0};
  for (int k = 0; k < frames; ++k) {
    FrameSet fs;
    fs.index = k;
    fs.timestamp = k / kRate;
    for (int c = 0; c < rig.NumCameras(); ++c) {
      CameraObservation o;
      o.camera = c;
      o.present = true;
      o.timestamp = fs.timestamp;
      Eigen::Vector2d p;
      const auto& in = rig.cameras[c].intrinsics;
      if (Project(rig.cameras[c], Marker(k / kRate + offsets[c]), &p)) {
        Blob2D b;
        b.x = p.x() + noise(rng);
        b.y = p.y() + noise(rng);
        if (b.x > 0 && b.y > 0 && b.x < in.width - 1 && b.y < in.height - 1) o.blobs.blobs.push_back(b);
      }
      fs.cameras.push_back(o);
    }
    seq.frames.push_back(fs);
  }
  return seq;
}

struct Outcome {
  WandResult result;
  double max_centre_mm = 0.0;
};

Outcome Calibrate(const Rig& truth, const WandSequence& seq, bool estimate) {
  WandOptions options;
  options.allow_unknown_scale = true;
  options.use_initial_poses = true;
  options.estimate_time_offsets = estimate;
  options.bundle.refine_focal = options.bundle.refine_distortion = false;
  Outcome out;
  out.result = CalibrateWand(options, truth, {seq});
  out.max_centre_mm = 1000.0 * CompareRigs(truth, out.result.rig, true).max_centre_error_m;
  return out;
}

TEST(WandTimeOffsets, OffsetsOfZeroToEightMillisecondsAreRecovered) {
  const Rig truth = testing::RingRig(4);
  const std::vector<double> offsets = {0.0, 0.002, 0.005, 0.008};
  const WandSequence seq = Recording(truth, offsets, 900, 3);
  const Outcome synced = Calibrate(truth, Recording(truth, {0, 0, 0, 0}, 900, 3), false);
  const Outcome ignored = Calibrate(truth, seq, false);
  const Outcome estimated = Calibrate(truth, seq, true);
  std::printf(
      "synchronised: RMS %.3f px, centres %.2f mm; offsets ignored: RMS %.3f px, %.2f mm; estimated (%d rounds): "
      "RMS %.3f px, %.2f mm; offsets ms:",
      synced.result.rms_px,
      synced.max_centre_mm,
      ignored.result.rms_px,
      ignored.max_centre_mm,
      estimated.result.time_offset_rounds,
      estimated.result.rms_px,
      estimated.max_centre_mm);
  for (size_t c = 0; c < offsets.size(); ++c) {
    const double ms = 1000.0 * estimated.result.cameras[c].time_offset_s;
    std::printf(" %.3f (truth %.1f)", ms, 1000.0 * offsets[c]);
    EXPECT_NEAR(ms, 1000.0 * offsets[c], 0.05) << truth.cameras[c].name;
    EXPECT_EQ(estimated.result.rig.cameras[c].extra.count("time_offset_s"), 1u);
  }
  std::printf("\n");
  EXPECT_NEAR(estimated.result.frame_period_s, 1.0 / kRate, 1e-9);
  EXPECT_LT(estimated.result.rms_px, 1.15 * synced.result.rms_px);
  EXPECT_GT(ignored.result.rms_px, 2.0 * synced.result.rms_px);
  EXPECT_LT(estimated.max_centre_mm, std::max(2.0 * synced.max_centre_mm, 0.5));
}

TEST(WandTimeOffsets, WithoutTimestampsTheRefusalSaysWhatIsMissing) {
  const Rig truth = testing::RingRig(4);
  WandSequence seq = Recording(truth, {0, 0, 0, 0}, 200, 4);
  for (FrameSet& fs : seq.frames) fs.timestamp = 0.0;
  try {
    Calibrate(truth, seq, true);
    ADD_FAILURE() << "no refusal";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("timestamps"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace glint::calibration
