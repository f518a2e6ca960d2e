// glint reconstruct: recorded footage (a recording folder of per-camera images) to labelled 3D
// trajectories: detect blobs, match and triangulate, track IDs, fill gaps, write C3D/TRC/CSV; rigid
// bodies tracked in 6 DoF (--rigid-body); rigid-body definitions from a selection (--define-rigid-body).

#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "core/error.h"
#include "core/recording.h"
#include "core/rig.h"
#include "core/trc.h"
#include "predict/method.h"
#include "predict/offline.h"
#include "reconstruct/pipeline.h"
#include "reconstruct/rigid_body.h"
#include "reconstruct/rigid_body_sequence.h"

namespace glint::apps {
namespace {

struct ReconstructArgs {
  std::string rig;        // rig file; empty: the recording's rig.json
  std::string recording;  // folder
  std::string out;
  std::string fill = "offline";
  bool no_fill = false;
  bool detect = false;  // detect in the images even where blobs.csv exists
  double rate = 0.0;
  int threshold = reconstruct::PipelineOptions().blobs.detector.threshold;
  int min_views = reconstruct::CorrespondenceOptions().min_views;
  int min_track_frames = reconstruct::PipelineOptions().min_track_frames;
  bool no_camera_check = false;
  std::vector<std::string> rigid_bodies;  // definition files
  std::string define_name;                // --define-rigid-body NAME
  std::string define_markers;             // M001,M002,...
  int define_frame = -1;
  bool quiet = false;
};

// OUT.c3d -> OUT.<body>.csv
std::string PosePath(const std::string& out, const std::string& body) {
  std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + "." + body + ".csv")).string();
}

// Throws glint::Error from `where` unless `name` can name the pose file OUT.<name>.csv.
void CheckBodyName(const std::string& where, const std::string& name) {
  if (name.empty() || name == "." || name == ".." || name.find_first_of("/\\") != std::string::npos)
    throw Error(where + ": rigid body name \"" + name +
                "\": expected a name without / or \\ (its poses go to OUT.<name>.csv)");
}

