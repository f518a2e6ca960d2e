// glint bench live: the whole live pipeline (live/live_pipeline.h) at camera rate on this machine. A
// ring of cameras (--cameras, default 4; --size, default 1280x1024) films real human motion (CMU 85_02 from the shared
// data, else the built-in walker), rendered once into memory (compactly: live/compact_frames.h); the frames are
// replayed from memory at 120 fps with real-time pacing (every camera due at the same instants, as a triggered rig)
// through detection, grouping, reconstruction, tracking, causal gap filling and a UDP stream to localhost. Reported:
// frames processed and dropped, latency median / p99 per stage and end to end; target no drops and an end-to-end p99
// under 5 ms. Baseline in the same run: the same frames processed one instant at a time on one thread (4 detections,
// reconstruction, filling), the latency floor without a pipeline. The pipeline's threads (and the baseline's) run under
// SCHED_FIFO at live::kDefaultRealtimePriority as `glint live` does, which keeps other processes on the host out of the
// latency tail; --priority 0 measures normal scheduling. The rendered 2.5 s are replayed --loops times (10 s by
// default), so that the p99 rests on 12 instants, not 3, without holding more frames in memory. At each seam the
// markers jump back to the start of the motion and the tracker takes them up again; those instants
// are in the figures.
// The machine's own stalls are measured in the same run (live/stall_watch.h): an idle thread pinned
// to each CPU, one priority above the pipeline's, wakes every millisecond, and every instant over the
// 5 ms target is checked against the stalls they saw.
// Also: the sustained rate when the replay runs as fast as possible without dropping.
//
// Second part: the same pipeline fed over the real GigE Vision protocol by 3 of Aravis's fake cameras
// (capture/fake_gige_cameras.h, each on its own loopback address in a private network namespace),
// 640x480 at 100 fps, free running on their own clocks (timestamp grouping), serving a 3-camera
// rendering of the same motion (looped); AravisSource receives them.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/plot.h"
#include "capture/aravis_source.h"
#include "capture/blobs/blob_detector.h"
#include "capture/fake_gige_cameras.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/scenes.h"
#include "capture/synthetic/sequence.h"
#include "core/error.h"
#include "live/latency_histogram.h"
#include "live/live_pipeline.h"
#include "live/live_reconstruction.h"
#include "live/memory_source.h"
#include "live/stall_watch.h"
#include "live/stream.h"
#include "live/thread_priority.h"
#include "studio/studio.h"
#include "studio/viewer_load.h"

