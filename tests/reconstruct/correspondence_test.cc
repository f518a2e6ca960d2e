#include "reconstruct/correspondence.h"

#include <Eigen/Dense>
#include <cstdio>
#include <optional>
#include <random>

#include <gtest/gtest.h>

#include "capture/blobs/blob_detector.h"
#include "capture/synthetic/renderer.h"
#include "capture/synthetic/rig_layouts.h"
#include "core/error.h"
#include "core/trajectories.h"
#include "geometry/point_covariance.h"
#include "test_scene.h"

namespace glint::reconstruct {
namespace {

using Eigen::Vector3d;

struct Score {
  int truth_visible = 0;  // points seen by >= 2 cameras
  int correct = 0;        // output markers whose blobs all belong to one point, within 5 mm of it
  int output = 0;
  int ghosts_rejected = 0;
  double sq_error = 0.0;
  double Recall() const { return truth_visible ? static_cast<double>(correct) / truth_visible : 1.0; }
  double Precision() const { return output ? static_cast<double>(correct) / output : 1.0; }
  double Rmse() const { return correct ? std::sqrt(sq_error / correct) : 0.0; }
};

void ScoreFrame(const std::vector<Vector3d>& truth,
                const std::vector<std::vector<int>>& truth_blob,
                const std::vector<Marker3D>& markers,
                Score* s) {
  const int nc = static_cast<int>(truth_blob.size());
  for (size_t k = 0; k < truth.size(); ++k) {
    int views = 0;
    for (int c = 0; c < nc; ++c) views += truth_blob[c][k] >= 0 ? 1 : 0;
    s->truth_visible += views >= 2 ? 1 : 0;
  }
  for (const Marker3D& m : markers) {
    ++s->output;
    int point = -2;
    for (size_t v = 0; v < m.observations.size(); ++v) {
      const auto& col = truth_blob[m.observations[v].camera];
      const int k = static_cast<int>(std::find(col.begin(), col.end(), m.blobs[v]) - col.begin());
      if (point == -2) point = k;
      if (k != point) point = -1;
    }
    if (point < 0 || point >= static_cast<int>(truth.size())) continue;
    const double e = (m.position - truth[point]).norm();
    if (e > 0.005) continue;
    ++s->correct;
    s->sq_error += e * e;
  }
}

Score RunFrames(int cameras, int markers, int frames, uint32_t seed, CorrespondenceOptions options = {}) {
  const Rig rig = testing::TestRig(cameras);
  Reconstructor rec(options, rig);
  std::mt19937 rng(seed);
  Score s;
  for (int f = 0; f < frames; ++f) {
    const auto pts = testing::RandomPoints(rng, markers);
    std::vector<std::vector<int>> truth_blob;
    const FrameSet fs = testing::ProjectFrame(rig, pts, 0.1, rng, &truth_blob);
    CorrespondenceStats st;
    const auto out = rec.Reconstruct(fs, {}, &st);
    ScoreFrame(pts, truth_blob, out, &s);
    s.ghosts_rejected += st.ghosts_rejected;
  }
  return s;
}

TEST(Correspondence, FortyMarkersEightCameras) {
  const Score s = RunFrames(8, 40, 20, 21);
  EXPECT_GE(s.Recall(), 0.995) << s.correct << "/" << s.truth_visible;
  EXPECT_GE(s.Precision(), 0.999) << s.correct << "/" << s.output;
  EXPECT_LT(s.Rmse(), 0.0005);
}

TEST(Correspondence, FortyMarkersFourCameras) {
  const Score s = RunFrames(4, 40, 20, 22);
  EXPECT_GE(s.Recall(), 0.97) << s.correct << "/" << s.truth_visible;
  EXPECT_GE(s.Precision(), 0.99) << s.correct << "/" << s.output;
  EXPECT_LT(s.Rmse(), 0.001);
}

TEST(Correspondence, GhostsAreRejected) {
  // Four cameras and many markers: epipolar lines cross other markers' blobs, so pairs of rays meet
  // where there is no marker; none of those may come out.
  const Score s = RunFrames(4, 60, 10, 23);
  EXPECT_GT(s.ghosts_rejected, 0);
  EXPECT_GE(s.Precision(), 0.99) << s.correct << "/" << s.output;
}

// A body in front of a marker: X is seen by cameras 0 and 1 of the 4-camera ring, and cameras 2 and
// 3 are blocked by it; two markers on the body's surface between X and those cameras (0.15 m nearer,
// 0.05 m off the line of sight) are seen by all four. Far from the body, a pure ghost: the ray of
// camera 0 to P and the ray of camera 1 to Q (each seen by that camera only) meet at G.
struct OccludedScene {
  Rig rig = testing::TestRig(4);
  Vector3d x{0.1, 0.2, 1.2}, g{0.9, -0.8, 0.9};
  std::vector<Vector3d> points;  // X, the two blockers, P, Q
  std::vector<std::vector<int>> truth_blob;
  FrameSet frame;

