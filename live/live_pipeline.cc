#include "live/live_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <mutex>
#include <sstream>
#include <thread>

#include "capture/mirrored_cameras.h"
#include "core/error.h"
#include "live/bounded_queue.h"
#include "live/camera_worker.h"
#include "live/live_reconstruction.h"
#include "live/thread_priority.h"
#include "live/trajectory_collector.h"
#include "reconstruct/time_alignment.h"

namespace glint::live {

std::string LivePipelineOptions::Check() const {
  std::ostringstream os;
  const std::string d = detector.Check();
  if (!d.empty()) os << "detector: " << d;
  capture::FrameGrouperOptions g = grouper;  // the rig's camera count is checked by the pipeline
  g.num_cameras = std::max({1,
                            g.reference_camera + 1,
                            static_cast<int>(g.frame_id_offsets.size()),
                            static_cast<int>(g.exposure_offsets.size())});
  g.frame_rate = frame_rate > 0.0 ? frame_rate : 1.0;
  const std::string gw = g.Check();
  if (!gw.empty()) os << "grouper: " << gw;
  const std::string r = reconstruction.Check();
  if (!r.empty()) os << "reconstruction: " << r;
  LiveFillerOptions f = fill;
  f.rate_hz = frame_rate > 0.0 ? frame_rate : 1.0;
  const std::string fw = f.Check();
  if (!fw.empty()) os << "fill: " << fw;
  const std::string rb = rigid_body_options.Check();
  if (!rb.empty()) os << "rigid bodies: " << rb;
  if (!(frame_rate > 0.0)) os << "frame_rate must be > 0 (got " << frame_rate << "); ";
  if (!(grouper.max_delay_frames > 0.0))
    os << "grouper.max_delay_frames must be > 0 (got " << grouper.max_delay_frames << "); ";
  if (!(lossless_max_delay_frames > 0.0)) os << "lossless_max_delay_frames must be > 0; ";
  if (camera_queue_capacity < 1) os << "camera_queue_capacity must be >= 1; ";
  if (set_queue_capacity < 1) os << "set_queue_capacity must be >= 1; ";
  if (!(duration >= 0.0)) os << "duration must be >= 0 (got " << duration << "); ";
  if (max_frames < 0) os << "max_frames must be >= 0; ";
  if (!(stall_timeout > 0.0)) os << "stall_timeout must be > 0; ";
  if (!(status_interval > 0.0)) os << "status_interval must be > 0; ";
  if (!(grab_timeout > 0.0)) os << "grab_timeout must be > 0; ";
  if (realtime_priority < 0 || realtime_priority > 99) os << "realtime_priority must be 0..99; ";
  return os.str();
}

namespace {

// The grouper's options as the pipeline runs it: the rig's camera count and, unless given, its time
// offsets (reconstruct/time_alignment.h, when the reconstruction uses them).
capture::FrameGrouperOptions GrouperOptions(const LivePipelineOptions& options, const Rig& rig) {
  capture::FrameGrouperOptions go = options.grouper;
  go.num_cameras = rig.NumCameras();
  if (go.exposure_offsets.empty() && options.reconstruction.time_alignment.enabled) {
    go.exposure_offsets = reconstruct::RigTimeOffsets(rig);
    bool any = false;
    for (const double o : go.exposure_offsets) any = any || o != 0.0;
    if (!any) go.exposure_offsets.clear();
  }
  go.frame_rate = options.frame_rate;
  if (options.lossless) {
    go.max_delay_frames = std::max(go.max_delay_frames, options.lossless_max_delay_frames);
    // A replay as fast as possible has cameras far apart in time: none is given up for silence there.
    go.inactive_after_frames = 0.0;
    go.lag_window = 0;  // nor is the wait shortened for a camera that has kept up so far
  }
  return go;
}

// A grouped set on its way to reconstruction, with the times its latency is measured from.
struct GroupedSet {
  FrameSet set;
  double capture_host_time = 0.0;  // earliest host arrival of its images
  bool clock_settled = false;      // grouped on settled clock models (FrameGrouper::ClockSettled)
};

// Host arrival and detection-done times of the frames waiting in the grouper, per camera in frame
// order, so that an emitted set finds its frames' times.
class FrameTimes {
 public:
  explicit FrameTimes(int cameras) : times_(cameras) {}
  void Add(const DetectedFrame& f) {
    auto& q = times_[f.camera];
    q.push_back({f.frame_id, f.host_timestamp, f.detected_time});
    if (q.size() > kMaxWaiting) q.pop_front();  // frames that never made a set (late, duplicates)
  }
  // The times of camera c's frame `frame_id` (dropping older entries); false if unknown.
  bool Take(int c, int64_t frame_id, double* host, double* detected) {
    auto& q = times_[c];
    while (!q.empty() && q.front().frame_id != frame_id) q.pop_front();
    if (q.empty()) return false;
    *host = q.front().host;
    *detected = q.front().detected;
    q.pop_front();
    return true;
  }

