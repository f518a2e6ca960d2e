// glint live: the rig's cameras (each rig camera's "source" object) through the real-time pipeline
// (live/live_pipeline.h): detection per camera, grouping, reconstruction, tracking, causal gap
// filling and rigid bodies; live streams out, optionally a recording, and the trajectories written at
// the end. Stops at Ctrl-C, at --duration / --frames, or at the end of recorded footage.

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "capture/aravis_source.h"
#include "capture/camera_config.h"
#include "core/error.h"
#include "core/rig.h"
#include "core/trc.h"
#include "live/live_pipeline.h"
#include "live/stream.h"
#include "live/thread_priority.h"
#include "nodes/node_hub.h"
#include "nodes/node_source.h"
#include "predict/method.h"
#include "reconstruct/rigid_body.h"
#include "reconstruct/time_alignment.h"

namespace glint::apps {
namespace {

// The take a node records for `glint live --record DIR`: DIR's last name.
std::string NodeTakeName(const std::string& record) {
  std::filesystem::path p = std::filesystem::path(record).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

struct LiveArgs {
  std::string rig;
  std::string record;
  std::vector<std::string> streams;
  std::string out;
  std::string refined_rig;  // where the rig with re-estimated camera poses goes (at the end, on SIGUSR1)
  double duration = 0.0;
  int64_t frames = 0;
  std::string fill = "causal";
  bool no_fill = false;
  std::vector<std::string> rigid_bodies;
  std::string sync = "auto";
  double rate = 0.0;
  int threshold = 0;  // 0: each camera's source.threshold (glint studio saves it), else the default
  bool quiet = false;
  int priority = -1;  // -1: live::kDefaultRealtimePriority unless the replay is lossless
};

std::atomic<bool> g_stop{false};
std::atomic<bool> g_write_rig{false};
extern "C" void OnInterrupt(int) { g_stop = true; }
extern "C" void OnWriteRig(int) { g_write_rig = true; }

// The rig with the cameras the live monitor re-estimated (live_pipeline.h), to `path` through a
// temporary file (the path may be the rig read at the start: a crash mid-write must not lose it).
// Says in one line what was written, or why nothing was.
void WriteRefinedRig(const live::LivePipeline& pipeline, const std::string& path) {
  std::vector<std::string> refined;
  const Rig rig = pipeline.RefinedRig(&refined);
  if (refined.empty()) {
    std::fprintf(stderr, "glint live: no camera has been re-estimated (none moved); %s not written\n", path.c_str());
    return;
  }
  const std::string temporary = path + ".tmp";
  WriteRig(temporary, rig);
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) throw Error("--refined-rig " + path + ": cannot replace it: " + ec.message());
  std::string names;
  for (const std::string& r : refined) names += (names.empty() ? "" : ", ") + r;
  std::fprintf(stderr, "glint live: wrote the refined rig to %s: %s\n", path.c_str(), names.c_str());
}

// The sources of every rig camera; `frame_rate` and `sync` from what they are.
std::vector<std::unique_ptr<capture::CameraSource>> OpenSources(const Rig& rig,
                                                                const std::string& rig_path,
                                                                double* frame_rate,
                                                                bool* all_playback,
                                                                bool* all_paced,
                                                                bool* all_triggered) {
  const std::filesystem::path rig_dir = std::filesystem::path(rig_path).parent_path();
  std::vector<std::unique_ptr<capture::CameraSource>> sources;
  *all_playback = *all_paced = *all_triggered = true;
  for (int c = 0; c < rig.NumCameras(); ++c) {
    capture::CameraSourceConfig config = capture::ParseCameraSource(rig, c, rig_path);
    double rate = 0.0;
    switch (config.backend) {
      case capture::CameraSourceConfig::Backend::kPlayback: {
        // A relative folder is taken relative to the rig file (else to the working directory).
        auto& folder = config.playback.folder;
        if (std::filesystem::path(folder).is_relative() && std::filesystem::exists(rig_dir / folder))
          folder = (rig_dir / folder).string();
        *all_paced = *all_paced && config.playback.realtime;
        *all_triggered = false;
        break;
      }
      case capture::CameraSourceConfig::Backend::kV4l2:
        rate = config.v4l2.frame_rate;
        *all_playback = false;
        *all_triggered = false;
        break;
      case capture::CameraSourceConfig::Backend::kAravis:
        rate = config.aravis.frame_rate;
        *all_playback = false;
        *all_triggered = *all_triggered && config.aravis.trigger == capture::AravisTrigger::kHardware;
        break;
      case capture::CameraSourceConfig::Backend::kNode:  // a capture node's camera (docs/nodes.md)
        rate = config.node.frame_rate;
        *all_playback = false;
        *all_triggered = false;
        break;
    }
    if (rate > 0.0 && *frame_rate <= 0.0) *frame_rate = rate;
    sources.push_back(capture::OpenCameraSource(config));
  }
  return sources;
}

void RunLive(const LiveArgs& a) {
  if (!a.out.empty()) {
    const std::string ext = std::filesystem::path(a.out).extension().string();
    if (ext != ".c3d" && ext != ".trc" && ext != ".csv")
      throw Error("--out " + a.out + ": the extension must be .c3d, .trc or .csv");
    CheckOutputFile("--out", a.out);  // before the take, not after it
  }
  if (!a.refined_rig.empty()) CheckOutputFile("--refined-rig", a.refined_rig);
  if (a.sync != "auto" && a.sync != "frame-id" && a.sync != "timestamp")
    throw Error("--sync \"" + a.sync + "\": expected auto, frame-id or timestamp");
  live::LivePipelineOptions o;
  o.fill.method = predict::FillMethod::kNone;
  if (!a.no_fill) {
    const predict::MethodInfo* method = predict::FindMethod(a.fill);
    if (!method) throw Error("--fill \"" + a.fill + "\": unknown method; glint fill --list names them");
    if (!method->causal)
      throw Error("--fill " + a.fill + ": not a causal method (live output can use only the past); try --fill causal");
    o.fill.method = method->method;
  }
  const Rig rig = ReadRigForUse(a.rig);
  for (const std::string& path : a.rigid_bodies) o.rigid_bodies.push_back(reconstruct::ReadRigidBody(path));
  std::vector<std::unique_ptr<live::LiveStream>> streams;
  for (const std::string& url : a.streams) streams.push_back(live::OpenLiveStream(url));

  // Node cameras record the take on their nodes (under each node's --record-to), and take --threshold.
  auto hub = std::make_shared<nodes::NodeHub>();
  nodes::RegisterNodeBackend({}, hub);
  if (!a.record.empty()) hub->SetRecording(NodeTakeName(a.record));
  for (int c = 0; c < rig.NumCameras() && a.threshold > 0; ++c) hub->SetDetector(c, a.threshold, Image8());
  double rate = a.rate;
  bool all_playback = false, all_paced = false, all_triggered = false;
  auto sources = OpenSources(rig, a.rig, &rate, &all_playback, &all_paced, &all_triggered);
  if (!RateInRange(rate))
    throw Error(a.rig + ": a camera's source frame_rate " + std::to_string(rate) + " Hz is out of range");
  o.frame_rate = rate > 0.0 ? rate : 120.0;
  const bool frame_ids = a.sync == "frame-id" || (a.sync == "auto" && (all_playback || all_triggered));
  o.grouper.mode =
      frame_ids ? capture::FrameGrouperOptions::Mode::kFrameId : capture::FrameGrouperOptions::Mode::kTimestamp;
  // Recorded footage replayed as fast as possible: nothing is dropped, the result is the offline one.
  o.lossless = all_playback && !all_paced;
  o.duration = a.duration;
  o.max_frames = a.frames;
  o.record_folder = a.record;
  if (a.threshold > 0) o.detector.threshold = a.threshold;
  o.realtime_priority = a.priority >= 0 ? a.priority : o.lossless ? 0 : live::kDefaultRealtimePriority;

  // The GigE/USB3 Vision cameras, whose every frame the summary accounts for (owned by the pipeline).
  std::vector<std::pair<int, const capture::AravisSource*>> aravis;
  for (size_t c = 0; c < sources.size(); ++c)
    if (const auto* s = dynamic_cast<const capture::AravisSource*>(sources[c].get())) aravis.emplace_back(c, s);
  live::LivePipeline pipeline(o, rig, std::move(sources));
  const std::vector<double> offsets = reconstruct::RigTimeOffsets(rig);
  if (std::any_of(offsets.begin(), offsets.end(), [](double t) { return t != 0.0; })) {
    std::string line;
    for (int c = 0; c < rig.NumCameras(); ++c) {
      char one[96];
      std::snprintf(one, sizeof one, " %s %+.3f ms", rig.cameras[c].name.c_str(), 1000.0 * offsets[c]);
      line += one;
    }
    std::fprintf(stderr,
                 "glint live: time offsets from the rig:%s; each camera's blobs are moved to the set's instant%s\n",
                 line.c_str(),
                 frame_ids ? "" : " and frames grouped on their corrected exposure instants");
  }
  for (int c = 0; c < rig.NumCameras() && a.threshold == 0; ++c) {
    capture::BlobDetectorOptions d = o.detector;
    d.threshold = capture::SourceThreshold(rig, c, a.rig);
    if (d.threshold > 0) pipeline.SetDetectorOptions(c, d);
  }
  for (auto& s : streams) {
    live::LiveStream* stream = s.get();
    pipeline.AddSink([stream](const live::LiveFrame& f) { stream->Send(f); });
  }
  const live::LivePipeline* running = &pipeline;
  pipeline.SetStatusHandler([&a, running, hub](const live::LiveStats& s) {
    for (const std::string& m : hub->TakeMessages()) std::fprintf(stderr, "glint live: %s\n", m.c_str());
    if (g_write_rig.exchange(false) && !a.refined_rig.empty()) {
      try {
        WriteRefinedRig(*running, a.refined_rig);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "glint live: %s\n", e.what());  // the take goes on
      }
    }
    if (a.quiet) return;
    std::fprintf(stderr, "%s\n", live::FormatStatusLine(s).c_str());
    std::fflush(stderr);
  });
  g_stop = false;
  g_write_rig = false;
  const auto old_int = std::signal(SIGINT, OnInterrupt);
  const auto old_term = std::signal(SIGTERM, OnInterrupt);
  const auto old_usr1 = std::signal(SIGUSR1, OnWriteRig);
  const live::LiveStats stats = pipeline.Run(&g_stop);
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  std::signal(SIGUSR1, old_usr1);

