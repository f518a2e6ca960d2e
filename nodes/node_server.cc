#include "nodes/node_server.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <random>
#include <thread>

#include "capture/playback_source.h"
#include "core/error.h"
#include "core/options.h"
#include "nodes/node_protocol.h"
#include "nodes/transport.h"

namespace glint::nodes {

std::string NodeServerOptions::Check() const {
  if (listen.rfind("tcp://", 0) != 0 && listen.rfind("ipc://", 0) != 0 && listen.rfind("inproc://", 0) != 0)
    return "NodeServerOptions.listen \"" + listen + "\": expected tcp://ADDR:PORT";
  if (token.size() > kMaxNameBytes) return "NodeServerOptions.token: at most 255 bytes";
  if (queue < 1) return "NodeServerOptions.queue must be at least 1";
  if (high_water_mark < 1) return "NodeServerOptions.high_water_mark must be at least 1";
  if (send_buffer < 1024) return "NodeServerOptions.send_buffer must be at least 1024 bytes";
  if (!(subscription_timeout > 0.0)) return "NodeServerOptions.subscription_timeout must be positive";
  if (!(status_interval > 0.0)) return "NodeServerOptions.status_interval must be positive";
  if (!std::isfinite(clock_offset)) return "NodeServerOptions.clock_offset must be finite";
  if (!(start_wait >= 0.0 && start_wait <= 60.0)) return "NodeServerOptions.start_wait must be in [0, 60] s";
  return detector.Check();
}

namespace {

struct NodeCamera {
  std::string name;
  std::unique_ptr<capture::CameraSource> source;
  std::thread thread;
  std::atomic<int> state{static_cast<int>(capture::SourceState::kStopped)};
  std::atomic<int64_t> frames{0}, sent{0}, node_dropped{0}, source_dropped{0}, rejected{0}, blobs{0};
  std::mutex clock_mutex;
  ClockInfo clock;        // under clock_mutex: from the latest hello for this camera
  double start_at = 0.0;  // under clock_mutex: the latest hello's start instant (host clock)
  bool heard = false;     // under clock_mutex: a host has subscribed to it
  // Sender thread only:
  int last_sent_state = -1;
  double last_status = 0.0;
};

struct Subscriber {
  std::string routing_id;
  int camera = 0;
  double last_hello = 0.0;
};

uint64_t RandomSession() {
  std::random_device rd;
  uint64_t s = 0;
  while (s == 0) s = (static_cast<uint64_t>(rd()) << 32) ^ rd();
  return s;
}

}  // namespace

struct NodeServer::Impl {
  NodeServerOptions o;
  uint64_t session = RandomSession();
  std::vector<std::unique_ptr<NodeCamera>> cameras;
  zmq::socket_t router{Context(), zmq::socket_type::router};
  zmq::socket_t pull{Context(), zmq::socket_type::pull};
  std::string inproc;
  std::atomic<bool> started{false}, stopping{false};
  std::atomic<int64_t> foreign{0};
  std::atomic<int> hosts{0};
  std::vector<Subscriber> subscribers;  // sender thread only
  mutable std::mutex mutex;
  ClockInfo last_clock;  // under mutex
  double start_time = 0.0;

