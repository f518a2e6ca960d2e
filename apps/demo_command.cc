// glint demo: the whole pipeline on a synthetic scene, compared with the truth. A ring of 4 cameras
// films a 3-marker wand waved through the volume and an L-frame on the floor (rendered in memory);
// the rig is calibrated from their blobs knowing only the image size and a nominal focal length,
// the floor set from the L-frame; then a 7-marker walker (2 s at 120 Hz, the left ankle hidden for
// 0.4 s) is rendered to a recording folder, detected, reconstructed and tracked with the calibrated
// rig, its gaps filled by the best offline filler and written as C3D.

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <unistd.h>

#include "apps/commands.h"
#include "calibration/calibration_session.h"
#include "calibration/report.h"
#include "calibration/rig_comparison.h"
#include "capture/synthetic/recording_writer.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/scenes.h"
#include "capture/synthetic/sequence.h"
#include "core/c3d.h"
#include "core/error.h"
#include "core/rig.h"
#include "predict/method.h"
#include "predict/offline.h"
#include "reconstruct/pipeline.h"
#include "reconstruct/trajectory_comparison.h"

namespace glint::apps {
namespace {

namespace fs = std::filesystem;
using namespace glint::synthetic;

struct DemoArgs {
  std::string out;
  bool force = false;
  bool quiet = false;
  bool small = false;
  uint64_t seed = 1;
};

std::string MakeTempFolder() {
  std::string pattern = (fs::temp_directory_path() / "glint-demo-XXXXXX").string();
  std::vector<char> buf(pattern.begin(), pattern.end());
  buf.push_back('\0');
  if (!mkdtemp(buf.data())) throw Error(pattern + ": cannot create a temporary folder");
  return buf.data();
}

// One progress line per stage on stderr: rewritten in place on a terminal, every 20 % otherwise.
class StageProgress {
 public:
  explicit StageProgress(bool quiet) : quiet_(quiet), tty_(isatty(fileno(stderr)) != 0) {}
  void operator()(const char* stage, int done, int total) {
    if (quiet_ || total <= 0) return;
    const int step = tty_ ? done : 5 * done / total;
    if (stage == stage_ && step == step_) return;
    stage_ = stage;
    step_ = step;
    std::fprintf(stderr, tty_ ? "\r%-16s %6d / %-6d" : "%-16s %6d / %d\n", stage, done, total);
    if (tty_ && done >= total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  bool quiet_, tty_;
  std::string stage_;
  int step_ = -1;
};

void RunDemo(const DemoArgs& a) {
  std::error_code ec;
  if (!a.out.empty() && !a.force && fs::is_directory(a.out, ec) && !fs::is_empty(a.out, ec))
    throw Error(a.out + ": the folder is not empty (choose another, or give --force to overwrite the demo in it)");
  const std::string folder = a.out.empty() ? MakeTempFolder() : a.out;
  fs::create_directories(folder, ec);
  if (ec) throw Error(folder + ": cannot create the folder (" + ec.message() + ")");
  StageProgress progress(a.quiet);
  auto report = [&progress](const char* stage, int done, int total) { progress(stage, done, total); };

  // The true rig: a ring of 4 cameras with a slight barrel distortion nobody tells the calibration.
  RingLayoutOptions ring;
  ring.k1 = -0.03;
  if (a.small) {
    ring.width = 640;
    ring.height = 512;
    ring.focal_length = 550;
  }
  const Rig truth_rig = MakeRingRig(ring);

  // 1. Calibration from the rendered wand and L-frame.
  calibration::SyntheticCalibrationOptions cal;
  cal.noise.seed = a.seed;
  const calibration::RigCalibration calibrated = calibration::CalibrateSyntheticRig(cal, truth_rig, report);
  const std::string rig_path = (fs::path(folder) / "rig.json").string();
  const std::string report_png = (fs::path(folder) / "calibration_report.png").string();
  const std::string report_json = (fs::path(folder) / "calibration_report.json").string();
  WriteRig(rig_path, calibrated.rig);
  calibration::WriteReportPng(report_png, calibrated.report);
  calibration::WriteReportJson(report_json, calibrated.report);
  const calibration::RigErrors rig_error = calibration::CompareRigsByName(truth_rig, calibrated.rig);
  const calibration::RigErrors rig_aligned = calibration::CompareRigsByName(truth_rig, calibrated.rig, true);

  // 2. The walker, rendered to a recording folder (its rig.json is the truth).
  SceneOptions so;
  so.rate_hz = 120.0;
  so.duration = 2.0;
  const Scene scene = MakeScene("walker", so);
  SequenceOptions seq;
  seq.rate_hz = so.rate_hz;
  RenderTruthOptions truth = TruthForScene(scene, seq.rate_hz);
  truth.reflections = RandomReflections(truth_rig, 1, a.seed);
  RenderNoiseOptions noise;
  noise.seed = a.seed + 1;
  RecordingWriterOptions writer;
  writer.overwrite = a.force;
  const std::string recording = (fs::path(folder) / "walker").string();
  const RecordingSummary rendered =
      WriteSyntheticRecording(recording, scene, truth_rig, seq, truth, noise, writer, [&](int done, int total) {
        progress("render walker", done, total);
      });

  // 3. Detection, reconstruction and tracking with the calibrated rig; 4. gap filling.
  reconstruct::PipelineOptions options;
  reconstruct::PipelineSummary summary;
  const Trajectories measured = reconstruct::ReconstructRecording(options, calibrated.rig, recording, &summary, report);
  const predict::MethodInfo* method = predict::FindMethod(predict::kBestOffline);
  const Trajectories filled = predict::FillWithMethod(predict::kBestOffline, measured);
  const int64_t gaps_filled = filled.Count(Provenance::kFilled) + filled.Count(Provenance::kPredicted) -
                              measured.Count(Provenance::kFilled) - measured.Count(Provenance::kPredicted);
  const std::string c3d_path = (fs::path(folder) / "walker.c3d").string();
  WriteC3d(c3d_path, filled);
  const Trajectories truth_traj = ResampleTrajectories(scene.trajectories, seq.rate_hz, measured.NumFrames());
  const reconstruct::TrajectoryComparison cmp = reconstruct::CompareTrajectories(filled, truth_traj);

  // The figures.
  const Camera& c0 = truth_rig.cameras[0];
  const calibration::WandResult& w = calibrated.wand;
  std::printf("glint demo: the whole pipeline on a synthetic scene, compared with the truth\n\n");
  std::printf(
      "rig: a ring of %d cameras, %dx%d, f = %.0f px, k1 = %.2f (the calibration is told only the image\n"
      "     size and f = %.0f px, no distortion, no poses)\n",
      truth_rig.NumCameras(),
      c0.intrinsics.width,
      c0.intrinsics.height,
      c0.intrinsics.fx,
      c0.intrinsics.dist[0],
      (1.0 + cal.focal_error) * c0.intrinsics.fx);
  std::printf("\ncalibration from a rendered 3-marker wand (%.0f s at %g Hz) and an L-frame, %.2f s:\n",
              cal.wand_seconds,
              cal.wand_rate_hz,
              w.seconds);
  std::printf("  reprojection RMS %.3f px; L-frame fit %.2f mm\n", w.rms_px, 1000.0 * calibrated.floor.rms_m);
  std::printf("  wand length error %.3f +- %.3f mm (mean, std; %d frames re-triangulated with the calibrated rig)\n",
              calibrated.wand_check_mean_mm,
              calibrated.wand_check_std_mm,
              calibrated.wand_check_samples);
  std::printf("  %-6s %8s %9s %9s %8s %9s %12s\n",
              "camera",
              "samples",
              "coverage",
              "RMS px",
              "centre",
              "rotation",
              "focal error");
  for (int c = 0; c < truth_rig.NumCameras(); ++c) {
    const auto& s = w.cameras[c];
    const auto& e = rig_error.cameras[c];
    std::printf("  %-6s %8d %8.0f%% %9.3f %5.2f mm %5.3f deg %+10.3f %%\n",
                s.name.c_str(),
                s.samples,
                100.0 * s.grid.Coverage(),
                s.rms_px,
                e.centre_mm,
                e.rotation_deg,
                e.focal_percent);
  }
  std::printf(
      "  camera errors vs the truth in the floor frame: max %.2f mm, %.3f deg (after a rigid alignment of the\n"
      "  centres: max %.2f mm, %.3f deg)\n",
      rig_error.max_centre_mm,
      rig_error.max_rotation_deg,
      rig_aligned.max_centre_mm,
      rig_aligned.max_rotation_deg);
  std::printf("\nwalker (%s): %d frames x %d cameras rendered in %.1f s\n",
              scene.description.c_str(),
              rendered.frames,
              rendered.cameras,
              rendered.render_seconds);
  std::printf(
      "  reconstruction with the calibrated rig: %d markers (truth: %d), %d frames, mean residual %.3f px "
      "(%.3f mm)\n",
      summary.markers,
      truth_traj.NumMarkers(),
      summary.frames,
      summary.mean_residual_px,
      1000.0 * summary.mean_residual_m);
  std::printf("  ghosts rejected %lld; %.1f s detection, %.2f s reconstruction\n",
              static_cast<long long>(summary.ghosts_rejected),
              summary.detect_seconds,
              summary.reconstruct_seconds);
  std::printf("  gaps filled: %lld samples by %s; %lld left missing\n",
              static_cast<long long>(gaps_filled),
              method ? method->name : "?",
              static_cast<long long>(filled.Count(Provenance::kMissing)));
  std::printf(
      "  position error vs the truth: measured RMSE %.3f mm (max %.3f, %lld samples), filled RMSE %.1f mm "
      "(max %.1f, %lld samples)%s\n",
      1000.0 * cmp.measured_rmse_m,
      1000.0 * cmp.measured_max_m,
      static_cast<long long>(cmp.measured),
      1000.0 * cmp.filled_rmse_m,
      1000.0 * cmp.filled_max_m,
      static_cast<long long>(cmp.filled),
      cmp.one_to_one ? "" : "; two trajectories follow one marker");
  for (const std::string& line : summary.excluded) std::printf("  %s\n", line.c_str());
  for (const std::string& warning : summary.warnings) std::printf("  warning: %s\n", warning.c_str());

  std::printf("\nEverything is in %s:\n", folder.c_str());
  std::printf("  rig.json                   the calibrated rig (floor frame: z up, origin at the L-frame's corner)\n");
  std::printf("  calibration_report.png     the rig from above and the side, error per camera (also .json)\n");
  std::printf(
      "  walker/                    the recording: cam0/ .. cam%d/ PNG images, timestamps.csv, rig.json (the\n"
      "                             true rig), truth/ (true trajectories and 2D centroids)\n",
      truth_rig.NumCameras() - 1);
  std::printf(
      "  walker.c3d                 the reconstructed, tracked and filled trajectories (mm; provenance per "
      "sample)\n");
  std::printf("\nNext: glint info %s, or glint reconstruct --rig %s %s --out walker.trc\n",
              c3d_path.c_str(),
              rig_path.c_str(),
              recording.c_str());
}

}  // namespace

void AddDemoCommand(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "Run the whole pipeline on a synthetic scene (calibrate from a wand, reconstruct, track, fill) and "
      "compare with the truth");
  cmd->add_option("-o,--out", args->out, "Folder to write (default: a new temporary folder)");
  cmd->add_flag("--force", args->force, "Overwrite an earlier demo in the folder");
  cmd->add_flag("--small", args->small, "640x512 cameras instead of 1280x1024 (faster)");
  cmd->add_option("--seed", args->seed, "Random seed")->capture_default_str();
  cmd->add_flag("-q,--quiet", args->quiet, "No progress output");
  cmd->callback([args] { RunDemo(*args); });
}

}  // namespace glint::apps
