#include "studio/studio.h"

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <thread>
#include <tuple>
#include <utility>

#include <nlohmann/json.hpp>

#include "calibration/calibration_session.h"
#include "capture/camera_config.h"
#include "capture/playback_source.h"
#include "capture/recording_blobs.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/v4l2_source.h"
#include "core/error.h"
#include "core/recording.h"
#include "core/rig_covariance.h"
#include "core/trc.h"
#include "live/live_pipeline.h"
#include "live/stream.h"
#include "nodes/node_hub.h"
#include "studio/protocol.h"
#include "studio/reflection_mask.h"
#include "studio/volume_layer.h"

namespace glint::studio {
namespace {

using nlohmann::json;

void WriteFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(path + ": cannot write (" + tmp + ")");
    out << text;
    out.flush();
    if (!out) throw Error(path + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw Error(path + ": cannot replace: " + ec.message());
}

}  // namespace

std::string DefaultWebRoot() {
  const char* env = std::getenv("GLINT_STUDIO_WEB");
  if (env && *env) return env;
#ifdef GLINT_STUDIO_WEB_DIR
  return GLINT_STUDIO_WEB_DIR;
#else
  return "studio/web";
#endif
}

std::string StudioOptions::Check() const {
  if (rig_path.empty() && recording.empty()) return "give --rig RIG.json, --recording DIR, or both";
  if (!(speed > 0.0 && speed <= 16.0)) return "speed: expected (0, 16]";
  if (realtime_priority < 0 || realtime_priority > 99) return "realtime_priority: expected 0..99";
  std::string why = server.Check();
  if (!why.empty()) return why;
  if (why = wizard.Check(); !why.empty()) return why;
  return viewer.Check();
}

struct Studio::Impl {
  StudioOptions options;
  Rig rig;       // the cameras run (the rig file's, else the recording's)
  Rig rig_file;  // as read from options.rig_path, written back with the thresholds
  std::optional<RecordingIndex> recording;
  double rate_hz = 120.0;
  std::unique_ptr<RecordingReview> review;
  std::unique_ptr<WebServer> server;
  std::unique_ptr<LiveViewer> viewer;
  std::unique_ptr<CalibrationWizard> wizard;
  std::vector<std::unique_ptr<live::LiveStream>> streams;  // opened once; fed by every pipeline run

  std::mutex mutex;
  std::vector<int> thresholds;              // under mutex, per rig camera
  std::vector<Image8> masks;                // under mutex, per rig camera: static reflections (empty: none)
  std::vector<std::string> backends;        // per rig camera: the source's backend ("" : none)
  std::vector<std::string> local_backends;  // per rig camera of backend "node": its node's source's ("" : unknown)
  std::vector<json> controls;               // under mutex, per rig camera: device controls set, by source field
  std::mutex learn_mutex;
  std::vector<std::unique_ptr<ReflectionMaskLearner>> learners;  // under learn_mutex: masks being learnt
  live::LivePipeline* pipeline = nullptr;                        // under mutex, while one runs
  // Under mutex: the last run's refined rig and its cameras (LivePipeline::RefinedRig), when it had any.
  std::optional<std::pair<Rig, std::vector<std::string>>> last_refined;

  std::atomic<bool> stop_pipeline{false};
  std::atomic<bool> run_stop{false};  // ends the current run (stop, or a restart to start/stop a take)
  std::atomic<bool> restart{false};   // the current run ends to start again at once
  std::string record_folder;          // under mutex: the take the next run records ("": none)
  std::atomic<bool> serving{false};   // server and viewer both exist: handlers may run
  std::atomic<int> full_view{-1};
  bool setup = false;                          // --rig names a file that does not exist yet: the page makes it
  std::string volume_text;                     // the map of the volume for the 3D view (volume_layer.h); "" : none
  std::string wand_text;                       // where the calibration's wand was seen (volume_layer.h); "" : none
  std::optional<Trajectories> wand_samples;    // ... as read (world metres)
  std::optional<std::string> saved_wand_path;  // under mutex: Studio::SavedWandPath
  std::atomic<bool> reload{false};             // the page wrote the rig: Run returns to start again on it

  struct ReviewJob {
    int client = 0;
    int64_t frame = 0;
    std::string id_json;
  };
  std::mutex review_mutex;
  std::condition_variable review_wake;
  std::optional<ReviewJob> review_job;  // under review_mutex: the latest request (older ones are replaced)
  bool review_stop = false;             // under review_mutex

  void Say(const std::string& line) {
    std::fprintf(stderr, "glint studio: %s\n", line.c_str());
    std::fflush(stderr);
    if (server) server->Broadcast(TextMessage(json({{"type", "message"}, {"text", line}}).dump(), true));
  }

  capture::BlobDetectorOptions DetectorFor(int c) const {
    capture::BlobDetectorOptions o;
    o.threshold = thresholds[c];
    return o;
  }