  double Now() const { return capture::MonotonicNow() + o.clock_offset; }
  NodeCameraStatus Status(const NodeCamera& c) const;
  void Capture(NodeCamera& c);
  void StartInStep(NodeCamera& c);
  void Publish(NodeCamera& c, const capture::Frame& frame, BlobList blobs, zmq::socket_t& push);
  void Receive();
  void Hello(const zmq::message_t& id, zmq::message_t& payload, double t2);
  void Forward();
  void SendTo(const std::string& id, const std::vector<uint8_t>& bytes, NodeCamera* counted);
  void SendStatuses(double now);
};

NodeCameraStatus NodeServer::Impl::Status(const NodeCamera& c) const {
  NodeCameraStatus s;
  s.session = session;
  s.camera = c.name;
  s.state = static_cast<capture::SourceState>(c.state.load());
  s.source_dropped = static_cast<uint32_t>(c.source_dropped.load());
  s.node_dropped = static_cast<uint32_t>(c.node_dropped.load());
  s.rejected = static_cast<uint32_t>(c.rejected.load());
  return s;
}

void NodeServer::Impl::Capture(NodeCamera& c) {
  while (!started.load() && !stopping.load()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  if (stopping.load()) return;
  if (!c.source->Start()) {
    c.state = static_cast<int>(capture::SourceState::kFailed);
    std::fprintf(stderr,
                 "glint node: camera %s (%s) failed: %s\n",
                 c.name.c_str(),
                 c.source->Describe().c_str(),
                 c.source->last_error().c_str());
    return;
  }
  StartInStep(c);
  zmq::socket_t push(Context(), zmq::socket_type::push);
  push.set(zmq::sockopt::linger, 0);
  push.set(zmq::sockopt::sndhwm, o.queue);
  push.connect(inproc);
  capture::BlobDetector detector(o.detector);
  while (!stopping.load()) {
    std::optional<capture::Frame> frame = c.source->Grab(0.05);
    const capture::CameraSourceStats st = c.source->Stats();
    c.source_dropped = st.dropped;
    c.rejected = st.incomplete;
    const capture::SourceState state = c.source->state();
    c.state = static_cast<int>(state);
    if (!frame) {
      if (state == capture::SourceState::kEnded || state == capture::SourceState::kFailed ||
          state == capture::SourceState::kStopped)
        break;
      continue;
    }
    BlobList blobs;
    try {
      if (frame->blobs) {
        blobs = *frame->blobs;  // detected upstream (a camera that sends blobs)
      } else {
        blobs = frame->Is16Bit() ? detector.Detect(frame->image16().View()) : detector.Detect(frame->image8().View());
      }
    } catch (const std::exception&) {
      ++c.rejected;
      continue;
    }
    ++c.frames;
    Publish(c, *frame, std::move(blobs), push);
  }
  const capture::SourceState final_state = c.source->state();
  c.source->Stop();
  c.state =
      static_cast<int>(final_state == capture::SourceState::kStreaming ? capture::SourceState::kStopped : final_state);
}

// A replay (recorded footage, realtime) delivers its first frame at the host's start instant
// (HelloMessage::start_at), put on this node's clock by the host's estimate, so that the replays of
// several nodes run in step as the cameras of one trigger do; it waits for the first hello with a
// valid clock estimate for at most `start_wait`. Live cameras stream as they come (their frames carry
// their own timestamps), and an instant more than a second past (this node restarted during the
// host's take) starts the replay now.
void NodeServer::Impl::StartInStep(NodeCamera& c) {
  auto* replay = dynamic_cast<capture::PlaybackSource*>(c.source.get());
  if (!replay) return;
  const double give_up = capture::MonotonicNow() + o.start_wait;
  while (!stopping.load() && capture::MonotonicNow() < give_up) {
    ClockInfo clock;
    double start_at = 0.0;
    bool heard = false;
    {
      std::lock_guard<std::mutex> lock(c.clock_mutex);
      clock = c.clock;
      start_at = c.start_at;
      heard = c.heard;
    }
    if (heard && start_at <= 0.0) return;
    if (heard && clock.valid) {
      const double local = clock.ToNode(start_at) - o.clock_offset;  // on this process's CLOCK_MONOTONIC
      // (Past by less than a second, the instant still holds: the frames due meanwhile come at once and
      // the rest in step with the other nodes.)
      if (local > capture::MonotonicNow() - 1.0) replay->SetStartTime(local);
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

void NodeServer::Impl::Publish(NodeCamera& c, const capture::Frame& frame, BlobList blobs, zmq::socket_t& push) {
  FrameMessage m;
  m.status = Status(c);
  m.frame_id = frame.frame_id;
  m.device_timestamp = frame.device_timestamp;
  m.node_timestamp = frame.host_timestamp + o.clock_offset;
  {
    std::lock_guard<std::mutex> lock(c.clock_mutex);
    m.host_estimate_valid = c.clock.valid;
    m.host_timestamp = c.clock.valid ? c.clock.ToHost(m.node_timestamp) : 0.0;
  }
  c.blobs += static_cast<int64_t>(blobs.blobs.size());
  m.blobs = std::move(blobs);
  const std::vector<uint8_t> bytes = EncodeFrame(m);
  if (!push.send(zmq::buffer(c.name), zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
    ++c.node_dropped;  // the sender is behind: the whole frame is dropped
    return;
  }
  push.send(zmq::buffer(bytes), zmq::send_flags::none);
}

void NodeServer::Impl::SendTo(const std::string& id, const std::vector<uint8_t>& bytes, NodeCamera* counted) {
  try {
    if (!router.send(zmq::buffer(id), zmq::send_flags::sndmore | zmq::send_flags::dontwait) ||
        !router.send(zmq::buffer(bytes), zmq::send_flags::dontwait)) {
      if (counted) ++counted->node_dropped;  // the host's link is full (its high-water mark)
      return;
    }
    if (counted) ++counted->sent;
  } catch (const zmq::error_t&) {
    // EHOSTUNREACH: the host's connection went away; it is forgotten when its hellos stop.
  }
}

void NodeServer::Impl::Hello(const zmq::message_t& id, zmq::message_t& payload, double t2) {
  if (!o.host.empty()) {
    const char* peer = nullptr;
    try {
      peer = payload.gets("Peer-Address");
    } catch (const zmq::error_t&) {
    }
    if (!peer || o.host != peer) {
      ++foreign;
      return;
    }
  }
  HelloMessage h;
  if (!DecodeHello(Bytes(payload), payload.size(), &h) || h.token != o.token) {
    ++foreign;
    return;
  }
  int camera = -1;
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i]->name == h.camera) camera = static_cast<int>(i);
  if (camera < 0) {
    ++foreign;
    return;
  }
  const std::string rid(static_cast<const char*>(id.data()), id.size());
  const double now = capture::MonotonicNow();
  bool known = false;
  for (Subscriber& s : subscribers)
    if (s.routing_id == rid) {
      s.camera = camera;
      s.last_hello = now;
      known = true;
    }
  if (!known) subscribers.push_back({rid, camera, now});
  {
    std::lock_guard<std::mutex> lock(cameras[camera]->clock_mutex);
    cameras[camera]->clock = h.clock;
    cameras[camera]->start_at = h.start_at;
    cameras[camera]->heard = true;
  }
  if (h.clock.valid) {
    std::lock_guard<std::mutex> lock(mutex);
    last_clock = h.clock;
  }
  PongMessage p;
  p.session = session;
  p.sequence = h.sequence;
  p.host_send = h.host_send;
  p.node_receive = t2;
  p.node_send = std::max(t2, Now());
  SendTo(rid, EncodePong(p), nullptr);
  if (!known) cameras[camera]->last_sent_state = -1;  // a new host hears the camera's status at once
  started = true;
}

void NodeServer::Impl::Receive() {
  for (int n = 0; n < 256; ++n) {
    zmq::message_t id, payload;
    if (!router.recv(id, zmq::recv_flags::dontwait)) return;
    const double t2 = Now();
    if (!id.more() || !router.recv(payload, zmq::recv_flags::dontwait)) {
      ++foreign;
      continue;
    }
    bool extra = false;
    while (payload.more()) {  // a message of more parts is not ours
      zmq::message_t rest;
      if (!router.recv(rest, zmq::recv_flags::dontwait)) break;
      extra = true;
      if (!rest.more()) break;
    }
    if (extra) {
      ++foreign;
      continue;
    }
    Hello(id, payload, t2);
  }
}

void NodeServer::Impl::Forward() {
  for (int n = 0; n < 256; ++n) {
    zmq::message_t name, payload;
    if (!pull.recv(name, zmq::recv_flags::dontwait)) return;
    if (!name.more() || !pull.recv(payload, zmq::recv_flags::dontwait)) continue;
    const std::string camera(static_cast<const char*>(name.data()), name.size());
    int c = -1;
    for (size_t i = 0; i < cameras.size(); ++i)
      if (cameras[i]->name == camera) c = static_cast<int>(i);
    if (c < 0) continue;
    const std::vector<uint8_t> bytes(Bytes(payload), Bytes(payload) + payload.size());
    for (const Subscriber& s : subscribers)
      if (s.camera == c) SendTo(s.routing_id, bytes, cameras[c].get());
  }
}

void NodeServer::Impl::SendStatuses(double now) {
  subscribers.erase(std::remove_if(subscribers.begin(),
                                   subscribers.end(),
                                   [&](const Subscriber& s) { return now - s.last_hello > o.subscription_timeout; }),
                    subscribers.end());
  hosts = static_cast<int>(subscribers.size());
  for (size_t c = 0; c < cameras.size(); ++c) {
    NodeCamera& cam = *cameras[c];
    const int state = cam.state.load();
    if (state == cam.last_sent_state && now - cam.last_status < o.status_interval) continue;
    const std::vector<uint8_t> bytes = EncodeStatus(Status(cam));
    for (const Subscriber& s : subscribers)
      if (s.camera == static_cast<int>(c)) SendTo(s.routing_id, bytes, nullptr);
    cam.last_sent_state = state;
    cam.last_status = now;
  }
}

NodeServer::NodeServer(const NodeServerOptions& options,
                       std::vector<std::string> names,
                       std::vector<std::unique_ptr<capture::CameraSource>> sources)
    : impl_(std::make_unique<Impl>()) {
  CheckOptions(options);
  GLINT_CHECK(names.size() == sources.size() && !names.empty());
  Impl& m = *impl_;
  m.o = options;
  for (size_t i = 0; i < names.size(); ++i) {
    auto c = std::make_unique<NodeCamera>();
    c->name = names[i];
    c->source = std::move(sources[i]);
    m.cameras.push_back(std::move(c));
  }
  char inproc[64];
  std::snprintf(inproc, sizeof inproc, "inproc://glint-node-%p", static_cast<void*>(this));
  m.inproc = inproc;
  SetCommonOptions(m.router, options.high_water_mark, 1000);
  m.router.set(zmq::sockopt::router_mandatory, 1);
  m.router.set(zmq::sockopt::sndbuf, options.send_buffer);
  m.pull.set(zmq::sockopt::linger, 0);
  m.pull.set(zmq::sockopt::rcvhwm, 1);
  try {
    m.router.bind(options.listen);
    m.pull.bind(m.inproc);
  } catch (const zmq::error_t& e) {
    throw Error("--listen " + options.listen + ": cannot listen there: " + e.what());
  }
}

NodeServer::~NodeServer() {
  impl_->stopping = true;
  for (auto& c : impl_->cameras)
    if (c->thread.joinable()) c->thread.join();
}

std::string NodeServer::endpoint() const { return impl_->router.get(zmq::sockopt::last_endpoint); }

void NodeServer::Run(const std::atomic<bool>& stop, const std::function<void(const NodeServerStats&)>& status) {
  Impl& m = *impl_;
  m.start_time = capture::MonotonicNow();
  for (auto& c : m.cameras) {
    NodeCamera* cam = c.get();
    cam->thread = std::thread([&m, cam] { m.Capture(*cam); });
  }
  double last_report = m.start_time;
  while (!stop.load()) {
    zmq::pollitem_t items[] = {{static_cast<void*>(m.router), 0, ZMQ_POLLIN, 0},
                               {static_cast<void*>(m.pull), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 2, std::chrono::milliseconds(20));
    if (items[0].revents & ZMQ_POLLIN) m.Receive();
    if (items[1].revents & ZMQ_POLLIN) m.Forward();
    const double now = capture::MonotonicNow();
    m.SendStatuses(now);
    if (status && now - last_report >= 1.0) {
      last_report = now;
      status(Stats());
    }
  }
  m.stopping = true;
  for (auto& c : m.cameras)
    if (c->thread.joinable()) c->thread.join();
  m.SendStatuses(capture::MonotonicNow());
}

NodeServerStats NodeServer::Stats() const {
  const Impl& m = *impl_;
  NodeServerStats s;
  s.elapsed = m.start_time > 0.0 ? capture::MonotonicNow() - m.start_time : 0.0;
  for (const auto& c : m.cameras) {
    NodeCameraCounters k;
    k.name = c->name;
    k.state = static_cast<capture::SourceState>(c->state.load());
    k.frames = c->frames;
    k.sent = c->sent;
    k.node_dropped = c->node_dropped;
    k.source_dropped = c->source_dropped;
    k.rejected = c->rejected;
    k.blobs = c->blobs;
    s.cameras.push_back(k);
  }
  s.foreign = m.foreign;
  s.hosts = m.hosts;
  std::lock_guard<std::mutex> lock(m.mutex);
  s.clock_valid = m.last_clock.valid;
  s.clock_offset = m.last_clock.offset;
  s.clock_uncertainty = m.last_clock.uncertainty;
  return s;
}

std::string FormatNodeStatus(const NodeServerStats& s) {
  std::string line;
  char buf[200];
  std::snprintf(buf, sizeof buf, "%6.1f s ", s.elapsed);
  line += buf;
  for (const NodeCameraCounters& c : s.cameras) {
    std::snprintf(buf,
                  sizeof buf,
                  "| %s %lld frames %lld sent %lld drop %s ",
                  c.name.c_str(),
                  static_cast<long long>(c.frames),
                  static_cast<long long>(c.sent),
                  static_cast<long long>(c.node_dropped + c.source_dropped),
                  capture::SourceStateName(c.state));
    line += buf;
  }
  std::snprintf(buf,
                sizeof buf,
                "| %d host connection%s | %lld foreign",
                s.hosts,
                s.hosts == 1 ? "" : "s",
                static_cast<long long>(s.foreign));
  line += buf;
  if (s.clock_valid) {
    std::snprintf(
        buf, sizeof buf, " | clock %+.3f ms ±%.3f (host's estimate)", 1e3 * s.clock_offset, 1e3 * s.clock_uncertainty);
    line += buf;
  }
  return line;
}

}  // namespace glint::nodes
