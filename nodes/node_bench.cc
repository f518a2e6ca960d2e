#include "nodes/node_bench.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <time.h>

#include "capture/pacing.h"
#include "core/options.h"
#include "nodes/node_protocol.h"
#include "nodes/node_server.h"
#include "nodes/node_source.h"

namespace glint::nodes {

std::string NodeBenchOptions::Check() const {
  if (nodes < 1 || nodes > 64) return "NodeBenchOptions.nodes must be in [1, 64]";
  if (cameras_per_node < 1 || cameras_per_node > 16) return "NodeBenchOptions.cameras_per_node must be in [1, 16]";
  if (local_cameras < 1 || local_cameras > 16) return "NodeBenchOptions.local_cameras must be in [1, 16]";
  if (!(rate_hz >= 1.0 && rate_hz <= 1000.0)) return "NodeBenchOptions.rate_hz must be in [1, 1000]";
  if (blobs < 0 || blobs > kMaxBlobsPerMessage) return "NodeBenchOptions.blobs must be in [0, 8192]";
  if (!(seconds > 0.0 && seconds <= 600.0)) return "NodeBenchOptions.seconds must be in (0, 600]";
  if (!(warm_up >= 0.0 && warm_up < seconds)) return "NodeBenchOptions.warm_up must be in [0, seconds)";
  if (!(settle >= 0.0 && settle < seconds)) return "NodeBenchOptions.settle must be in [0, seconds)";
  if (!(std::abs(clock_spacing) <= 1e6)) return "NodeBenchOptions.clock_spacing must be finite";
  for (const NodeBenchRemote& r : remote) {
    if (r.endpoint.rfind("tcp://", 0) != 0)
      return "NodeBenchOptions.remote: endpoint \"" + r.endpoint + "\": expected tcp://ADDR:PORT";
    if (!(std::abs(r.clock_offset) <= 1e7)) return "NodeBenchOptions.remote: clock_offset must be finite";
  }
  return "";
}

std::string NodeBenchNodeOptions::Check() const {
  if (listen.rfind("tcp://", 0) != 0) return "NodeBenchNodeOptions.listen: expected tcp://ADDR:PORT";
  if (node < 0 || node > 63) return "NodeBenchNodeOptions.node must be in [0, 63]";
  if (cameras < 1 || cameras > 16) return "NodeBenchNodeOptions.cameras must be in [1, 16]";
  if (!(rate_hz >= 1.0 && rate_hz <= 1000.0)) return "NodeBenchNodeOptions.rate_hz must be in [1, 1000]";
  if (blobs < 0 || blobs > kMaxBlobsPerMessage) return "NodeBenchNodeOptions.blobs must be in [0, 8192]";
  if (!(seconds > 0.0 && seconds <= 3600.0)) return "NodeBenchNodeOptions.seconds must be in (0, 3600]";
  return "";
}

namespace {

// A synthetic camera of blobs: frame k is due at start + k / rate and is delivered then with the
// same blobs every time; its device timestamp and its arrival time are that instant (the truth the
// host compares with). Ends when `stop` is set.
class BlobCamera : public capture::CameraSource {
 public:
  BlobCamera(int index, double rate, int blobs, const std::atomic<bool>* stop)
      : index_(index), rate_(rate), stop_(stop) {
    auto list = std::make_shared<BlobList>();
    for (int b = 0; b < blobs; ++b) {
      Blob2D blob;
      blob.x = 20.0 + 12.25 * b;
      blob.y = 40.0 + 7.5 * (b % 9);
      blob.area = 9.0;
      blob.peak = 200.0;
      blob.sum = 1500.0;
      list->blobs.push_back(blob);
    }
    blobs_ = std::move(list);
  }
  std::string Describe() const override { return "synthetic blob camera " + std::to_string(index_); }
  bool Start() override {
    start_ = capture::MonotonicNow() + 0.01;
    state_ = capture::SourceState::kStreaming;
    return true;
  }
  void Stop() override { state_ = capture::SourceState::kStopped; }
  std::optional<capture::Frame> Grab(double timeout_s) override {
    if (stop_->load()) state_ = capture::SourceState::kEnded;
    if (state_ != capture::SourceState::kStreaming) return std::nullopt;
    const double due = start_ + static_cast<double>(next_) / rate_;
    if (!capture::WaitUntilDue(due, timeout_s, &stats_)) return std::nullopt;
    capture::Frame f;
    f.camera = index_;
    f.frame_id = next_++;
    f.device_timestamp = due;
    f.host_timestamp = due;
    f.blobs = blobs_;
    ++stats_.frames;
    produced.fetch_add(1);
    return f;
  }
  capture::CameraSourceStats Stats() const override { return stats_; }
  capture::SourceState state() const override { return state_; }
  std::string last_error() const override { return ""; }