  // Under mutex: camera c's detector (threshold and mask) into the pipeline, and its tile redrawn.
  void ApplyDetector(int c) {
    const capture::BlobDetector d = DetectorWithMask(DetectorFor(c), masks[c]);
    if (pipeline) pipeline->SetDetector(c, d);
    if (options.nodes && backends[c] == "node") options.nodes->SetDetector(c, thresholds[c], masks[c]);
    viewer->Redraw(c, d);  // the tile shows the new blobs at once, also when no new frame comes
  }

  std::vector<std::unique_ptr<capture::CameraSource>> OpenSources(bool* playback) {
    std::vector<std::unique_ptr<capture::CameraSource>> sources;
    *playback = recording.has_value();
    if (recording) {
      for (int c = 0; c < rig.NumCameras(); ++c) {
        capture::PlaybackSourceOptions po;
        po.folder = options.recording;
        po.camera = rig.cameras[c].name;
        po.camera_index = c;
        po.realtime = true;
        po.speed = options.speed;
        po.rate_hz = rate_hz;
        po.width = rig.cameras[c].intrinsics.width;
        po.height = rig.cameras[c].intrinsics.height;
        sources.push_back(std::make_unique<capture::PlaybackSource>(po, *recording));
      }
      return sources;
    }
    const std::filesystem::path rig_dir = std::filesystem::path(options.rig_path).parent_path();
    *playback = true;  // every camera replays footage: frame-id grouping
    for (int c = 0; c < rig.NumCameras(); ++c) {
      capture::CameraSourceConfig config = capture::ParseCameraSource(rig, c, options.rig_path);
      if (config.backend == capture::CameraSourceConfig::Backend::kPlayback) {
        auto& folder = config.playback.folder;
        if (std::filesystem::path(folder).is_relative() && std::filesystem::exists(rig_dir / folder))
          folder = (rig_dir / folder).string();
      } else {
        *playback = false;
      }
      sources.push_back(capture::OpenCameraSource(config));
    }
    return sources;
  }

  void RunPipelineOnce() {
    bool playback = false;
    auto sources = OpenSources(&playback);
    live::LivePipelineOptions o;
    o.fill.method = predict::kBestCausal;
    o.frame_rate = rate_hz;
    o.grouper.mode =
        playback ? capture::FrameGrouperOptions::Mode::kFrameId : capture::FrameGrouperOptions::Mode::kTimestamp;
    o.status_interval = options.viewer.status_interval;
    o.collect_trajectories = false;
    o.realtime_priority = playback ? 0 : options.realtime_priority;
    {
      std::lock_guard<std::mutex> lock(mutex);
      o.record_folder = record_folder;
    }
    // Node cameras record the take on their nodes, under each node's --record-to (docs/nodes.md):
    // asked of this run's sources (the last run's have stopped theirs).
    if (options.nodes) options.nodes->SetRecording(std::filesystem::path(o.record_folder).filename().string());
    live::LivePipeline p(o, rig, std::move(sources));
    wizard->NewRun();
    CalibrationWizard* w = wizard.get();
    viewer->Attach(p, [w](capture::Frame& f, const BlobList& b) { w->Tap(f, b); });
    for (auto& s : streams) {
      live::LiveStream* stream = s.get();
      p.AddSink([stream](const live::LiveFrame& f) { stream->Send(f); });
    }
    // The camera monitor's lines (a camera moved, used again) come with its state at once.
    p.SetMessageHandler([this, &p](const std::string& line) {
      Say(line);
      if (server) server->Broadcast(TextMessage(WatchJson(rig, p.WatchedCameras())));
    });
    {
      std::lock_guard<std::mutex> lock(mutex);
      for (int c = 0; c < rig.NumCameras(); ++c) {
        p.SetDetector(c, DetectorWithMask(DetectorFor(c), masks[c]));
        if (options.nodes && backends[c] == "node") options.nodes->SetDetector(c, thresholds[c], masks[c]);
      }
      pipeline = &p;
    }
    const live::LiveStats final_stats = p.Run(&run_stop);
    {
      std::lock_guard<std::mutex> lock(mutex);
      pipeline = nullptr;
      std::vector<std::string> refined;
      Rig r = p.RefinedRig(&refined);
      if (!refined.empty()) last_refined = {std::move(r), std::move(refined)};  // kept over the replay's loops
    }
    if (!o.record_folder.empty()) wizard->SetBoardTake(o.record_folder);  // a take ended: the next board take
    if (!o.record_folder.empty() && options.nodes)
      for (const std::string& line : options.nodes->RecordingLines()) Say(line);
    // A replay that starts again keeps showing the last periodic figures (not "stopped" in between).
    if (!(recording && options.loop)) viewer->SetFinalStats(final_stats);
  }

