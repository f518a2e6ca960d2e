#include "reconstruct/camera_check.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"
#include "reconstruct/pipeline.h"
#include "test_scene.h"

namespace glint::reconstruct {
namespace {

using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;

// 35 markers moving smoothly; each (camera, marker) is hidden for stretches (occlusion) with about
// `hidden` of the frames, camera `crowded` (if >= 0) with twice that.
std::vector<FrameSet> MovingScene(
    const Rig& rig, int frames, double hidden, int crowded, uint32_t seed, std::vector<std::vector<Vector3d>>* truth) {
  std::mt19937 rng(seed);
  const auto base = testing::RandomPoints(rng, 35, 0.08);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int nc = rig.NumCameras();
  std::vector<std::vector<double>> phase(nc, std::vector<double>(base.size()));
  for (auto& row : phase)
    for (double& p : row) p = 2.0 * kPi * u(rng);
  std::vector<FrameSet> out;
  truth->clear();
  for (int f = 0; f < frames; ++f) {
    std::vector<Vector3d> pts;
    for (size_t k = 0; k < base.size(); ++k)
      pts.push_back(base[k] + 0.2 * Vector3d(std::sin(0.05 * f + k), std::cos(0.04 * f + 2.0 * k), 0.0));
    std::vector<std::vector<int>> tb;
    // Hidden where a slow per-(camera, marker) wave is low: stretches of about 25 frames.
    auto is_hidden = [&](int c, int k) {
      const double h = c == crowded ? 2.0 * hidden : hidden;
      return 0.5 + 0.5 * std::sin(0.12 * f + phase[c][k]) < h;
    };
    out.push_back(testing::ProjectFrame(rig, pts, 0.1, rng, &tb, is_hidden));
    truth->push_back(pts);
  }
  return out;
}

struct Score {
  int64_t correct = 0, ghosts = 0;
  double sq = 0.0;
  double Rmse() const { return correct ? std::sqrt(sq / correct) : 0.0; }
};

// Reconstructs `frames` with `rig`; scores frames from `from` on against the truth.
Score RunScored(const PipelineOptions& options,
                const Rig& rig,
                const std::vector<FrameSet>& frames,
                const std::vector<std::vector<Vector3d>>& truth,
                int from,
                PipelineSummary* summary) {
  SequenceReconstructor seq(options, rig);
  Score s;
  for (size_t f = 0; f < frames.size(); ++f) {
    const FrameResult& r = seq.Push(frames[f]);
    if (static_cast<int>(f) < from) continue;
    for (const Marker3D& m : r.markers) {
      double best = 1e9;
      for (const Vector3d& p : truth[f]) best = std::min(best, (m.position - p).norm());
      if (best < 0.003) {
        ++s.correct;
        s.sq += best * best;
      } else {
        ++s.ghosts;
      }
    }
  }
  seq.Finish(120.0, summary);
  return s;
}

Rig WithoutCamera(const Rig& rig, int camera) {
  Rig out = rig;
  out.cameras.erase(out.cameras.begin() + camera);
  return out;
}

std::vector<FrameSet> WithoutCamera(std::vector<FrameSet> frames, int camera) {
  for (FrameSet& fs : frames) {
    fs.cameras.erase(fs.cameras.begin() + camera);
    for (size_t c = 0; c < fs.cameras.size(); ++c) fs.cameras[c].camera = static_cast<int>(c);
  }
  return frames;
}

void ExpectExcludedAndAsGoodAsWithout(const Rig& truth_rig, const Rig& wrong_rig, int bad) {
  std::vector<std::vector<Vector3d>> truth;
  const auto frames = MovingScene(truth_rig, 200, 0.2, -1, 7, &truth);
  const int from = PipelineOptions().camera_check.frames;
  PipelineSummary with_check, good_only, without_check;
  const Score a = RunScored(PipelineOptions(), wrong_rig, frames, truth, from, &with_check);
  const Score g =
      RunScored(PipelineOptions(), WithoutCamera(truth_rig, bad), WithoutCamera(frames, bad), truth, from, &good_only);
  PipelineOptions off;
  off.camera_check.enabled = false;
  const Score n = RunScored(off, wrong_rig, frames, truth, from, &without_check);
  std::printf(
      "bad %s: with the check %lld correct, %lld ghosts, %.3f mm; good cameras only %lld, %lld, %.3f mm; "
      "without the check %lld, %lld, %.3f mm\n",
      truth_rig.cameras[bad].name.c_str(),
      static_cast<long long>(a.correct),
      static_cast<long long>(a.ghosts),
      1000 * a.Rmse(),
      static_cast<long long>(g.correct),
      static_cast<long long>(g.ghosts),
      1000 * g.Rmse(),
      static_cast<long long>(n.correct),
      static_cast<long long>(n.ghosts),
      1000 * n.Rmse());
  ASSERT_EQ(with_check.excluded.size(), 1u);
  EXPECT_NE(with_check.excluded[0].find("camera " + truth_rig.cameras[bad].name + " excluded"), std::string::npos)
      << with_check.excluded[0];
  EXPECT_NE(with_check.excluded[0].find(" px"), std::string::npos);
  for (int c = 0; c < truth_rig.NumCameras(); ++c)
    EXPECT_EQ(with_check.per_camera[c].check.excluded, c == bad) << truth_rig.cameras[c].name;
  EXPECT_GT(with_check.per_camera[bad].check.offset_px, 3.0);
  // After the check window the result is that of the good cameras alone.
  EXPECT_GE(a.correct, g.correct - g.correct / 200);
  EXPECT_LE(a.ghosts, g.ghosts + 2);
  EXPECT_LT(a.Rmse(), 1.05 * g.Rmse());
  EXPECT_TRUE(without_check.excluded.empty());
}

TEST(CameraCheck, CameraRotatedByOneDegreeIsExcluded) {
  const Rig truth = testing::TestRig(5);
  Rig wrong = truth;
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(kPi / 180.0, Vector3d(0.3, 1.0, 0.2).normalized()));
  wrong.cameras[2].cam_from_world = Pose(turn, Vector3d::Zero()) * truth.cameras[2].cam_from_world;
  ExpectExcludedAndAsGoodAsWithout(truth, wrong, 2);
}

TEST(CameraCheck, CameraShiftedByThreeCentimetresIsExcluded) {
  const Rig truth = testing::TestRig(6);
  Rig wrong = truth;
  // The centre moves by 3 cm sideways: t' = t - R delta.
  const Pose& p = truth.cameras[4].cam_from_world;
  wrong.cameras[4].cam_from_world = Pose(p.rotation, p.translation - p.RotationMatrix() * Vector3d(0.03, 0.0, 0.0));
  ExpectExcludedAndAsGoodAsWithout(truth, wrong, 4);
}

TEST(CameraCheck, GoodCamerasAreNeverExcluded) {
  for (int cameras : {4, 6, 8}) {
    for (double hidden : {0.1, 0.3}) {
      const Rig rig = testing::TestRig(cameras);
      std::vector<std::vector<Vector3d>> truth;
      // One camera sees much less than the others (twice the occlusion).
      const auto frames = MovingScene(rig, 90, hidden, 1, 11 + cameras, &truth);
      PipelineSummary summary;
      RunScored(PipelineOptions(), rig, frames, truth, 0, &summary);
      EXPECT_TRUE(summary.excluded.empty()) << cameras << " cameras: " << summary.excluded[0];
      for (const CameraSummary& c : summary.per_camera) {
        EXPECT_TRUE(c.check.judged) << c.name;
        EXPECT_FALSE(c.check.wrong) << cameras << " cameras, hidden " << hidden << ": " << c.check.message;
        EXPECT_LT(c.check.offset_px, 0.5) << c.name;
      }
    }
  }
}

TEST(CameraCheck, TwoWrongCamerasOfFourAreNotExcluded) {
  // Half of the rig disagrees with the other half: nothing says which half is right.
  const Rig truth = testing::TestRig(4);
  Rig wrong = truth;
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(kPi / 180.0, Vector3d::UnitY()));
  for (int c : {0, 1}) wrong.cameras[c].cam_from_world = Pose(turn, Vector3d::Zero()) * truth.cameras[c].cam_from_world;
  std::vector<std::vector<Vector3d>> points;
  const auto frames = MovingScene(truth, 90, 0.1, -1, 5, &points);
  PipelineSummary summary;
  RunScored(PipelineOptions(), wrong, frames, points, 0, &summary);
  EXPECT_TRUE(summary.excluded.empty());
}

TEST(CameraCheck, OptionsAreChecked) {
  CameraCheckOptions o;
  EXPECT_TRUE(o.Check().empty());
  o.frames = 0;
  EXPECT_NE(o.Check().find("frames"), std::string::npos);
  EXPECT_THROW(CameraCheck(o, testing::TestRig(4)), Error);
}

}  // namespace
}  // namespace glint::reconstruct