 private:
  static constexpr size_t kMaxWaiting = 256;
  struct Entry {
    int64_t frame_id;
    double host, detected;
  };
  std::vector<std::deque<Entry>> times_;
};

}  // namespace

struct LivePipeline::Impl {
  LivePipelineOptions options;
  Rig rig;
  std::vector<std::unique_ptr<CameraWorker>> workers;
  std::unique_ptr<capture::Recorder> recorder;
  std::vector<LiveSink> sinks;
  LiveMessageHandler message_handler;
  LiveStatusHandler status_handler;
  LiveFrameTap frame_tap;
  std::mutex message_mutex;
  bool ran = false;

  BoundedQueue<DetectedFrame> frame_queue;
  BoundedQueue<GroupedSet> set_queue;
  std::atomic<bool> stop_workers{false};
  std::atomic<bool> recording{false};
  std::atomic<bool> output_full{false};   // max_frames reached
  std::atomic<bool> stage_failed{false};  // grouping or reconstruction threw (reported)
  std::vector<char> stalled;              // per camera, as last reported (Run's thread)

  // Under stats_mutex.
  mutable std::mutex stats_mutex;
  LiveStats stats;
  double first_output_host = 0.0;   // monotonic s when the first set was handed to the sinks (stats_mutex)
  double first_settled_host = 0.0;  // ... the first set grouped on settled clocks (stats_mutex)
  std::string recording_error;
  std::unique_ptr<TrajectoryCollector> collector;
  Rig refined_rig;                   // LiveReconstruction::RefinedRig as of its last event
  std::vector<std::string> refined;  // its cameras

  Impl(const LivePipelineOptions& o, const Rig& r)
      : options(o),
        rig(r),
        frame_queue(static_cast<size_t>(o.camera_queue_capacity) * std::max<size_t>(1, r.cameras.size())),
        set_queue(static_cast<size_t>(o.set_queue_capacity)),
        refined_rig(r) {}

  void Message(const std::string& line) {
    std::lock_guard<std::mutex> lock(message_mutex);
    if (message_handler)
      message_handler(line);
    else
      std::fprintf(stderr, "glint live: %s\n", line.c_str());
  }

  // The pipeline's threads call this first: real-time scheduling when asked (one line if refused).
  void OnThreadStart() {
    if (options.realtime_priority <= 0) return;
    std::string error;
    if (!SetCurrentThreadRealtime(options.realtime_priority, &error) && !priority_refused.exchange(true))
      Message(error + "; the pipeline runs with normal scheduling");
  }
  std::atomic<bool> priority_refused{false};

