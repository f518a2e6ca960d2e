// glint synth: render a scene (built-in or from a motion file) with a rig into a recording folder.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <unistd.h>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "calibration/board.h"
#include "calibration/floor.h"
#include "calibration/wand.h"
#include "capture/synthetic/recording_writer.h"
#include "capture/synthetic/renderer.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/scenes.h"
#include "capture/synthetic/sequence.h"
#include "capture/synthetic/sheet_recording.h"
#include "core/c3d.h"
#include "core/error.h"
#include "core/rig.h"

namespace glint::apps {
namespace {

using namespace glint::synthetic;

struct SynthArgs {
  bool list = false;
  std::string scene;
  std::string motion;
  std::string up = "auto";
  double start = 0.0;
  double duration = 0.0;
  int cameras = 4;
  std::string rig;
  double k1 = 0.0;
  int frames = 0;
  double rate = 120.0;
  double noise = RenderNoiseOptions().read_noise;
  double shot_noise = 0.0;
  uint64_t seed = 1;
  int reflections = 0;
  std::vector<std::string> occluders;
  std::vector<std::string> hide;
  std::vector<std::string> bumps;  // CAMERA:SECONDS:DEGREES
  bool no_scene_gaps = false;
  double diameter = 0.0;
  double blur = RenderTruthOptions().lens_blur;
  double peak = RenderTruthOptions().marker_peak;
  double background = RenderTruthOptions().background;
  double jitter = 0.0;
  std::vector<double> phase_offsets;
  std::vector<double> clock_offsets;
  int threads = 0;
  bool force = false;
  bool quiet = false;
  std::string out;
  std::string board = "charuco:5x7:0.15:0.75:DICT_4X4_50";  // --scene board: the board carried through the volume
};

// Progress on stderr: one updating line on a terminal, a line every 10% otherwise.
class ProgressLine {
 public:
  ProgressLine(bool quiet, int cameras) : quiet_(quiet), cameras_(cameras), tty_(isatty(fileno(stderr)) != 0) {}
  void operator()(int done, int total) {
    if (quiet_ || total <= 0) return;
    const auto now = std::chrono::steady_clock::now();
    const bool last = done >= total;
    if (tty_) {
      if (!last && now - shown_ < std::chrono::milliseconds(100)) return;
      std::fprintf(stderr, "\rrendering frame %d/%d (%d cameras)", done, total, cameras_);
      if (last) std::fprintf(stderr, "\n");
    } else {
      const int decile = static_cast<int>(10LL * done / total);
      if (decile == decile_ && !last) return;
      if (last && decile_ == 10) return;
      decile_ = decile;
      std::fprintf(stderr, "rendering frame %d/%d (%d cameras)\n", done, total, cameras_);
    }
    shown_ = now;
  }