  void PipelineLoop() {
    while (!stop_pipeline) {
      run_stop = false;
      if (stop_pipeline) break;  // Run sets stop_pipeline before run_stop: a stop is never lost
      try {
        RunPipelineOnce();
      } catch (const std::exception& e) {
        Say(std::string("pipeline: ") + e.what());
      }
      if (stop_pipeline) break;
      if (restart.exchange(false)) continue;
      if (recording && !options.loop) break;
      // Live cameras that all ended or failed: try again in a second (a replugged camera comes back).
      if (!recording)
        for (int i = 0; i < 20 && !stop_pipeline; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }

  std::string HelloText() {
    HelloInfo info;
    info.mode = setup ? "setup" : recording ? "recording" : "live";
    info.rig_path = options.rig_path;
    info.recording = options.recording;
    info.record_root = options.record_root;
    info.review_frames = review ? review->NumFrames() : 0;
    info.rate_hz = rate_hz;
    info.backends = backends;
    for (size_t c = 0; c < backends.size(); ++c)  // a node camera's controls are in its node's source's units
      if (!local_backends[c].empty()) info.backends[c] = local_backends[c];
    {
      std::lock_guard<std::mutex> lock(mutex);
      info.thresholds = thresholds;
      for (const json& c : controls) info.controls.push_back(c.dump());
    }
    return HelloJson(rig, info);
  }

  void OnConnect(int client) {
    if (!serving) return;
    server->Send(client, TextMessage(HelloText()));
    if (viewer) server->Send(client, TextMessage(viewer->StatusText()));
    server->Send(client, TextMessage(StreamsText()));
    if (!volume_text.empty()) server->Send(client, TextMessage(volume_text));
    if (!wand_text.empty()) server->Send(client, TextMessage(wand_text));
    if (wizard) server->Send(client, TextMessage(wizard->StateJson()));
  }

  // Under mutex: the thresholds and device controls into the rig file's sources.
  std::string SaveRig() {
    if (options.rig_path.empty()) return "not saved (no --rig)";
    for (int c = 0; c < rig_file.NumCameras(); ++c) {
      const int k = rig.FindCamera(rig_file.cameras[c].name);
      if (k < 0) continue;
      auto& extra = rig_file.cameras[c].extra;
      json src = json::object();
      const auto it = extra.find("source");
      if (it != extra.end()) src = json::parse(it->second, nullptr, false);
      if (!src.is_object()) src = json::object();
      if (!src.contains("backend") && recording)
        src = {{"backend", "playback"},
               {"folder", std::filesystem::absolute(options.recording).string()},
               {"realtime", true}};
      src["threshold"] = thresholds[k];
      // A node camera's device controls belong to the source its node opens ("local").
      json& target = backends[k] == "node" && src.contains("local") && src["local"].is_object() ? src["local"] : src;
      for (const auto& [field, value] : controls[k].items()) target[field] = value;
      extra["source"] = src.dump();
    }
    WriteFileAtomically(options.rig_path, SerializeRig(rig_file));
    return "saved to " + options.rig_path;
  }

  std::string SetThreshold(int camera, int value) {
    std::lock_guard<std::mutex> lock(mutex);
    std::string who;
    for (int c = 0; c < rig.NumCameras(); ++c) {
      if (camera >= 0 && c != camera) continue;
      thresholds[c] = value;
      viewer->SetThresholds(thresholds);
      ApplyDetector(c);
      who += (who.empty() ? "" : ", ") + rig.cameras[c].name;
    }
    return "threshold " + std::to_string(value) + " for " + who + "; " + SaveRig();
  }

  // A device control on camera c while it runs: the value read back is saved into its source.
  std::string SetControl(int c, capture::CameraControl control, double value, std::string* data) {
    std::lock_guard<std::mutex> lock(mutex);
    // A node camera's control goes to its node (nodes/node_source.h), in the units of its node's source.
    const bool node = backends[c] == "node";
    const std::string units = node ? local_backends[c] : backends[c];
    if (!node && units != "v4l2" && units != "aravis")
      throw Error(rig.cameras[c].name + ": " + capture::CameraControlName(control) + ": " +
                  (backends[c].empty() ? "no source" : backends[c] + " source") +
                  ": recorded footage has no device controls");
    if (!pipeline) throw Error("set_control: the cameras are not running (yet); try again in a second");
    const capture::CameraControlReading r = pipeline->SetCameraControl(c, control, value);
    const bool known = units == "v4l2" || units == "aravis";  // else not saved: the node's source is not in this rig
    const std::string field = known ? capture::CameraControlSourceField(control, units) : "";
    const bool integer =
        units == "v4l2" && control != capture::CameraControl::kFrameRate;  // V4L2 controls are integers
    if (known) controls[c][field] = integer ? json(std::lround(r.value)) : json(r.value);
    *data = json({{"camera", rig.cameras[c].name},
                  {"control", capture::CameraControlName(control)},
                  {"field", field},
                  {"value", r.value},
                  {"min", r.min},
                  {"max", r.max}})
                .dump();
    char text[160];
    std::snprintf(text,
                  sizeof(text),
                  "%s of %s: asked %g, the device reads back %g; ",
                  capture::CameraControlName(control).c_str(),
                  rig.cameras[c].name.c_str(),
                  value,
                  r.value);
    return text + (known ? SaveRig() : "not saved (the rig does not say which source the node opens)");
  }

  // Learning: every camera's next `frames` frames (as the picture encoder takes them) are counted;
  // clearing: the mask goes at once (and its file).
  std::string Mask(int camera, bool learn, int frames) {
    std::string who;
    for (int c = 0; c < rig.NumCameras(); ++c) {
      if (camera >= 0 && c != camera) continue;
      who += (who.empty() ? "" : ", ") + rig.cameras[c].name;
      if (learn && backends[c] == "node")
        throw Error(rig.cameras[c].name +
                    ": a node camera's mask is not learnt here (its frames stay on the node); a mask file beside "
                    "the rig (" +
                    MaskPath(options.rig_path, rig.cameras[c].name) + ") is sent to its node");
      if (learn) {
        ReflectionMaskOptions mo;
        mo.frames = frames;
        int threshold = 0;
        {
          std::lock_guard<std::mutex> lock(mutex);
          threshold = thresholds[c];
        }
        std::lock_guard<std::mutex> lock(learn_mutex);
        learners[c] = std::make_unique<ReflectionMaskLearner>(mo, threshold);
        continue;
      }
      {
        std::lock_guard<std::mutex> lock(learn_mutex);
        learners[c].reset();
      }
      std::lock_guard<std::mutex> lock(mutex);
      masks[c] = Image8();
      ApplyDetector(c);
      if (!options.rig_path.empty()) std::filesystem::remove(MaskPath(options.rig_path, rig.cameras[c].name));
      server->Broadcast(TextMessage(json({{"type", "mask"}, {"camera", rig.cameras[c].name}, {"masked", 0}}).dump()));
    }
    if (learn)
      return "learning the reflection mask of " + who + " from " + std::to_string(frames) +
             " frames (keep the wand out of view)";
    return "reflection mask cleared for " + who;
  }

  // The streams being sent, with their counters (the page lists them).
  std::string StreamsText() const {
    json list = json::array();
    for (const auto& s : streams) {
      const live::LiveStreamStats st = s->Stats();
      list.push_back({{"url", s->Url()},
                      {"frames", st.frames},
                      {"frames_sent", st.frames_sent},
                      {"send_errors", st.send_errors},
                      {"clients", st.clients},
                      {"frames_dropped", st.frames_dropped}});
    }
    return json({{"type", "streams"}, {"streams", list}}).dump();
  }

  // The connected cameras, as `glint cameras` lists them.
  static std::string ListCameras(bool aravis) {
    json v = json::array(), a = json::array();
    for (const capture::V4l2DeviceInfo& d : capture::ListV4l2Devices())
      v.push_back({{"path", d.path},
                   {"card", d.card},
                   {"driver", d.driver},
                   {"bus", d.bus_info},
                   {"serial", d.serial},
                   {"formats", d.formats}});
    if (aravis)
      for (const capture::AravisCameraInfo& c : capture::ListAravisCameras())
        a.push_back({{"id", c.id},
                     {"vendor", c.vendor},
                     {"model", c.model},
                     {"serial", c.serial},
                     {"address", c.address},
                     {"protocol", c.protocol}});
    return json({{"v4l2", v}, {"aravis", a}, {"aravis_scanned", aravis}}).dump();
  }

  // Setup mode: the rig file from the cameras chosen in the page (names, sources, sizes), with
  // placeholder poses on a ring and nominal intrinsics (fx = fy = width) until it is calibrated.
  std::string MakeRig(const std::vector<ControlRequest::NewCamera>& cameras) {
    if (!setup)
      throw Error("make_rig: only when glint studio starts with --rig naming a file that does not exist yet (" +
                  (options.rig_path.empty() ? std::string("no --rig") : options.rig_path + " exists") + ")");
    synthetic::RingLayoutOptions ring;
    ring.num_cameras = static_cast<int>(cameras.size());
    const Rig placed = synthetic::MakeRingRig(ring);
    Rig out;
    for (size_t i = 0; i < cameras.size(); ++i) {
      const ControlRequest::NewCamera& n = cameras[i];
      Camera cam;
      cam.name = n.name;
      cam.cam_from_world = placed.cameras[i].cam_from_world;
      cam.intrinsics.width = n.width;
      cam.intrinsics.height = n.height;
      cam.intrinsics.fx = cam.intrinsics.fy = n.width;
      cam.intrinsics.cx = 0.5 * (n.width - 1);
      cam.intrinsics.cy = 0.5 * (n.height - 1);
      json src = n.backend == "v4l2" ? json({{"backend", "v4l2"}, {"device", n.device}})
                                     : json({{"backend", "aravis"}, {"camera", n.device}});
      if (n.frame_rate > 0.0) src["frame_rate"] = n.frame_rate;
      cam.extra["source"] = src.dump();
      cam.extra["calibrated"] = "false";
      out.cameras.push_back(cam);
    }
    for (int c = 0; c < out.NumCameras(); ++c)
      capture::ParseCameraSource(out, c, options.rig_path);  // as glint live reads it
    WriteFileAtomically(options.rig_path, SerializeRig(out));
    reload = true;
    return "rig with " + std::to_string(out.NumCameras()) + " cameras written to " + options.rig_path +
           "; starting its cameras (calibrate it next)";
  }

  // The wizard's calibration into the rig file (poses, intrinsics, the calibration's figures; the
  // sources and thresholds as SaveRig keeps them); the studio then starts again on it.
  std::string SaveCalibration() {
    if (options.rig_path.empty())
      throw Error(
          "save: start glint studio with --rig RIG.json to save the calibration (it writes only the rig file named "
          "on the command line)");
    const Rig calibrated = wizard->Result();
    std::string saved;
    {
      std::lock_guard<std::mutex> lock(mutex);
      // The calibration's covariance names later cameras in its cross blocks: kept only when the rig
      // file holds the calibrated cameras in the same order (core/rig_covariance.h).
      bool same_cameras = rig_file.NumCameras() == calibrated.NumCameras();
      for (int c = 0; same_cameras && c < rig_file.NumCameras(); ++c)
        same_cameras = rig_file.cameras[c].name == calibrated.cameras[c].name;
      for (Camera& cam : rig_file.cameras) {
        const int k = calibrated.FindCamera(cam.name);
        if (k < 0) continue;
        const Camera& from = calibrated.cameras[k];
        cam.intrinsics = from.intrinsics;
        cam.cam_from_world = from.cam_from_world;
        if (!same_cameras) cam.extra.erase(kCalibrationCovarianceKey);
        for (const char* field : {"calibrated",
                                  "wand_rms_px",
                                  kWandNoiseKey,
                                  "board_rms_px",
                                  "scale",
                                  "scale_unit",
                                  "mirrored",
                                  same_cameras ? kCalibrationCovarianceKey : ""}) {
          if (!*field) continue;
          const auto it = from.extra.find(field);
          if (it != from.extra.end()) {
            cam.extra[field] = it->second;
          } else {
            cam.extra.erase(field);  // an earlier calibration's figure, not this one's
          }
        }
      }
      saved = SaveRig();
      saved += SaveWandPath();
    }
    reload = true;
    return "calibration " + saved + "; starting again on it";
  }

  // Under mutex, after SaveRig: the wizard's wand samples beside the rig file; an earlier
  // calibration's file there is removed when this one has none (a board calibration).
  std::string SaveWandPath() {
    const std::optional<Trajectories> path = wizard->WandPath();
    const std::string file = calibration::WandPathFile(options.rig_path);
    saved_wand_path = "";
    if (path) {
      try {
        saved_wand_path = calibration::WriteWandPath(options.rig_path, *path);
      } catch (const Error& e) {
        return std::string(", the wand samples not saved: ") + e.what();
      }
      return ", wand samples to " + file;
    }
    std::error_code error;
    if (std::filesystem::remove(file, error)) return ", " + file + " (an earlier wand calibration's) removed";
    return "";
  }

  // The "wand_samples" message (volume_layer.h) of options.wand_samples_path, else of the file beside
  // the rig file run; "" when there is none. A --samples file that cannot be read is an error; one
  // beside the rig is said and left out.
  void LoadWandSamples(const std::string& rig_file) {
    const bool given = !options.wand_samples_path.empty();
    const std::string file = given ? options.wand_samples_path : calibration::WandPathFile(rig_file);
    if (!given && (rig_file.empty() || !std::filesystem::exists(file))) return;
    try {
      wand_samples = ReadTrajectories(file);
      wand_text = WandSamplesJson(*wand_samples, file, VolumeLayerOptions());
    } catch (const Error& e) {
      if (given) throw Error(std::string("glint studio: --samples: ") + e.what());
      std::fprintf(stderr, "glint studio: the wand samples are not drawn: %s\n", e.what());
    }
  }

  std::string RefinedRigPath() const {
    if (!options.refined_rig_path.empty()) return options.refined_rig_path;
    const std::filesystem::path rig_file = options.rig_path.empty()
                                               ? std::filesystem::path(options.recording) / "rig.json"
                                               : std::filesystem::path(options.rig_path);
    return (rig_file.parent_path() / (rig_file.stem().string() + ".refined.json")).string();
  }

  // The rig file (else the rig run) with the poses the camera monitor re-estimated, to RefinedRigPath.
  std::string SaveRefinedRig(std::string* data) {
    std::lock_guard<std::mutex> lock(mutex);
    std::vector<std::string> refined;
    Rig from;
    if (pipeline) from = pipeline->RefinedRig(&refined);
    if (refined.empty() && last_refined) std::tie(from, refined) = *last_refined;
    if (refined.empty())
      throw Error(
          "save_refined_rig: no camera has been re-estimated yet (a camera found moved is used again, with its new "
          "pose, once its residuals are back to normal)");
    Rig out = options.rig_path.empty() ? rig : rig_file;
    json cameras = json::array();
    for (Camera& cam : out.cameras) {
      const int k = from.FindCamera(cam.name), r = rig.FindCamera(cam.name);
      if (k < 0 || r < 0) continue;
      const Pose& now = from.cameras[k].cam_from_world;
      if (now.rotation.coeffs() == rig.cameras[r].cam_from_world.rotation.coeffs() &&
          now.translation == rig.cameras[r].cam_from_world.translation)
        continue;
      cam.cam_from_world = now;
      cameras.push_back(cam.name);
    }
    const std::string path = RefinedRigPath();
    WriteFileAtomically(path, SerializeRig(out));
    std::string names;
    for (const std::string& line : refined) names += (names.empty() ? "" : ", ") + line;
    *data = json({{"file", std::filesystem::absolute(path).string()}, {"cameras", cameras}}).dump();
    return "refined rig written to " + path + ": " + names;
  }

  std::string Wizard(const ControlRequest& r) {
    if (!wizard) throw Error("wizard: no cameras run yet; write the rig file first");
    std::string message;
    if (r.action == "record_wand") message = wizard->RecordWand(calibration::ParseWandSpec(r.wand));
    if (r.action == "stop_wand") message = wizard->StopWand();
    if (r.action == "calibrate") message = wizard->Calibrate(r.number);
    if (r.action == "calibrate_board") message = wizard->CalibrateBoard(r.board, r.on);
    if (r.action == "lframe") message = wizard->RecordLFrame(static_cast<int>(r.frame));
    if (r.action == "save") message = SaveCalibration();
    server->Broadcast(TextMessage(wizard->StateJson()));
    Say(message);
    return message;
  }

  // On the picture encoder's thread: a frame for a mask being learnt.
  void ObserveFrame(int c, const capture::Frame& frame) {
    std::unique_ptr<ReflectionMaskLearner> done;
    {
      std::lock_guard<std::mutex> lock(learn_mutex);
      if (c < 0 || c >= static_cast<int>(learners.size()) || !learners[c]) return;
      if (!learners[c]->Add(frame)) return;
      done = std::move(learners[c]);
    }
    Image8 mask = done->Mask();
    const int64_t n = MaskedPixels(mask);
    std::string saved = "not saved (no --rig)";
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!options.rig_path.empty()) {
        const std::string path = MaskPath(options.rig_path, rig.cameras[c].name);
        try {
          WriteMask(path, mask);
          saved = "saved to " + path;
        } catch (const std::exception& e) {
          saved = e.what();
        }
      }
      masks[c] = std::move(mask);
      ApplyDetector(c);
    }
    Say(rig.cameras[c].name + ": reflection mask learnt from " + std::to_string(done->frames_seen()) +
        " frames: " + std::to_string(n) + " pixels masked; " + saved);
    server->Broadcast(TextMessage(json({{"type", "mask"}, {"camera", rig.cameras[c].name}, {"masked", n}}).dump()));
  }