  void GroupLoop();
  void ReconstructLoop();
  LiveStats Snapshot(std::vector<int64_t>* last_frames,
                     std::vector<int64_t>* last_blobs,
                     double* last_time,
                     double start);
};

void LivePipeline::Impl::GroupLoop() {
  OnThreadStart();
  capture::FrameGrouper grouper(GrouperOptions(options, rig));
  FrameTimes times(rig.NumCameras());
  const std::vector<char> mirrored = capture::MirroredCameras(rig);  // "mirrored": true (its driver flips)
  // wait_for_room: at the end of the stream nothing is dropped (the sets left are the last ones), nor
  // are the sets that had waited for a camera now given up (a one-off burst of at most
  // max_delay_frames sets that reconstruction works off).
  auto send = [&](std::vector<FrameSet>&& sets, bool wait_for_room) {
    const double now = capture::MonotonicNow();
    const bool settled = grouper.ClockSettled();
    for (FrameSet& s : sets) {
      GroupedSet g;
      g.clock_settled = settled;
      double earliest_host = 1e300, earliest_detected = 1e300;
      for (const CameraObservation& o : s.cameras) {
        double host = 0.0, detected = 0.0;
        if (!o.present || !times.Take(o.camera, o.frame_id, &host, &detected)) continue;
        earliest_host = std::min(earliest_host, host);
        earliest_detected = std::min(earliest_detected, detected);
      }
      g.capture_host_time = earliest_host < 1e299 ? earliest_host : now;
      const double waited = earliest_detected < 1e299 ? now - earliest_detected : 0.0;
      g.set = std::move(s);
      const bool queued =
          options.lossless || wait_for_room ? set_queue.Push(std::move(g)) : set_queue.TryPush(std::move(g));
      std::lock_guard<std::mutex> lock(stats_mutex);
      stats.grouping.Add(waited);
      stats.sets_dropped += queued ? 0 : 1;
    }
  };
  for (;;) {
    std::optional<DetectedFrame> f = frame_queue.Pop(0.05);
    if (!f) {
      if (frame_queue.Finished()) break;
      continue;
    }
    if (f->set_active) {
      grouper.SetActive(f->camera, *f->set_active);
      send(grouper.Pop(), true);
      continue;
    }
    times.Add(*f);
    if (mirrored[f->camera]) capture::UnmirrorBlobs(rig.cameras[f->camera].intrinsics.width, &f->blobs);
    const int64_t inactive_before = grouper.stats().inactive_sets;
    grouper.Push(f->camera, f->frame_id, f->device_timestamp, f->host_timestamp, std::move(f->blobs));
    std::vector<FrameSet> ready = grouper.Pop();
    const bool burst = ready.size() > 1 && grouper.stats().inactive_sets > inactive_before;
    send(std::move(ready), burst);
    std::lock_guard<std::mutex> lock(stats_mutex);
    stats.grouper = grouper.stats();
  }
  send(grouper.Flush(), true);
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    stats.grouper = grouper.stats();
  }
  set_queue.Close();
}

void LivePipeline::Impl::ReconstructLoop() {
  OnThreadStart();
  LiveReconstructionOptions ro;
  ro.reconstruction = options.reconstruction;
  ro.fill = options.fill;
  ro.fill.rate_hz = options.frame_rate;
  ro.rigid_bodies = options.rigid_bodies;
  ro.rigid_body_options = options.rigid_body_options;
  LiveReconstruction stage(ro, rig);
  std::vector<char> sink_ok(sinks.size(), 1);
  int64_t last_index = -1;
  const int max_coast = options.reconstruction.tracker.max_coast_frames;
  for (;;) {
    std::optional<GroupedSet> g = set_queue.Pop(0.05);
    if (!g) {
      if (set_queue.Finished()) break;
      continue;
    }
    if (output_full.load()) continue;  // drain without output
    // Instants that never arrived (dropped sets, or no camera saw them): the tracker coasts and the
    // filler predicts through them as offline; they go into the file, not to the sinks. Beyond the
    // tracker's coasting time every track has ended, so longer gaps need no frames.
    if (last_index >= 0 && g->set.index > last_index + 1) {
      const int64_t gap = g->set.index - last_index - 1;
      FrameSet empty;
      empty.cameras.resize(rig.NumCameras());
      for (int c = 0; c < rig.NumCameras(); ++c) empty.cameras[c].camera = c;
      for (int64_t k = 1; k <= std::min<int64_t>(gap, max_coast + 1); ++k) {
        empty.index = last_index + k;
        empty.timestamp = g->set.timestamp - static_cast<double>(gap + 1 - k) / options.frame_rate;
        LiveFrame lf = stage.Process(empty);
        std::lock_guard<std::mutex> lock(stats_mutex);
        if (collector) collector->Add(lf);
      }
      std::lock_guard<std::mutex> lock(stats_mutex);
      stats.frames_skipped += gap;
    }
    last_index = g->set.index;
    LiveReconstructionTiming timing;
    LiveFrame lf = stage.Process(g->set, &timing);
    const std::vector<std::string> events = stage.TakeMessages();
    if (!events.empty()) {
      std::vector<std::string> refined_now;
      Rig refined_rig_now = stage.RefinedRig(&refined_now);
      std::lock_guard<std::mutex> lock(stats_mutex);
      refined_rig = std::move(refined_rig_now);
      refined = std::move(refined_now);
      stats.watched = stage.watched();
    }
    for (const std::string& line : events) Message(line);  // after the state that made them
    lf.capture_host_time = g->capture_host_time;
    const double handed = capture::MonotonicNow();
    for (size_t s = 0; s < sinks.size(); ++s) {
      if (!sink_ok[s]) continue;
      try {
        sinks[s](lf);
      } catch (const std::exception& e) {
        sink_ok[s] = 0;
        Message("output " + std::to_string(s) + " failed and is switched off: " + e.what());
      }
    }
    int predicted = 0;
    for (const LiveMarker& m : lf.markers) predicted += m.predicted ? 1 : 0;
    std::lock_guard<std::mutex> lock(stats_mutex);
    const double latency = handed - lf.capture_host_time;
    stats.end_to_end.Add(latency);
    stats.end_to_end_recent.Add(latency);
    if (stats.frames_output == 0) {
      first_output_host = handed;
      stats.first_latency = latency;
    }
    if (handed - first_output_host < 1.0) stats.end_to_end_first_second.Add(latency);
    if (g->clock_settled && stats.first_settled_latency < 0.0) {
      first_settled_host = handed;
      stats.first_settled_latency = latency;
    }
    if (g->clock_settled && handed - first_settled_host < 1.0) stats.end_to_end_settled_second.Add(latency);
    stats.reconstruction.Add(timing.reconstruction);
    stats.fill.Add(timing.fill);
    stats.markers = static_cast<int>(lf.markers.size());
    stats.predicted = predicted;
    stats.filler_resets = stage.filler_resets();
    stats.watched = stage.watched();  // a few cameras' figures; the vector keeps its storage
    ++stats.frames_output;
    if (collector) collector->Add(lf);
    if (options.max_frames > 0 && stats.frames_output >= options.max_frames) output_full = true;
  }
}