  std::atomic<int64_t> produced{0};

 private:
  int index_;
  double rate_;
  const std::atomic<bool>* stop_;
  std::shared_ptr<BlobList> blobs_;  // shared by every frame (read only)
  double start_ = 0.0;
  int64_t next_ = 0;
  capture::CameraSourceStats stats_;
  capture::SourceState state_ = capture::SourceState::kStopped;
};

std::string CameraName(int node, int camera) { return "n" + std::to_string(node) + "c" + std::to_string(camera); }

double ThreadCpu() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

NodeBenchQuantiles Quantiles(std::vector<double> v) {
  NodeBenchQuantiles q;
  q.count = static_cast<int64_t>(v.size());
  if (v.empty()) return q;
  std::sort(v.begin(), v.end());
  auto at = [&](double p) { return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())))]; };
  q.p50 = at(0.5);
  q.p99 = at(0.99);
  q.max = v.back();
  return q;
}

// What the host's reading threads gathered.
struct Samples {
  std::mutex mutex;
  std::vector<double> local, node, clock;
  int64_t received = 0, local_frames = 0;
  int64_t ids = 0;  // node cameras: frame ids from the first received to the last (summed)
  int clock_source = 2;
  bool clock_agrees = true;
  double reported_error = 0.0, round_trip_error = 0.0;
  double cpu = 0.0;
};

// Reads `source` until `stop`: latency (and, for node cameras, clock error) of every frame. A frame's
// true capture instant on the host's clock is its device timestamp - `offset` (the node's clock's,
// when its cameras stamp them); `truth` is the node's clock - the host's (its Stats' clock_offset).
void ReadCamera(capture::CameraSource* source,
                bool is_node,
                double offset,
                double truth,
                double t0,
                const NodeBenchOptions& o,
                const std::atomic<bool>& stop,
                Samples* out) {
  const double cpu0 = ThreadCpu();
  std::vector<double> latency, clock;
  int64_t frames = 0, first_id = -1, last_id = -1;
  while (!stop.load()) {
    std::optional<capture::Frame> f = source->Grab(0.05);
    if (!f) continue;
    const double now = capture::MonotonicNow();
    const double truth = f->device_timestamp - offset;
    ++frames;
    if (first_id < 0) first_id = f->frame_id;
    last_id = std::max(last_id, f->frame_id);
    if (truth - t0 >= o.warm_up) latency.push_back(now - truth);
    if (is_node && truth - t0 >= o.settle) clock.push_back(std::abs(f->host_timestamp - truth));
  }
  const double cpu = ThreadCpu() - cpu0;
  std::lock_guard<std::mutex> lock(out->mutex);
  auto& dst = is_node ? out->node : out->local;
  dst.insert(dst.end(), latency.begin(), latency.end());
  out->clock.insert(out->clock.end(), clock.begin(), clock.end());
  (is_node ? out->received : out->local_frames) += frames;
  if (is_node) out->cpu += cpu;
  if (is_node) {
    out->ids += first_id >= 0 ? last_id - first_id + 1 : 0;
    const capture::CameraSourceStats st = source->Stats();
    out->clock_source = std::min(out->clock_source, st.clock_source);
    out->clock_agrees = out->clock_agrees && st.clock_agrees;
    const double round_trips = st.clock_source > 0 ? st.clock_round_trip_offset : st.clock_offset;
    out->reported_error = std::max(out->reported_error, std::abs(st.clock_offset - truth));
    out->round_trip_error = std::max(out->round_trip_error, std::abs(round_trips - truth));
  }
}

}  // namespace

