#include "reconstruct/pipeline.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <random>

#include <gtest/gtest.h>

#include "capture/blobs/blob_detector.h"
#include "capture/image_io.h"
#include "capture/synthetic/observations.h"
#include "capture/synthetic/recording_writer.h"
#include "capture/synthetic/renderer.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/scenes.h"
#include "capture/synthetic/sequence.h"
#include "core/error.h"
#include "core/recording.h"
#include "core/trc.h"
#include "predict/method.h"
#include "predict/offline.h"
#include "reconstruct/trajectory_comparison.h"
#include "test_scene.h"
#include "tests/test_data.h"
#include "uncertainty_take.h"

namespace glint::reconstruct {
namespace {

using Eigen::Vector3d;

// The markers move together (one translation, up to 1.2 m/s): the one hidden for 30 frames, longer
// than TrackerOptions::reacquire_max_coast_frames, is re-acquired where its neighbours' distances put
// it. (Markers that each move their own way give no such evidence; one hidden that long comes back
// under a new ID.)
TEST(Pipeline, SequenceKeepsIdsThroughAnOcclusion) {
  const Rig rig = testing::TestRig(6);
  ASSERT_LT(PipelineOptions().tracker.reacquire_max_coast_frames, 30);
  SequenceReconstructor seq(PipelineOptions(), rig);
  std::mt19937 rng(51);
  const auto base = testing::RandomPoints(rng, 30, 0.08);
  const int frames = 120;
  for (int f = 0; f < frames; ++f) {
    std::vector<Vector3d> pts;
    for (size_t k = 0; k < base.size(); ++k)
      pts.push_back(base[k] + 0.2 * Vector3d(std::sin(0.05 * f), std::cos(0.04 * f), 0.0));
    std::vector<std::vector<int>> tb;
    // Marker 3 is hidden from every camera for frames 40..69.
    const FrameSet fs =
        testing::ProjectFrame(rig, pts, 0.1, rng, &tb, [&](int, int k) { return k == 3 && f >= 40 && f < 70; });
    seq.Push(fs);
  }
  PipelineSummary summary;
  const Trajectories t = seq.Finish(120.0, &summary);
  EXPECT_EQ(t.NumMarkers(), 30);
  EXPECT_EQ(summary.frames, frames);
  int with_gap = 0;
  for (int m = 0; m < t.NumMarkers(); ++m) {
    int missing = 0;
    for (int f = 0; f < frames; ++f) missing += t.Valid(f, m) ? 0 : 1;
    if (missing == 30)
      ++with_gap;
    else
      EXPECT_EQ(missing, 0);
  }
  EXPECT_EQ(with_gap, 1);
  EXPECT_GT(summary.mean_residual_px, 0.0);
  EXPECT_LT(summary.mean_residual_px, 0.3);
}

// A marker moving with the others and hidden for 150 frames, longer than the tracker coasts, comes
// back under a new ID; Finish joins the two pieces (one trajectory, the gap missing), or, with the join
// off, leaves two.
TEST(Pipeline, FinishJoinsTheTrackOfAMarkerHiddenLongerThanTheTrackerCoasts) {
  const Rig rig = testing::TestRig(6);
  const int frames = 400, begin = 150, end = 300;
  ASSERT_GT(end - begin, PipelineOptions().tracker.max_coast_frames);
  for (const bool join : {true, false}) {
    PipelineOptions options;
    options.track_join.enabled = join;
    SequenceReconstructor seq(options, rig);
    std::mt19937 rng(53);
    const auto base = testing::RandomPoints(rng, 12, 0.08);
    Vector3d mean = Vector3d::Zero();
    for (const Vector3d& p : base) mean += p / static_cast<double>(base.size());
    for (int f = 0; f < frames; ++f) {
      // One rigid body: turning about z by up to 0.8 rad and drifting.
      const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.002 * f, Vector3d::UnitZ()).toRotationMatrix();
      std::vector<Vector3d> pts;
      for (const Vector3d& p : base)
        pts.push_back(mean + turn * (p - mean) + 0.1 * Vector3d(std::sin(0.01 * f), std::cos(0.013 * f) - 1.0, 0.0));
      std::vector<std::vector<int>> tb;
      seq.Push(
          testing::ProjectFrame(rig, pts, 0.1, rng, &tb, [&](int, int k) { return k == 3 && f >= begin && f < end; }));
    }
    PipelineSummary summary;
    const Trajectories t = seq.Finish(120.0, &summary);
    EXPECT_EQ(t.NumMarkers(), join ? 12 : 13) << (join ? "joined" : "not joined");
    EXPECT_EQ(summary.tracks_joined, join ? 1 : 0);
    int with_gap = 0;
    for (int m = 0; m < t.NumMarkers(); ++m) {
      int missing = 0;
      for (int f = 0; f < frames; ++f) missing += t.Valid(f, m) ? 0 : 1;
      with_gap += missing == end - begin ? 1 : 0;
    }
    EXPECT_EQ(with_gap, join ? 1 : 0);
  }
}

// Truth trajectory index for each output column: the truth marker nearest on average.
std::vector<int> MatchColumns(const Trajectories& out, const Trajectories& truth) {
  std::vector<int> match(out.NumMarkers(), -1);
  for (int m = 0; m < out.NumMarkers(); ++m) {
    double best = 1e9;
    for (int k = 0; k < truth.NumMarkers(); ++k) {
      double sum = 0.0;
      int n = 0;
      for (int f = 0; f < out.NumFrames() && f < truth.NumFrames(); ++f) {
        if (out.At(f, m).provenance != Provenance::kMeasured) continue;
        sum += (out.At(f, m).position - truth.At(f, k).position).norm();
        ++n;
      }
      if (n > 0 && sum / n < best) {
        best = sum / n;
        match[m] = k;
      }
    }
  }
  return match;
}

class EndToEnd : public ::testing::Test {
 protected:
  // Rendered once for the suite (the last test removes two images).
  static void SetUpTestSuite() {
    folder_ = (std::filesystem::temp_directory_path() / ("glint_recon_e2e_" + std::to_string(::getpid()))).string();
    std::filesystem::remove_all(folder_);
    rig_ = testing::SmallImageRig();
    synthetic::SceneOptions so;
    so.duration = 1.6;
    scene_ = synthetic::MakeScene("walker", so);  // the left ankle is hidden 0.8-1.2 s
    synthetic::SequenceOptions seq;
    seq.rate_hz = 120;
    seq.threads = 2;
    synthetic::RenderNoiseOptions noise;
    noise.seed = 7;
    synthetic::WriteSyntheticRecording(
        folder_, scene_, rig_, seq, synthetic::TruthForScene(scene_, seq.rate_hz), noise);
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(folder_); }

