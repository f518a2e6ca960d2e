// The board calibration's own uncertainty (board_rig.h with bundle_covariance.h): each camera's
// calibration error against the truth, in the held root camera's gauge, under the covariance the
// calibration wrote into the rig, pooled over independent calibrations. Projected corners with
// Gaussian noise must follow χ² with the covariance's degrees of freedom; rendered takes
// (capture/synthetic/sheet_renderer.h, the renderer of `glint synth --scene board`, corners found by
// DetectBoard) are measured and printed.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "calibration/board.h"
#include "calibration/board_rig.h"
#include "calibration/bundle_covariance.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/sheet_recording.h"
#include "capture/synthetic/sheet_renderer.h"
#include "core/rig_covariance.h"
#include "tests/calibration/calibration_error.h"

namespace glint::calibration {
namespace {

using testing::CalibrationError;

// The camera whose frame is the world frame (held by the bundle adjustment): no tree edge reaches it.
int RootOf(const BoardRigResult& r) {
  for (int c = 0; c < r.rig.NumCameras(); ++c)
    if (std::none_of(r.tree.begin(), r.tree.end(), [c](const std::pair<int, int>& e) { return e.second == c; }))
      return c;
  return 0;
}

// d² of every camera but the root against its covariance, in the root's gauge.
struct Coverage {
  int n = 0, inside = 0;
  double sum = 0.0;
  void Add(const BoardRigResult& r, const Rig& truth, double chi2_95) {
    const int root = RootOf(r);
    const Rig rig = InGaugeOf(r.rig, truth, root);
    for (int c = 0; c < truth.NumCameras(); ++c) {
      if (c == root) continue;
      const auto cov = GetCalibrationCovariance(rig.cameras[c]);
      ASSERT_TRUE(cov.has_value()) << "camera " << c << " has no calibration_covariance";
      const Eigen::VectorXd d = CalibrationError(rig.cameras[c], truth.cameras[c], *cov);
      const double d2 = d.dot(cov->matrix.ldlt().solve(d));
      ++n;
      inside += d2 < chi2_95 ? 1 : 0;
      sum += d2;
    }
  }
  double Fraction() const { return n ? static_cast<double>(inside) / n : 0.0; }
  double Mean() const { return n ? sum / n : 0.0; }
};

constexpr double kChi2Twelve95 = 21.026;  // 95 % quantile of χ² with 12 degrees of freedom (pose + 6 intrinsics)

synthetic::RingLayoutOptions SmallRing() {
  synthetic::RingLayoutOptions ring;
  ring.width = 640;
  ring.height = 512;
  ring.focal_length = 550;
  ring.k1 = -0.05;
  return ring;
}

// Projected corners of the board carried as `glint synth --scene board` carries it, Gaussian noise.
std::vector<BoardRigCamera> ProjectedTake(const Rig& truth,
                                          const BoardSpec& board,
                                          const synthetic::Sheet& sheet,
                                          int frames,
                                          double noise_px,
                                          unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  synthetic::SheetTakeOptions take;
  take.frames = frames;
  std::vector<BoardRigCamera> cameras;
  for (const Camera& cam : truth.cameras) {
    BoardRigCamera c;
    c.name = cam.name;
    c.intrinsics = cam.intrinsics;
    c.views.camera = cam.name;
    c.views.width = cam.intrinsics.width;
    c.views.height = cam.intrinsics.height;
    c.views.frames_read = frames;
    for (int k = 0; k < frames; ++k) {
      // The board frame in the sheet: DrawBoard's print is the board at 40 texels per square.
      const Pose world_from_board = synthetic::SheetPoseAt(take, sheet, k);
      BoardDetection d;
      d.frame = k;
      for (int id = 0; id < board.NumCorners(); ++id) {
        Eigen::Vector2d px;
        if (!Project(cam, world_from_board * board.CornerInBoard(id), &px)) continue;
        if (px.x() < 0 || px.y() < 0 || px.x() > cam.intrinsics.width - 1 || px.y() > cam.intrinsics.height - 1)
          continue;
        d.ids.push_back(id);
        d.image_points.push_back(px + Eigen::Vector2d(noise(rng), noise(rng)));
      }
      if (d.ids.size() >= 6) c.views.views.push_back(d);
    }
    cameras.push_back(std::move(c));
  }
  return cameras;
}

synthetic::Sheet BoardSheet(const BoardSpec& board) {
  synthetic::Sheet sheet;
  sheet.front = sheet.back = DrawBoard(board, 40);
  sheet.texel_size = board.square / 40;
  return sheet;
}

TEST(BoardCovariance, ProjectedBoardCalibrationErrorsFollowChiSquared) {
  const Rig truth = synthetic::MakeRingRig(SmallRing());
  const BoardSpec board = ParseBoardSpec("charuco:4x5:0.2:0.75:DICT_4X4_50");
  const synthetic::Sheet sheet = BoardSheet(board);
  Coverage cov;
  double seconds = 0.0;
  // 16 calibrations of 60 frames: the three cameras of one calibration err together, so fewer or
  // shorter takes spread widely (10 of 30 frames: mean d² 14.8; 60 of 30 frames: 12.15).
  constexpr int kCalibrations = 16;
  const BoardRigOptions options;
  for (unsigned seed = 1; seed <= kCalibrations; ++seed) {
    const BoardRigResult r = CalibrateBoardRig(options, board, ProjectedTake(truth, board, sheet, 60, 0.2, seed));
    ASSERT_TRUE(r.covariance.usable) << r.covariance.message;
    seconds += r.covariance.seconds;
    for (double sigma : r.covariance.noise_px) EXPECT_NEAR(sigma, 0.2, 0.03);  // the corners' noise, per axis
    cov.Add(r, truth, kChi2Twelve95);
  }
  std::printf(
      "projected board takes: %d camera calibrations, %.1f %% inside the 95 %% ellipsoid, mean d² %.2f (12 "
      "expected); covariance %.3f s per calibration\n",
      cov.n,
      100.0 * cov.Fraction(),
      cov.Mean(),
      seconds / kCalibrations);
  EXPECT_GT(cov.Mean(), 10.0);
  EXPECT_LT(cov.Mean(), 14.5);
  EXPECT_GE(cov.Fraction(), 0.88);
}

// The detected corners' error against the truth (the renderer's sheet pose; the print's board frame
// is offset by one square from the sheet's, calibration/board.h's DrawBoard), for views of the front
// and views found mirrored (the board seen through from behind): RMS and mean per axis, pixels.
struct CornerErrors {
  double sq[2] = {0, 0};
  Eigen::Vector2d sum[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  int n[2] = {0, 0};
  void Add(const CornerErrors& o) {
    for (int k = 0; k < 2; ++k) sq[k] += o.sq[k], sum[k] += o.sum[k], n[k] += o.n[k];
  }
  double Rms(int k) const { return n[k] ? std::sqrt(sq[k] / (2 * n[k])) : 0.0; }
  // Per view, its mean y error (the same sign for both sides) against the size of a texel of the print
  // in the image (px): an offset of the detector is constant in pixels, one of the print scales with it.
  double st = 0, se = 0, stt = 0, ste = 0;
  int views = 0;
  void AddView(double texel_px, double mean_error_y) {
    st += texel_px, se += mean_error_y, stt += texel_px * texel_px, ste += texel_px * mean_error_y;
    ++views;
  }
  void AddFit(const CornerErrors& o) { st += o.st, se += o.se, stt += o.stt, ste += o.ste, views += o.views; }
  // (a, b) of mean_error_y = a + b texel_px, least squares over the views.
  std::pair<double, double> Fit() const {
    const double b = (views * ste - st * se) / (views * stt - st * st);
    return {(se - b * st) / views, b};
  }
};

// Renders and detects one take (the sheet's noise from `seed`, the board's path shifted by `phase`
// frames so that the takes differ in motion too). Two threads, one camera each at a time.
std::vector<BoardRigCamera> RenderedTake(const Rig& truth,
                                         const BoardSpec& board,
                                         const synthetic::Sheet& sheet,
                                         int frames,
                                         int phase,
                                         uint64_t seed,
                                         CornerErrors* errors) {
  synthetic::SheetTakeOptions take;
  take.frames = frames + phase;
  take.render.samples = 1;  // the corners are as well found as with 2 (0.28 against 0.27 px RMS), 4x faster
  take.render.seed = seed;
  const int N = truth.NumCameras();
  std::vector<BoardRigCamera> cameras(N);
  std::vector<CornerErrors> camera_errors(N);
  const Eigen::Vector3d margin(board.square, board.square, 0.0);
  const auto work = [&](int c) {
    BoardRigCamera& cam = cameras[c];
    cam.name = truth.cameras[c].name;
    cam.intrinsics = truth.cameras[c].intrinsics;
    cam.views.camera = cam.name;
    cam.views.width = cam.intrinsics->width;
    cam.views.height = cam.intrinsics->height;
    bool mirrored_first = false;
    Image8 image;
    synthetic::Sheet moved = sheet;
    for (int k = 0; k < frames; ++k) {
      moved.world_from_sheet = synthetic::SheetPoseAt(take, sheet, k + phase);
      synthetic::RenderSheet(take.render, truth.cameras[c], c, k, moved, &image);
      ++cam.views.frames_read;
      auto det = DetectBoard(BoardDetectionOptions(), board, image.View(), &mirrored_first);
      if (!det) continue;
      det->frame = k;
      double view_sum_y = 0.0;
      int view_n = 0;
      for (size_t i = 0; i < det->ids.size(); ++i) {
        Eigen::Vector2d px;
        if (!Project(truth.cameras[c], moved.world_from_sheet * (board.CornerInBoard(det->ids[i]) + margin), &px))
          continue;
        const Eigen::Vector2d e = det->image_points[i] - px;
        camera_errors[c].sq[det->mirrored] += e.squaredNorm();
        camera_errors[c].sum[det->mirrored] += e;
        ++camera_errors[c].n[det->mirrored];
        view_sum_y += e.y(), ++view_n;
      }
      Eigen::Vector2d a, b;  // one texel along the sheet's y at the board's centre, in the image
      const Eigen::Vector3d centre = margin + board.CornerInBoard(board.NumCorners() / 2);
      if (view_n && Project(truth.cameras[c], moved.world_from_sheet * centre, &a) &&
          Project(truth.cameras[c], moved.world_from_sheet * (centre + Eigen::Vector3d(0, sheet.texel_size, 0)), &b))
        camera_errors[c].AddView((b - a).norm(), view_sum_y / view_n);
      cam.views.mirrored_views += det->mirrored;
      cam.views.views.push_back(std::move(*det));
    }
  };
  for (int c = 0; c < N; c += 2) {
    std::thread other(work, c);
    if (c + 1 < N) work(c + 1);
    other.join();
  }
  for (const CornerErrors& e : camera_errors) errors->Add(e), errors->AddFit(e);
  return cameras;
}

// The take without the views found mirrored.
std::vector<BoardRigCamera> FrontViews(std::vector<BoardRigCamera> cameras) {
  for (BoardRigCamera& cam : cameras) {
    auto& v = cam.views.views;
    v.erase(std::remove_if(v.begin(), v.end(), [](const BoardDetection& d) { return d.mirrored; }), v.end());
    cam.views.mirrored_views = 0;
  }
  return cameras;
}

// Rendered takes (the renderer of `glint synth --scene board`, corners found by DetectBoard), pooled
// over takes: measured and printed (docs/accuracy.md), the covariance asserted present and usable on
// every camera. The corners' error is not the Gaussian noise the covariance assumes: it is printed
// against the truth, for the front and for the mirrored views.
TEST(BoardCovariance, RenderedBoardTakesAreMeasured) {
  const Rig truth = synthetic::MakeRingRig(SmallRing());
  const BoardSpec board = ParseBoardSpec("charuco:4x5:0.2:0.75:DICT_4X4_50");
  const synthetic::Sheet sheet = BoardSheet(board);
  Coverage all, front;
  CornerErrors corners;
  constexpr int kTakes = 2, kFrames = 16;
  for (int t = 0; t < kTakes; ++t) {
    const std::vector<BoardRigCamera> take = RenderedTake(truth, board, sheet, kFrames, 3 * t, 11 + t, &corners);
    for (const bool front_only : {false, true}) {
      const BoardRigResult r = CalibrateBoardRig(BoardRigOptions(), board, front_only ? FrontViews(take) : take);
      ASSERT_TRUE(r.covariance.usable) << r.covariance.message;
      std::printf(
          "rendered take %d, %s: RMS %.3f px, noise per axis", t, front_only ? "front views" : "all views", r.rms_px);
      for (double sigma : r.covariance.noise_px) {
        std::printf(" %.3f", sigma);
        EXPECT_TRUE(std::isfinite(sigma) && sigma > 0.0);
      }
      std::printf(" px\n");
      (front_only ? front : all).Add(r, truth, kChi2Twelve95);
    }
  }
  for (int k = 0; k < 2; ++k)
    std::printf("corners of %s views against the truth: %d, RMS %.3f px per axis, mean (%+.3f, %+.3f) px\n",
                k ? "mirrored" : "front",
                corners.n[k],
                corners.Rms(k),
                corners.n[k] ? corners.sum[k].x() / corners.n[k] : 0.0,
                corners.n[k] ? corners.sum[k].y() / corners.n[k] : 0.0);
  const auto [offset_px, per_texel] = corners.Fit();
  std::printf("per view, mean y error = %+.3f px %+.3f x (a texel of the print in px), %d views\n",
              offset_px,
              per_texel,
              corners.views);
  for (const auto& [label, cov] : {std::make_pair("all views", &all), std::make_pair("front views only", &front)})
    std::printf(
        "rendered board takes, %s: %d camera calibrations, %.1f %% inside the 95 %% ellipsoid, mean d² %.2f "
        "(12 expected)\n",
        label,
        cov->n,
        100.0 * cov->Fraction(),
        cov->Mean());
  EXPECT_EQ(all.n, kTakes * (truth.NumCameras() - 1));
}

}  // namespace
}  // namespace glint::calibration