  explicit OccludedScene(uint32_t seed) {
    points.push_back(x);
    for (int c : {2, 3}) {
      const Vector3d u = (rig.cameras[c].CentreInWorld() - x).normalized();
      points.push_back(x + 0.15 * u + 0.05 * u.cross(Vector3d::UnitZ()).normalized());
    }
    points.push_back(g + 0.6 * (g - rig.cameras[0].CentreInWorld()).normalized());  // P, behind G for camera 0
    points.push_back(g + 0.6 * (g - rig.cameras[1].CentreInWorld()).normalized());  // Q, behind G for camera 1
    std::mt19937 rng(seed);
    frame = testing::ProjectFrame(rig, points, 0.1, rng, &truth_blob, [](int c, int k) {
      return (k == 0 && c >= 2) || (k == 3 && c != 0) || (k == 4 && c != 1);
    });
  }

  // The output markers within 5 mm of p.
  static int Near(const std::vector<Marker3D>& markers, const Vector3d& p, int* views = nullptr) {
    int n = 0;
    for (const Marker3D& m : markers) {
      if ((m.position - p).norm() > 0.005) continue;
      ++n;
      if (views) *views = m.NumViews();
    }
    return n;
  }
};

TEST(Correspondence, TwoViewMarkerBlockedByTheBodyIsKeptAndAPureGhostIsNot) {
  const OccludedScene scene(31);
  // The scene is what it says: X in cameras 0 and 1 only, G where the two rays meet.
  ASSERT_GE(scene.truth_blob[0][0], 0);
  ASSERT_GE(scene.truth_blob[1][0], 0);
  ASSERT_LT(scene.truth_blob[2][0], 0);
  ASSERT_LT(scene.truth_blob[3][0], 0);
  for (int c = 0; c < 4; ++c) ASSERT_GE(scene.truth_blob[c][1], 0);
  ASSERT_GE(scene.truth_blob[0][3], 0);
  ASSERT_GE(scene.truth_blob[1][4], 0);
  Reconstructor rec(CorrespondenceOptions(), scene.rig);
  CorrespondenceStats st;
  const auto out = rec.Reconstruct(scene.frame, {}, &st);
  int views = 0;
  EXPECT_EQ(OccludedScene::Near(out, scene.x, &views), 1);  // the strict test alone rejects it
  EXPECT_EQ(views, 2);
  EXPECT_EQ(OccludedScene::Near(out, scene.g), 0);
  EXPECT_EQ(out.size(), 3u);  // X and the two blockers
  EXPECT_EQ(st.two_view, 1);
  EXPECT_GE(st.ghosts_rejected, 1);  // G was formed (the rays meet) and rejected
}

TEST(Correspondence, TwoViewMarkerContinuingATrackIsKeptAndAPureGhostIsNot) {
  // The same with predictions from the tracker: X and G both predicted (G a stale track's guess far
  // off, 0.2 m away, beyond the seed gate): X is kept, G is not.
  const OccludedScene scene(32);
  Reconstructor rec(CorrespondenceOptions(), scene.rig);
  const std::vector<Vector3d> predicted = {
      scene.x + Vector3d(0.002, 0.001, -0.001), scene.points[1], scene.points[2], scene.g + Vector3d(0.2, 0.0, 0.0)};
  const auto out = rec.Reconstruct(scene.frame, predicted);
  EXPECT_EQ(OccludedScene::Near(out, scene.x), 1);
  EXPECT_EQ(OccludedScene::Near(out, scene.g), 0);
  EXPECT_EQ(out.size(), 3u);
}

TEST(Correspondence, WithoutOccluderReasoningTheBlockedMarkerIsRejected) {
  // The same scene with the occluder test off (the strict test), and with the blockers out of the
  // frame: nothing in front of X explains the missing views, so it is taken for a ghost.
  const OccludedScene scene(33);
  CorrespondenceOptions strict;
  strict.occluder_radius_m = 0.0;
  EXPECT_EQ(OccludedScene::Near(Reconstructor(strict, scene.rig).Reconstruct(scene.frame), scene.x), 0);
  FrameSet alone = scene.frame;
  for (int c = 0; c < 4; ++c) {
    auto& blobs = alone.cameras[c].blobs.blobs;
    std::vector<Blob2D> kept;
    for (size_t b = 0; b < blobs.size(); ++b)
      if (static_cast<int>(b) != scene.truth_blob[c][1] && static_cast<int>(b) != scene.truth_blob[c][2])
        kept.push_back(blobs[b]);
    blobs = kept;
  }
  EXPECT_EQ(OccludedScene::Near(Reconstructor(CorrespondenceOptions(), scene.rig).Reconstruct(alone), scene.x), 0);
}

TEST(Correspondence, EpipolarIndexFindsWhatBruteForceFinds) {
  const Rig rig = testing::TestRig(6);
  CorrespondenceOptions brute;
  brute.use_epipolar_index = false;
  Reconstructor fast(CorrespondenceOptions(), rig), slow(brute, rig);
  std::mt19937 rng(24);
  for (int f = 0; f < 5; ++f) {
    const auto pts = testing::RandomPoints(rng, 40);
    std::vector<std::vector<int>> tb;
    const FrameSet fs = testing::ProjectFrame(rig, pts, 0.1, rng, &tb);
    CorrespondenceStats sf, ss;
    const auto a = fast.Reconstruct(fs, {}, &sf);
    const auto b = slow.Reconstruct(fs, {}, &ss);
    ASSERT_EQ(a.size(), b.size());
    for (size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].blobs, b[k].blobs);
      EXPECT_LT((a[k].position - b[k].position).norm(), 1e-12);
    }
    EXPECT_EQ(sf.pair_candidates, ss.pair_candidates);
    EXPECT_LT(sf.pair_tests * 3, ss.pair_tests);  // the index avoids most of the pair tests
  }
}