LiveStats LivePipeline::Impl::Snapshot(std::vector<int64_t>* last_frames,
                                       std::vector<int64_t>* last_blobs,
                                       double* last_time,
                                       double start) {
  const double now = capture::MonotonicNow();
  const double dt = std::max(1e-9, now - *last_time);
  std::vector<LiveCameraStats> cameras;
  for (const auto& w : workers) cameras.push_back(w->Snapshot());
  LiveStats out;
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    out = stats;
    stats.end_to_end_recent.Clear();
    out.recording_error = recording_error;
    if (out.frames_output > 0) out.first_output_after = std::max(0.0, first_output_host - start);
    if (out.first_settled_latency >= 0.0) out.settled_after = std::max(0.0, first_settled_host - start);
  }
  out.elapsed = now - start;
  out.frame_period = 1.0 / options.frame_rate;
  out.frames_waiting_max = static_cast<int64_t>(frame_queue.high_water());
  out.sets_waiting_max = static_cast<int64_t>(set_queue.high_water());
  out.recording = recorder != nullptr && recording.load();
  out.cameras = std::move(cameras);
  for (size_t c = 0; c < out.cameras.size(); ++c) {
    LiveCameraStats& s = out.cameras[c];
    const int64_t df = s.frames - (*last_frames)[c];
    s.fps = static_cast<double>(df) / dt;
    s.blobs_per_frame = df > 0 ? static_cast<double>(s.blobs - (*last_blobs)[c]) / static_cast<double>(df) : 0.0;
    s.stalled = stalled[c] != 0;
    (*last_frames)[c] = s.frames;
    (*last_blobs)[c] = s.blobs;
  }
  *last_time = now;
  return out;
}