  static std::string folder_;
  static Rig rig_;
  static synthetic::Scene scene_;
};

std::string EndToEnd::folder_;
Rig EndToEnd::rig_;
synthetic::Scene EndToEnd::scene_;

TEST_F(EndToEnd, RenderDetectReconstructTrackFill) {
  PipelineOptions options;
  options.blobs.threads = 2;
  PipelineSummary summary;
  const Trajectories out = ReconstructRecording(options, rig_, folder_, &summary);
  const Trajectories truth = ReadTrajectories(folder_ + "/truth/truth.csv");
  ASSERT_EQ(out.NumFrames(), truth.NumFrames());
  EXPECT_NEAR(out.Rate(), 120.0, 1e-6);
  // One trajectory per marker: the hidden ankle keeps its ID through the gap.
  ASSERT_EQ(out.NumMarkers(), truth.NumMarkers());
  const std::vector<int> match = MatchColumns(out, truth);
  std::vector<int> sorted = match;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::unique(sorted.begin(), sorted.end()), sorted.end()) << "two trajectories follow one marker";
  double sq = 0.0, worst = 0.0;
  int64_t n = 0, missing = 0;
  for (int m = 0; m < out.NumMarkers(); ++m) {
    for (int f = 0; f < out.NumFrames(); ++f) {
      if (!out.Valid(f, m)) {
        ++missing;
        continue;
      }
      const double e = (out.At(f, m).position - truth.At(f, match[m]).position).norm();
      sq += e * e;
      worst = std::max(worst, e);
      ++n;
    }
  }
  const double rmse = std::sqrt(sq / n);
  EXPECT_LT(rmse, 0.001) << "RMSE " << rmse * 1000 << " mm";
  EXPECT_LT(worst, 0.005) << "no sample of a wrong marker (ID swap)";
  // The hidden stretch (0.4 s = 48 frames) is the only gap of any size.
  EXPECT_GE(missing, 40);
  EXPECT_LE(missing, 70);
  EXPECT_EQ(summary.markers, 7);

