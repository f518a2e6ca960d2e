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
  double cpu = 0.0;
};

// Reads `source` until `stop`: latency (and, for node cameras, clock error) of every frame.
void ReadCamera(capture::CameraSource* source,
                bool is_node,
                double t0,
                const NodeBenchOptions& o,
                const std::atomic<bool>& stop,
                Samples* out) {
  const double cpu0 = ThreadCpu();
  std::vector<double> latency, clock;
  int64_t frames = 0;
  while (!stop.load()) {
    std::optional<capture::Frame> f = source->Grab(0.05);
    if (!f) continue;
    const double now = capture::MonotonicNow();
    ++frames;
    if (f->device_timestamp - t0 >= o.warm_up) latency.push_back(now - f->device_timestamp);
    if (is_node && f->device_timestamp - t0 >= o.settle)
      clock.push_back(std::abs(f->host_timestamp - f->device_timestamp));
  }
  const double cpu = ThreadCpu() - cpu0;
  std::lock_guard<std::mutex> lock(out->mutex);
  auto& dst = is_node ? out->node : out->local;
  dst.insert(dst.end(), latency.begin(), latency.end());
  out->clock.insert(out->clock.end(), clock.begin(), clock.end());
  (is_node ? out->received : out->local_frames) += frames;
  if (is_node) out->cpu += cpu;
}

}  // namespace

NodeBenchResult RunNodeBench(const NodeBenchOptions& o) {
  CheckOptions(o);
  std::atomic<bool> cameras_stop{false}, host_stop{false}, nodes_stop{false};
  // The nodes: their cameras, servers and serving threads.
  std::vector<BlobCamera*> node_cameras;
  std::vector<std::unique_ptr<NodeServer>> servers;
  std::vector<std::string> names;
  for (int k = 0; k < o.nodes; ++k) {
    NodeServerOptions so;
    so.listen = "tcp://127.0.0.1:*";
    so.clock_offset = (k + 1) * o.clock_spacing;
    std::vector<std::string> node_names;
    std::vector<std::unique_ptr<capture::CameraSource>> sources;
    for (int j = 0; j < o.cameras_per_node; ++j) {
      auto cam = std::make_unique<BlobCamera>(k * o.cameras_per_node + j, o.rate_hz, o.blobs, &cameras_stop);
      node_cameras.push_back(cam.get());
      sources.push_back(std::move(cam));
      node_names.push_back("n" + std::to_string(k) + "c" + std::to_string(j));
    }
    names.insert(names.end(), node_names.begin(), node_names.end());
    servers.push_back(std::make_unique<NodeServer>(so, node_names, std::move(sources)));
  }
  std::vector<std::thread> node_threads;
  for (auto& s : servers) node_threads.emplace_back([&s, &nodes_stop] { s->Run(nodes_stop); });
  // The host: a source per node camera, and the local cameras.
  std::vector<std::unique_ptr<capture::CameraSource>> host_sources;
  for (int k = 0; k < o.nodes; ++k)
    for (int j = 0; j < o.cameras_per_node; ++j) {
      capture::NodeSourceOptions no;
      no.address = servers[k]->endpoint();
      no.camera = names[k * o.cameras_per_node + j];
      no.camera_index = static_cast<int>(host_sources.size());
      host_sources.push_back(std::make_unique<NodeSource>(no));
    }
  for (int j = 0; j < o.local_cameras; ++j)
    host_sources.push_back(std::make_unique<BlobCamera>(1000 + j, o.rate_hz, o.blobs, &cameras_stop));
  Samples samples;
  const double t0 = capture::MonotonicNow();
  std::vector<std::thread> host_threads;
  for (size_t i = 0; i < host_sources.size(); ++i) {
    capture::CameraSource* source = host_sources[i].get();
    source->Start();
    const bool is_node = static_cast<int>(i) < o.nodes * o.cameras_per_node;
    host_threads.emplace_back([&, source, is_node] { ReadCamera(source, is_node, t0, o, host_stop, &samples); });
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
  r.nodes = o.nodes;
  r.node_cameras = o.nodes * o.cameras_per_node;
  r.local_cameras = o.local_cameras;
  FrameMessage m;
  m.status.camera = names.front();
  m.blobs.blobs.resize(static_cast<size_t>(o.blobs));
  r.frame_bytes = EncodeFrame(m).size();
  r.local = Quantiles(samples.local);
  r.node = Quantiles(samples.node);
  r.clock = Quantiles(samples.clock);
  for (const BlobCamera* c : node_cameras) r.produced += c->produced.load();
  r.received = samples.received;
  r.local_frames = samples.local_frames;
  r.host_cpu_per_frame = samples.received > 0 ? samples.cpu / static_cast<double>(samples.received) : 0.0;
  return r;
}

}  // namespace glint::nodes