  std::printf("glint live: %d cameras, %.1f s, %s grouping%s%s\n",
              rig.NumCameras(),
              stats.elapsed,
              frame_ids ? "frame-id" : "timestamp",
              o.lossless ? ", lossless replay" : "",
              g_stop ? ", stopped by the user" : "");
  std::printf("%s", live::FormatRunSummary(stats).c_str());
  for (const auto& [c, source] : aravis)
    std::printf("  %s frames: %s\n", rig.cameras[c].name.c_str(), source->Account().Format().c_str());
  for (const auto& s : streams) {
    const live::LiveStreamStats ss = s->Stats();
    std::printf("  stream %s: %llu frames sent, %llu send errors",
                s->Url().c_str(),
                static_cast<unsigned long long>(ss.frames_sent),
                static_cast<unsigned long long>(ss.send_errors));
    if (ss.frames_dropped + ss.bad_input > 0) {
      std::printf(", %llu frames not delivered to a client, %llu bad inputs from clients dropped",
                  static_cast<unsigned long long>(ss.frames_dropped),
                  static_cast<unsigned long long>(ss.bad_input));
    }
    std::printf("\n");
  }
  if (!a.record.empty()) {
    int64_t recorded = 0;
    for (const auto& c : stats.cameras) recorded += c.recorded;
    std::printf("  recording %s: %lld frames%s%s\n",
                a.record.c_str(),
                static_cast<long long>(recorded),
                stats.recording_error.empty() ? "" : ", stopped: ",
                stats.recording_error.c_str());
    for (const std::string& line : hub->RecordingLines()) std::printf("  %s\n", line.c_str());
  }
  if (!a.refined_rig.empty()) WriteRefinedRig(pipeline, a.refined_rig);
  if (!a.out.empty()) {
    const Trajectories t = pipeline.Collected();
    WriteTrajectories(a.out, t);
    std::printf("  -> %s: %d markers, %d frames (%lld measured, %lld predicted samples)\n",
                a.out.c_str(),
                t.NumMarkers(),
                t.NumFrames(),
                static_cast<long long>(t.Count(Provenance::kMeasured)),
                static_cast<long long>(t.Count(Provenance::kPredicted)));
  }
}

}  // namespace