TEST(Correspondence, PredictionSeedsTheSameMarkers) {
  const Rig rig = testing::TestRig(8);
  Reconstructor rec(CorrespondenceOptions(), rig);
  std::mt19937 rng(25);
  const auto pts = testing::RandomPoints(rng, 40);
  std::vector<std::vector<int>> tb;
  const FrameSet fs = testing::ProjectFrame(rig, pts, 0.1, rng, &tb);
  std::vector<Vector3d> predicted;
  for (const auto& p : pts) predicted.push_back(p + Vector3d(0.002, -0.001, 0.001));
  CorrespondenceStats st;
  const auto out = rec.Reconstruct(fs, predicted, &st);
  Score s;
  ScoreFrame(pts, tb, out, &s);
  EXPECT_EQ(st.seeded, 40);
  EXPECT_EQ(s.correct, s.truth_visible);
  EXPECT_EQ(s.output, s.correct);
}

TEST(Correspondence, PredictedMarkersSkipThePairwiseSearch) {
  // With every marker predicted, the pairwise search has (almost) nothing left to do, and the
  // markers are those that brute force (every blob pair, the same predictions) finds.
  const Rig rig = testing::TestRig(8);
  CorrespondenceOptions brute;
  brute.use_epipolar_index = false;
  Reconstructor fast(CorrespondenceOptions(), rig), slow(brute, rig), unguided(CorrespondenceOptions(), rig);
  std::mt19937 rng(26);
  for (int f = 0; f < 3; ++f) {
    const auto pts = testing::RandomPoints(rng, 40);
    std::vector<std::vector<int>> tb;
    const FrameSet fs = testing::ProjectFrame(rig, pts, 0.1, rng, &tb);
    std::vector<Vector3d> predicted;
    for (const auto& p : pts) predicted.push_back(p + Vector3d(0.001, 0.002, -0.001));
    CorrespondenceStats sf, ss, su;
    const auto a = fast.Reconstruct(fs, predicted, &sf);
    const auto b = slow.Reconstruct(fs, predicted, &ss);
    const auto c = unguided.Reconstruct(fs, {}, &su);
    ASSERT_EQ(a.size(), b.size());
    for (size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].blobs, b[k].blobs);
      EXPECT_LT((a[k].position - b[k].position).norm(), 1e-12);
    }
    Score s;
    ScoreFrame(pts, tb, a, &s);
    EXPECT_EQ(s.correct, s.truth_visible);
    EXPECT_EQ(s.output, s.correct);
    EXPECT_EQ(a.size(), c.size());
    EXPECT_LT(sf.pair_tests * 10, su.pair_tests);  // predicted blobs are not searched in pairs
  }
}

