// Why rendered takes are over-covered (issue 19, item 1; docs/accuracy.md): on the rendered wand
// takes of reconstruct_test's CalibrationUncertainty.RenderedTakes (4-camera ring, k1 -0.05, 6 DN
// sensor noise, the blob detector, Glint's three-marker wand), the noise the calibration estimates
// from its residuals (BundleCovariance::noise_px, the sigma its covariance and the markers' use)
// against the wand blobs' true centroid error (detected against the renderer's projected centre),
// split by the detector's flags, and against isolated markers' true error; each camera's
// calibration error, whitened by its covariance, per parameter and jointly over the rig; the
// coverage of rendered markers reconstructed with each calibrated rig; and all of it again for a
// Gaussian twin of each take (the same blobs with the truth + Gaussian noise of the same RMS).
// Measurement knobs (environment): GLINT_CALIBRATIONS (default 4, the reconstruct test's seeds),
// GLINT_DISTANCE_SIGMA (the wand-length terms' sigma, m; default BundleOptions' 2e-4).
#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include <gtest/gtest.h>

#include "calibration/bundle_covariance.h"
#include "calibration/wand.h"
#include "capture/blobs/blob_detector.h"
#include "capture/synthetic/renderer.h"
#include "capture/synthetic/rig_layouts.h"
#include "core/rig_covariance.h"
#include "core/trajectories.h"
#include "reconstruct/correspondence.h"
#include "tests/calibration/calibration_error.h"