void AddLiveCommand(CLI::App& app) {
  auto args = std::make_shared<LiveArgs>();
  CLI::App* cmd =
      app.add_subcommand("live", "Run the rig live: cameras to tracked, gap-filled 3D markers in real time");
  cmd->add_option("--rig", args->rig, "Rig file whose cameras have a \"source\" object")->required();
  cmd->add_option("--record",
                  args->record,
                  "Record every frame (PGM) and its blobs into this new folder; node cameras record it on their "
                  "nodes (glint node --record-to ROOT: ROOT/<this folder's name>)");
  cmd->add_option("--stream",
                  args->streams,
                  "Live output (repeatable): udp://HOST:PORT, osc://HOST:PORT, or a server: "
                  "vrpn://[ADDR][:PORT][?markers=1&frame=yup], natnet://[ADDR][?multicast=0&frame=yup]");
  cmd->add_option("-o,--out", args->out, "Trajectories written at the end (.c3d, .trc or .csv)");
  cmd->add_option("--refined-rig",
                  args->refined_rig,
                  "Where to write the rig with the re-estimated poses of the cameras that moved: at the end, and "
                  "when the process gets SIGUSR1 (kill -USR1 PID); may be the --rig file itself");
  cmd->add_option("--duration", args->duration, "Stop after this many seconds")->check(FiniteRange(0, 1e7));
  cmd->add_option("--frames", args->frames, "Stop after this many output frames")->check(FiniteRange(0, 1e15));
  cmd->add_option("--fill", args->fill, "Causal gap-filling method (glint fill --list), or 'causal' for the best")
      ->capture_default_str();
  cmd->add_flag("--no-fill", args->no_fill, "Output the measured markers only");
  cmd->add_option("--rigid-body", args->rigid_bodies, "Rigid-body definition (JSON) to track (repeatable)");
  cmd->add_option("--sync",
                  args->sync,
                  "Frame grouping: frame-id (hardware-triggered cameras, recorded footage), timestamp, or auto "
                  "(frame-id when every camera is local recorded footage or hardware-triggered, else timestamp: "
                  "node cameras replaying footage need --sync frame-id)")
      ->capture_default_str();
  cmd->add_option("--rate", args->rate, "Frame rate in Hz (default: the sources' frame_rate, else 120)")
      ->check(FiniteRange(0.001, kMaxRateHz));
  cmd->add_option("--threshold",
                  args->threshold,
                  "Blob detection threshold (pixel value) of every camera (default: each camera's "
                  "source.threshold, else 48)")
      ->check(FiniteRange(1, 65535));
  cmd->add_option("--priority",
                  args->priority,
                  "SCHED_FIFO priority of the pipeline's threads (1..99, needs the privilege; refused: normal "
                  "scheduling, said in one line); 0: normal scheduling. Default " +
                      std::to_string(live::kDefaultRealtimePriority) + ", 0 for a lossless replay")
      ->check(CLI::Range(0, 99));
  cmd->add_flag("-q,--quiet", args->quiet, "No status line on stderr");
  cmd->footer(
      "Once a second stderr shows per camera fps, drops and blobs per frame, the markers, and the end-to-end\n"
      "latency (image arrival to output) median / p99. Faults (a camera that fails, disconnects, stalls or\n"
      "sends frames of the wrong size; a full disk while recording) are reported in one line and the run goes\n"
      "on with what it has. A camera that moves (bumped) is named, left out and its pose re-estimated from the\n"
      "live markers (--refined-rig saves it). Ctrl-C stops cleanly and writes --out.\n"
      "Example: glint live --rig rig.json --stream udp://127.0.0.1:9870 --out take1.c3d");
  cmd->callback([args] { RunLive(*args); });
}

}  // namespace glint::apps