  // Starts a take in the next free record_root/takeNNN, or stops the one running: the pipeline
  // restarts with (or without) a recorder.
  std::string Record(bool on) {
    if (options.record_root.empty()) throw Error("record: start glint studio with --record-to DIR to record takes");
    std::string message;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (on == !record_folder.empty()) return on ? "already recording to " + record_folder : "not recording";
      if (on) {
        for (int k = 1; k < 10000 && record_folder.empty(); ++k) {
          char name[16];
          std::snprintf(name, sizeof(name), "take%03d", k);
          const std::filesystem::path take = std::filesystem::path(options.record_root) / name;
          if (!std::filesystem::exists(take)) record_folder = take.string();
        }
        if (record_folder.empty()) throw Error("record: " + options.record_root + " holds 9999 takes already");
        message = "recording to " + record_folder;
      } else {
        message = "recording stopped: " + record_folder;
        record_folder.clear();
      }
    }
    restart = true;
    run_stop = true;
    return message;
  }

  void OnReceive(int client, const std::string& text) {
    if (!serving) return;
    std::string error, id_json;
    const std::optional<ControlRequest> r = ParseControl(text, rig, review ? review->NumFrames() : 0, &error, &id_json);
    if (!r) {
      server->Send(client, TextMessage(ErrorJson(id_json, error)));
      return;
    }
    try {
      switch (r->kind) {
        case ControlRequest::Kind::kSetThreshold:
          server->Send(client, TextMessage(OkJson(r->id_json, SetThreshold(r->camera, r->value))));
          break;
        case ControlRequest::Kind::kView:
          full_view = r->camera;
          viewer->SetFullView(r->camera);
          for (int c = 0; c < rig.NumCameras() && options.nodes; ++c)  // a node camera's node sends it that wide
            if (backends[c] == "node")
              options.nodes->SetPictureWidth(c, c == r->camera ? options.viewer.pictures.full_width : 0);
          server->Send(client,
                       TextMessage(OkJson(
                           r->id_json,
                           r->camera < 0 ? "no full-size view" : "full-size view of " + rig.cameras[r->camera].name)));
          break;
        case ControlRequest::Kind::kRecord:
          server->Send(client, TextMessage(OkJson(r->id_json, Record(r->on))));
          break;
        case ControlRequest::Kind::kSetControl: {
          std::string data;
          const std::string message = SetControl(r->camera, r->control, r->number, &data);
          server->Send(client, TextMessage(OkJson(r->id_json, message, data)));
          break;
        }
        case ControlRequest::Kind::kListCameras: {
          const std::string data = ListCameras(r->on);
          server->Send(client, TextMessage(OkJson(r->id_json, "cameras listed", data)));
          break;
        }
        case ControlRequest::Kind::kMakeRig:
          server->Send(client, TextMessage(OkJson(r->id_json, MakeRig(r->new_cameras))));
          break;
        case ControlRequest::Kind::kMask:
          server->Send(client, TextMessage(OkJson(r->id_json, Mask(r->camera, r->on, static_cast<int>(r->frame)))));
          break;
        case ControlRequest::Kind::kWizard:
          server->Send(client, TextMessage(OkJson(r->id_json, Wizard(*r))));
          break;
        case ControlRequest::Kind::kSaveRefinedRig: {
          std::string data;
          const std::string message = SaveRefinedRig(&data);
          Say(message);
          server->Send(client, TextMessage(OkJson(r->id_json, message, data)));
          break;
        }
        case ControlRequest::Kind::kReviewFrame: {
          {
            std::lock_guard<std::mutex> lock(review_mutex);
            review_job = ReviewJob{client, r->frame, r->id_json};
          }
          review_wake.notify_one();
          break;
        }
      }
    } catch (const std::exception& e) {
      server->Send(client, TextMessage(ErrorJson(r->id_json, e.what())));
    }
  }