namespace glint::calibration {
namespace {

using Eigen::Vector3d;

// True centroid errors per axis of the blobs matched to a marker (nearest within 1.5 px).
struct CentroidErrors {
  double sq_all = 0, sq_clean = 0, sq_split = 0;
  int n_all = 0, n_clean = 0, n_split = 0, missed = 0;
  // Also replaces each matched blob of *twin (a copy of `blobs`) by the truth + Gaussian noise.
  void Add(const BlobList& blobs,
           const std::vector<synthetic::MarkerTruth2D>& truth,
           BlobList* twin = nullptr,
           std::mt19937* rng = nullptr,
           double twin_noise_px = 0.0) {
    std::normal_distribution<double> gauss(0.0, twin_noise_px);
    for (const auto& t : truth) {
      if (!t.Visible()) continue;
      const Blob2D* best = nullptr;
      double best_d = 1.5;
      for (const Blob2D& b : blobs.blobs) {
        const double d = (Eigen::Vector2d(b.x, b.y) - t.pixel).norm();
        if (d < best_d) best_d = d, best = &b;
      }
      if (!best) {
        ++missed;
        continue;
      }
      if (twin) {
        Blob2D& b = twin->blobs[best - blobs.blobs.data()];
        b.x = t.pixel.x() + gauss(*rng);
        b.y = t.pixel.y() + gauss(*rng);
      }
      const double e2 = (Eigen::Vector2d(best->x, best->y) - t.pixel).squaredNorm();
      sq_all += e2, n_all += 2;
      if (best->flags & (Blob2D::kSplit | Blob2D::kTouchesBorder)) {
        sq_split += e2, n_split += 2;
      } else {
        sq_clean += e2, n_clean += 2;
      }
    }
  }
  static double Rms(double sq, int n) { return n ? std::sqrt(sq / n) : 0.0; }
};

// A rendered wand take as reconstruct_test's (same seeds), with each camera's true centroid errors.
// *twin: the same take with every matched blob at its true centre + Gaussian noise of twin_noise_px
// (the same blobs, frames and wand identification; only the centroid errors differ).
WandSequence RenderWand(const Rig& truth,
                        int seed,
                        int frames,
                        std::vector<CentroidErrors>* errors,
                        WandSequence* twin,
                        double twin_noise_px) {
  std::mt19937 twin_rng(900 + seed);
  twin->wand = GlintWand();
  twin->frames.clear();
  synthetic::RenderNoiseOptions sensor;
  sensor.read_noise = 6.0;
  sensor.seed = 100 + seed;
  synthetic::FrameRenderer renderer(synthetic::RenderTruthOptions(), sensor, truth);
  capture::BlobDetector detector{capture::BlobDetectorOptions()};
  std::mt19937 rng(500 + seed);
  WandSequence take;
  take.wand = GlintWand();
  std::uniform_real_distribution<double> xy(-1.2, 1.2), z(0.4, 1.6);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double mid = 0.5 * take.wand.Length();
  errors->assign(truth.NumCameras(), CentroidErrors());
  Image8 image;
  for (int f = 0; f < frames; ++f) {
    const Vector3d centre(xy(rng), xy(rng), z(rng));
    const Vector3d dir = Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
    std::vector<std::optional<Vector3d>> markers;
    for (double along : take.wand.offsets) markers.emplace_back(centre + (along - mid) * dir);
    FrameSet frame;
    frame.index = f;
    frame.timestamp = f / 120.0;
    frame.cameras.resize(truth.NumCameras());
    std::vector<std::vector<synthetic::MarkerTruth2D>> truth_2d(truth.NumCameras());
    for (int c = 0; c < truth.NumCameras(); ++c) {
      renderer.Render(c, f, markers, &image, &truth_2d[c]);
      CameraObservation& o = frame.cameras[c];
      o.camera = c;
      o.frame_id = f;
      o.timestamp = frame.timestamp;
      o.present = true;
      o.blobs = detector.Detect(image.View());
    }
    FrameSet twin_frame = frame;
    for (int c = 0; c < truth.NumCameras(); ++c) {
      (*errors)[c].Add(frame.cameras[c].blobs, truth_2d[c], &twin_frame.cameras[c].blobs, &twin_rng, twin_noise_px);
    }
    twin->frames.push_back(std::move(twin_frame));
    take.frames.push_back(std::move(frame));
  }
  return take;
}

// Isolated markers (0.2 m apart, as the marker take): their true centroid error per camera, and the
// frames (*take) with their truth (*markers_of_frame) for reconstructing them.
std::vector<CentroidErrors> IsolatedMarkerErrors(const Rig& truth,
                                                 int frames,
                                                 std::vector<FrameSet>* take,
                                                 std::vector<std::vector<std::optional<Vector3d>>>* markers_of_frame) {
  synthetic::RenderNoiseOptions sensor;
  sensor.read_noise = 6.0;
  synthetic::FrameRenderer renderer(synthetic::RenderTruthOptions(), sensor, truth);
  capture::BlobDetector detector{capture::BlobDetectorOptions()};
  std::mt19937 rng(1919);
  std::uniform_real_distribution<double> xy(-1.4, 1.4), z(0.2, 1.8);
  std::vector<CentroidErrors> errors(truth.NumCameras());
  Image8 image;
  std::vector<synthetic::MarkerTruth2D> truth_2d;
  for (int f = 0; f < frames; ++f) {
    std::vector<std::optional<Vector3d>> markers;
    while (markers.size() < 6) {
      const Vector3d p(xy(rng), xy(rng), z(rng));
      bool apart = true;
      for (const auto& q : markers) apart = apart && (*q - p).norm() > 0.2;
      if (apart) markers.emplace_back(p);
    }
    FrameSet frame;
    frame.index = 100000 + f;
    frame.timestamp = f / 120.0;
    frame.cameras.resize(truth.NumCameras());
    for (int c = 0; c < truth.NumCameras(); ++c) {
      renderer.Render(c, 100000 + f, markers, &image, &truth_2d);
      CameraObservation& o = frame.cameras[c];
      o.camera = c;
      o.frame_id = frame.index;
      o.timestamp = frame.timestamp;
      o.present = true;
      o.blobs = detector.Detect(image.View());
      errors[c].Add(o.blobs, truth_2d);
    }
    take->push_back(std::move(frame));
    markers_of_frame->push_back(std::move(markers));
  }
  return errors;
}

// Each camera's calibration error (but the held camera 0's), whitened per parameter by its
// covariance, and its d², accumulated over calibrations.
struct Whitened {
  Eigen::VectorXd sum_z = Eigen::VectorXd::Zero(10), sum_z2 = Eigen::VectorXd::Zero(10);
  double sum_d2 = 0.0, sum_joint_d2 = 0.0;
  int cameras = 0, calibrations = 0, joint_size = 0;
  void Add(const WandResult& result, const Rig& truth) {
    const Rig rig = InGaugeOf(result.rig, truth, 0);
    const int N = truth.NumCameras();
    // The joint error of every camera's parameters against the joint covariance (the blocks and the
    // cross blocks of the rig file), camera 0's held pose left out: what the markers' calibration
    // term uses, cross-camera correlations included.
    Eigen::VectorXd joint_d(10 * N);
    Eigen::MatrixXd joint(10 * N, 10 * N);
    for (int c = 0; c < N; ++c) {
      const auto cov = GetCalibrationCovariance(rig.cameras[c]);
      ASSERT_TRUE(cov.has_value());
      ASSERT_EQ(cov->Size(), 10);
      const Eigen::VectorXd d = testing::CalibrationError(rig.cameras[c], truth.cameras[c], *cov);
      joint_d.segment(10 * c, 10) = d;
      joint.block(10 * c, 10 * c, 10, 10) = cov->matrix;
      for (int e = c + 1; e < N; ++e) {
        const Eigen::MatrixXd& cross = cov->cross.at(truth.cameras[e].name);
        joint.block(10 * c, 10 * e, 10, 10) = cross;
        joint.block(10 * e, 10 * c, 10, 10) = cross.transpose();
      }
      if (c == 0) continue;  // the held camera
      const Eigen::VectorXd z = d.array() / cov->matrix.diagonal().array().sqrt();
      sum_z += z;
      sum_z2 += z.cwiseProduct(z);
      sum_d2 += d.dot(cov->matrix.ldlt().solve(d));
      ++cameras;
    }
    const int n = 10 * N - 6;  // camera 0's intrinsics, then every other camera's parameters
    const Eigen::VectorXd dj = joint_d.tail(n);
    const Eigen::MatrixXd Sj = joint.bottomRightCorner(n, n);
    sum_joint_d2 += dj.dot(Sj.ldlt().solve(dj));
    joint_size = n;
    ++calibrations;
  }
  void Print(const char* label) const {
    std::printf(
        "%s, %d camera calibrations: mean d² %.2f (10 expected); per parameter (wx wy wz tx ty tz fx fy k1 k2) "
        "mean z",
        label,
        cameras,
        sum_d2 / cameras);
    for (int k = 0; k < 10; ++k) std::printf(" %+.2f", sum_z(k) / cameras);
    std::printf("; RMS z");
    for (int k = 0; k < 10; ++k) std::printf(" %.2f", std::sqrt(sum_z2(k) / cameras));
    std::printf("; joint d² over the rig %.2f (%d expected)\n", sum_joint_d2 / calibrations, joint_size);
  }
};

// The markers of `take` reconstructed with `rig` (its wand_noise_px and calibration_covariance as the
// calibration wrote them): inside the 95 % ellipsoid of χ²(3), pooled.
struct MarkerCoverage {
  int markers = 0, inside = 0;
  double sum_d2 = 0.0;
  void Add(const Rig& rig,
           const std::vector<FrameSet>& take,
           const std::vector<std::vector<std::optional<Vector3d>>>& truth) {
    reconstruct::Reconstructor reconstructor(reconstruct::CorrespondenceOptions(), rig);
    for (size_t f = 0; f < take.size(); ++f)
      for (const reconstruct::Marker3D& m : reconstructor.Reconstruct(take[f])) {
        const Vector3d* t = nullptr;
        for (const auto& p : truth[f])
          if ((*p - m.position).norm() < 0.01) t = &*p;
        if (!t) continue;
        const double d2 = PositionCovariance::From(m.covariance).Mahalanobis2(m.position - *t);
        if (d2 < 0.0) continue;
        ++markers;
        inside += d2 < 7.8147 ? 1 : 0;
        sum_d2 += d2;
      }
  }
  void Print(const char* label) const {
    std::printf("%s: markers %.1f %% of %d inside the 95 %% ellipsoid, mean d² %.2f (3 expected)\n",
                label,
                markers ? 100.0 * inside / markers : 0.0,
                markers,
                markers ? sum_d2 / markers : 0.0);
  }
};

// Measured and printed (docs/accuracy.md); asserted: the estimated noise is the wand blobs' true
// centroid error (within 15 %), the twins' calibration errors follow their joint covariance, the
// rendered markers are covered (at least 93 %; they are over-covered: the wand-length terms'
// distance_sigma_m is an uncertainty the rendered wand's exact length does not have).
TEST(RenderedWandNoise, CalibrationNoiseAgainstTheTrueCentroidError) {
  synthetic::RingLayoutOptions layout;
  layout.num_cameras = 4;
  layout.k1 = -0.05;
  const Rig truth = synthetic::MakeRingRig(layout);
  std::vector<FrameSet> marker_take;
  std::vector<std::vector<std::optional<Vector3d>>> marker_truth;
  const std::vector<CentroidErrors> isolated = IsolatedMarkerErrors(truth, 60, &marker_take, &marker_truth);
  MarkerCoverage rendered_markers, twin_markers;
  double isolated_sum = 0.0;
  for (int c = 0; c < truth.NumCameras(); ++c)
    isolated_sum += CentroidErrors::Rms(isolated[c].sq_clean, isolated[c].n_clean);
  const int calibrations = std::getenv("GLINT_CALIBRATIONS") ? std::atoi(std::getenv("GLINT_CALIBRATIONS")) : 4;
  Whitened rendered, twin;
  double ratio_sum = 0.0, true_sum = 0.0;
  int flagged = 0, blobs = 0;
  for (int seed = 0; seed < calibrations; ++seed) {
    std::vector<CentroidErrors> wand_errors;
    WandSequence twin_take;
    const WandSequence take = RenderWand(truth, seed, 60, &wand_errors, &twin_take, 0.029);
    WandOptions options;
    options.use_initial_poses = true;
    options.min_samples_per_camera = 20;
    if (std::getenv("GLINT_DISTANCE_SIGMA"))
      options.bundle.distance_sigma_m = std::atof(std::getenv("GLINT_DISTANCE_SIGMA"));
    const WandResult result = CalibrateWand(options, truth, {take});
    const WandResult twin_result = CalibrateWand(options, truth, {twin_take});
    ASSERT_TRUE(result.covariance.usable) << result.covariance.message;
    ASSERT_TRUE(twin_result.covariance.usable) << twin_result.covariance.message;
    for (int c = 0; c < truth.NumCameras(); ++c) {
      const CentroidErrors& e = wand_errors[c];
      const double clean = CentroidErrors::Rms(e.sq_clean, e.n_clean);
      ratio_sum += result.covariance.noise_px[c] / clean;
      true_sum += clean;
      flagged += e.n_split / 2;
      blobs += e.n_all / 2;
    }
    rendered.Add(result, truth);
    twin.Add(twin_result, truth);
    rendered_markers.Add(InGaugeOf(result.rig, truth, 0), marker_take, marker_truth);
    twin_markers.Add(InGaugeOf(twin_result.rig, truth, 0), marker_take, marker_truth);
  }
  const double ratio = ratio_sum / (calibrations * truth.NumCameras());
  std::printf(
      "isolated markers' true centroid error %.4f px per axis; wand blobs' %.4f (%d of %d flagged); the "
      "calibration's estimated noise / the wand blobs' true error: %.2f (mean over cameras)\n",
      isolated_sum / truth.NumCameras(),
      true_sum / (calibrations * truth.NumCameras()),
      flagged,
      blobs,
      ratio);
  rendered.Print("rendered wand takes");
  twin.Print("the same takes, centroids at the truth + 0.029 px Gaussian noise");
  rendered_markers.Print("rendered markers, rigs calibrated from the rendered wand takes");
  twin_markers.Print("rendered markers, rigs calibrated from their Gaussian twins");
  EXPECT_NEAR(ratio, 1.0, 0.15);
  const double twin_joint = twin.sum_joint_d2 / twin.calibrations;
  EXPECT_GT(twin_joint, 0.7 * twin.joint_size);  // the twins' errors follow the joint covariance
  EXPECT_LT(twin_joint, 1.3 * twin.joint_size);
  EXPECT_GE(static_cast<double>(rendered_markers.inside) / rendered_markers.markers, 0.93);
}

}  // namespace
}  // namespace glint::calibration
