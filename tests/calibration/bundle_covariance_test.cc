// The calibration's own uncertainty (calibration/bundle_covariance.h): on projected wand takes with
// Gaussian centroid noise (calibration/wand_simulation.h, no bias), each camera's calibration error
// against the truth under its covariance must follow χ² with the covariance's degrees of freedom,
// over independent takes.
#include "calibration/bundle_covariance.h"

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "calibration/floor.h"
#include "calibration/wand.h"
#include "calibration/wand_simulation.h"
#include "core/rig_covariance.h"
#include "geometry/point_covariance.h"
#include "geometry/so3.h"
#include "tests/calibration/calibration_error.h"
#include "tests/calibration/ring_rigs.h"

namespace glint::calibration {
namespace {

using testing::CalibrationError;

TEST(BundleCovariance, CalibrationErrorsFollowChiSquared) {
  const Rig truth = testing::RingRig(4, -0.05);
  constexpr double kChi2Ten95 = 18.307;  // 95 % quantile of χ² with 10 degrees of freedom
  int n = 0, inside = 0;
  double sum = 0.0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    WandSimulationOptions sim;
    sim.frames = 150;
    sim.noise_px = 0.1;
    sim.seed = seed;
    WandOptions options;
    options.use_initial_poses = true;  // camera 0 holds the gauge at its true pose
    const WandResult result = CalibrateWand(options, truth, {SimulateWand(sim, truth)});
    ASSERT_TRUE(result.covariance.usable) << result.covariance.message;
    // Camera 0 held its pose (moved by the coarse scale step): compare in its gauge.
    const Rig rig = InGaugeOf(result.rig, truth, 0);
    for (int c = 1; c < truth.NumCameras(); ++c) {
      const auto cov = GetCalibrationCovariance(rig.cameras[c]);
      ASSERT_TRUE(cov.has_value());
      ASSERT_EQ(cov->Size(), 10);
      const Eigen::VectorXd d = CalibrationError(rig.cameras[c], truth.cameras[c], *cov);
      const double d2 = d.dot(cov->matrix.ldlt().solve(d));
      ++n;
      inside += d2 < kChi2Ten95 ? 1 : 0;
      sum += d2;
    }
  }
  std::printf("%d camera calibrations: %.1f %% inside the 95 %% ellipsoid, mean d² %.2f (10 expected)\n",
              n,
              100.0 * inside / n,
              sum / n);
  EXPECT_GT(sum / n, 8.0);
  EXPECT_LT(sum / n, 12.0);
  EXPECT_GE(static_cast<double>(inside) / n, 0.85);
}

// The corrected noise (BundleCovariance::noise_px) goes into the rig as wand_noise_px, which the
// reconstruction's centroid noise reads before the raw wand_rms_px; it is nearer the true 0.1 px than
// the raw RMS (biased low by the degrees of freedom the fit used). Rigs without it read as before.
TEST(BundleCovariance, CorrectedNoiseIsWrittenAndReadAsTheCentroidNoise) {
  const Rig truth = testing::RingRig(4, -0.05);
  constexpr double kTrue = 0.1;
  double raw = 0.0, corrected = 0.0;
  int n = 0;
  for (unsigned seed = 1; seed <= 4; ++seed) {
    WandSimulationOptions sim;
    sim.frames = 60;
    sim.noise_px = kTrue;
    sim.seed = seed;
    const WandResult result = CalibrateWand(WandOptions(), truth, {SimulateWand(sim, truth)});
    ASSERT_EQ(result.covariance.noise_px.size(), 4u);
    Rig with_raw = result.rig;
    for (int c = 0; c < 4; ++c) {
      const auto it = result.rig.cameras[c].extra.find(kWandNoiseKey);
      ASSERT_NE(it, result.rig.cameras[c].extra.end()) << "camera " << c << " has no " << kWandNoiseKey;
      EXPECT_NEAR(std::stod(it->second), result.covariance.noise_px[c], 1e-6);
      with_raw.cameras[c].extra["wand_rms_px"] = std::to_string(result.cameras[c].rms_px);
      raw += result.cameras[c].rms_px / std::sqrt(2.0);
      corrected += result.covariance.noise_px[c];
      ++n;
    }
    const std::vector<double> read = geometry::RigCentroidNoise(with_raw, 0.5);
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(read[c], result.covariance.noise_px[c], 1e-6);
    for (Camera& cam : with_raw.cameras) cam.extra.erase(kWandNoiseKey);
    const std::vector<double> old = geometry::RigCentroidNoise(with_raw, 0.5);
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(old[c], result.cameras[c].rms_px / std::sqrt(2.0), 1e-5);
  }
  raw /= n;
  corrected /= n;
  std::printf("per-axis noise, true %.3f px: raw RMS / sqrt 2 %.4f px, corrected %.4f px\n", kTrue, raw, corrected);
  EXPECT_LT(std::abs(corrected - kTrue), std::abs(raw - kTrue));
  EXPECT_NEAR(corrected, kTrue, 0.05 * kTrue);
}

}  // namespace
}  // namespace glint::calibration