  void ReviewLoop() {
    for (;;) {
      ReviewJob job;
      {
        std::unique_lock<std::mutex> lock(review_mutex);
        review_wake.wait(lock, [this] { return review_stop || review_job.has_value(); });
        if (review_stop) return;
        job = *review_job;
        review_job.reset();
      }
      try {
        std::vector<int> t;
        {
          std::lock_guard<std::mutex> lock(mutex);
          t = thresholds;
        }
        for (std::string& m : review->Pictures(job.frame, t, full_view.load()))
          server->Send(job.client, BinaryMessage(std::move(m), false));
        server->Send(job.client, TextMessage(review->Markers(job.frame)));
        server->Send(job.client, TextMessage(OkJson(job.id_json, "frame " + std::to_string(job.frame))));
      } catch (const std::exception& e) {
        server->Send(job.client, TextMessage(ErrorJson(job.id_json, e.what())));
      }
    }
  }
};

Studio::Studio(const StudioOptions& options) : impl_(std::make_unique<Impl>()) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("glint studio: " + why);
  Impl& m = *impl_;
  m.options = options;
  if (!options.recording.empty()) m.recording = ReadRecordingIndex(options.recording);
  m.setup = options.recording.empty() && !options.rig_path.empty() && !std::filesystem::exists(options.rig_path);
  if (m.setup) {
    // Nothing to run yet: the page lists the connected cameras and writes the rig (MakeRig).
  } else if (!options.rig_path.empty() && (!m.recording || std::filesystem::exists(options.rig_path))) {
    m.rig_file = ReadRig(options.rig_path);
    m.rig = m.rig_file;
  } else if (m.recording->has_rig) {
    m.rig = m.recording->rig;
    if (!options.rig_path.empty()) m.rig_file = m.rig;  // written on the first save
  } else {
    throw Error("glint studio: " + options.recording + " has no rig.json; give --rig RIG.json");
  }
  if (!m.setup && m.rig.NumCameras() < 2)
    throw Error("glint studio: the rig has " + std::to_string(m.rig.NumCameras()) + " cameras; at least 2 are needed");
  for (int c = 0; c < m.rig.NumCameras(); ++c) {
    const int t = capture::SourceThreshold(m.rig, c, options.rig_path.empty() ? "rig" : options.rig_path);
    m.thresholds.push_back(t > 0 ? t : capture::BlobDetectorOptions().threshold);
    m.controls.push_back(json::object());
    m.learners.emplace_back();
    const Camera& cam = m.rig.cameras[c];
    m.masks.push_back(
        options.rig_path.empty()
            ? Image8()
            : ReadMask(MaskPath(options.rig_path, cam.name), cam.intrinsics.width, cam.intrinsics.height));
    const auto it = cam.extra.find("source");
    const json src = it == cam.extra.end() ? json() : json::parse(it->second, nullptr, false);
    std::string backend = src.is_object() && src.contains("backend") && src["backend"].is_string()
                              ? src["backend"].get<std::string>()
                              : (m.recording ? "playback" : "");
    if (m.recording) backend = "playback";  // --recording replays every camera
    m.backends.push_back(backend);
    const bool has_local = backend == "node" && src.contains("local") && src["local"].is_object() &&
                           src["local"].contains("backend") && src["local"]["backend"].is_string();
    m.local_backends.push_back(has_local ? src["local"]["backend"].get<std::string>() : "");
    const json& saved = has_local ? src["local"] : src;  // a node camera's controls: in its node's source
    for (const char* field : {"exposure", "exposure_us", "gain", "frame_rate"})
      if (saved.is_object() && saved.contains(field) && saved[field].is_number())
        m.controls.back()[field] = saved[field];
  }
  if (!m.setup) {
    std::string no_map;
    m.volume_text = VolumeLayerJson(m.rig, VolumeLayerOptions(), &no_map).value_or("");
    if (m.volume_text.empty()) std::fprintf(stderr, "glint studio: no map of the volume: %s\n", no_map.c_str());
    const bool from_rig_file = !options.rig_path.empty() && std::filesystem::exists(options.rig_path);
    m.LoadWandSamples(from_rig_file ? options.rig_path
                      : m.recording ? (std::filesystem::path(options.recording) / "rig.json").string()
                                    : "");
  }
  if (m.recording) {
    capture::CheckRigMatchesRecording(m.rig, *m.recording);
    const double rate = capture::RecordingRateHz(*m.recording, m.rig.cameras[0].name);
    if (rate > 0.0) m.rate_hz = rate;
    m.review = std::make_unique<RecordingReview>(options.review, m.rig, options.recording);
  } else {
    for (int c = 0; c < m.rig.NumCameras(); ++c) {
      const capture::CameraSourceConfig config =
          capture::ParseCameraSource(m.rig, c, options.rig_path);  // errors now, not later
      const double rate = config.backend == capture::CameraSourceConfig::Backend::kV4l2     ? config.v4l2.frame_rate
                          : config.backend == capture::CameraSourceConfig::Backend::kAravis ? config.aravis.frame_rate
                                                                                            : 0.0;
      if (rate > 0.0 && c == 0) m.rate_hz = rate;
    }
  }
  for (const std::string& url : options.streams) m.streams.push_back(live::OpenLiveStream(url));
  m.server = std::make_unique<WebServer>(
      options.server,
      [&m](int client) { m.OnConnect(client); },
      [&m](int client, const std::string& text) { m.OnReceive(client, text); });
  m.viewer = std::make_unique<LiveViewer>(options.viewer, m.rig, m.server.get());
  m.viewer->SetThresholds(m.thresholds);
  m.viewer->SetObserver([&m](int c, const capture::Frame& f) { m.ObserveFrame(c, f); });
  if (!m.setup)
    m.wizard = std::make_unique<CalibrationWizard>(options.wizard, m.rig, [&m](const std::string& message) {
      if (m.serving) m.server->Broadcast(TextMessage(message));
    });
  if (m.wizard && m.recording && !m.recording->blobs_only) m.wizard->SetBoardTake(options.recording);
  if (m.wizard && m.wand_samples) m.wizard->SetRigWandPath(*m.wand_samples);  // a floor set moves them too
  m.serving = true;
}