TEST(Correspondence, MarkerCarriesResidualCamerasAndCovariance) {
  const Rig rig = testing::TestRig(4);
  Reconstructor rec(CorrespondenceOptions(), rig);
  std::mt19937 rng(26);
  const std::vector<Vector3d> pts = {Vector3d(0.1, 0.2, 1.0)};
  std::vector<std::vector<int>> tb;
  const FrameSet fs = testing::ProjectFrame(rig, pts, 0.1, rng, &tb);
  const auto out = rec.Reconstruct(fs);
  ASSERT_EQ(out.size(), 1u);
  const Marker3D& m = out[0];
  EXPECT_EQ(m.NumViews(), 4);
  EXPECT_EQ(m.camera_mask, 0xfu);
  EXPECT_GT(m.residual_px, 0.0);
  EXPECT_LT(m.residual_px, 0.5);
  EXPECT_GT(m.residual_m, 0.0);
  EXPECT_LT(m.residual_m, 0.001);
  // σ = 0.1 px at ~4 m with f = 1100 px: each axis well under a millimetre, positive definite.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(m.covariance);
  EXPECT_GT(eig.eigenvalues()(0), 0.0);
  EXPECT_LT(std::sqrt(eig.eigenvalues()(2)), 0.001);
}

TEST(Correspondence, AbsentCameraAndEmptyFrames) {
  const Rig rig = testing::TestRig(4);
  Reconstructor rec(CorrespondenceOptions(), rig);
  std::mt19937 rng(27);
  const auto pts = testing::RandomPoints(rng, 10);
  std::vector<std::vector<int>> tb;
  FrameSet fs = testing::ProjectFrame(rig, pts, 0.1, rng, &tb);
  fs.cameras[2].present = false;
  fs.cameras[2].blobs.blobs.clear();
  for (auto& k : tb[2]) k = -1;
  Score s;
  ScoreFrame(pts, tb, rec.Reconstruct(fs), &s);
  EXPECT_GE(s.Recall(), 0.9);
  EXPECT_EQ(s.output, s.correct);
  FrameSet empty;
  empty.cameras.resize(4);
  EXPECT_TRUE(rec.Reconstruct(empty).empty());
}

TEST(Correspondence, BadOptionsAndRigsAreErrors) {
  CorrespondenceOptions o;
  EXPECT_TRUE(o.Check().empty());
  o.min_views = 1;
  EXPECT_NE(o.Check().find("min_views"), std::string::npos);
  CorrespondenceOptions occ;
  occ.occluder_min_ray_angle_deg = 95.0;
  occ.occluder_radius_m = -0.1;
  EXPECT_NE(occ.Check().find("occluder_min_ray_angle_deg"), std::string::npos);
  EXPECT_NE(occ.Check().find("occluder_radius_m"), std::string::npos);
  EXPECT_THROW(Reconstructor(o, testing::TestRig(4)), Error);
  EXPECT_THROW(Reconstructor(CorrespondenceOptions(), testing::TestRig(1)), Error);
}

