#include "calibration/calibration_session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>

#include "capture/image_io.h"
#include "capture/synthetic/renderer.h"
#include "capture/synthetic/scenes.h"
#include "core/error.h"
#include "core/options.h"
#include "core/trc.h"
#include "geometry/triangulation.h"

namespace glint::calibration {

using Eigen::Vector2d;
using Eigen::Vector3d;

Rig NominalRig(const Rig& cameras, double focal_px) {
  if (!(focal_px > 0.0 && std::isfinite(focal_px)))
    throw Error("nominal focal length: expected a positive number of pixels, found " + std::to_string(focal_px));
  Rig rig = cameras;
  for (Camera& cam : rig.cameras) {
    CameraIntrinsics& in = cam.intrinsics;
    if (in.width <= 0 || in.height <= 0)
      throw Error("camera \"" + cam.name + "\": the image size is unknown (" + std::to_string(in.width) + "x" +
                  std::to_string(in.height) + ")");
    in.fx = in.fy = focal_px;
    in.cx = 0.5 * (in.width - 1);
    in.cy = 0.5 * (in.height - 1);
    in.dist = {0, 0, 0, 0, 0};
    cam.cam_from_world = Pose::Identity();
  }
  return rig;
}

Rig RigFromRecordingImages(const RecordingIndex& recording) {
  Rig rig;
  for (const auto& files : recording.cameras) {
    if (!files.video.empty())
      throw Error("camera \"" + files.name + "\": video input (" + files.video +
                  ") is not supported here yet; use an image sequence");
    if (files.frames.empty()) throw Error("camera \"" + files.name + "\": no images in " + recording.folder);
    const std::string path = FrameImagePath(recording.folder, files.name, files.frames.front(), files.extension);
    const capture::GrayImage image = capture::ReadGrayImage(path);
    Camera cam;
    cam.name = files.name;
    cam.intrinsics.width = image.Width();
    cam.intrinsics.height = image.Height();
    rig.cameras.push_back(cam);
  }
  return rig;
}

std::vector<FrameSet> RenderBlobs(const synthetic::SequenceOptions& sequence,
                                  const synthetic::RenderTruthOptions& truth,
                                  const synthetic::RenderNoiseOptions& noise,
                                  const capture::BlobDetectorOptions& detector,
                                  const Rig& rig,
                                  const Trajectories& trajectories,
                                  const Progress& progress) {
  const std::string why = detector.Check();
  if (!why.empty()) throw Error("detector options: " + why);
  const int nc = rig.NumCameras();
  const int num_frames = synthetic::SequenceFrameCount(sequence, trajectories);
  std::vector<FrameSet> frames(num_frames);
  for (int f = 0; f < num_frames; ++f) {
    frames[f].index = f;
    frames[f].timestamp = f / sequence.rate_hz;
    frames[f].cameras.resize(nc);
  }
  // Detectors hold scratch only (no mask): any free one serves any frame.
  std::mutex pool_mutex;
  std::vector<std::unique_ptr<capture::BlobDetector>> pool;
  auto sink = [&](const synthetic::RenderedFrame& r) {
    std::unique_ptr<capture::BlobDetector> det;
    {
      std::lock_guard<std::mutex> lock(pool_mutex);
      if (!pool.empty()) {
        det = std::move(pool.back());
        pool.pop_back();
      }
    }
    if (!det) det = std::make_unique<capture::BlobDetector>(detector);
    CameraObservation& o = frames[r.frame].cameras[r.camera];
    o.camera = r.camera;
    o.frame_id = r.frame;
    o.timestamp = r.clock_time;
    o.present = true;
    o.blobs = det->Detect(r.image->View());
    std::lock_guard<std::mutex> lock(pool_mutex);
    pool.push_back(std::move(det));
  };
  synthetic::ProgressCallback render_progress;
  if (progress) render_progress = [&](int done, int total) { progress("render", done, total); };
  synthetic::RenderSequence(sequence, truth, noise, rig, trajectories, sink, render_progress);
  return frames;
}

std::vector<Vector3d> MeasureStaticMarkers(const Rig& rig,
                                           const std::vector<FrameSet>& frames,
                                           double match_px,
                                           double threshold_px) {
  const int nc = rig.NumCameras();
  std::vector<std::vector<Vector2d>> averaged(nc);
  for (int c = 0; c < nc; ++c) {
    std::vector<Vector2d> reference, sum;
    std::vector<int> seen;
    int frames_with_blobs = 0;
    for (const FrameSet& fs : frames) {
      if (c >= static_cast<int>(fs.cameras.size()) || !fs.cameras[c].present) continue;
      const auto& blobs = fs.cameras[c].blobs.blobs;
      if (blobs.empty()) continue;
      ++frames_with_blobs;
      if (reference.empty()) {
        for (const Blob2D& b : blobs) reference.emplace_back(b.x, b.y);
        sum.assign(reference.size(), Vector2d::Zero());
        seen.assign(reference.size(), 0);
      }
      for (size_t r = 0; r < reference.size(); ++r) {
        double best = match_px;
        int which = -1;
        for (size_t k = 0; k < blobs.size(); ++k) {
          const double d = (Vector2d(blobs[k].x, blobs[k].y) - reference[r]).norm();
          if (d <= best) {
            best = d;
            which = static_cast<int>(k);
          }
        }
        if (which < 0) continue;
        sum[r] += Vector2d(blobs[which].x, blobs[which].y);
        ++seen[r];
      }
    }
    for (size_t r = 0; r < reference.size(); ++r)
      if (2 * seen[r] >= frames_with_blobs && seen[r] > 0) averaged[c].push_back(sum[r] / seen[r]);
  }
  return TriangulateStaticMarkers(rig, averaged, threshold_px);
}

std::string RigCalibrationOptions::Check() const {
  if (std::string problem = wand.Check(); !problem.empty()) return problem;
  if (!(static_match_px > 0.0)) return std::string("RigCalibrationOptions.static_match_px: expected > 0 pixels");
  if (!(static_threshold_px > 0.0))
    return std::string("RigCalibrationOptions.static_threshold_px: expected > 0 pixels");
  if (!(floor_max_rms_m > 0.0)) return std::string("RigCalibrationOptions.floor_max_rms_m: expected > 0 metres");
  return {};
}

namespace {

// The end-to-end length error of a three-marker wand triangulated per frame with `rig`
// (geometry::TriangulateRobust over the frame's usable observations): count, mean and std, mm.
void CheckWandLength(const WandOptions& options,
                     const Rig& rig,
                     const WandSequence& sequence,
                     int* samples,
                     double* mean_mm,
                     double* std_mm) {
  *samples = 0;
  *mean_mm = *std_mm = 0.0;
  if (sequence.wand.NumMarkers() != 3) return;
  const std::vector<WandObservation> obs = ExtractWandObservations(options, sequence, rig.NumCameras());
  std::map<int64_t, std::vector<const WandObservation*>> by_frame;
  for (const auto& o : obs) by_frame[o.frame].push_back(&o);
  std::vector<double> errors;
  for (const auto& [frame, views] : by_frame) {
    if (views.size() < 2) continue;
    Vector3d ends[2];
    bool ok = true;
    for (int e = 0; e < 2 && ok; ++e) {
      std::vector<geometry::Observation> rays;
      for (const auto* v : views) rays.push_back({v->camera, v->markers[e == 0 ? 0 : 2]});
      const auto X = geometry::TriangulateRobust(rig.cameras, rays, options.outlier_px, 2);
      ok = X.has_value();
      if (ok) ends[e] = *X;
    }
    if (ok) errors.push_back(1000.0 * ((ends[1] - ends[0]).norm() - sequence.wand.Length()));
  }
  if (errors.empty()) return;
  double mean = 0.0, var = 0.0;
  for (double e : errors) mean += e;
  mean /= errors.size();
  for (double e : errors) var += (e - mean) * (e - mean);
  *samples = static_cast<int>(errors.size());
  *mean_mm = mean;
  *std_mm = std::sqrt(var / errors.size());
}

}  // namespace

std::string ScaleDistance::Check() const {
  if (metres == 0.0 && camera_a.empty() && camera_b.empty()) return {};  // none given
  if (!(metres > 0.0 && std::isfinite(metres)))
    return "scale distance: expected a positive number of metres, found " + std::to_string(metres);
  if (camera_a.empty() || camera_b.empty()) return std::string("scale distance: name two cameras");
  if (camera_a == camera_b) return "scale distance: two different cameras are needed, found \"" + camera_a + "\" twice";
  return {};
}

ScaleDistance ParseScaleDistance(const std::string& text) {
  const std::string expected = "expected CAM_A,CAM_B,METRES (the distance between two cameras' centres)";
  const size_t c1 = text.find(','), c2 = c1 == std::string::npos ? c1 : text.find(',', c1 + 1);
  if (c2 == std::string::npos || text.find(',', c2 + 1) != std::string::npos)
    throw Error("scale distance \"" + text + "\": " + expected);
  ScaleDistance d;
  d.camera_a = text.substr(0, c1);
  d.camera_b = text.substr(c1 + 1, c2 - c1 - 1);
  const std::string metres = text.substr(c2 + 1);
  size_t used = 0;
  try {
    d.metres = std::stod(metres, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != metres.size() || !(d.metres > 0.0) || !std::isfinite(d.metres))
    throw Error("scale distance \"" + text + "\": \"" + metres + "\" is not a positive number of metres; " + expected);
  CheckOptions(d);
  return d;
}

const char* ScaleSourceName(ScaleSource source) {
  switch (source) {
    case ScaleSource::kWand:
      return "three-marker wand";
    case ScaleSource::kLFrame:
      return "L-frame";
    case ScaleSource::kDistance:
      return "camera distance";
    case ScaleSource::kArbitrary:
      break;
  }
  return "arbitrary";
}

namespace {

// Multiplies every length of a wand calibration (camera positions, points) by s.
void ScaleWandResult(double s, WandResult* w) {
  for (Camera& cam : w->rig.cameras) cam.cam_from_world.translation *= s;
  for (Vector3d& p : w->points) p *= s;
  geometry::Similarity3 scaled;
  scaled.scale = s;
  MoveWandPath(scaled, &w->wand_path);
}

// The camera of that name in the rig, else glint::Error listing the rig's cameras.
int ScaleCamera(const Rig& rig, const std::string& name) {
  const int c = rig.FindCamera(name);
  if (c >= 0) return c;
  std::string names;
  for (const Camera& cam : rig.cameras) names += (names.empty() ? "" : ", ") + cam.name;
  throw Error("scale distance: camera \"" + name + "\" is not in the rig (its cameras: " + names + ")");
}

// An arbitrary scale made explicit: the rig rescaled so that its first two chained cameras (or
// cameras 0 and 1) are one unit apart. Returns what one unit is.
std::string NormaliseArbitraryScale(WandResult* w) {
  int a = 0, b = 1;
  if (!w->tree.empty()) std::tie(a, b) = w->tree.front();
  const double d = (w->rig.cameras[a].CentreInWorld() - w->rig.cameras[b].CentreInWorld()).norm();
  if (!(d > 0.0) || !std::isfinite(d))
    throw Error("wand calibration: cameras \"" + w->rig.cameras[a].name + "\" and \"" + w->rig.cameras[b].name +
                "\" coincide; the rig's scale cannot be set");
  ScaleWandResult(1.0 / d, w);
  return "the distance between the centres of " + w->rig.cameras[a].name + " and " + w->rig.cameras[b].name;
}

}  // namespace

RigCalibration CalibrateRig(const RigCalibrationOptions& options,
                            const Rig& initial,
                            const std::vector<WandSequence>& wand,
                            const std::vector<FrameSet>& lframe,
                            const std::vector<Vector3d>& lframe_known,
                            const Progress& progress) {
  CheckOptions(options);
  bool any_three = false;
  for (const WandSequence& seq : wand) any_three = any_three || seq.wand.NumMarkers() == 3;
  const bool have_distance = options.scale_distance.metres > 0.0;
  if (!any_three && lframe.empty() && !have_distance && !options.arbitrary_scale && !options.wand.allow_unknown_scale)
    throw Error(
        "wand calibration: only one-marker wand recordings, so the scale is unknown; give it with an L-frame "
        "recording (--lframe), a known distance between two cameras (--scale-distance CAM_A,CAM_B,METRES), a "
        "three-marker wand recording, or accept an arbitrary scale (--arbitrary-scale)");
  int distance_a = -1, distance_b = -1;
  if (have_distance) {
    distance_a = ScaleCamera(initial, options.scale_distance.camera_a);
    distance_b = ScaleCamera(initial, options.scale_distance.camera_b);
  }
  RigCalibration out;
  WandOptions wand_options = options.wand;
  wand_options.allow_unknown_scale = wand_options.allow_unknown_scale || !any_three;
  out.wand = CalibrateWand(wand_options, initial, wand, progress);
  out.scale = out.wand.scale_known ? ScaleSource::kWand : ScaleSource::kArbitrary;
  if (!out.wand.scale_known) out.scale_unit = NormaliseArbitraryScale(&out.wand);
  if (have_distance) {
    const double d =
        (out.wand.rig.cameras[distance_a].CentreInWorld() - out.wand.rig.cameras[distance_b].CentreInWorld()).norm();
    out.scale_applied = options.scale_distance.metres / d;
    ScaleWandResult(out.scale_applied, &out.wand);
    out.scale = ScaleSource::kDistance;
    out.scale_unit.clear();
  }
  out.rig = out.wand.rig;
  out.wand_path = out.wand.wand_path;
  for (const WandSequence& seq : wand)
    if (seq.wand.NumMarkers() == 3 && out.wand_check_samples == 0)
      CheckWandLength(
          options.wand, out.wand.rig, seq, &out.wand_check_samples, &out.wand_check_mean_mm, &out.wand_check_std_mm);
  WandResult moved = out.wand;
  if (out.wand_check_samples > 0) {  // the report shows the independent figure
    moved.wand_error_mean_mm = out.wand_check_mean_mm;
    moved.wand_error_std_mm = out.wand_check_std_mm;
    moved.wand_samples = out.wand_check_samples;
  }
  if (!lframe.empty()) {
    out.lframe_measured =
        MeasureStaticMarkers(out.wand.rig, lframe, options.static_match_px, options.static_threshold_px);
    if (out.lframe_measured.size() < lframe_known.size())
      throw Error("L-frame: " + std::to_string(out.lframe_measured.size()) + " of its " +
                  std::to_string(lframe_known.size()) +
                  " markers were found in two or more cameras; every marker must be seen by at least two cameras "
                  "(and the wand calibration must be right)");
    const bool with_scale = out.scale == ScaleSource::kArbitrary;
    out.floor = FloorFromLFrame(out.wand.rig, out.lframe_measured, lframe_known, options.floor_max_rms_m, with_scale);
    if (with_scale) {
      out.scale = ScaleSource::kLFrame;
      out.scale_applied = out.floor.floor_from_rig.scale;
      out.scale_unit.clear();
    }
    out.has_floor = true;
    out.rig = out.floor.rig;
    moved.rig = out.rig;
    for (Vector3d& p : moved.points) p = out.floor.floor_from_rig * p;
    MoveWandPath(out.floor.floor_from_rig, &out.wand_path);
  }
  out.report = MakeReport(moved);
  return out;
}

void MoveWandPath(const geometry::Similarity3& to_from_path, Trajectories* path) {
  for (int f = 0; f < path->NumFrames(); ++f)
    for (int m = 0; m < path->NumMarkers(); ++m)
      if (path->Valid(f, m)) path->At(f, m).position = to_from_path * path->At(f, m).position;
}

std::string WandPathFile(const std::string& rig_path) {
  const std::filesystem::path rig(rig_path);
  return (rig.parent_path() / (rig.stem().string() + ".wand.trc")).string();
}

std::string WriteWandPath(const std::string& rig_path, const Trajectories& path) {
  const std::string file = WandPathFile(rig_path);
  WriteTrc(file, path);
  return file;
}

std::string SyntheticCalibrationOptions::Check() const {
  if (!(focal_error > -0.5 && focal_error < 0.5))
    return std::string("SyntheticCalibrationOptions.focal_error: expected a fraction in (-0.5, 0.5)");
  if (!(wand_seconds > 0.0 && wand_rate_hz > 0.0))
    return std::string("SyntheticCalibrationOptions.wand_seconds, wand_rate_hz: expected > 0");
  if (!(lframe_seconds >= 0.0 && lframe_rate_hz > 0.0))
    return std::string("SyntheticCalibrationOptions.lframe_seconds: expected >= 0 (0: no floor); lframe_rate_hz > 0");
  if (reflections_per_camera < 0)
    return std::string("SyntheticCalibrationOptions.reflections_per_camera: expected >= 0");
  if (threads < 0) return std::string("SyntheticCalibrationOptions.threads: expected 0 (automatic) or more");
  if (std::string problem = noise.Check(); !problem.empty()) return problem;
  if (std::string why = detector.Check(); !why.empty()) return "SyntheticCalibrationOptions.detector: " + why;
  if (std::string problem = calibration.Check(); !problem.empty()) return problem;
  return {};
}

RigCalibration CalibrateSyntheticRig(const SyntheticCalibrationOptions& options,
                                     const Rig& truth,
                                     const Progress& progress) {
  CheckOptions(options);
  if (truth.NumCameras() < 2) throw Error("synthetic calibration: the rig needs at least two cameras");
  const std::vector<synthetic::Reflection> reflections =
      synthetic::RandomReflections(truth, options.reflections_per_camera, options.noise.seed + 101);
  auto render = [&](const std::string& name, double seconds, double rate, const char* stage) {
    synthetic::SceneOptions so;
    so.rate_hz = rate;
    so.duration = seconds;
    so.wand_offsets = GlintWand().offsets;
    so.lframe_markers = GlintLFrameMarkers(synthetic::Scene().marker_diameter);
    const synthetic::Scene scene = synthetic::MakeScene(name, so);
    synthetic::SequenceOptions seq;
    seq.rate_hz = rate;
    seq.threads = options.threads;
    synthetic::RenderTruthOptions t = synthetic::TruthForScene(scene, rate);
    t.reflections = reflections;
    Progress staged;
    if (progress) staged = [&](const char*, int done, int total) { progress(stage, done, total); };
    return RenderBlobs(seq, t, options.noise, options.detector, truth, scene.trajectories, staged);
  };
  WandSequence wand;
  wand.wand = GlintWand();
  wand.frames = render("wand", options.wand_seconds, options.wand_rate_hz, "render wand");
  std::vector<FrameSet> lframe;
  if (options.lframe_seconds > 0.0)
    lframe = render("lframe", options.lframe_seconds, options.lframe_rate_hz, "render L-frame");
  const Rig initial = NominalRig(truth, (1.0 + options.focal_error) * truth.cameras[0].intrinsics.fx);
  if (progress) progress("calibrate", 0, 1);
  RigCalibration r = CalibrateRig(
      options.calibration, initial, {wand}, lframe, GlintLFrameMarkers(synthetic::Scene().marker_diameter));
  if (progress) progress("calibrate", 1, 1);
  return r;
}

}  // namespace glint::calibration