namespace glint::apps {
namespace {

struct BenchLiveArgs {
  bool json = false;
  std::string data;
  double duration = 2.5;  // s of motion rendered (held compactly in memory)
  double rate = 120.0;
  bool skip_fast = false;
  int priority = live::kDefaultRealtimePriority;  // SCHED_FIFO priority of the pipeline's threads; 0: normal
  int loops = 4;                                  // replays of the rendered motion in a row
  std::string plots;                              // folder for the PNG plot (empty: none)
  bool skip_aravis = false;
  bool viewers = false;            // also the replay with 0, 1 and 4 glint studio viewers attached
  int cameras = 4;                 // cameras of the replayed ring
  std::string size = "1280x1024";  // their image size, WIDTHxHEIGHT
};

// The replayed ring: `cameras` cameras of the given size around the volume, the focal length scaled
// with the width (the field of view of the default 1280-pixel, f = 1100 px cameras).
Rig BenchRig(const BenchLiveArgs& a) {
  synthetic::RingLayoutOptions ring;
  ring.num_cameras = a.cameras;
  if (std::sscanf(a.size.c_str(), "%dx%d", &ring.width, &ring.height) != 2 || ring.width < 64 || ring.height < 64 ||
      ring.width > 8192 || ring.height > 8192)
    throw Error("bench live: --size " + a.size + ": expected WIDTHxHEIGHT, 64 to 8192 pixels each (e.g. 640x480)");
  ring.focal_length = 1100.0 * ring.width / 1280.0;
  const std::string why = ring.Check();
  if (!why.empty()) throw Error("bench live: " + why);
  return synthetic::MakeRingRig(ring);
}

// "8 x 1280x1024 at 120 Hz"
std::string RigLabel(const Rig& rig, double rate) {
  char label[96];
  std::snprintf(label,
                sizeof label,
                "%d x %dx%d at %.0f Hz",
                rig.NumCameras(),
                rig.cameras.front().intrinsics.width,
                rig.cameras.front().intrinsics.height,
                rate);
  return label;
}

using CameraFrames = std::vector<std::shared_ptr<const live::CompactFrames>>;

// Pixels below this are replaced by the dark level in memory: far below any detection threshold in
// use (48 by default), so detection sees exactly the rendered frames (live/compact_frames.h).
constexpr uint8_t kKeepAbove = 16;

// Renders `scene` with `rig` into memory, compactly: frames[c]->frames[k], device timestamps on the
// cameras' clocks.
CameraFrames RenderToMemory(const Rig& rig, const synthetic::Scene& scene, double rate, double duration) {
  synthetic::SequenceOptions seq;
  seq.rate_hz = rate;
  seq.num_frames = static_cast<int>(duration * rate);
  synthetic::RenderNoiseOptions noise;
  noise.seed = 85;
  const int n = synthetic::SequenceFrameCount(seq, scene.trajectories);
  const synthetic::RenderTruthOptions truth = synthetic::TruthForScene(scene, rate);
  std::vector<live::CompactFrames> frames(rig.NumCameras());
  for (int c = 0; c < rig.NumCameras(); ++c) {
    frames[c].width = rig.cameras[c].intrinsics.width;
    frames[c].height = rig.cameras[c].intrinsics.height;
    frames[c].keep_above = kKeepAbove;
    frames[c].fill = static_cast<uint8_t>(std::lround(truth.background));
    frames[c].frames.resize(n);
  }
  synthetic::RenderSequence(seq, truth, noise, rig, scene.trajectories, [&](const synthetic::RenderedFrame& r) {
    capture::Frame f;
    f.camera = r.camera;
    f.frame_id = r.frame;
    f.device_timestamp = r.clock_time;
    f.image = *r.image;
    // Distinct slots: thread-safe.
    frames[r.camera].frames[r.frame] = live::MakeCompactFrame(f, frames[r.camera]);
  });
  CameraFrames out;
  for (auto& v : frames) out.push_back(std::make_shared<const live::CompactFrames>(std::move(v)));
  return out;
}

live::LivePipelineOptions PipelineOptions(double rate, int priority = 0) {
  live::LivePipelineOptions o;
  GLINT_CHECK(o.detector.threshold >= kKeepAbove);  // detection sees the rendered frames exactly
  o.realtime_priority = priority;
  o.frame_rate = rate;
  // The rendered cameras expose in step and count the same frames, as a hardware-triggered rig.
  o.grouper.mode = capture::FrameGrouperOptions::Mode::kFrameId;
  o.fill.method = predict::kBestCausal;
  o.status_interval = 1e9;  // no status callbacks
  return o;
}

// The baseline: every instant on one thread, detection of each camera one after the other, then
// reconstruction and filling; seconds per instant.
live::LatencyHistogram SerialBaseline(const Rig& rig, const CameraFrames& frames, double rate) {
  const live::LivePipelineOptions po = PipelineOptions(rate);
  live::LiveReconstructionOptions ro;
  ro.reconstruction = po.reconstruction;
  ro.fill = po.fill;
  ro.fill.rate_hz = rate;
  live::LiveReconstruction stage(ro, rig);
  std::vector<capture::BlobDetector> detectors(rig.NumCameras(), capture::BlobDetector(po.detector));
  live::LatencyHistogram h;
  const size_t n = frames.front()->frames.size();
  capture::Frame f;
  for (size_t k = 0; k < n; ++k) {
    const double t0 = capture::MonotonicNow();
    FrameSet set;
    set.index = static_cast<int64_t>(k);
    set.timestamp = static_cast<double>(k) / rate;
    set.cameras.resize(rig.NumCameras());
    for (int c = 0; c < rig.NumCameras(); ++c) {
      live::ExpandFrame(*frames[c], k, &f);  // as the replay does
      CameraObservation& o = set.cameras[c];
      o.camera = c;
      o.frame_id = f.frame_id;
      o.timestamp = set.timestamp;
      o.present = true;
      o.blobs = detectors[c].Detect(f.image8().View());
    }
    stage.Process(set);
    h.Add(capture::MonotonicNow() - t0);
  }
  return h;
}

// An output frame as the sink saw it.
struct SinkRecord {
  double capture = 0.0;  // s, CLOCK_MONOTONIC when its images reached the host
  double latency = 0.0;  // s, from then to the sink, after the UDP send
  int64_t index = 0;     // the instant
};

// One replay of the frames from memory through the live pipeline, `loops` times in a row.
// `records` (optional) receives every output frame.
// `attach` (optional) is called with the pipeline before it runs.
live::LiveStats RunReplay(const Rig& rig,
                          const CameraFrames& frames,
                          double rate,
                          bool realtime,
                          int priority,
                          int loops,
                          std::vector<SinkRecord>* records = nullptr,
                          const std::function<void(live::LivePipeline&)>& attach = nullptr) {
  live::LivePipelineOptions o = PipelineOptions(rate, priority);
  o.lossless = !realtime;
  std::vector<std::unique_ptr<capture::CameraSource>> sources;
  const double start = capture::MonotonicNow() + 0.3;  // every camera due at the same instants
  for (int c = 0; c < rig.NumCameras(); ++c) {
    live::MemorySourceOptions mo;
    mo.name = rig.cameras[c].name;
    mo.realtime = realtime;
    mo.start_host_time = realtime ? start : 0.0;
    mo.loops = loops;
    sources.push_back(std::make_unique<live::MemorySource>(mo, frames[c]));
  }
  live::LivePipeline pipeline(o, rig, std::move(sources));
  // The UDP stream to a port nobody listens on: the encoding and the send are paid as live.
  std::unique_ptr<live::LiveStream> stream = live::OpenLiveStream("udp://127.0.0.1:9");
  pipeline.AddSink([&stream, records](const live::LiveFrame& f) {
    stream->Send(f);
    if (records)
      records->push_back({f.capture_host_time, capture::MonotonicNow() - f.capture_host_time, f.frame_index});
  });
  std::vector<std::string> messages;
  pipeline.SetMessageHandler([&messages](const std::string& line) { messages.push_back(line); });
  if (attach) attach(pipeline);
  const live::LiveStats stats = pipeline.Run();
  for (const std::string& m : messages) std::fprintf(stderr, "glint bench live: %s\n", m.c_str());
  return stats;
}

nlohmann::json Ms(const live::LatencyHistogram& h) {
  return {{"median_ms", 1e3 * h.Quantile(0.5)},
          {"p99_ms", 1e3 * h.Quantile(0.99)},
          {"max_ms", 1e3 * h.max()},
          {"count", h.count()}};
}

int64_t Drops(const live::LiveStats& s) {
  int64_t d = s.sets_dropped + s.frames_skipped;
  for (const auto& c : s.cameras) d += c.queue_dropped + c.source_dropped + c.wrong_size;
  return d;
}

// The Aravis part; false (with the reason) when the fake cameras cannot run here.
struct AravisRun {
  bool ran = false;
  std::string why;
  live::LiveStats stats;
  int64_t incomplete = 0;
  std::vector<capture::AravisFrameAccount> accounts;  // per camera, where its frames went
  std::vector<int64_t> sent;                          // per camera, the fake's own count when the run ended
};

// One camera's frames: what it sent against what the source accounts for (capture/aravis_source.h).
std::string FormatAccount(int camera, int64_t sent, const capture::AravisFrameAccount& a, int64_t queue_dropped) {
  std::ostringstream os;
  os << "  cam" << camera << ": sent " << sent << " = " << a.Format() << "; " << sent - a.Total()
     << " unaccounted (on the wire at the stop); of those delivered, " << queue_dropped << " dropped by the queue\n";
  return os.str();
}

AravisRun RunAravisFakes(const synthetic::Scene& scene, double duration, int priority) {
  AravisRun run;
  const std::string ns = capture::EnterPrivateNetworkNamespace();
  if (!ns.empty()) {
    run.why = "no private network namespace: " + ns;
    return run;
  }
  synthetic::RingLayoutOptions ring;
  ring.num_cameras = 3;
  ring.width = 640;
  ring.height = 480;
  ring.focal_length = 550;
  const Rig rig = synthetic::MakeRingRig(ring);
  const double rate = 100.0;
  const CameraFrames frames = RenderToMemory(rig, scene, rate, std::min(duration, 3.0));
  capture::FakeGigECamerasOptions fo;
  fo.num_cameras = 3;
  fo.width = 640;
  fo.height = 480;
  fo.frame_rate = rate;
  fo.fill = [&frames](int camera, int64_t frame_index, Image8* image) {
    const live::CompactFrames& v = *frames[camera];
    if (image->width == v.width && image->height == v.height)
      live::ExpandPixels(v, static_cast<size_t>(frame_index) % v.frames.size(), image);
  };
  try {
    capture::FakeGigECameras fakes(fo);
    std::vector<std::unique_ptr<capture::CameraSource>> sources;
    std::vector<const capture::AravisSource*> aravis;  // owned by the pipeline, which outlives their use here
    for (int c = 0; c < 3; ++c) {
      capture::AravisSourceOptions ao;
      ao.camera = fakes.Address(c);
      ao.roi_width = 640;
      ao.roi_height = 480;
      ao.frame_rate = rate;
      ao.packet_size = 32768;  // loopback MTU is 64 KiB
      ao.num_buffers = 32;
      ao.camera_index = c;
      auto source = std::make_unique<capture::AravisSource>(ao);
      aravis.push_back(source.get());
      sources.push_back(std::move(source));
    }
    live::LivePipelineOptions o = PipelineOptions(rate, priority);
    o.grouper.mode = capture::FrameGrouperOptions::Mode::kTimestamp;  // free running, each on its own clock
    o.duration = duration;
    live::LivePipeline pipeline(o, rig, std::move(sources));
    std::vector<std::string> messages;
    pipeline.SetMessageHandler([&messages](const std::string& line) { messages.push_back(line); });
    run.stats = pipeline.Run();
    for (int c = 0; c < 3; ++c) {  // the sources have stopped: the fakes' acquisition with them
      run.sent.push_back(fakes.frames_served(c));
      run.accounts.push_back(aravis[c]->Account());
    }
    for (const std::string& m : messages) std::fprintf(stderr, "glint bench live (aravis): %s\n", m.c_str());
    run.ran = true;
  } catch (const Error& e) {
    run.why = e.what();
  }
  return run;
}

constexpr double kTarget = 0.005;  // s, end-to-end p99

// --viewers: the real-time replay three times in a row with glint studio's viewer attached (frame
// tap, pictures encoded at nice 10, markers and status to every client) and 0, 1 and 4 WebSocket
// clients on 127.0.0.1: 1 reading as fast as it can; 2 reading and 2 that never read (stalled).
struct ViewerRun {
  int readers = 0, stalled = 0;
  live::LiveStats stats;
  studio::ViewerLoadReport report;
};

std::vector<ViewerRun> RunViewers(const Rig& rig, const CameraFrames& frames, const BenchLiveArgs& a) {
  std::vector<ViewerRun> runs;
  for (const auto& [readers, stalled] : {std::pair<int, int>{0, 0}, {1, 0}, {2, 2}}) {
    ViewerRun v;
    v.readers = readers;
    v.stalled = stalled;
    if (readers + stalled == 0) {
      v.stats = RunReplay(rig, frames, a.rate, true, a.priority, a.loops);
    } else {
      studio::ViewerLoad load(rig, readers, stalled, studio::DefaultWebRoot());
      v.stats = RunReplay(
          rig, frames, a.rate, true, a.priority, a.loops, nullptr, [&load](live::LivePipeline& p) { load.Attach(p); });
      v.report = load.Report();
    }
    runs.push_back(std::move(v));
  }
  return runs;
}

nlohmann::json ViewersJson(const std::vector<ViewerRun>& runs) {
  nlohmann::json out = nlohmann::json::array();
  const double p99_0 = runs.front().stats.end_to_end.Quantile(0.99);
  for (const ViewerRun& v : runs) {
    nlohmann::json clients = nlohmann::json::array();
    for (size_t k = 0; k < v.report.clients.size(); ++k)
      clients.push_back({{"sent", v.report.clients[k].sent},
                         {"dropped", v.report.clients[k].dropped},
                         {"read", k < v.report.read.size() ? v.report.read[k] : 0}});
    const double p99 = v.stats.end_to_end.Quantile(0.99);
    out.push_back({{"clients", v.readers + v.stalled},
                   {"reading", v.readers},
                   {"stalled", v.stalled},
                   {"frames_output", v.stats.frames_output},
                   {"drops", Drops(v.stats)},
                   {"end_to_end", Ms(v.stats.end_to_end)},
                   {"p99_over_no_viewer_p99", p99_0 > 0.0 ? p99 / p99_0 : 0.0},
                   {"pictures_encoded", v.report.pictures.encoded},
                   {"picture_encode_ms", v.report.pictures.encode_ms},
                   {"per_client", clients}});
  }
  return out;
}

void PrintViewers(const std::vector<ViewerRun>& runs) {
  std::printf("with glint studio viewers (the same real-time replay, 0 / 1 / 4 WebSocket clients on 127.0.0.1):\n");
  const double p99_0 = runs.front().stats.end_to_end.Quantile(0.99);
  for (const ViewerRun& v : runs) {
    const double p99 = v.stats.end_to_end.Quantile(0.99);
    std::printf(
        "  %d clients (%d reading, %d stalled): %lld instants, %lld dropped, end to end median %.3f ms, p99 "
        "%.3f ms (%.2f x the run without viewers); %lld pictures encoded (%.2f ms each)\n",
        v.readers + v.stalled,
        v.readers,
        v.stalled,
        static_cast<long long>(v.stats.frames_output),
        static_cast<long long>(Drops(v.stats)),
        1e3 * v.stats.end_to_end.Quantile(0.5),
        1e3 * p99,
        p99_0 > 0.0 ? p99 / p99_0 : 0.0,
        static_cast<long long>(v.report.pictures.encoded),
        v.report.pictures.encode_ms);
    for (size_t k = 0; k < v.report.clients.size(); ++k)
      std::printf("    client %zu (%s): %lld messages sent, %lld dropped by its queue, %lld read\n",
                  k + 1,
                  static_cast<int>(k) < v.readers ? "reading" : "stalled",
                  static_cast<long long>(v.report.clients[k].sent),
                  static_cast<long long>(v.report.clients[k].dropped),
                  static_cast<long long>(k < v.report.read.size() ? v.report.read[k] : 0));
  }
}

// The motion to replay: CMU 85_02 from the shared data, else the built-in walker; its name.
synthetic::Scene LoadBenchScene(const BenchLiveArgs& a, std::string* scene_name) {
  std::string data = a.data;
  if (data.empty()) {
    const char* env = std::getenv("GLINT_DATA");
    data = env && *env ? env : "../shared/data";
  }
  const std::string motion = data + "/mocap_120hz/85_02.c3d";
  try {
    synthetic::MotionOptions mo;
    mo.duration = a.duration;
    synthetic::Scene scene = synthetic::LoadMotionScene(motion, mo);
    *scene_name = "CMU 85_02 (" + motion + ")";
    return scene;
  } catch (const Error& e) {
    std::fprintf(stderr, "glint bench live: %s; using the built-in walker\n", e.what());
    synthetic::SceneOptions so;
    so.duration = a.duration;
    *scene_name = "walker (built-in)";
    return synthetic::MakeScene("walker", so);
  }
}

// The real-time replay's figures beside the machine's own stalls in the same run.
struct RealtimeRun {
  live::LiveStats rt;
  std::vector<SinkRecord> records;
  live::LatencyHistogram wakeup;                  // lateness of the stall watch's idle threads
  size_t stalls = 0;                              // machine stalls of 2 ms or more
  int64_t over_target = 0;                        // instants over the target
  int64_t over_in_stall = 0;                      // of which overlap a machine stall
  live::LatencyHistogram unstalled;               // latency of the instants outside stalls
  live::LatencyHistogram steady;                  // at the sink from 0.5 s on
  std::vector<std::pair<double, int64_t>> worst;  // (latency, instant), the 5 worst
};

// The latency of every instant and the stalls over it, as a PNG in `folder`.
void WriteLatencyPlot(const std::string& folder,
                      const std::string& rig_label,
                      const Curve& latency_curve,
                      const Curve& stall_curve) {
  std::filesystem::create_directories(folder);
  const Curve target{
      "5 ms target", {latency_curve.x.front(), latency_curve.x.back()}, {5.0, 5.0}, 2, Curve::Style::kDashed, false, 1};
  WriteFigure(folder + "/live_latency.png",
              {Panel{"glint bench live: end-to-end latency of every instant, " + rig_label,
                     "time since the first instant (s)",
                     "latency (ms)",
                     true,
                     {latency_curve, target}},
               Panel{"stalls of the machine itself: an idle thread on each CPU, 2 ms or more late",
                     "time since the first instant (s)",
                     "stall (ms)",
                     true,
                     {stall_curve, target}}});
}

// The real-time replay under the stall watch; every instant judged against the stalls it overlaps.
RealtimeRun RunRealtime(const Rig& rig, const CameraFrames& frames, const BenchLiveArgs& a) {
  RealtimeRun out;
  live::StallWatchOptions wo;
  // Above the pipeline's threads, so that what the watch sees is the machine, not the pipeline.
  wo.realtime_priority = std::min(99, a.priority + 1);
  live::StallWatch watch(wo);
  out.rt = RunReplay(rig, frames, a.rate, true, a.priority, a.loops, &out.records);
  watch.Stop();
  out.wakeup = watch.Lateness();
  out.stalls = watch.Stalls().size();
  // The instants over the target, and those of them during which the machine stalled a CPU; the
  // latency of the others (the pipeline's own tail on this machine).
  Curve latency_curve{"end to end", {}, {}, 0, Curve::Style::kSolid, false, 1};
  Curve stall_curve{"machine stall", {}, {}, 1, Curve::Style::kSolid, true, 1};
  const std::vector<SinkRecord>& records = out.records;
  for (const SinkRecord& r : records) {
    const double stall = watch.LongestOverlap(r.capture, r.capture + r.latency);
    const bool stalled = stall > 0.0;
    const double t = r.capture - (records.empty() ? 0.0 : records.front().capture);
    latency_curve.x.push_back(t);
    latency_curve.y.push_back(1e3 * r.latency);
    stall_curve.x.push_back(t);
    stall_curve.y.push_back(stalled ? 1e3 * stall : 0.0);  // 0: off the log axis, the line breaks
    if (!stalled) out.unstalled.Add(r.latency);
    if (r.latency < kTarget) continue;
    ++out.over_target;
    out.over_in_stall += stalled;
  }
  if (!a.plots.empty() && !latency_curve.x.empty())
    WriteLatencyPlot(a.plots, RigLabel(rig, a.rate), latency_curve, stall_curve);
  for (const SinkRecord& r : records) out.worst.emplace_back(r.latency, r.index);
  // Steady state: latency at the sink (after the UDP send) from the first 0.5 s on, when the threads'
  // first touches of their buffers (page faults, cold caches) are behind them.
  for (const auto& [latency, index] : out.worst)
    if (static_cast<double>(index) >= 0.5 * a.rate) out.steady.Add(latency);
  std::sort(out.worst.rbegin(), out.worst.rend());
  out.worst.resize(std::min<size_t>(out.worst.size(), 5));
  return out;
}

// Everything the bench measured, for the JSON and the table.
struct BenchLiveResult {
  std::string scene_name;
  std::string rig_label;  // RigLabel
  int cameras = 0, width = 0, height = 0;
  int64_t rendered = 0;  // instants rendered
  int64_t instants = 0;  // instants replayed
  double render_s = 0.0;
  live::LatencyHistogram serial;  // the baseline
  RealtimeRun realtime;
  live::LiveStats fast;
  double fast_fps = 0.0;
  std::vector<ViewerRun> viewer_runs;
  AravisRun aravis;
  live::LatencyHistogram detection;  // every camera's, merged
  int64_t drops = 0;
  double p99 = 0.0;
  bool pass = false;
  double ratio = 0.0;  // live median / baseline median
};

void PrintBenchLiveJson(const BenchLiveArgs& a, const BenchLiveResult& b) {
  const live::LiveStats& rt = b.realtime.rt;
  const live::LiveStats& fast = b.fast;
  const AravisRun& aravis = b.aravis;
  nlohmann::json j;
  j["scene"] = b.scene_name;
  j["cameras"] = b.cameras;
  j["width"] = b.width;
  j["height"] = b.height;
  j["rate_hz"] = a.rate;
  j["instants"] = b.instants;
  j["loops"] = a.loops;
  j["realtime_priority"] = a.priority;
  j["render_seconds"] = b.render_s;
  j["realtime"] = {{"frames_output", rt.frames_output},
                   {"drops", b.drops},
                   {"sets_dropped", rt.sets_dropped},
                   {"complete_sets", rt.grouper.complete_sets},
                   {"detection", Ms(b.detection)},
                   {"grouping", Ms(rt.grouping)},
                   {"reconstruction", Ms(rt.reconstruction)},
                   {"fill", Ms(rt.fill)},
                   {"end_to_end", Ms(rt.end_to_end)},
                   {"markers_last_frame", rt.markers}};
  j["serial_baseline"] = Ms(b.serial);
  j["end_to_end_median_over_serial_median"] = b.ratio;
  j["as_fast_as_possible"] = {{"frames_output", fast.frames_output},
                              {"seconds", fast.elapsed},
                              {"fps", b.fast_fps},
                              {"drops", a.skip_fast ? 0 : Drops(fast)}};
  j["target"] = {{"drops", 0}, {"end_to_end_p99_ms", 5.0}, {"pass", b.pass}};
  nlohmann::json w = nlohmann::json::array();
  for (const auto& [latency, index] : b.realtime.worst) w.push_back({{"instant", index}, {"ms", 1e3 * latency}});
  j["realtime"]["worst_instants"] = w;
  j["realtime"]["steady_state_after_0.5s_at_sink"] = Ms(b.realtime.steady);
  j["realtime"]["idle_thread_wakeup_lateness"] = Ms(b.realtime.wakeup);
  j["realtime"]["machine_stalls_over_2ms"] = b.realtime.stalls;
  j["realtime"]["instants_over_5ms"] = b.realtime.over_target;
  j["realtime"]["instants_over_5ms_during_a_machine_stall"] = b.realtime.over_in_stall;
  j["realtime"]["instants_outside_machine_stalls"] = Ms(b.realtime.unstalled);
  if (!b.viewer_runs.empty()) j["viewers"] = ViewersJson(b.viewer_runs);
  if (aravis.ran) {
    j["aravis_fake_cameras"] = {{"run", true},
                                {"cameras", 3},
                                {"width", 640},
                                {"height", 480},
                                {"rate_hz", 100},
                                {"frames_output", aravis.stats.frames_output},
                                {"complete_sets", aravis.stats.grouper.complete_sets},
                                {"drops", Drops(aravis.stats)},
                                {"grouping", Ms(aravis.stats.grouping)},
                                {"end_to_end", Ms(aravis.stats.end_to_end)},
                                {"slots_missing", aravis.stats.grouper.missing},
                                {"slots_before_first", aravis.stats.grouper.before_first},
                                {"slots_after_last", aravis.stats.grouper.after_last}};
    nlohmann::json acc = nlohmann::json::array();
    for (size_t c = 0; c < aravis.accounts.size(); ++c) {
      const capture::AravisFrameAccount& x = aravis.accounts[c];
      acc.push_back({{"sent", aravis.sent[c]},
                     {"delivered", x.delivered},
                     {"queue_dropped", aravis.stats.cameras[c].queue_dropped},
                     {"missing_packets", x.missing_packets},
                     {"timed_out", x.timed_out},
                     {"damaged", x.damaged},
                     {"underrun", x.underrun},
                     {"unseen", x.unseen},
                     {"before_first", x.before_first},
                     {"after_last", x.after_last},
                     {"unaccounted", aravis.sent[c] - x.Total()}});
    }
    j["aravis_fake_cameras"]["frames"] = acc;
  } else {
    j["aravis_fake_cameras"] = {{"run", false}, {"why", aravis.why}};
  }
  std::cout << j.dump(2) << "\n";
}

void PrintBenchLiveTable(const BenchLiveArgs& a, const BenchLiveResult& b) {
  const live::LiveStats& rt = b.realtime.rt;
  const RealtimeRun& r = b.realtime;
  std::printf("glint bench live: %s, %s, %lld instants (%lld rendered in %.1f s, replayed %d times)\n",
              b.scene_name.c_str(),
              b.rig_label.c_str(),
              static_cast<long long>(b.instants),
              static_cast<long long>(b.rendered),
              b.render_s,
              a.loops);
  std::printf("real-time replay from memory (frame-id grouping, %s filling, UDP stream to localhost, %s):\n",
              predict::FindMethod(predict::kBestCausal)->name,
              a.priority > 0 ? ("SCHED_FIFO " + std::to_string(a.priority)).c_str() : "normal scheduling");
  std::printf("%s", live::FormatRunSummary(rt).c_str());
  std::printf("  worst instants (index: ms):");
  for (const auto& [latency, index] : r.worst) std::printf(" %lld: %.2f", static_cast<long long>(index), 1e3 * latency);
  if (r.steady.count() == 0)  // a replay of 0.5 s or less has none: no 0.000 ms made up
    std::printf(
        "\n  steady state (from 0.5 s on, at the sink after the UDP send): no instants (the replay is 0.5 s or "
        "shorter)\n");
  else
    std::printf("\n  steady state (from 0.5 s on, at the sink after the UDP send): median %.3f ms, p99 %.3f ms\n",
                1e3 * r.steady.Quantile(0.5),
                1e3 * r.steady.Quantile(0.99));
  std::printf(
      "  noise floor, an idle thread on each CPU waking every 1 ms (same run, above the pipeline): late by median "
      "%.3f ms, p99 %.3f ms, max %.3f ms; %zu stalls of 2 ms or more\n",
      1e3 * r.wakeup.Quantile(0.5),
      1e3 * r.wakeup.Quantile(0.99),
      1e3 * r.wakeup.max(),
      r.stalls);
  std::printf(
      "  instants over 5 ms: %lld, of which %lld overlap such a stall (the machine held a CPU); the %lld "
      "instants outside stalls: median %.3f ms, p99 %.3f ms, max %.3f ms\n",
      static_cast<long long>(r.over_target),
      static_cast<long long>(r.over_in_stall),
      static_cast<long long>(r.unstalled.count()),
      1e3 * r.unstalled.Quantile(0.5),
      1e3 * r.unstalled.Quantile(0.99),
      1e3 * r.unstalled.max());
  std::printf(
      "  baseline, one instant at a time on one thread: median %.3f ms, p99 %.3f ms; live median / baseline "
      "median = %.2f\n",
      1e3 * b.serial.Quantile(0.5),
      1e3 * b.serial.Quantile(0.99),
      b.ratio);
  if (!a.skip_fast)
    std::printf(
        "as fast as possible (lossless): %lld instants in %.2f s = %.0f instants/s (%.1f x real time), "
        "%lld dropped\n",
        static_cast<long long>(b.fast.frames_output),
        b.fast.elapsed,
        b.fast_fps,
        b.fast_fps / a.rate,
        static_cast<long long>(Drops(b.fast)));
  if (!b.viewer_runs.empty()) PrintViewers(b.viewer_runs);
  if (b.aravis.ran) {
    std::printf("Aravis fake GigE cameras (3 x 640x480 at 100 fps, timestamp grouping), %.1f s:\n",
                b.aravis.stats.elapsed);
    std::printf("%s", live::FormatRunSummary(b.aravis.stats).c_str());
    for (size_t c = 0; c < b.aravis.accounts.size(); ++c)
      std::printf(
          "%s",
          FormatAccount(
              static_cast<int>(c), b.aravis.sent[c], b.aravis.accounts[c], b.aravis.stats.cameras[c].queue_dropped)
              .c_str());
  } else {
    std::printf("Aravis fake GigE cameras: not run: %s\n", b.aravis.why.c_str());
  }
  if (!a.plots.empty()) std::printf("plot written to %s/live_latency.png\n", a.plots.c_str());
  std::printf("target: no drops, end-to-end p99 < 5 ms: %lld dropped, p99 %.3f ms: %s\n",
              static_cast<long long>(b.drops),
              1e3 * b.p99,
              b.pass ? "PASS" : "FAIL");
}

// Stages: the scene, its rendering, the serial baseline, the real-time replay under the stall watch,
// the replay as fast as possible, the viewers, the Aravis fake cameras; then the figures.
void RunBenchLive(const BenchLiveArgs& a) {
  BenchLiveResult b;
  const Rig rig = BenchRig(a);
  const synthetic::Scene scene = LoadBenchScene(a, &b.scene_name);
  b.cameras = rig.NumCameras();
  b.width = rig.cameras.front().intrinsics.width;
  b.height = rig.cameras.front().intrinsics.height;
  b.rig_label = RigLabel(rig, a.rate);
  if (!a.json)
    std::fprintf(
        stderr, "rendering %s, %s, %.1f s into memory...\n", b.scene_name.c_str(), b.rig_label.c_str(), a.duration);
  const double r0 = capture::MonotonicNow();
  const CameraFrames frames = RenderToMemory(rig, scene, a.rate, a.duration);
  b.render_s = capture::MonotonicNow() - r0;
  b.rendered = static_cast<int64_t>(frames.front()->frames.size());
  b.instants = b.rendered * a.loops;

  // The baseline runs under the same scheduling as the pipeline's threads.
  std::thread baseline([&] {
    std::string refused;
    if (a.priority > 0 && !live::SetCurrentThreadRealtime(a.priority, &refused))
      std::fprintf(stderr, "glint bench live: %s\n", refused.c_str());
    b.serial = SerialBaseline(rig, frames, a.rate);
  });
  baseline.join();
  b.realtime = RunRealtime(rig, frames, a);
  if (!a.skip_fast) b.fast = RunReplay(rig, frames, a.rate, false, 0, 1);  // lossless: normal scheduling
  b.fast_fps = a.skip_fast || b.fast.elapsed <= 0.0 ? 0.0 : static_cast<double>(b.fast.frames_output) / b.fast.elapsed;
  if (a.viewers) b.viewer_runs = RunViewers(rig, frames, a);
  b.aravis =
      a.skip_aravis ? AravisRun{false, "--no-aravis", {}, 0, {}, {}} : RunAravisFakes(scene, a.duration, a.priority);

  const live::LiveStats& rt = b.realtime.rt;
  for (const auto& c : rt.cameras) b.detection.Merge(c.detection);
  b.drops = Drops(rt);
  b.p99 = rt.end_to_end.Quantile(0.99);
  b.pass = b.drops == 0 && rt.frames_output == b.instants && b.p99 < kTarget;
  b.ratio = b.serial.Quantile(0.5) > 0.0 ? rt.end_to_end.Quantile(0.5) / b.serial.Quantile(0.5) : 0.0;
  if (a.json) {
    PrintBenchLiveJson(a, b);
  } else {
    PrintBenchLiveTable(a, b);
  }
}

}  // namespace

void AddBenchLiveCommand(CLI::App& bench) {
  auto args = std::make_shared<BenchLiveArgs>();
  CLI::App* cmd = bench.add_subcommand(
      "live", "The live pipeline at camera rate (default 4 x 1280x1024 cameras at 120 fps): drops, latency");
  cmd->add_flag("--json", args->json, "Machine-readable output");
  cmd->add_option(
      "--data", args->data, "Shared data folder (default: $GLINT_DATA, else ../shared/data from the current folder)");
  cmd->add_option("--duration", args->duration, "Seconds of motion to render and replay")->capture_default_str();
  cmd->add_option("--rate", args->rate, "Camera frame rate, Hz")->check(CLI::Range(1.0, 2000.0))->capture_default_str();
  cmd->add_option("--cameras", args->cameras, "Cameras of the replayed ring")
      ->check(CLI::Range(2, 32))
      ->capture_default_str();
  cmd->add_option("--size", args->size, "Their image size, WIDTHxHEIGHT (e.g. 640x480)")->capture_default_str();
  cmd->add_flag("--no-fast", args->skip_fast, "Skip the as-fast-as-possible run");
  cmd->add_flag("--no-aravis", args->skip_aravis, "Skip the run over Aravis's fake GigE cameras");
  cmd->add_flag("--viewers",
                args->viewers,
                "Also replay with glint studio's viewer and 0, 1 and 4 WebSocket clients (1 reading; 2 reading, 2 "
                "stalled): drops and latency against the run without viewers");
  cmd->add_option("--priority",
                  args->priority,
                  "SCHED_FIFO priority of the pipeline's threads (1..99; needs the privilege); 0: normal scheduling")
      ->capture_default_str();
  cmd->add_option(
      "--plots", args->plots, "Folder to write live_latency.png to (latency and machine stalls per instant)");
  cmd->add_option("--loops", args->loops, "Replays of the rendered motion in a row (frames stay in memory once)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->callback([args] { RunBenchLive(*args); });
}

}  // namespace glint::apps