// Each marker's covariance is (Σ_i J_iᵀ J_i / σ_i²)⁻¹ over its views at its position
// (geometry::PointCovariance), both where every view has one noise (the fit's normal matrix
// rescaled, no new projection) and where the cameras' noises differ (summed view by view), on a
// distorted rig (k1 = -0.08).
TEST(Correspondence, MarkerCovarianceIsThePointCovarianceOfItsViews) {
  for (const bool same_noise : {true, false}) {
    Rig rig = testing::TestRig(6, -0.08);
    for (int c = 0; c < rig.NumCameras(); ++c)
      rig.cameras[c].extra["wand_rms_px"] = std::to_string(same_noise ? 0.3 : 0.2 + 0.05 * c);
    const std::vector<double> noise = geometry::RigCentroidNoise(rig, 0.1);
    std::mt19937 rng(21);
    std::vector<std::vector<int>> truth_blob;
    const FrameSet fs = testing::ProjectFrame(rig, testing::RandomPoints(rng, 30, 0.1), 0.1, rng, &truth_blob);
    Reconstructor reconstructor(CorrespondenceOptions(), rig);
    const std::vector<Marker3D> markers = reconstructor.Reconstruct(fs);
    ASSERT_GE(markers.size(), 25u);
    for (const Marker3D& m : markers) {
      std::vector<const Camera*> cameras;
      std::vector<double> sigma;
      for (const Observation& o : m.observations) {
        cameras.push_back(&rig.cameras[o.camera]);
        sigma.push_back(noise[o.camera]);
      }
      const auto expected = geometry::PointCovariance(cameras, sigma, m.position);
      ASSERT_TRUE(expected);
      EXPECT_LT((m.covariance - *expected).norm(), 1e-9 * expected->norm()) << same_noise;
    }
  }
}