std::vector<std::string> SplitCommas(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

// glint reconstruct --define-rigid-body NAME --markers A,B,C [--frame K] TRAJECTORIES --out BODY.json
void RunDefineRigidBody(const ReconstructArgs& a) {
  if (std::filesystem::path(a.out).extension() != ".json")
    throw Error("--out " + a.out + ": a rigid-body definition is written as .json");
  CheckBodyName("--define-rigid-body", a.define_name);
  CheckOutputFile("--out", a.out);
  const Trajectories traj = ReadTrajectories(a.recording);
  const reconstruct::RigidBodyDefinition body =
      reconstruct::DefineRigidBodyFromTrajectories(a.define_name, traj, SplitCommas(a.define_markers), a.define_frame);
  reconstruct::WriteRigidBody(a.out, body);
  std::printf("rigid body \"%s\": %zu markers from %s -> %s\n",
              body.name.c_str(),
              body.markers_in_body.size(),
              a.recording.c_str(),
              a.out.c_str());
  for (size_t i = 0; i < body.markers_in_body.size(); ++i) {
    const Eigen::Vector3d& p = body.markers_in_body[i];
    std::printf("  %zu: %8.2f %8.2f %8.2f mm\n", i, 1000 * p.x(), 1000 * p.y(), 1000 * p.z());
  }
}

void RunReconstruct(const ReconstructArgs& a) {
  if (!a.define_name.empty()) return RunDefineRigidBody(a);
  if (!a.define_markers.empty() || a.define_frame >= 0)
    throw Error("--markers and --frame go with --define-rigid-body NAME");
  if (a.recording.empty() || a.out.empty()) throw Error("glint reconstruct: give RECORDING and --out OUT");
  const std::string ext = std::filesystem::path(a.out).extension().string();
  if (ext != ".c3d" && ext != ".trc" && ext != ".csv")
    throw Error("--out " + a.out + ": the extension must be .c3d, .trc or .csv");
  const predict::MethodInfo* method = nullptr;
  if (!a.no_fill) {
    method = predict::FindMethod(a.fill);
    if (!method) throw Error("--fill \"" + a.fill + "\": unknown method; glint fill --list names them");
  }
  std::string rig_path = a.rig;
  if (rig_path.empty()) {
    rig_path = (std::filesystem::path(a.recording) / kRecordingRigFile).string();
    if (!std::filesystem::exists(rig_path)) throw Error("no --rig given and " + rig_path + " does not exist");
  }
  const Rig rig = ReadRigForUse(rig_path);
  std::vector<reconstruct::RigidBodyDefinition> bodies;
  for (const std::string& path : a.rigid_bodies) {
    bodies.push_back(reconstruct::ReadRigidBody(path));
    for (size_t k = 0; k + 1 < bodies.size(); ++k)
      if (bodies[k].name == bodies.back().name)
        throw Error(path + ": rigid body \"" + bodies.back().name + "\" is defined twice (by " + a.rigid_bodies[k] +
                    " too); the pose files are named after the bodies");
    CheckBodyName(path, bodies.back().name);
  }
  // Before the work, not after it: the trajectories and every body's poses.
  CheckOutputFile("--out", a.out);
  for (size_t k = 0; k < bodies.size(); ++k)
    CheckOutputFile("--rigid-body " + a.rigid_bodies[k] + ": its poses,", PosePath(a.out, bodies[k].name));

  reconstruct::PipelineOptions options;
  options.rate_hz = a.rate;
  options.blobs.detector.threshold = a.threshold;
  options.correspondence.min_views = a.min_views;
  options.min_track_frames = a.min_track_frames;
  options.blobs.use_recorded = !a.detect;
  options.camera_check.enabled = !a.no_camera_check;
  const bool show = !a.quiet;
  auto progress = [show](const char* stage, int done, int total) {
    if (!show) return;
    std::fprintf(stderr, "\r%-12s %6d / %-6d", stage, done, total);
    if (done >= total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  };
  reconstruct::PipelineSummary summary;
  Trajectories traj = reconstruct::ReconstructRecording(options, rig, a.recording, &summary, progress);
  for (const std::string& line : summary.excluded) std::fprintf(stderr, "glint: %s\n", line.c_str());
  // Rigid bodies from the measured markers (filled samples are not measurements).
  std::vector<std::string> body_lines;
  for (const auto& body : bodies) {
    const auto poses = reconstruct::TrackRigidBodySequence(reconstruct::RigidBodyOptions(), body, traj);
    const std::string path = PosePath(a.out, body.name);
    reconstruct::WriteRigidBodyPoses(path, traj, poses);
    int found = 0;
    double rms = 0.0;
    for (const auto& p : poses)
      if (p) rms += p->rms, ++found;
    char line[512];
    std::snprintf(line,
                  sizeof(line),
                  "  rigid body %-8s found in %d of %d frames, mean fit %.3f mm -> %s",
                  body.name.c_str(),
                  found,
                  traj.NumFrames(),
                  found ? 1000.0 * rms / found : 0.0,
                  path.c_str());
    body_lines.emplace_back(line);
  }
  int64_t filled = 0;
  if (method) {
    const int64_t before = traj.Count(Provenance::kPredicted) + traj.Count(Provenance::kFilled);
    traj = predict::FillWithMethod(method->method, traj);
    filled = traj.Count(Provenance::kPredicted) + traj.Count(Provenance::kFilled) - before;
  }
  WriteTrajectories(a.out, traj);

  for (const std::string& w : summary.warnings) std::fprintf(stderr, "glint: warning: %s\n", w.c_str());
  std::printf(
      "%s: %d cameras, %d frames at %.6g Hz\n", a.recording.c_str(), summary.cameras, summary.frames, traj.Rate());
  std::printf("  markers:          %d tracked (%d broken tracks joined, %d short tracks dropped)\n",
              summary.markers,
              summary.tracks_joined,
              summary.tracks_dropped);
  std::printf("  measured samples: %lld (%lld seen by two cameras only)\n",
              static_cast<long long>(summary.measured_samples),
              static_cast<long long>(summary.two_view_samples));
  std::printf("  mean residual:    %.3f px, %.3f mm\n", summary.mean_residual_px, 1000.0 * summary.mean_residual_m);
  std::printf("  ghosts rejected:  %lld\n", static_cast<long long>(summary.ghosts_rejected));
  if (!summary.time_offsets.empty()) {
    const reconstruct::TimeAlignmentStats& t = summary.time_alignment;
    std::printf("  time offsets:     ");
    for (size_t c = 0; c < summary.time_offsets.size(); ++c)
      std::printf("%s %+.3f ms  ", summary.per_camera[c].name.c_str(), 1000.0 * summary.time_offsets[c]);
    std::printf(
        "(the rig's \"time_offset_s\"): %lld blobs moved to their frame's instant (mean %.2f px), %lld "
        "used as seen (no track in their camera yet)\n",
        static_cast<long long>(t.moved),
        t.mean_shift_px,
        static_cast<long long>(t.unmatched));
  }
  std::printf("  gaps filled:      %lld samples%s%s, %lld left missing\n",
              static_cast<long long>(filled),
              method ? " by " : "",
              method ? method->name : " (--no-fill)",
              static_cast<long long>(traj.Count(Provenance::kMissing)));
  std::printf("  time:             %.2f s detection, %.2f s reconstruction (%.0f us per frame)\n",
              summary.detect_seconds,
              summary.reconstruct_seconds,
              summary.frames ? 1e6 * summary.reconstruct_seconds / summary.frames : 0.0);
  for (const auto& c : summary.per_camera)
    std::printf("  %-10s %8lld blobs, %8lld used, mean error %.3f px%s\n",
                c.name.c_str(),
                static_cast<long long>(c.blobs),
                static_cast<long long>(c.observations),
                c.mean_error_px,
                c.check.excluded ? " (excluded: calibration wrong)" : "");
  for (const std::string& line : body_lines) std::printf("%s\n", line.c_str());
  std::printf("  -> %s\n", a.out.c_str());
}

}  // namespace

void AddReconstructCommand(CLI::App& app) {
  auto args = std::make_shared<ReconstructArgs>();
  CLI::App* cmd = app.add_subcommand("reconstruct", "Recorded footage to labelled 3D trajectories (.c3d, .trc, .csv)");
  cmd->add_option("recording",
                  args->recording,
                  "Recording folder (cam0/000000.png, ...); with --define-rigid-body: a trajectory file");
  cmd->add_option("--rig", args->rig, "Rig file (default: RECORDING/rig.json)");
  cmd->add_option(
         "-o,--out", args->out, "Output trajectories (.c3d, .trc or .csv); with --define-rigid-body: BODY.json")
      ->required();
  cmd->add_option("--fill", args->fill, "Gap-filling method (glint fill --list), or 'causal' / 'offline'")
      ->capture_default_str();
  cmd->add_flag("--no-fill", args->no_fill, "Leave the gaps");
  cmd->add_flag("--detect", args->detect, "Detect blobs in the images even where RECORDING/blobs.csv exists");
  cmd->add_option("--rate", args->rate, "Frame rate in Hz (default: from timestamps.csv, else 120)")
      ->check(FiniteRange(0.001, kMaxRateHz));
  cmd->add_option("--threshold", args->threshold, "Blob detection threshold (pixel value)")
      ->capture_default_str()
      ->check(FiniteRange(1, 65535));
  cmd->add_option("--min-views", args->min_views, "Cameras a marker needs (>= 2)")
      ->capture_default_str()
      ->check(FiniteRange(2, 1000));
  cmd->add_option("--min-track-frames", args->min_track_frames, "Shorter tracks are dropped")
      ->capture_default_str()
      ->check(FiniteRange(1, 1e9));
  cmd->add_flag("--no-camera-check",
                args->no_camera_check,
                "Keep every camera, even one whose calibration disagrees with the others");
  cmd->add_option("--rigid-body",
                  args->rigid_bodies,
                  "Rigid-body definition (JSON, repeatable): its 6-DoF pose per frame goes to OUT.<name>.csv")
      ->allow_extra_args(false);
  cmd->add_option("--define-rigid-body",
                  args->define_name,
                  "Write a rigid-body definition NAME from --markers of the trajectory file given as RECORDING");
  cmd->add_option("--markers", args->define_markers, "With --define-rigid-body: marker labels, e.g. M001,M004,M007");
  cmd->add_option("--frame",
                  args->define_frame,
                  "With --define-rigid-body: the file's frame number (default: the first frame with every marker)");
  cmd->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  cmd->footer(
      "Trajectories are written in the output format's units (mm for C3D and TRC); every sample says whether\n"
      "it was measured or filled (C3D: POINT:GLINT_PROVENANCE) and which cameras saw it (C3D camera mask).\n"
      "\n"
      "A camera whose calibration is clearly wrong (the other cameras' markers land pixels from its blobs) is\n"
      "found over the first 60 frames with markers and left out, with one line naming it and its error, when\n"
      "at least 3 cameras that agree remain (--no-camera-check keeps it).\n"
      "\n"
      "Rigid bodies: each --rigid-body FILE.json is found among the measured markers of every frame (by its\n"
      "inter-marker distances; one missing marker or a stray one nearby is tolerated) and its pose written to\n"
      "OUT.<name>.csv, one row per frame:\n"
      "  frame,time_s,qw,qx,qy,qz,x_mm,y_mm,z_mm,rms_mm,markers\n"
      "frame numbers as in OUT; (qw,qx,qy,qz) the rotation world_from_body as a unit quaternion (scalar first);\n"
      "x,y,z the body origin in the world in mm (as Vicon and Qualisys export); rms_mm the fit error; markers\n"
      "the markers matched (0 and empty pose fields where the body is not found). The body frame is the one of\n"
      "its definition: origin at the markers' centroid, axes parallel to the world's in the defining frame.\n"
      "\n"
      "Examples:\n"
      "  glint reconstruct --rig rig.json take1 --out take1.c3d --fill offline\n"
      "  glint reconstruct --define-rigid-body wand --markers M003,M004,M009 --frame 120 take1.c3d --out wand.json\n"
      "  glint reconstruct take2 --out take2.c3d --rigid-body wand.json     (poses in take2.wand.csv)");
  cmd->callback([args] { RunReconstruct(*args); });
}

}  // namespace glint::apps