NodeBenchResult RunNodeBench(const NodeBenchOptions& o) {
  CheckOptions(o);
  std::atomic<bool> cameras_stop{false}, host_stop{false}, nodes_stop{false};
  // The nodes: their cameras, servers and serving threads.
  std::vector<BlobCamera*> node_cameras;
  std::vector<std::unique_ptr<NodeServer>> servers;
  std::vector<std::string> names;
  for (int k = 0; k < (o.remote.empty() ? o.nodes : 0); ++k) {
    NodeServerOptions so;
    so.listen = "tcp://127.0.0.1:*";
    so.clock_offset = (k + 1) * o.clock_spacing;
    std::vector<std::string> node_names;
    std::vector<std::unique_ptr<capture::CameraSource>> sources;
    for (int j = 0; j < o.cameras_per_node; ++j) {
      auto cam = std::make_unique<BlobCamera>(k * o.cameras_per_node + j, o.rate_hz, o.blobs, &cameras_stop);
      node_cameras.push_back(cam.get());
      sources.push_back(std::move(cam));
      node_names.push_back(CameraName(k, j));
    }
    names.insert(names.end(), node_names.begin(), node_names.end());
    servers.push_back(std::make_unique<NodeServer>(so, node_names, std::move(sources)));
  }
  std::vector<std::thread> node_threads;
  for (auto& s : servers) node_threads.emplace_back([&s, &nodes_stop] { s->Run(nodes_stop); });
  // The host: a source per node camera, and the local cameras.
  const bool remote = !o.remote.empty();
  const int nodes = remote ? static_cast<int>(o.remote.size()) : o.nodes;
  std::vector<std::unique_ptr<capture::CameraSource>> host_sources;
  std::vector<double> offsets;  // of each host source's device timestamps' clock
  std::vector<double> truths;   // of each node's clock against the host's
  for (int k = 0; k < nodes; ++k)
    for (int j = 0; j < o.cameras_per_node; ++j) {
      capture::NodeSourceOptions no;
      no.address = remote ? o.remote[k].endpoint : servers[k]->endpoint();
      no.camera = CameraName(k, j);
      no.camera_index = static_cast<int>(host_sources.size());
      host_sources.push_back(std::make_unique<NodeSource>(no));
      offsets.push_back(remote ? o.remote[k].clock_offset : 0.0);
      truths.push_back(remote ? o.remote[k].clock_offset : (k + 1) * o.clock_spacing);
    }
  for (int j = 0; j < o.local_cameras; ++j)
    host_sources.push_back(std::make_unique<BlobCamera>(1000 + j, o.rate_hz, o.blobs, &cameras_stop));
  Samples samples;
  const double t0 = capture::MonotonicNow();
  std::vector<std::thread> host_threads;
  for (size_t i = 0; i < host_sources.size(); ++i) {
    capture::CameraSource* source = host_sources[i].get();
    source->Start();
    const bool is_node = i < offsets.size();
    const double offset = is_node ? offsets[i] : 0.0, truth = is_node ? truths[i] : 0.0;
    host_threads.emplace_back([&, source, is_node, offset, truth] {
      ReadCamera(source, is_node, offset, truth, t0, o, host_stop, &samples);
    });
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(o.seconds));
  cameras_stop = true;  // the cameras end; what they sent has 0.5 s to arrive
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  host_stop = true;
  for (auto& t : host_threads) t.join();
  for (auto& s : host_sources) s->Stop();
  nodes_stop = true;
  for (auto& t : node_threads) t.join();

  NodeBenchResult r;
  r.nodes = nodes;
  r.node_cameras = nodes * o.cameras_per_node;
  r.local_cameras = o.local_cameras;
  FrameMessage m;
  m.status.camera = CameraName(0, 0);
  m.blobs.blobs.resize(static_cast<size_t>(o.blobs));
  r.frame_bytes = EncodeFrame(m).size();
  r.local = Quantiles(samples.local);
  r.node = Quantiles(samples.node);
  r.clock = Quantiles(samples.clock);
  for (const BlobCamera* c : node_cameras) r.produced += c->produced.load();
  // The ids from each camera's first received to its last: lost = those missing (frames a node's camera
  // made before this host's subscription to it reached the node were never asked for).
  if (remote) r.produced = samples.ids;
  r.clock_source = samples.clock_source;
  r.clock_agrees = samples.clock_agrees;
  r.reported_offset_error = samples.reported_error;
  r.round_trip_offset_error = samples.round_trip_error;
  r.received = samples.received;
  r.local_frames = samples.local_frames;
  r.host_cpu_per_frame = samples.received > 0 ? samples.cpu / static_cast<double>(samples.received) : 0.0;
  return r;
}

int64_t RunNodeBenchNode(const NodeBenchNodeOptions& o, const std::atomic<bool>& stop) {
  CheckOptions(o);
  std::atomic<bool> cameras_stop{false};
  std::vector<BlobCamera*> cameras;
  std::vector<std::string> names;
  std::vector<std::unique_ptr<capture::CameraSource>> sources;
  for (int j = 0; j < o.cameras; ++j) {
    auto cam = std::make_unique<BlobCamera>(j, o.rate_hz, o.blobs, &cameras_stop);
    cameras.push_back(cam.get());
    sources.push_back(std::move(cam));
    names.push_back(CameraName(o.node, j));
  }
  NodeServerOptions so;
  so.listen = o.listen;
  so.ptp = o.ptp;
  NodeServer server(so, names, std::move(sources));
  std::atomic<bool> server_stop{false};
  const double end = capture::MonotonicNow() + o.seconds;
  std::thread serving([&] { server.Run(server_stop); });
  while (!stop.load() && capture::MonotonicNow() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  cameras_stop = true;
  server_stop = true;
  serving.join();
  int64_t produced = 0;
  for (const BlobCamera* c : cameras) produced += c->produced.load();
  return produced;
}

}  // namespace glint::nodes