// Per-marker uncertainty (issue 19, item 1) on rendered, detected markers: each camera's centroid
// noise is measured against the renderer's truth on clean blobs (what a wand calibration's residuals
// estimate, written as the rig's wand_rms_px), then markers of other frames are reconstructed and the
// squared Mahalanobis distances of their errors under their covariances must follow χ² with 3 degrees
// of freedom: 95 % inside the 95 % ellipsoid (7.815), within 93–97 %.
namespace uncertainty {

std::vector<std::optional<Eigen::Vector3d>> RandomMarkers(std::mt19937* rng, int count) {
  std::uniform_real_distribution<double> xy(-1.4, 1.4), z(0.2, 1.8);
  std::vector<std::optional<Eigen::Vector3d>> markers;
  while (static_cast<int>(markers.size()) < count) {
    const Eigen::Vector3d p(xy(*rng), xy(*rng), z(*rng));
    bool apart = true;
    for (const auto& q : markers) apart = apart && (*q - p).norm() > 0.2;
    if (apart) markers.push_back(p);
  }
  return markers;
}

struct RenderedFrame {
  FrameSet frame;
  std::vector<std::optional<Eigen::Vector3d>> truth;
  std::vector<std::vector<synthetic::MarkerTruth2D>> truth_2d;  // per camera, per marker
};

RenderedFrame Render(synthetic::FrameRenderer* renderer,
                     capture::BlobDetector* detector,
                     int64_t index,
                     std::mt19937* rng) {
  RenderedFrame out;
  out.truth = RandomMarkers(rng, 6);
  out.frame.index = index;
  const int cameras = renderer->rig().NumCameras();
  out.frame.cameras.resize(cameras);
  out.truth_2d.resize(cameras);
  Image8 image;
  for (int c = 0; c < cameras; ++c) {
    renderer->Render(c, index, out.truth, &image, &out.truth_2d[c]);
    CameraObservation& o = out.frame.cameras[c];
    o.camera = c;
    o.frame_id = index;
    o.present = true;
    o.blobs = detector->Detect(image.View());
  }
  return out;
}

// Each camera's centroid noise per axis against the truth, over clean blobs matched within 1.5 px.
std::vector<double> MeasuredNoise(const std::vector<RenderedFrame>& frames, int cameras) {
  std::vector<double> sq(cameras, 0.0);
  std::vector<int> n(cameras, 0);
  for (const RenderedFrame& f : frames) {
    for (int c = 0; c < cameras; ++c) {
      for (const synthetic::MarkerTruth2D& t : f.truth_2d[c]) {
        if (!t.Visible()) continue;
        for (const Blob2D& b : f.frame.cameras[c].blobs.blobs) {
          const Eigen::Vector2d e = Eigen::Vector2d(b.x, b.y) - t.pixel;
          if (e.norm() > 1.5 || (b.flags & (Blob2D::kSplit | Blob2D::kTouchesBorder))) continue;
          sq[c] += e.squaredNorm();
          n[c] += 2;
        }
      }
    }
  }
  std::vector<double> sigma(cameras, 0.0);
  for (int c = 0; c < cameras; ++c) sigma[c] = n[c] > 0 ? std::sqrt(sq[c] / n[c]) : 0.0;
  return sigma;
}

struct Coverage {
  int markers = 0;
  double inside = 0.0;   // share with d² below the 95 % quantile of χ²(3)
  double mean_d2 = 0.0;  // 3 for a right covariance
};

Coverage Measure(const Rig& rig, const std::vector<RenderedFrame>& frames) {
  Reconstructor reconstructor(CorrespondenceOptions(), rig);
  Coverage out;
  int inside = 0;
  double sum = 0.0;
  for (const RenderedFrame& f : frames) {
    for (const Marker3D& m : reconstructor.Reconstruct(f.frame)) {
      const Eigen::Vector3d* truth = nullptr;
      for (const auto& t : f.truth)
        if ((*t - m.position).norm() < 0.005) truth = &*t;
      if (!truth) continue;
      const double d2 = PositionCovariance::From(m.covariance).Mahalanobis2(m.position - *truth);
      if (d2 < 0.0) continue;
      ++out.markers;
      inside += d2 < 7.8147 ? 1 : 0;
      sum += d2;
    }
  }
  out.inside = out.markers ? static_cast<double>(inside) / out.markers : 0.0;
  out.mean_d2 = out.markers ? sum / out.markers : 0.0;
  return out;
}

TEST(CorrespondenceUncertainty, RenderedMarkersFollowChiSquaredWithThreeDof) {
  synthetic::RingLayoutOptions layout;
  layout.num_cameras = 4;
  Rig rig = synthetic::MakeRingRig(layout);
  synthetic::RenderTruthOptions truth;
  synthetic::RenderNoiseOptions sensor;
  sensor.read_noise = 6.0;
  synthetic::FrameRenderer renderer(truth, sensor, rig);
  capture::BlobDetector detector{capture::BlobDetectorOptions()};
  std::mt19937 rng(19);
  std::vector<RenderedFrame> calibration, take;
  for (int f = 0; f < 60; ++f) calibration.push_back(Render(&renderer, &detector, f, &rng));
  for (int f = 0; f < 220; ++f) take.push_back(Render(&renderer, &detector, 1000 + f, &rng));
  const std::vector<double> sigma = MeasuredNoise(calibration, rig.NumCameras());
  for (int c = 0; c < rig.NumCameras(); ++c) {
    ASSERT_GT(sigma[c], 0.0) << "camera " << c;
    rig.cameras[c].extra["wand_rms_px"] = std::to_string(std::sqrt(2.0) * sigma[c]);
  }
  const Coverage right = Measure(rig, take);
  std::printf("rendered: %d markers, %.1f %% inside the 95 %% ellipsoid, mean d² %.2f (3 expected); noise %.3f px\n",
              right.markers,
              100.0 * right.inside,
              right.mean_d2,
              sigma[0]);
  ASSERT_GT(right.markers, 1000);
  EXPECT_GE(right.inside, 0.93);
  EXPECT_LE(right.inside, 0.97);
  // The check has teeth: the noise stated twice too large puts nearly every error inside.
  for (int c = 0; c < rig.NumCameras(); ++c)
    rig.cameras[c].extra["wand_rms_px"] = std::to_string(2.0 * std::sqrt(2.0) * sigma[c]);
  EXPECT_GT(Measure(rig, take).inside, 0.99);
}

}  // namespace uncertainty

}  // namespace
}  // namespace glint::reconstruct