Studio::~Studio() {
  Impl& m = *impl_;
  m.serving = false;
  m.wizard.reset();  // joins its thread (a calibration running is waited for)
  m.viewer.reset();  // no picture or status reaches the server after this
  m.server.reset();  // closes the connections, no handler runs after this
}

int Studio::port() const { return impl_->server->port(); }

std::optional<std::string> Studio::SavedWandPath() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->saved_wand_path;
}

std::string Studio::Url() const {
  const Impl& m = *impl_;
  std::string url = "http://" + m.options.server.bind + ":" + std::to_string(port()) + "/";
  if (!m.options.server.token.empty()) url += "?token=" + m.options.server.token;
  return url;
}

bool Studio::Run(const std::atomic<bool>& stop) {
  Impl& m = *impl_;
  m.stop_pipeline = false;
  m.run_stop = false;
  std::thread pipeline;
  if (!m.setup) pipeline = std::thread([&m] { m.PipelineLoop(); });
  std::thread review;
  if (m.review) review = std::thread([&m] { m.ReviewLoop(); });
  for (int tick = 0; !stop.load() && !m.reload.load(); ++tick) {
    if (m.review) m.viewer->SetReviewState(m.review->State());
    if (m.options.nodes)
      for (const std::string& message : m.options.nodes->TakeMessages()) m.Say(message);
    if (tick % 20 == 0) m.server->Broadcast(TextMessage(m.StreamsText(), true));  // once a second
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  m.stop_pipeline = true;
  m.run_stop = true;
  if (pipeline.joinable()) pipeline.join();
  {
    std::lock_guard<std::mutex> lock(m.review_mutex);
    m.review_stop = true;
  }
  m.review_wake.notify_all();
  if (review.joinable()) review.join();
  return m.reload.load() && !stop.load();
}

}  // namespace glint::studio