LivePipeline::LivePipeline(const LivePipelineOptions& options,
                           const Rig& rig,
                           std::vector<std::unique_ptr<capture::CameraSource>> sources) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("live pipeline options: " + why);
  if (rig.NumCameras() < 2)
    throw Error("live pipeline: the rig has " + std::to_string(rig.NumCameras()) +
                " cameras; reconstruction needs at least 2");
  if (static_cast<int>(sources.size()) != rig.NumCameras())
    throw Error("live pipeline: " + std::to_string(sources.size()) + " camera sources for a rig of " +
                std::to_string(rig.NumCameras()) + " cameras");
  capture::MirroredCameras(rig);  // a bad "mirrored" field is refused before the take
  const capture::FrameGrouperOptions go = GrouperOptions(options, rig);
  for (size_t c = 0; c < go.exposure_offsets.size(); ++c) {
    if (std::abs(go.exposure_offsets[c]) < 0.5 / options.frame_rate) continue;
    char line[320];
    std::snprintf(line,
                  sizeof line,
                  "rig camera \"%s\": \"time_offset_s\" %.6g s is half a frame period (%.3g ms) or more at %.6g Hz; "
                  "check the frame rate (glint live --rate), or calibrate the offsets again at this rate "
                  "(glint calibrate wand --time-offsets)",
                  rig.cameras[c].name.c_str(),
                  go.exposure_offsets[c],
                  500.0 / options.frame_rate,
                  options.frame_rate);
    throw Error(line);
  }
  const std::string grouping = go.Check();
  if (!grouping.empty()) throw Error("live pipeline options: grouper: " + grouping);
  impl_ = std::make_unique<Impl>(options, rig);
  for (int c = 0; c < rig.NumCameras(); ++c) {
    if (!sources[c]) throw Error("live pipeline: no source for camera " + rig.cameras[c].name);
    impl_->workers.push_back(
        std::make_unique<CameraWorker>(c, rig.cameras[c], std::move(sources[c]), options.detector));
  }
  if (!options.record_folder.empty()) {
    capture::RecorderOptions ro;
    ro.folder = options.record_folder;
    for (const Camera& cam : rig.cameras) ro.camera_names.push_back(cam.name);
    ro.format = options.record_format;
    ro.record_blobs = true;
    impl_->recorder = std::make_unique<capture::Recorder>(ro);
    impl_->recording = true;
  }
  if (options.collect_trajectories)
    impl_->collector =
        std::make_unique<TrajectoryCollector>(options.reconstruction.min_track_frames, options.fill.method);
}

LivePipeline::~LivePipeline() = default;

void LivePipeline::AddSink(LiveSink sink) { impl_->sinks.push_back(std::move(sink)); }
void LivePipeline::SetMessageHandler(LiveMessageHandler handler) { impl_->message_handler = std::move(handler); }
void LivePipeline::SetStatusHandler(LiveStatusHandler handler) { impl_->status_handler = std::move(handler); }
void LivePipeline::SetFrameTap(LiveFrameTap tap) { impl_->frame_tap = std::move(tap); }

void LivePipeline::SetDetectorOptions(int camera, const capture::BlobDetectorOptions& options) {
  if (camera < 0 || camera >= static_cast<int>(impl_->workers.size()))
    throw Error("live pipeline: no camera " + std::to_string(camera));
  const std::string why = options.Check();
  if (!why.empty()) throw Error("camera " + impl_->workers[camera]->name() + ": detector options: " + why);
  impl_->workers[camera]->SetDetectorOptions(options);
}

void LivePipeline::SetDetector(int camera, const capture::BlobDetector& detector) {
  if (camera < 0 || camera >= static_cast<int>(impl_->workers.size()))
    throw Error("live pipeline: no camera " + std::to_string(camera));
  impl_->workers[camera]->SetDetector(detector);
}

capture::CameraControlReading LivePipeline::SetCameraControl(int camera,
                                                             capture::CameraControl control,
                                                             double value,
                                                             double timeout_s) {
  if (camera < 0 || camera >= static_cast<int>(impl_->workers.size()))
    throw Error("live pipeline: no camera " + std::to_string(camera));
  return impl_->workers[camera]->SetControl(control, value, timeout_s);
}