  // Fill with the prediction stage and compare the gap with the truth.
  const Trajectories filled = predict::FillWithMethod(predict::kBestOffline, out);
  EXPECT_EQ(filled.Count(Provenance::kMissing), 0);
  double gap_sq = 0.0;
  int gap_n = 0;
  for (int m = 0; m < out.NumMarkers(); ++m)
    for (int f = 0; f < out.NumFrames(); ++f)
      if (!out.Valid(f, m)) {
        gap_sq += (filled.At(f, m).position - truth.At(f, match[m]).position).squaredNorm();
        ++gap_n;
      }
  const double gap_rmse = std::sqrt(gap_sq / std::max(gap_n, 1));
  EXPECT_LT(gap_rmse, 0.05) << "gap RMSE " << gap_rmse * 1000 << " mm";
  std::printf("end to end: %d markers, RMSE %.3f mm, worst %.3f mm, %lld missing filled with RMSE %.1f mm, %.3f px\n",
              out.NumMarkers(),
              rmse * 1000,
              worst * 1000,
              static_cast<long long>(missing),
              gap_rmse * 1000,
              summary.mean_residual_px);
}

TEST_F(EndToEnd, RecordedBlobsAreUsedInsteadOfDetectingAgain) {
  // A copy of the recording with its blobs written beside the images, as glint detect does.
  const std::string copy = folder_ + "_blobs";
  std::filesystem::remove_all(copy);
  std::filesystem::copy(folder_, copy, std::filesystem::copy_options::recursive);
  PipelineOptions options;
  options.blobs.threads = 2;
  {
    const RecordingIndex index = ReadRecordingIndex(copy);
    BlobsCsvWriter writer(copy + "/" + kRecordingBlobsFile);
    capture::BlobDetector detector(options.blobs.detector);
    for (const auto& cam : index.cameras)
      for (int64_t f : cam.frames)
        writer.Write(
            cam.name,
            f,
            detector.Detect(capture::ReadGrayImage(FrameImagePath(copy, cam.name, f, cam.extension)).image8.View()));
  }
  PipelineSummary detected_summary, recorded_summary;
  options.blobs.use_recorded = false;
  const Trajectories detected = ReconstructRecording(options, rig_, copy, &detected_summary);
  // Spoil one image: detecting again now fails, the recorded blobs do not need it.
  std::ofstream(FrameImagePath(copy, rig_.cameras[0].name, 10), std::ios::binary | std::ios::trunc) << "not a png";
  EXPECT_THROW(ReconstructRecording(options, rig_, copy, &detected_summary), Error);
  options.blobs.use_recorded = true;
  const Trajectories recorded = ReconstructRecording(options, rig_, copy, &recorded_summary);
  std::filesystem::remove_all(copy);
  ASSERT_EQ(recorded.NumMarkers(), detected.NumMarkers());
  ASSERT_EQ(recorded.NumFrames(), detected.NumFrames());
  int compared = 0;
  for (int f = 0; f < detected.NumFrames(); ++f)
    for (int m = 0; m < detected.NumMarkers(); ++m) {
      if (!detected.Valid(f, m) || detected.At(f, m).provenance != Provenance::kMeasured) continue;
      ASSERT_TRUE(recorded.Valid(f, m)) << "frame " << f << " marker " << m;
      // blobs.csv keeps centroids to 1e-6 px.
      EXPECT_LT((recorded.At(f, m).position - detected.At(f, m).position).norm(), 1e-6);
      ++compared;
    }
  EXPECT_GT(compared, 1000);
}