 private:
  bool quiet_;
  int cameras_;
  bool tty_;
  int decile_ = -1;
  std::chrono::steady_clock::time_point shown_{};
};

// "CAM:MARKER:FIRST:LAST": CAM a camera index or name or '*' (all), MARKER an index or a label,
// frames inclusive.
// --bump CAMERA:SECONDS:DEGREES: the camera turned by DEGREES about its centre from SECONDS on (the
// turn's axis (1, 0.2, -0.4) in the camera's frame: mostly a tilt, some pan and roll).
CameraBump ParseBump(const std::string& text, const Rig& rig, double rate_hz) {
  const size_t a = text.find(':'), b = a == std::string::npos ? a : text.find(':', a + 1);
  if (b == std::string::npos)
    throw Error("--bump \"" + text + "\": expected CAMERA:SECONDS:DEGREES (e.g. cam1:5.3:0.5)");
  CameraBump bump;
  bump.camera = rig.FindCamera(text.substr(0, a));
  if (bump.camera < 0) throw Error("--bump \"" + text + "\": no camera \"" + text.substr(0, a) + "\" in the rig");
  double seconds = 0.0, degrees = 0.0;
  try {
    size_t used = 0;
    seconds = std::stod(text.substr(a + 1, b - a - 1), &used);
    degrees = std::stod(text.substr(b + 1), &used);
  } catch (const std::exception&) {
    throw Error("--bump \"" + text + "\": SECONDS and DEGREES must be numbers");
  }
  if (!(seconds >= 0.0) || !std::isfinite(degrees) || std::abs(degrees) > 90.0)
    throw Error("--bump \"" + text + "\": expected SECONDS >= 0 and |DEGREES| <= 90");
  bump.first_frame = static_cast<int64_t>(std::ceil(seconds * rate_hz - 1e-9));
  bump.cam_from_world =
      TurnedAboutCentre(rig.cameras[bump.camera].cam_from_world, Eigen::Vector3d(1.0, 0.2, -0.4), degrees);
  return bump;
}

ScriptedOcclusion ParseHide(const std::string& text, const Rig& rig, const Trajectories& traj) {
  std::vector<std::string> parts;
  std::stringstream ss(text);
  std::string p;
  while (std::getline(ss, p, ':')) parts.push_back(p);
  if (parts.size() != 4)
    throw Error("--hide \"" + text + "\": expected CAMERA:MARKER:FIRST:LAST (e.g. cam0:ankle_l:100:160)");
  auto index = [&](const std::string& s, int found, int count, const char* what) {
    if (found >= 0) return found;
    try {
      size_t used = 0;
      const int i = std::stoi(s, &used);
      if (used == s.size() && i >= 0 && i < count) return i;
    } catch (const std::exception&) {
    }
    throw Error("--hide \"" + text + "\": no " + what + " \"" + s + "\"");
  };
  ScriptedOcclusion o;
  o.camera = parts[0] == "*" ? -1 : index(parts[0], rig.FindCamera(parts[0]), rig.NumCameras(), "camera");
  o.marker = index(parts[1], traj.FindMarker(parts[1]), traj.NumMarkers(), "marker");
  try {
    o.first_frame = std::stoi(parts[2]);
    o.last_frame = std::stoi(parts[3]);
  } catch (const std::exception&) {
    throw Error("--hide \"" + text + "\": FIRST and LAST must be frame numbers");
  }
  if (o.last_frame < o.first_frame || o.first_frame < 0)
    throw Error("--hide \"" + text + "\": expected 0 <= FIRST <= LAST");
  return o;
}

void ListSceneNames() {
  std::printf("Built-in scenes (glint synth --scene NAME):\n");
  for (const SceneInfo& s : ListScenes())
    std::printf("  %-8s %5.1f s  %s\n", s.name.c_str(), s.default_duration, s.description.c_str());
  std::printf("  %-8s %5.1f s  %s\n",
              "board",
              SheetTakeOptions().frames / SynthArgs().rate,  // its frames at the command's --rate
              "a ChArUco board (--board SPEC) carried through the volume, turned once about the vertical (images for "
              "glint calibrate board)");
  std::printf("Or real motion: glint synth --motion FILE.c3d|.trc|.csv (placed in the volume, floor at z = 0).\n");
}

// --scene board: the board's print on a sheet (calibration/board.h's DrawBoard, 40 texels per square)
// carried through the volume by capture/synthetic/sheet_recording.h.
void RenderBoardTake(const SynthArgs& a, const Rig& rig) {
  const calibration::BoardSpec board = calibration::ParseBoardSpec(a.board);
  if (board.type != calibration::BoardSpec::Type::kCharuco)
    throw Error("--board " + a.board + ": --scene board renders ChArUco boards only (charuco:COLSxROWS:SQUARE...)");
  constexpr int kTexelsPerSquare = 40;
  Sheet sheet;
  sheet.front = calibration::DrawBoard(board, kTexelsPerSquare);
  sheet.back = sheet.front;  // a thin sheet seen through from behind, or the mirror print on a thick board's back
  sheet.texel_size = board.square / kTexelsPerSquare;
  sheet.thickness = board.thickness;
  SheetTakeOptions o;
  if (a.frames > 0) o.frames = a.frames;
  if (a.duration > 0) o.frames = std::max(1, static_cast<int>(std::lround(a.duration * a.rate)));
  o.rate_hz = a.rate;
  o.label = a.board;
  o.render.samples = 2;  // 4 rays per pixel: half the time of the default 9, corners as well found
  o.render.read_noise = a.noise;
  o.render.seed = a.seed;
  o.threads = a.threads;
  o.overwrite = a.force;
  ProgressLine progress(a.quiet, rig.NumCameras());
  const RecordingSummary s =
      WriteSheetRecording(a.out, rig, sheet, o, [&](int done, int total) { progress(done, total); });
  std::printf("rendered board %s: %d cameras x %d frames (%.2f s at %g Hz)\n",
              a.board.c_str(),
              s.cameras,
              s.frames,
              s.duration,
              o.rate_hz);
  std::printf("wrote %lld images, rig.json, timestamps.csv and truth/ (sheet_poses.csv) to %s (%.1f s)\n",
              static_cast<long long>(s.images),
              s.folder.c_str(),
              s.render_seconds);
}

void RunSynth(const SynthArgs& a) {
  if (a.list) {
    ListSceneNames();
    return;
  }
  if (a.scene.empty() == a.motion.empty())
    throw Error("give exactly one of --scene NAME and --motion FILE (see --list)");
  if (a.out.empty()) throw Error("--out DIR is required: the recording folder to write");
  std::error_code ec;
  if (!a.force && std::filesystem::is_directory(a.out, ec) && !std::filesystem::is_empty(a.out, ec))
    throw Error(a.out + ": the folder is not empty (choose another, or give --force to overwrite the recording in it)");

  Rig rig;
  if (!a.rig.empty()) {
    rig = ReadRig(a.rig);
  } else {
    RingLayoutOptions layout;
    layout.num_cameras = a.cameras;
    layout.k1 = a.k1;
    rig = MakeRingRig(layout);
  }
  if (a.scene == "board") {
    RenderBoardTake(a, rig);
    return;
  }

  Scene scene;
  if (!a.scene.empty()) {
    SceneOptions so;
    so.rate_hz = a.rate;
    so.duration = a.duration;
    so.wand_offsets = calibration::GlintWand().offsets;  // the targets of the "wand" and "lframe" scenes
    so.lframe_markers = calibration::GlintLFrameMarkers(Scene().marker_diameter);
    scene = MakeScene(a.scene, so);
  } else {
    MotionOptions mo;
    mo.up_axis = a.up;
    mo.start = a.start;
    mo.duration = a.duration;
    scene = LoadMotionScene(a.motion, mo);
    // The truth is written as C3D at the end: a motion it cannot hold is refused before rendering.
    try {
      SerializeC3d(scene.trajectories);
    } catch (const Error& e) {
      throw Error(a.motion + ": cannot be rendered, its truth would not fit a C3D file: " + e.what());
    }
  }
  if (a.no_scene_gaps) scene.occlusions.clear();

  SequenceOptions seq;
  seq.rate_hz = a.rate;
  seq.num_frames = a.frames;
  seq.threads = a.threads;
  if (!a.phase_offsets.empty() || !a.clock_offsets.empty()) {
    for (const auto* list : {&a.phase_offsets, &a.clock_offsets})
      if (!list->empty() && static_cast<int>(list->size()) != rig.NumCameras())
        throw Error("--phase-offsets and --clock-offsets take one value per camera (" +
                    std::to_string(rig.NumCameras()) + ")");
    seq.timing.resize(rig.NumCameras());
    for (int c = 0; c < rig.NumCameras(); ++c) {
      if (!a.phase_offsets.empty()) seq.timing[c].phase_offset = a.phase_offsets[c];
      if (!a.clock_offsets.empty()) seq.timing[c].clock_offset = a.clock_offsets[c];
    }
  }

  Rig bumped = rig;
  for (const std::string& text : a.bumps) {
    seq.bumps.push_back(ParseBump(text, rig, seq.rate_hz));
    bumped.cameras[seq.bumps.back().camera].cam_from_world = seq.bumps.back().cam_from_world;
  }

  RenderTruthOptions base;
  base.lens_blur = a.blur;
  base.marker_peak = a.peak;
  base.background = a.background;
  RenderTruthOptions truth = TruthForScene(scene, seq.rate_hz, base);
  if (a.diameter > 0) truth.marker_diameter = a.diameter;
  truth.reflections = RandomReflections(rig, a.reflections, a.seed);
  for (const std::string& text : a.occluders) {
    std::string why;
    const auto o = ParseOccluder(text, &why);
    if (!o) throw Error("--occluder: " + why);
    truth.occluders.push_back(*o);
  }
  for (const std::string& text : a.hide) truth.scripted.push_back(ParseHide(text, rig, scene.trajectories));

  RenderNoiseOptions noise;
  noise.read_noise = a.noise;
  noise.shot_noise_gain = a.shot_noise;
  noise.jitter = a.jitter;
  noise.seed = a.seed;

  RecordingWriterOptions writer;
  writer.overwrite = a.force;
  ProgressLine progress(a.quiet, rig.NumCameras());
  const RecordingSummary s = WriteSyntheticRecording(
      a.out, scene, rig, seq, truth, noise, writer, [&](int done, int total) { progress(done, total); });
  if (!seq.bumps.empty()) {  // the truth after the bump, beside the calibrated rig.json
    WriteRig((std::filesystem::path(a.out) / "truth" / "rig_bumped.json").string(), bumped);
    for (const CameraBump& b : seq.bumps)
      std::printf("%s bumped from frame %lld on (truth/rig_bumped.json)\n",
                  rig.cameras[b.camera].name.c_str(),
                  static_cast<long long>(b.first_frame));
  }
  std::printf("rendered %s: %d cameras x %d frames (%.2f s at %g Hz), %d markers, %.1f%% of marker views visible\n",
              scene.name.c_str(),
              s.cameras,
              s.frames,
              s.duration,
              seq.rate_hz,
              s.markers,
              100.0 * s.visible_fraction);
  std::printf("wrote %lld images, rig.json, timestamps.csv and truth/ to %s (%.1f s)\n",
              static_cast<long long>(s.images),
              s.folder.c_str(),
              s.render_seconds);
}

}  // namespace

void AddSynthCommand(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand("synth", "Render a synthetic multi-camera IR recording (images + ground truth)");
  cmd->footer(
      "Writes DIR/rig.json, DIR/cam<i>/NNNNNN.png, DIR/timestamps.csv and DIR/truth/ (truth.c3d, truth.csv,\n"
      "centroids_2d.csv, exposures.csv, scene.json). World frame: z up, origin on the floor at the volume centre.\n"
      "--scene board writes truth/sheet_poses.csv (the board's sheet pose per frame) instead of markers.\n"
      "Example: glint synth --scene walker --cameras 6 --out /tmp/walk");
  cmd->add_flag("--list", args->list, "List the built-in scenes and exit");
  auto* scene = cmd->add_option("--scene", args->scene, "Built-in scene (see --list)");
  auto* motion = cmd->add_option("--motion", args->motion, "Marker motion file (.c3d, .trc, .csv) to render instead");
  scene->excludes(motion);
  cmd->add_option("--up", args->up, "Up axis of the motion file: auto, x, y or z")->capture_default_str();
  cmd->add_option("--start", args->start, "Seconds into the motion file to start at")
      ->capture_default_str()
      ->check(FiniteRange(0, 1e7));
  cmd->add_option("--duration", args->duration, "Seconds of scene or motion to render (0: the whole)")
      ->capture_default_str()
      ->check(FiniteRange(0, 1e7));
  auto* cams = cmd->add_option("--cameras", args->cameras, "Ring of N cameras around a 4 m x 4 m volume (4, 6, 8, ...)")
                   ->capture_default_str();
  auto* rig = cmd->add_option("--rig", args->rig, "Rig file to use instead of a ring")->check(CLI::ExistingFile);
  cams->excludes(rig);
  cmd->add_option("--k1", args->k1, "Radial distortion k1 of the ring cameras (e.g. -0.05)")->capture_default_str();
  cmd->add_option("--frames", args->frames, "Frames per camera (0: the scene's length)")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000000));
  cmd->add_option("--rate", args->rate, "Camera frame rate, Hz")
      ->capture_default_str()
      ->check(FiniteRange(0.001, kMaxRateHz));
  cmd->add_option("--noise", args->noise, "Read noise sigma, DN (8-bit)")->capture_default_str();
  cmd->add_option("--shot-noise", args->shot_noise, "Shot-noise gain, DN per electron (0: off)")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Random seed: same seed, same bytes")->capture_default_str();
  cmd->add_option("--reflections", args->reflections, "Static bright reflections per camera")->capture_default_str();
  cmd->add_option("--occluder",
                  args->occluders,
                  "Occluder (repeatable): sphere:X,Y,Z,R | box:X0,Y0,Z0,X1,Y1,Z1 | cylinder:X,Y,R,Z0,Z1 (metres)");
  cmd->add_option("--hide", args->hide, "Scripted gap (repeatable): CAMERA:MARKER:FIRST:LAST (CAMERA '*' = all)");
  cmd->add_option("--bump",
                  args->bumps,
                  "A camera bumped during the take (repeatable): CAMERA:SECONDS:DEGREES, turned about its centre from "
                  "SECONDS on; rig.json stays the calibrated rig, truth/rig_bumped.json holds the bumped one");
  cmd->add_flag("--no-scene-gaps", args->no_scene_gaps, "Leave out the scene's own scripted gaps (the walker's ankle)");
  cmd->add_option("--diameter", args->diameter, "Marker diameter, m (0: the scene's)")
      ->capture_default_str()
      ->check(FiniteRange(0, 1));
  cmd->add_option("--blur", args->blur, "Lens blur sigma, pixels")->capture_default_str();
  cmd->add_option("--peak", args->peak, "Marker blob peak above background, DN")->capture_default_str();
  cmd->add_option("--background", args->background, "Dark background level, DN")->capture_default_str();
  cmd->add_option("--jitter", args->jitter, "Exposure-time jitter sigma, s")->capture_default_str();
  cmd->add_option("--phase-offsets", args->phase_offsets, "Per-camera exposure offsets, s (one per camera)")
      ->delimiter(',');
  cmd->add_option("--clock-offsets", args->clock_offsets, "Per-camera clock offsets, s (one per camera)")
      ->delimiter(',');
  cmd->add_option("--threads", args->threads, "Worker threads (0: all cores)")->capture_default_str();
  cmd->add_flag("--force", args->force, "Overwrite an earlier recording in DIR");
  cmd->add_flag("-q,--quiet", args->quiet, "No progress output");
  cmd->add_option(
         "--board",
         args->board,
         "--scene board: the ChArUco board, charuco:COLSxROWS:SQUARE[:RATIO[:DICT]] (as glint calibrate board)")
      ->capture_default_str();
  cmd->add_option("-o,--out", args->out, "Recording folder to write");
  cmd->callback([args] { RunSynth(*args); });
}

}  // namespace glint::apps
