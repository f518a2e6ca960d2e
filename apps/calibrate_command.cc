// glint calibrate: camera intrinsics from board images or a video (glint calibrate intrinsics), and
// the whole rig from a waved wand, with the floor from an L-frame (glint calibrate wand), or from one
// board filmed by every camera (glint calibrate board); the floor of a calibrated rig from an L-frame
// (glint calibrate floor). Thin over calibration/ (calibration_session.h: the workflow).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "calibration/board.h"
#include "calibration/board_rig.h"
#include "calibration/board_session.h"
#include "calibration/calibration_session.h"
#include "calibration/floor.h"
#include "calibration/intrinsics.h"
#include "calibration/report.h"
#include "calibration/wand.h"
#include "capture/recording_blobs.h"
#include "core/error.h"
#include "core/recording.h"
#include "core/rig.h"

namespace glint::apps {
namespace {

namespace fs = std::filesystem;

// Progress on stderr: rewritten in place on a terminal, every 10 % otherwise.
class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), tty_(isatty(fileno(stderr)) != 0) {}
  void operator()(const char* stage, int done, int total) {
    if (quiet_ || total <= 0) return;
    const int step = tty_ ? done : 10 * done / total;
    if (stage == last_stage_ && step == last_step_) return;
    last_stage_ = stage;
    last_step_ = step;
    std::fprintf(stderr, tty_ ? "\r%-16s %6d / %-6d" : "%-16s %6d / %d\n", stage, done, total);
    if (tty_ && done >= total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }
  void Say(const std::string& text) const {
    if (!quiet_) std::fprintf(stderr, "%s\n", text.c_str());
  }

 private:
  bool quiet_, tty_;
  std::string last_stage_;
  int last_step_ = -1;
};

// The L-frame's marker centres in the floor frame: --lframe-points x,y,z,... or Glint's L-frame.
std::vector<Eigen::Vector3d> LFrameMarkerPositions(const std::vector<double>& xyz) {
  if (xyz.empty()) return calibration::GlintLFrameMarkers();
  if (xyz.size() % 3 != 0 || xyz.size() < 9)
    throw Error("--lframe-points: expected x,y,z triples (metres) of at least three markers");
  std::vector<Eigen::Vector3d> known;
  for (size_t i = 0; i < xyz.size(); i += 3) known.emplace_back(xyz[i], xyz[i + 1], xyz[i + 2]);
  return known;
}

// ---------------------------------------------------------------------------------------------
// glint calibrate intrinsics

struct IntrinsicsArgs {
  std::vector<std::string> inputs;  // images, a folder of images, or one video
  std::string board;
  std::string out;
  std::string name = "cam0";
  int stride = 1;
  bool fix_aspect = false;
  bool zero_tangential = false;
  bool fix_k3 = false;
  bool quiet = false;
};

bool IsImage(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(
      ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".bmp" || ext == ".tif" ||
         ext == ".tiff";
}

void RunIntrinsics(const IntrinsicsArgs& a) {
  const calibration::BoardSpec board = calibration::ParseBoardSpec(a.board);
  if (a.stride < 1) throw Error("--stride: expected 1 or more, found " + std::to_string(a.stride));
  Progress progress(a.quiet);
  calibration::BoardDetectionOptions detection;
  calibration::BoardViews views;
  if (a.inputs.size() == 1 && IsVideoFile(a.inputs[0])) {
    progress.Say("detecting the board in " + a.inputs[0] + " ...");
    views = calibration::DetectBoardInVideo(detection, board, a.inputs[0], a.stride);
  } else {
    std::vector<std::string> paths;
    for (const std::string& in : a.inputs) {
      std::error_code ec;
      if (fs::is_directory(in, ec)) {
        std::vector<std::string> found;
        for (const auto& e : fs::directory_iterator(in))
          if (e.is_regular_file() && IsImage(e.path())) found.push_back(e.path().string());
        if (found.empty()) throw Error(in + ": the folder holds no images (.png, .jpg, .pgm, .bmp, .tif)");
        std::sort(found.begin(), found.end());
        paths.insert(paths.end(), found.begin(), found.end());
      } else {
        if (!fs::exists(in, ec)) throw Error(in + ": no such file");
        if (IsVideoFile(in)) throw Error(in + ": give one video file alone, or images");
        paths.push_back(in);
      }
    }
    progress.Say("detecting the board in " + std::to_string(paths.size()) + " images ...");
    views = calibration::DetectBoardInImages(detection, board, paths);
  }
  views.camera = a.name;
  progress.Say("board found in " + std::to_string(views.views.size()) + " of " + std::to_string(views.frames_read) +
               " views; calibrating ...");
  calibration::IntrinsicsOptions options;
  options.fix_aspect_ratio = a.fix_aspect;
  options.zero_tangential = a.zero_tangential;
  options.fix_k3 = a.fix_k3;
  const calibration::IntrinsicsResult r = calibration::CalibrateIntrinsics(options, board, views);

  Rig rig;
  Camera cam;
  cam.name = a.name;
  cam.intrinsics = r.intrinsics;
  char rms[32];
  std::snprintf(rms, sizeof rms, "%.6f", std::isfinite(r.rms_px) ? r.rms_px : 0.0);
  cam.extra["intrinsics_rms_px"] = rms;
  rig.cameras.push_back(cam);
  WriteRig(a.out, rig);

  const CameraIntrinsics& in = r.intrinsics;
  std::printf("%s: %dx%d, board %s, %d of %zu views used\n",
              a.name.c_str(),
              in.width,
              in.height,
              a.board.c_str(),
              r.views_used,
              r.views.size());
  std::printf("  RMS reprojection error: %.4f px (%.4f px before rejecting views)\n", r.rms_px, r.rms_all_views_px);
  std::printf("  fx %.2f  fy %.2f  cx %.2f  cy %.2f\n", in.fx, in.fy, in.cx, in.cy);
  std::printf("  dist k1 %.5f  k2 %.5f  p1 %.5f  p2 %.5f  k3 %.5f\n",
              in.dist[0],
              in.dist[1],
              in.dist[2],
              in.dist[3],
              in.dist[4]);
  std::printf("  %-40s %7s %8s  %s\n", "view", "corners", "RMS px", "");
  int rejected = 0;
  for (const calibration::ViewError& v : r.views) {
    std::string where = fs::path(v.source).filename().string();
    if (IsVideoFile(v.source)) where += " frame " + std::to_string(v.frame);
    std::printf("  %-40s %7d %8.4f  %s\n", where.c_str(), v.points, v.rms_px, v.used ? "" : "rejected");
    rejected += v.used ? 0 : 1;
  }
  std::printf("  %d view(s) rejected; -> %s\n", rejected, a.out.c_str());
}

// ---------------------------------------------------------------------------------------------
// glint calibrate wand

struct WandArgs {
  std::string recording;
  std::string wand = "3:0.2,0.5";
  std::string wand1;  // one-marker recording, optional
  std::string rig_guess;
  double focal = 0.0;
  std::string out;
  std::string report_png;
  std::string report_json;
  std::string lframe;
  std::vector<double> lframe_points;  // x,y,z triples, metres (default: Glint's L-frame)
  bool detect = false;                // ignore blobs.csv
  int threshold = capture::BlobDetectorOptions().threshold;
  bool refine_principal_point = false;
  bool fixed_intrinsics = false;
  std::string scale_distance;  // CAM_A,CAM_B,METRES
  bool arbitrary_scale = false;
  bool time_offsets = false;  // estimate a time offset per camera (no common trigger)
  bool quiet = false;
};

// Camera names and image sizes, and the starting intrinsics.
Rig StartingRig(const WandArgs& a) {
  Rig base;
  if (!a.rig_guess.empty()) {
    base = ReadRigForUse(a.rig_guess);
  } else {
    const RecordingIndex index = ReadRecordingIndex(a.recording);
    base = index.has_rig ? index.rig : calibration::RigFromRecordingImages(index);
    if (!(a.focal > 0.0))
      throw Error(
          "glint calibrate wand: give --focal PX (the cameras' nominal focal length in pixels, e.g. from the "
          "lens and sensor datasheets) or --rig-guess RIG with starting intrinsics");
  }
  if (a.focal > 0.0) return calibration::NominalRig(base, a.focal);
  for (Camera& cam : base.cameras) cam.cam_from_world = Pose::Identity();
  return base;
}

// Where the rig's scale came from, for the summary line and the rig file.
std::string ScaleLine(const calibration::RigCalibration& r) {
  using calibration::ScaleSource;
  switch (r.scale) {
    case ScaleSource::kWand:
      return "scale from the three-marker wand";
    case ScaleSource::kLFrame:
      return "scale from the L-frame's known distances";
    case ScaleSource::kDistance:
      return "scale from --scale-distance";
    case ScaleSource::kArbitrary:
      break;
  }
  return "ARBITRARY SCALE (the unit is " + r.scale_unit + ", not a metre)";
}

// The warning for focal lengths the recording leaves weakly determined (WandResult::focal_weak).
void PrintWeakFocal(const calibration::RigCalibration& r) {
  double worst = 0.0;
  for (int c = 0; c < r.rig.NumCameras(); ++c)
    worst = std::max(worst, r.wand.cameras[c].focal_sigma_px / r.rig.cameras[c].intrinsics.fx);
  std::printf("  WARNING: the focal lengths are weakly determined by this recording (sd up to %.1f %% of f).\n",
              100.0 * worst);
  if (r.scale == calibration::ScaleSource::kLFrame)
    std::printf(
        "  The L-frame is triangulated with these focal lengths: the scale it gives can be off by several\n"
        "  per cent (a 1.5 %% focal error made it 5 %% off on a 4-camera ring); a measured distance between\n"
        "  two camera centres (--scale-distance) does not depend on them.\n");
  std::printf(
      "  Fix the focal lengths from an intrinsics calibration (glint calibrate intrinsics, then --rig-guess\n"
      "  RIG --fixed-intrinsics), or record a three-marker wand too (this recording then goes with --wand1).\n");
}

void PrintCalibration(const calibration::RigCalibration& r) {
  const calibration::WandResult& w = r.wand;
  std::printf("wand calibration: %d cameras, RMS %.3f px, %s, %.2f s\n",
              r.rig.NumCameras(),
              w.rms_px,
              ScaleLine(r).c_str(),
              w.seconds);
  if (r.wand_check_samples > 0)
    std::printf(
        "  wand length error: %.3f +- %.3f mm (mean, std; %d frames re-triangulated with the calibrated rig;\n"
        "                     %.3f +- %.3f mm in the bundle adjustment, which holds the length)\n",
        r.wand_check_mean_mm,
        r.wand_check_std_mm,
        r.wand_check_samples,
        w.wand_error_mean_mm,
        w.wand_error_std_mm);
  std::printf("  %-10s %8s %8s %9s %8s %8s %8s  %s\n",
              "camera",
              "samples",
              "rejected",
              "coverage",
              "RMS px",
              "f px",
              "f sd px",
              "centre (m)");
  for (int c = 0; c < r.rig.NumCameras(); ++c) {
    const calibration::CameraStats& s = w.cameras[c];
    const Camera& cam = r.rig.cameras[c];
    const Eigen::Vector3d p = cam.CentreInWorld();
    char sd[32] = "-";
    if (s.focal_sigma_px > 0.0) std::snprintf(sd, sizeof sd, "%.2f", s.focal_sigma_px);
    std::printf("  %-10s %8d %8d %8.0f%% %8.3f %8.1f %8s  (%.3f, %.3f, %.3f)\n",
                s.name.c_str(),
                s.samples,
                s.rejected,
                100.0 * s.grid.Coverage(),
                s.rms_px,
                cam.intrinsics.fx,
                sd,
                p.x(),
                p.y(),
                p.z());
  }
  if (w.focal_weak) PrintWeakFocal(r);
  if (w.time_offset_rounds > 0) {
    std::printf("  time offsets (exposure after %s's, from the wand's motion, %d rounds, frame period %.3f ms):",
                r.rig.cameras[0].name.c_str(),
                w.time_offset_rounds,
                1000.0 * w.frame_period_s);
    for (const calibration::CameraStats& s : w.cameras)
      std::printf(" %s %+.3f ms", s.name.c_str(), 1000.0 * s.time_offset_s);
    std::printf(" (each camera's \"time_offset_s\")\n");
  }
  if (r.has_floor)
    std::printf("  floor: from the L-frame, fit residual %.2f mm (z up, origin at its corner)\n",
                1000.0 * r.floor.rms_m);
  else if (w.world_camera >= 0)
    std::printf("  floor: none given (world frame: camera %s's)\n", r.rig.cameras[w.world_camera].name.c_str());
  else
    std::printf("  floor: none given (world frame: the starting rig's)\n");
}

// Frames of a trajectory with at least one valid sample.
int CountFrames(const Trajectories& t) {
  int n = 0;
  for (int f = 0; f < t.NumFrames(); ++f) {
    bool any = false;
    for (int m = 0; m < t.NumMarkers() && !any; ++m) any = t.Valid(f, m);
    n += any ? 1 : 0;
  }
  return n;
}

void RunWand(const WandArgs& a) {
  if (a.out.empty()) throw Error("glint calibrate wand: give --out RIG");
  Progress progress(a.quiet);
  const Rig initial = StartingRig(a);
  capture::RecordingBlobsOptions blobs;
  blobs.use_recorded = !a.detect;
  blobs.detector.threshold = a.threshold;

  std::vector<calibration::WandSequence> sequences;
  auto staged = [&progress](const std::string& stage) {
    return [&progress, stage](const char*, int done, int total) { progress(stage.c_str(), done, total); };
  };
  auto load = [&](const std::string& folder, const calibration::WandSpec& spec) {
    bool from_csv = false;
    calibration::WandSequence seq;
    seq.wand = spec;
    seq.frames = capture::RecordingBlobs(
        blobs, initial, folder, &from_csv, staged("blobs " + fs::path(folder).filename().string()));
    // The frames' nominal instants from the recording's rate (timestamps.csv), which --time-offsets
    // needs to turn its offsets into seconds.
    const double rate = capture::RecordingRateHz(ReadRecordingIndex(folder), initial.cameras[0].name);
    if (rate > 0.0)
      for (FrameSet& f : seq.frames) f.timestamp = static_cast<double>(f.index) / rate;
    progress.Say(folder + ": " + std::to_string(seq.frames.size()) + " frames, blobs " +
                 (from_csv ? "from blobs.csv" : "detected in the images"));
    sequences.push_back(std::move(seq));
  };
  load(a.recording, calibration::ParseWandSpec(a.wand));
  if (!a.wand1.empty()) load(a.wand1, calibration::ParseWandSpec("1"));

  calibration::RigCalibrationOptions options;
  if (!a.scale_distance.empty()) options.scale_distance = calibration::ParseScaleDistance(a.scale_distance);
  options.arbitrary_scale = a.arbitrary_scale;
  options.wand.estimate_time_offsets = a.time_offsets;
  options.wand.bundle.refine_principal_point = a.refine_principal_point;
  if (a.fixed_intrinsics) options.wand.bundle.refine_focal = options.wand.bundle.refine_distortion = false;
  // Feedback before solving: what each camera has seen of the wand.
  for (const auto& seq : sequences) {
    const auto obs = calibration::ExtractWandObservations(options.wand, seq, initial.NumCameras());
    const std::vector<calibration::CoverageGrid> grids = calibration::WandCoverage(options.wand, initial, obs);
    std::vector<int> count(initial.NumCameras(), 0);
    for (const auto& o : obs) ++count[o.camera];
    std::string line = "usable wand samples (" + std::to_string(seq.wand.NumMarkers()) + "-marker):";
    for (int c = 0; c < initial.NumCameras(); ++c) {
      char buf[96];
      std::snprintf(buf,
                    sizeof buf,
                    " %s %d (%.0f%% of the image)",
                    initial.cameras[c].name.c_str(),
                    count[c],
                    100.0 * grids[c].Coverage());
      line += buf;
    }
    progress.Say(line);
  }

  std::vector<FrameSet> lframe;
  const std::vector<Eigen::Vector3d> known = LFrameMarkerPositions(a.lframe_points);
  if (!a.lframe.empty()) lframe = capture::RecordingBlobs(blobs, initial, a.lframe, nullptr, staged("blobs L-frame"));
  progress.Say("calibrating ...");
  const calibration::RigCalibration r = calibration::CalibrateRig(options, initial, sequences, lframe, known);

  Rig rig = r.rig;
  for (int c = 0; c < rig.NumCameras(); ++c) {
    char buf[32];
    const double rms = r.wand.cameras[c].rms_px;
    std::snprintf(buf, sizeof buf, "%.6f", std::isfinite(rms) ? rms : 0.0);
    rig.cameras[c].extra["wand_rms_px"] = buf;
    // The scale's source on every camera (JSON strings), so that a reader of the file can tell.
    rig.cameras[c].extra["scale"] = nlohmann::json(calibration::ScaleSourceName(r.scale)).dump();
    if (r.scale == calibration::ScaleSource::kArbitrary)
      rig.cameras[c].extra["scale_unit"] = nlohmann::json(r.scale_unit).dump();
  }
  WriteRig(a.out, rig);
  // Where the wand was seen, beside the rig (glint rig-map --samples and glint studio draw it).
  const std::string wand_path = calibration::WriteWandPath(a.out, r.wand_path);
  if (!a.report_json.empty()) calibration::WriteReportJson(a.report_json, r.report);
  if (!a.report_png.empty()) calibration::WriteReportPng(a.report_png, r.report);

  PrintCalibration(r);
  std::printf("  -> %s, %s (%d wand frames)", a.out.c_str(), wand_path.c_str(), CountFrames(r.wand_path));
  if (!a.report_png.empty()) std::printf(", %s", a.report_png.c_str());
  if (!a.report_json.empty()) std::printf(", %s", a.report_json.c_str());
  std::printf("\n");
}

// ---------------------------------------------------------------------------------------------
// glint calibrate board

struct BoardArgs {
  std::vector<std::string> inputs;  // one video file or image folder per camera, in rig order
  std::vector<std::string> names;
  std::vector<int> offsets;  // frame offsets: camera i's frame k is instant k + offsets[i]
  std::string board;
  std::string out;
  std::string intrinsics;           // rig file whose cameras' intrinsics are known (held, then refined)
  std::string time_shift = "none";  // untriggered cameras: none, camera or view (BoardRigOptions::TimeShift)
  int stride = 1;
  bool quiet = false;
};

void RunBoard(const BoardArgs& a) {
  Progress progress(a.quiet);
  const calibration::BoardSpec board = calibration::ParseBoardSpec(a.board);
  if (a.inputs.size() < 2) throw Error("calibrate board: need one video or image folder per camera, at least two");
  if (!a.names.empty() && a.names.size() != a.inputs.size())
    throw Error("calibrate board: --names gives " + std::to_string(a.names.size()) + " names for " +
                std::to_string(a.inputs.size()) + " cameras");
  if (!a.offsets.empty() && a.offsets.size() != a.inputs.size())
    throw Error("calibrate board: --offsets gives " + std::to_string(a.offsets.size()) + " offsets for " +
                std::to_string(a.inputs.size()) + " cameras");
  Rig known;
  if (!a.intrinsics.empty()) known = ReadRig(a.intrinsics);
  std::vector<calibration::BoardCameraInput> cameras;
  for (size_t i = 0; i < a.inputs.size(); ++i) {
    calibration::BoardCameraInput cam =
        calibration::BoardCameraFromPath(a.names.empty() ? "cam" + std::to_string(i) : a.names[i], a.inputs[i]);
    cam.offset = a.offsets.empty() ? 0 : a.offsets[i];
    if (!a.intrinsics.empty()) {
      const int k = known.FindCamera(cam.name);
      if (k < 0) throw Error(a.intrinsics + ": no camera named \"" + cam.name + "\" (--intrinsics needs every camera)");
      cam.intrinsics = known.cameras[k].intrinsics;
      const auto mirrored = known.cameras[k].extra.find("mirrored");
      cam.image_mirrored = mirrored != known.cameras[k].extra.end() && mirrored->second == "true";
    }
    cameras.push_back(std::move(cam));
  }
  calibration::BoardSessionOptions options;
  options.stride = a.stride;
  if (a.time_shift == "camera") options.rig.time_shift = calibration::BoardRigOptions::TimeShift::kPerCamera;
  if (a.time_shift == "view") options.rig.time_shift = calibration::BoardRigOptions::TimeShift::kPerView;
  const calibration::BoardSessionResult session = calibration::CalibrateBoardSession(
      options, board, cameras, [&progress](const calibration::BoardSessionProgress& p) {
        if (!p.message.empty()) progress.Say(p.message);
      });
  const calibration::BoardRigResult& r = session.board;
  WriteRig(a.out, r.rig);
  std::printf("board rig: %zu cameras, %d board poses, global RMS %.3f px (%.3f px before the bundle adjustment)\n",
              cameras.size(),
              r.board_poses,
              r.rms_px,
              r.initial_rms_px);
  std::printf("%-10s %7s %9s %10s %14s   %s\n", "camera", "views", "corners", "RMS px", "alone RMS px", "centre (m)");
  for (size_t i = 0; i < r.cameras.size(); ++i) {
    const auto& c = r.cameras[i];
    const Eigen::Vector3d centre = r.rig.cameras[i].CentreInWorld();
    std::printf("%-10s %7d %9d %10.3f %14.3f   (%.3f, %.3f, %.3f)\n",
                c.name.c_str(),
                c.views,
                c.corners,
                c.rms_px,
                c.intrinsics_rms_px,
                centre.x(),
                centre.y(),
                centre.z());
  }
  std::printf("rig written to %s (world frame: %s's)\n", a.out.c_str(), r.rig.cameras[session.root].name.c_str());
}

// ---------------------------------------------------------------------------------------------
// glint calibrate floor

struct FloorArgs {
  std::string rig;
  std::string lframe;
  std::vector<double> lframe_points;
  std::string out;
  bool quiet = false;
};

void RunFloor(const FloorArgs& a) {
  Progress progress(a.quiet);
  const Rig rig = ReadRigForUse(a.rig);
  const std::vector<Eigen::Vector3d> known = LFrameMarkerPositions(a.lframe_points);
  progress.Say("reading the L-frame blobs of " + a.lframe);
  const auto frames = capture::RecordingBlobs(capture::RecordingBlobsOptions(), rig, a.lframe);
  const calibration::RigCalibrationOptions options;
  const auto measured =
      calibration::MeasureStaticMarkers(rig, frames, options.static_match_px, options.static_threshold_px);
  if (measured.size() < known.size())
    throw Error(a.lframe + ": found " + std::to_string(measured.size()) + " static markers seen by two cameras, the " +
                "L-frame has " + std::to_string(known.size()) + "; is it in view of at least two cameras?");
  const calibration::FloorResult floor = calibration::FloorFromLFrame(rig, measured, known, options.floor_max_rms_m);
  WriteRig(a.out, floor.rig);
  std::printf("floor from %zu L-frame markers (%zu static markers found), fit RMS %.2f mm\n",
              known.size(),
              measured.size(),
              1000.0 * floor.rms_m);
  std::printf("%-10s   %s\n", "camera", "centre in the floor frame (m)");
  for (const Camera& cam : floor.rig.cameras) {
    const Eigen::Vector3d c = cam.CentreInWorld();
    std::printf("%-10s   (%.3f, %.3f, %.3f)\n", cam.name.c_str(), c.x(), c.y(), c.z());
  }
  std::printf("rig written to %s (z up, origin at the L-frame's corner)\n", a.out.c_str());
}

}  // namespace

void AddCalibrateCommand(CLI::App& app) {
  CLI::App* cal = app.add_subcommand("calibrate", "Calibrate cameras: intrinsics from a board, the rig from a wand");
  cal->require_subcommand(1);

  auto ia = std::make_shared<IntrinsicsArgs>();
  CLI::App* in = cal->add_subcommand("intrinsics", "One camera's intrinsics from chessboard or ChArUco views");
  in->add_option("inputs", ia->inputs, "Board images, folders of images, or one video file")->required();
  in->add_option(
        "--board", ia->board, "chess:COLSxROWS:SQUARE (inner corners, m) or charuco:COLSxROWS:SQUARE[:RATIO[:DICT]]")
      ->required();
  in->add_option("-o,--out", ia->out, "Rig file to write (one camera, identity pose)")->required();
  in->add_option("--name", ia->name, "Camera name in the rig file")->capture_default_str();
  in->add_option("--stride", ia->stride, "Video: use every N-th frame")->capture_default_str();
  in->add_flag("--fix-aspect", ia->fix_aspect, "Hold fy / fx");
  in->add_flag("--zero-tangential", ia->zero_tangential, "Hold p1 = p2 = 0");
  in->add_flag("--fix-k3", ia->fix_k3, "Hold k3 = 0 (narrow lenses, few views)");
  in->add_flag("-q,--quiet", ia->quiet, "No progress on stderr");
  in->footer("Example: glint calibrate intrinsics left*.png --board chess:9x6:0.025 --out cam.json");
  in->callback([ia] { RunIntrinsics(*ia); });

  auto wa = std::make_shared<WandArgs>();
  CLI::App* wd = cal->add_subcommand("wand", "The rig (poses, focal lengths, distortion) from a waved wand");
  wd->add_option("recording", wa->recording, "Wand recording folder (blobs.csv, or images to detect)")->required();
  wd->add_option("--wand", wa->wand, "The wand: 1 (one marker) or 3:A,B (markers at 0, A, B m)")->capture_default_str();
  wd->add_option("--wand1", wa->wand1, "A second recording, of a one-marker wand");
  wd->add_option("--rig-guess", wa->rig_guess, "Rig file with the cameras' names, image sizes and starting intrinsics");
  wd->add_option("--focal",
                 wa->focal,
                 "Nominal focal length, px (starting intrinsics: principal point at the centre, "
                 "no distortion)")
      ->check(FiniteRange(1.0, 1e6));
  wd->add_option("-o,--out", wa->out, "Rig file to write")->required();
  wd->add_option("--report", wa->report_png, "Report picture to write (.png)");
  wd->add_option("--report-json", wa->report_json, "Report to write as JSON");
  wd->add_option("--lframe", wa->lframe, "L-frame recording: sets the floor (z up, origin at the corner)");
  wd->add_option("--lframe-points",
                 wa->lframe_points,
                 "The L-frame's marker centres x,y,z,... in m (default: 0,0 / 0.15,0 / 0.40,0 / 0,0.30, 7 mm up)")
      ->delimiter(',');
  wd->add_flag("--detect", wa->detect, "Detect blobs in the images even where blobs.csv exists");
  wd->add_option("--threshold", wa->threshold, "Blob detection threshold (pixel value)")
      ->capture_default_str()
      ->check(FiniteRange(1, 65535));
  wd->add_flag("--refine-principal-point", wa->refine_principal_point, "Also refine cx, cy");
  wd->add_flag("--fixed-intrinsics", wa->fixed_intrinsics, "Hold the starting intrinsics (poses only)");
  wd->add_option("--scale-distance",
                 wa->scale_distance,
                 "CAM_A,CAM_B,METRES: the distance between two cameras' centres, which sets the scale "
                 "(one-marker wand alone; with a three-marker wand it rescales the rig)");
  wd->add_flag("--arbitrary-scale",
               wa->arbitrary_scale,
               "One-marker wand without an L-frame or --scale-distance: accept an arbitrary scale (said in the "
               "output and in the rig file's \"scale\" fields)");
  wd->add_flag("--time-offsets",
               wa->time_offsets,
               "Cameras without a common trigger: estimate each camera's exposure offset from the wand's motion "
               "(reported in ms, written as each camera's \"time_offset_s\")");
  wd->add_flag("-q,--quiet", wa->quiet, "No progress on stderr");
  wd->footer(
      "The starting intrinsics are a nominal focal length (--focal) or a rig file (--rig-guess); camera names and\n"
      "image sizes come from --rig-guess, else from RECORDING/rig.json, else from the images.\n"
      "With --wand 1 alone the scale comes from --lframe (its known distances), --scale-distance, or nowhere\n"
      "(--arbitrary-scale).\n"
      "Example: glint calibrate wand take_wand --focal 1100 --lframe take_lframe --out rig.json --report report.png");
  wd->callback([wa] { RunWand(*wa); });

  auto ba = std::make_shared<BoardArgs>();
  CLI::App* bd = cal->add_subcommand("board", "The rig from one board filmed by every camera at once");
  bd->add_option("inputs", ba->inputs, "One video file or image folder per camera, in rig order")->required();
  bd->add_option("--board",
                 ba->board,
                 "chess:COLSxROWS:SQUARE or charuco:COLSxROWS:SQUARE[:RATIO[:DICT[:inverted]]], then optionally "
                 ":thickness=M (the board's back face, M behind the front, for cameras that see it from behind)")
      ->required();
  bd->add_option("-o,--out", ba->out, "Rig file to write")->required();
  bd->add_option("--names", ba->names, "Camera names (default cam0, cam1, ...)")->delimiter(',');
  bd->add_option("--offsets", ba->offsets, "Frame offsets: camera i's frame k is the instant k + offset i")
      ->delimiter(',');
  bd->add_option("--stride", ba->stride, "Videos: use every N-th frame")->capture_default_str();
  bd->add_option("--intrinsics",
                 ba->intrinsics,
                 "Rig file with the cameras' intrinsics from an earlier calibration (by name), used instead of "
                 "calibrating them from the board views");
  bd->add_option("--time-shift",
                 ba->time_shift,
                 "Cameras not exposed together: estimate a time shift per camera or per view from the board's "
                 "image motion and correct the corners (none, camera, view)")
      ->check(CLI::IsMember({"none", "camera", "view"}))
      ->capture_default_str();
  bd->add_flag("-q,--quiet", ba->quiet, "No progress on stderr");
  bd->footer(
      "Example: glint calibrate board cam_0.mp4 cam_1.mp4 cam_2.mp4 --board "
      "charuco:4x5:0.054:0.75:DICT_4X4_1000:inverted "
      "--out rig.json");
  bd->callback([ba] { RunBoard(*ba); });

  auto fa = std::make_shared<FloorArgs>();
  CLI::App* fl = cal->add_subcommand("floor", "Move a calibrated rig's world frame onto the floor from an L-frame");
  fl->add_option("rig", fa->rig, "Calibrated rig file")->required();
  fl->add_option("lframe", fa->lframe, "Recording folder of the L-frame lying where the origin should be")->required();
  fl->add_option("-o,--out", fa->out, "Rig file to write (may be the input)")->required();
  fl->add_option("--lframe-points",
                 fa->lframe_points,
                 "The L-frame's marker centres x,y,z,... in m (default: 0,0 / 0.15,0 / 0.40,0 / 0,0.30, 7 mm up)")
      ->delimiter(',');
  fl->add_flag("-q,--quiet", fa->quiet, "No progress on stderr");
  fl->footer("Example: glint calibrate floor rig.json take_lframe --out rig.json");
  fl->callback([fa] { RunFloor(*fa); });
}

}  // namespace glint::apps