TEST_F(EndToEnd, RigThatDoesNotMatchTheRecordingIsAClearError) {
  Rig renamed = rig_;
  renamed.cameras[2].name = "camX";
  try {
    ReconstructRecording(PipelineOptions(), renamed, folder_, nullptr);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("camX"), std::string::npos) << e.what();
  }
  Rig resized = rig_;
  resized.cameras[1].intrinsics.width = 1280;
  try {
    ReconstructRecording(PipelineOptions(), resized, folder_, nullptr);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cam1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("640x512"), std::string::npos) << e.what();
  }
}

TEST_F(EndToEnd, MissingFramesOfOneCameraAreSurvived) {
  std::filesystem::remove(FrameImagePath(folder_, "cam3", 10));
  std::filesystem::remove(FrameImagePath(folder_, "cam3", 11));
  PipelineOptions options;
  options.blobs.threads = 2;
  PipelineSummary summary;
  const Trajectories out = ReconstructRecording(options, rig_, folder_, &summary);
  EXPECT_EQ(out.NumMarkers(), 7);
  ASSERT_EQ(summary.per_camera.size(), 4u);
  EXPECT_EQ(summary.per_camera[3].frames_missing, 2);
  ASSERT_FALSE(summary.warnings.empty());
  EXPECT_NE(summary.warnings[0].find("cam3"), std::string::npos);
}

TEST_F(EndToEnd, MiscalibratedCameraIsExcludedFromEveryFrame) {
  // cam1 turned by 1 degree about its optical axis' neighbour: about 10 px at f = 550 px.
  Rig wrong = rig_;
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(M_PI / 180.0, Vector3d(1.0, 0.2, 0.0).normalized()));
  wrong.cameras[1].cam_from_world = Pose(turn, Vector3d::Zero()) * rig_.cameras[1].cam_from_world;
  PipelineOptions options;
  options.blobs.threads = 2;
  PipelineSummary summary;
  const Trajectories out = ReconstructRecording(options, wrong, folder_, &summary);
  ASSERT_EQ(summary.excluded.size(), 1u);
  EXPECT_NE(summary.excluded[0].find("camera cam1 excluded"), std::string::npos) << summary.excluded[0];
  // The first pass judged the cameras: the main pass never used cam1.
  EXPECT_EQ(summary.per_camera[1].observations, 0);
  EXPECT_GT(summary.per_camera[0].observations, 0);
  EXPECT_TRUE(summary.per_camera[1].check.excluded);
  EXPECT_GT(summary.per_camera[1].check.offset_px, 3.0);
  EXPECT_EQ(out.NumMarkers(), 7);
  EXPECT_LT(summary.mean_residual_px, 0.1);
}

// Per-sample uncertainty through the whole offline pipeline (issue 19, item 1): a real full-body
// motion seen by an 8-camera ring with known centroid noise (blobs projected with Gaussian noise,
// capture/synthetic/observations.h; the rig's wand_rms_px states it), markers hidden from every camera
// for 0.1-0.5 s at random, reconstructed, tracked and filled (the best offline method). Measured samples: the
// squared Mahalanobis distances of the errors against the truth put 93-97 % inside the 95 %
// ellipsoid, not counting gross ones (d² > 1000: a sample of another marker, a ghost or a swapped
// identity, which no position covariance describes; fewer than 5 %).
// Filled samples are split by the gap of the reconstructed trajectory they are in (session 11,
// docs/accuracy.md):
//  - interior: measured on both sides, neither side gross: a fill of a gap; its σ follows the motion
//    before the gap (predict::MotionFactor, session 14). Those of the inserted gaps are asserted to be
//    covered at least 93 % (projected / rendered 97.6 % / 97.5 % here; 91.1 / 93.2, 97.9 / 98.3,
//    95.5 / 96.0 % at seeds 101, 203, 307; 97.8-99.9 % before the motion factor: the takes' slow
//    first 8 s against tables of faster motion);
//  - edge: the gap reaches the take's first or last frame: the tracker began the trajectory late or
//    ended it early (a track break; 99 % of the pipeline's own edge-gap samples have their marker
//    measured by another trajectory at that frame), and the fill extrapolates it from one side for up
//    to seconds, with neighbours ranked over the trajectory's short life; its σ has the deformation
//    of those neighbours as a floor (predict::SupportDeformation). Asserted 93-97 % (94.0 % / 96.1 %
//    here; 97.5 / 93.9, 96.0 / 95.7, 95.7 / 96.0 % at seeds 101, 203, 307; without the floor 78-80 %
//    here, 62-75 % there);
//  - identity: a side of the gap is a gross measured sample: the trajectory follows another marker
//    there, so the fill's error is not a fill error. Counted, left out.
// All filled samples that are not left out, pooled: asserted 93-97 % (95.5 % / 96.5 % here; 96.0 /
// 93.8, 95.8 / 95.7, 95.7 / 96.0 % at the other seeds; before the motion factor 97.6-97.8 % and
// 94.1-97.5 %, before the edge floor 84.9-88.4 % and 74.5-81.9 %). The pipeline's own interior gaps
// (101 samples rendered, 86.1 %) are printed, not asserted: tracking errors (docs/accuracy.md,
// session 15).
// The seed spread is sampling spread (session 17, docs/accuracy.md): a gap's samples are in or out
// together, and a run has 132-147 inserted interior gaps and 15-35 edge gaps. Runs drawn from the
// four seeds' pooled gaps (interior 95.6 % / 96.3 % covered) fall 92.3-98.0 % / 92.9-98.6 % in 95 %
// of draws (edge, pooled 96.1 % / 95.3 %: 90.6-99.2 % for 15-20 gaps), so the bands asserted here
// hold at the tests' seeds, not at every seed.