LiveStats LivePipeline::Run(const std::atomic<bool>* stop) {
  Impl& m = *impl_;
  if (m.ran) throw Error("live pipeline: Run may be called once");
  m.ran = true;
  const LivePipelineOptions& o = m.options;
  CameraWorkerContext ctx;
  ctx.queue = &m.frame_queue;
  ctx.lossless = o.lossless;
  ctx.grab_timeout = o.grab_timeout;
  ctx.first_frame_timeout = o.stall_timeout;
  ctx.recorder = m.recorder.get();
  ctx.recording = &m.recording;
  ctx.stop = &m.stop_workers;
  ctx.on_thread_start = [&m] { m.OnThreadStart(); };
  ctx.tap = m.frame_tap;
  ctx.message = [&m](const std::string& line) { m.Message(line); };
  ctx.recording_failed = [&m](const std::string& error) {
    const int64_t kept = m.recorder->frames_written();
    {
      std::lock_guard<std::mutex> lock(m.stats_mutex);
      m.recording_error = error;
    }
    m.Message("recording stopped: " + error + "; live processing goes on; the " + std::to_string(kept) +
              " frames recorded before stay readable in " + m.recorder->folder());
  };

  StartGate gate(static_cast<int>(m.workers.size()));
  ctx.gate = &gate;
  // A stage that throws ends the take (what was collected is kept) with one line, never the process.
  auto guarded = [&m](const char* stage, void (Impl::*loop)()) {
    try {
      (m.*loop)();
    } catch (const std::exception& e) {
      m.Message(std::string(stage) + " failed: " + e.what() + "; the take ends here");
      m.stage_failed = true;
      m.frame_queue.Close();
      m.set_queue.Close();
    }
  };
  std::thread reconstruct_thread([&] { guarded("reconstruction", &Impl::ReconstructLoop); });
  std::thread group_thread([&] { guarded("frame grouping", &Impl::GroupLoop); });
  for (auto& w : m.workers) w->Start(ctx);
  // The run (duration, stall detection, status) begins once every source has started.
  while (!gate.open() && !(stop && stop->load())) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const double start = gate.open() ? gate.open_time() : capture::MonotonicNow();

  const size_t nc = m.workers.size();
  std::vector<int64_t> last_frames(nc, 0), last_blobs(nc, 0);
  m.stalled.assign(nc, 0);
  std::vector<char>& stalled = m.stalled;
  double last_status = start;
  double next_status = start + o.status_interval;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const double now = capture::MonotonicNow();
    // The end of the sources: every one has ended or failed, or some ended (recorded footage) and
    // the rest are disconnected (waiting for those could be forever).
    bool all_done = true, any_finished = false;
    for (const auto& w : m.workers) {
      const bool gone = w->finished() || w->State() == capture::SourceState::kDisconnected;
      all_done = all_done && gone;
      any_finished = any_finished || w->finished();
    }
    all_done = all_done && any_finished;
    if (all_done || (stop && stop->load()) || m.output_full.load() || m.stage_failed.load() ||
        (o.duration > 0.0 && now - start >= o.duration))
      break;
    // Stalled cameras: streaming, silent for stall_timeout (the grouper goes on without them).
    for (size_t c = 0; c < nc; ++c) {
      double last_frame = 0.0;
      const capture::SourceState state = m.workers[c]->State(&last_frame);
      const bool silent =
          state == capture::SourceState::kStreaming && now - std::max(last_frame, start) > o.stall_timeout;
      if (silent && !stalled[c]) {
        if (!o.lossless) {  // sets stop waiting for it (after what it queued); its next frame rejoins it
          DetectedFrame gone;
          gone.camera = static_cast<int>(c);
          gone.set_active = false;
          m.frame_queue.Push(std::move(gone));
        }
        std::ostringstream os;
        os << "camera " << m.workers[c]->name() << ": no frame for " << o.stall_timeout
           << " s (stalled); going on with the other cameras";
        m.Message(os.str());
      } else if (!silent && stalled[c] && state == capture::SourceState::kStreaming) {
        m.Message("camera " + m.workers[c]->name() + ": frames again");
      }
      stalled[c] = silent ? 1 : 0;
    }
    if (now >= next_status) {
      next_status += o.status_interval;
      if (next_status < now) next_status = now + o.status_interval;
      const LiveStats s = m.Snapshot(&last_frames, &last_blobs, &last_status, start);
      if (m.status_handler) m.status_handler(s);
    }
  }
  m.stop_workers = true;
  for (auto& w : m.workers) w->Join();
  m.frame_queue.Close();
  group_thread.join();
  reconstruct_thread.join();
  LiveStats final_stats = m.Snapshot(&last_frames, &last_blobs, &last_status, start);
  final_stats.end_to_end_recent = final_stats.end_to_end;
  return final_stats;
}

Trajectories LivePipeline::Collected() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  if (!impl_->collector) return Trajectories();
  return impl_->collector->Finish(impl_->options.frame_rate);
}

std::vector<reconstruct::CameraDriftState> LivePipeline::WatchedCameras() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  return impl_->stats.watched;
}

Rig LivePipeline::RefinedRig(std::vector<std::string>* refined) const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  if (refined) *refined = impl_->refined;
  return impl_->refined_rig;
}

}  // namespace glint::live