// The filled samples of a take by the gap they are in (above), of the inserted gaps and of the
// pipeline's own.
struct FilledCoverage {
  testing::CoverageCount interior, edge;
  int64_t identity = 0;
};

// True where a side of gap `g` of marker `m` is a gross measured sample against truth marker `t`.
bool GrossSide(const Trajectories& input, const Trajectories& truth, int m, int t, const predict::GapRun& g) {
  for (int f : {g.begin - 1, g.end}) {
    if (f < 0 || f >= input.NumFrames() || !truth.Valid(f, t)) continue;
    const Sample& s = input.At(f, m);
    if (s.covariance.Mahalanobis2(s.position - truth.At(f, t).position) > 1000.0) return true;
  }
  return false;
}

// The filled samples of `out` (the fill of `input`) against the truth, split by gap class into
// *inserted (the truth marker hidden at that frame) and *own.
void CountFilled(const Trajectories& input,
                 const Trajectories& out,
                 const Trajectories& truth,
                 const std::vector<int>& truth_of_marker,
                 const std::vector<std::vector<char>>& hidden,
                 FilledCoverage* inserted,
                 FilledCoverage* own) {
  for (int m = 0; m < out.NumMarkers(); ++m) {
    const int t = truth_of_marker[m];
    if (t < 0) continue;
    for (const predict::GapRun& g : predict::FindGaps(input, m)) {
      const bool identity = GrossSide(input, truth, m, t, g), edge = !(g.has_before && g.has_after);
      for (int f = g.begin; f < g.end; ++f) {
        const Sample& s = out.At(f, m);
        if (!s.Valid() || !truth.Valid(f, t)) continue;
        FilledCoverage* c = hidden[f][t] ? inserted : own;
        if (identity) {
          ++c->identity;
          continue;
        }
        (edge ? c->edge : c->interior).Add(s.covariance.Mahalanobis2(s.position - truth.At(f, t).position));
      }
    }
  }
}

// A take of `path`'s motion (8 s at 120 Hz) with 90 markers hidden for 0.1-0.5 s at random, seen
// through `observe`, reconstructed, filled (the best offline method), counted against the truth.
void TakeCoverage(const std::string& path,
                  uint32_t seed,
                  const testing::ObserveFn& observe,
                  testing::CoverageCount* measured,
                  FilledCoverage* inserted,
                  FilledCoverage* own) {
  const testing::HiddenTake take = testing::MakeHiddenTake(path, seed);
  const Trajectories& truth = take.truth;
  const std::vector<std::vector<char>>& hidden = take.hidden;
  std::vector<FrameSet> sets;
  const Rig rig = observe(seed, truth, hidden, &sets);
  SequenceReconstructor reconstructor(PipelineOptions(), rig);
  for (const FrameSet& set : sets) reconstructor.Push(set);
  PipelineSummary summary;
  const Trajectories input = reconstructor.Finish(120.0, &summary);
  const Trajectories out = predict::FillWithMethod(predict::kBestOffline, input);
  const TrajectoryComparison cmp = CompareTrajectories(out, truth);
  for (int m = 0; m < out.NumMarkers(); ++m) {
    const int t = cmp.truth_of_marker[m];
    if (t < 0) continue;
    for (int f = 0; f < out.NumFrames(); ++f) {
      const Sample& s = out.At(f, m);
      if (s.Valid() && s.provenance == Provenance::kMeasured && truth.Valid(f, t))
        measured->Add(s.covariance.Mahalanobis2(s.position - truth.At(f, t).position));
    }
  }
  CountFilled(input, out, truth, cmp.truth_of_marker, hidden, inserted, own);
}

void PrintFilled(const char* what, const FilledCoverage& c) {
  std::printf(
      "  filled, %s gaps: interior %.1f %% of %lld, edge (track breaks) %.1f %% of %lld, %lld left out "
      "(a side gross: identity)\n",
      what,
      100.0 * c.interior.Share(),
      static_cast<long long>(c.interior.samples),
      100.0 * c.edge.Share(),
      static_cast<long long>(c.edge.samples),
      static_cast<long long>(c.identity));
}

// Both 120 Hz motions through `observe` (seeds from first_seed): the measured samples' coverage
// and the inserted gaps' interior fills asserted, the rest printed.
void ExpectCoverage(const char* what, uint32_t first_seed, const testing::ObserveFn& observe) {
  testing::CoverageCount measured;
  FilledCoverage inserted, own;
  int takes = 0;
  for (const std::string& path : testing::CoverageMotions()) {
    TakeCoverage(path, first_seed + takes, observe, &measured, &inserted, &own);
    ++takes;
  }
  if (takes == 0) GTEST_SKIP() << "no 120 Hz recordings in " << testdata::DataDir();
  std::printf("%s: measured %.1f %% of %lld inside the 95 %% ellipsoid (%lld gross left out)\n",
              what,
              100.0 * measured.Share(),
              static_cast<long long>(measured.samples),
              static_cast<long long>(measured.gross));
  PrintFilled("inserted", inserted);
  PrintFilled("own", own);
  const testing::CoverageCount edge = testing::Pooled({&inserted.edge, &own.edge});
  const testing::CoverageCount filled = testing::Pooled({&inserted.interior, &inserted.edge, &own.interior, &own.edge});
  std::printf("  filled, edge gaps: %.1f %% of %lld; all: %.1f %% of %lld\n",
              100.0 * edge.Share(),
              static_cast<long long>(edge.samples),
              100.0 * filled.Share(),
              static_cast<long long>(filled.samples));
  EXPECT_GT(measured.samples, 10000);
  EXPECT_LT(measured.gross, measured.samples / 20);
  EXPECT_GE(measured.Share(), 0.93);
  EXPECT_LE(measured.Share(), 0.97);
  EXPECT_GT(inserted.interior.samples, 1000);
  EXPECT_LT(inserted.interior.gross, inserted.interior.samples / 100);
  EXPECT_GE(inserted.interior.Share(), 0.93);
  EXPECT_GT(inserted.edge.samples, 0);
  // Edge gaps with the deformation of their neighbours (predict::SupportDeformation) as the measured
  // samples; all filled samples at least 93 % (the interior ones are over-covered here).
  EXPECT_LT(edge.gross, edge.samples / 100);
  EXPECT_GE(edge.Share(), 0.93);
  EXPECT_LE(edge.Share(), 0.97);
  EXPECT_GE(filled.Share(), 0.93);
  EXPECT_LE(filled.Share(), 0.97);
}

TEST(PipelineUncertainty, MeasuredSamplesFollowChiSquared) { ExpectCoverage("projected", 19, testing::ProjectedTake); }

// The same through rendered images and the blob detector (issue 19 item 1: "on rendered recordings
// with known noise"), 6 cameras at 960x768.
TEST(PipelineUncertainty, RenderedMeasuredSamplesFollowChiSquared) {
  ExpectCoverage("rendered", 29, testing::RenderedTake);
}

}  // namespace
}  // namespace glint::reconstruct
