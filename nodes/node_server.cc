#include "nodes/node_server.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <random>
#include <thread>

#include <arpa/inet.h>

#include "capture/blobs/detector_mask.h"
#include "capture/host_clock.h"
#include "capture/picture.h"
#include "capture/playback_source.h"
#include "capture/recorder.h"
#include "core/error.h"
#include "core/options.h"
#include "nodes/node_protocol.h"
#include "nodes/node_takes.h"
#include "nodes/transport.h"

namespace glint::nodes {

namespace {

// What is wrong with a tcp://ADDR:PORT endpoint (PORT 1..65535, or 0 or * for any free one), or "".
// ZeroMQ itself takes a port over 65535 modulo 65536 and a missing one as an error without the reason.
std::string TcpEndpointProblem(const std::string& endpoint) {
  const std::string rest = endpoint.substr(6);
  const size_t bracket = rest.rfind(']');  // tcp://[IPV6]:PORT: the port's colon comes after the ']'
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0 || (bracket != std::string::npos && colon < bracket))
    return "expected tcp://ADDR:PORT";
  const std::string port = rest.substr(colon + 1);
  if (port == "*" || port == "0") return "";
  const bool digits = !port.empty() && port.size() <= 5 &&
                      std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits || std::stoi(port) > 65535)
    return "port \"" + port + "\": expected 1..65535 (or 0 or * for any free port)";
  return "";
}

// The node's sockets are IPv4 (ZeroMQ's default): a host connects from an IPv4 address.
bool IsIpv4Address(const std::string& text) {
  in_addr address;
  return ::inet_pton(AF_INET, text.c_str(), &address) == 1;
}

}  // namespace

std::string NodeServerOptions::Check() const {
  if (listen.rfind("tcp://", 0) != 0 && listen.rfind("ipc://", 0) != 0 && listen.rfind("inproc://", 0) != 0)
    return "NodeServerOptions.listen (--listen) \"" + listen + "\": expected tcp://ADDR:PORT";
  if (listen.rfind("tcp://", 0) == 0)
    if (const std::string why = TcpEndpointProblem(listen); !why.empty())
      return "NodeServerOptions.listen (--listen) \"" + listen + "\": " + why;
  if (!host.empty() && !IsIpv4Address(host))
    return "NodeServerOptions.host (--host) \"" + host +
           "\": expected the host's IPv4 address (the address its connection comes from; no name)";
  if (token.size() > kMaxNameBytes) return "NodeServerOptions.token: at most 255 bytes";
  if (queue < 1) return "NodeServerOptions.queue must be at least 1";
  if (high_water_mark < 1) return "NodeServerOptions.high_water_mark must be at least 1";
  if (send_buffer < 1024) return "NodeServerOptions.send_buffer must be at least 1024 bytes";
  if (!(subscription_timeout > 0.0)) return "NodeServerOptions.subscription_timeout must be positive";
  if (!(status_interval > 0.0)) return "NodeServerOptions.status_interval must be positive";
  if (!std::isfinite(clock_offset)) return "NodeServerOptions.clock_offset must be finite";
  if (!(start_wait >= 0.0 && start_wait <= 60.0)) return "NodeServerOptions.start_wait must be in [0, 60] s";
  if (picture_quality < 1 || picture_quality > 100) return "NodeServerOptions.picture_quality must be in 1..100";
  if (!record_folder.empty() && !record_root.empty())
    return "NodeServerOptions: record_folder (--record) and record_root (--record-to) exclude each other";
  if (const std::string why = ptp.Check(); !why.empty()) return "NodeServerOptions.ptp: " + why;
  return detector.Check();
}

namespace {

struct NodeCamera {
  std::string name;
  std::unique_ptr<capture::CameraSource> source;
  std::thread thread;
  std::atomic<int> state{static_cast<int>(capture::SourceState::kStopped)};
  std::atomic<int64_t> frames{0}, sent{0}, node_dropped{0}, source_dropped{0}, rejected{0}, blobs{0};
  std::atomic<int64_t> pictures{0}, recorded{0};
  std::mutex clock_mutex;
  ClockInfo clock;            // under clock_mutex: from the latest hello for this camera
  double start_at = 0.0;      // under clock_mutex: the latest hello's start instant (host clock)
  bool heard = false;         // under clock_mutex: a host has subscribed to it
  double picture_rate = 0.0;  // under clock_mutex: Hz, the latest hello's (0: no pictures)
  int picture_width = 0;      // under clock_mutex
  // Sender thread only:
  int last_sent_state = -1;
  double last_status = 0.0;
  // Controls for the capture thread and its replies for the sender (under control_mutex).
  std::mutex control_mutex;
  std::vector<std::pair<std::string, ControlMessage>> controls;  // routing id, request
  std::vector<std::pair<std::string, ReplyMessage>> replies;     // routing id, answer
  std::atomic<bool> finished{false};                             // the capture thread has ended
  std::atomic<int64_t> controls_applied{0}, masked{0};
  std::atomic<int> threshold{0};
  // Capture thread only:
  int index = 0;              // in this node's cameras (the recorder's camera index)
  int width = 0, height = 0;  // of its latest frame
  double next_picture = 0.0;  // CLOCK_MONOTONIC when a picture is due
  capture::Frame picture_work;
};

struct Subscriber {
  std::string routing_id;
  int camera = 0;
  double last_hello = 0.0;
  bool pictures = false;  // its hellos ask for pictures
  // Its latest control request and the answer (nullopt while the capture thread applies it).
  uint32_t last_request = 0;
  std::optional<ReplyMessage> last_reply;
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
  zmq::socket_t picture_pull{Context(), zmq::socket_type::pull};
  std::string inproc;
  std::unique_ptr<capture::Recorder> recorder;  // record_folder
  std::unique_ptr<NodeTakes> takes;             // record_root: the takes hosts ask for
  std::atomic<bool> recording{false};
  std::atomic<bool> started{false}, stopping{false};
  std::atomic<int64_t> foreign{0};
  std::atomic<int> hosts{0};
  std::vector<Subscriber> subscribers;  // sender thread only
  mutable std::mutex mutex;
  ClockInfo last_clock;         // under mutex
  std::string recording_error;  // under mutex
  PtpReading ptp;               // under mutex: ptp4l's latest answer
  double host_realtime = 0.0;   // under mutex: the latest hello's (host realtime - monotonic)
  std::thread ptp_thread;
  std::atomic<double> start_time{0.0};  // CLOCK_MONOTONIC when Run began (0: not yet); Stats() reads it from any thread

  double Now() const { return capture::MonotonicNow() + o.clock_offset; }
  std::vector<std::string> Names() const {
    std::vector<std::string> n;
    for (const auto& c : cameras) n.push_back(c->name);
    return n;
  }
  NodeCameraStatus Status(const NodeCamera& c) const;
  void Capture(NodeCamera& c);
  void StartInStep(NodeCamera& c);
  void Publish(NodeCamera& c, const capture::Frame& frame, BlobList blobs, zmq::socket_t& push);
  void Picture(NodeCamera& c, const capture::Frame& frame, const BlobList& blobs, zmq::socket_t& push);
  void Record(NodeCamera& c, const capture::Frame& frame, const BlobList& blobs);
  void Receive();
  bool FromHost(zmq::message_t& payload) const;
  int CameraIndex(const std::string& name) const;
  void Hello(const zmq::message_t& id, zmq::message_t& payload, double t2);
  void Control(const std::string& rid, const zmq::message_t& payload);
  void ApplyControls(NodeCamera& c, capture::BlobDetector* detector);
  ReplyMessage ApplyControl(NodeCamera& c, const ControlMessage& m, capture::BlobDetector* detector);
  void Answer(const std::string& rid, ReplyMessage reply);
  void SendReplies();
  bool Forward(zmq::socket_t& from);
  void SendTo(const std::string& id, const std::vector<uint8_t>& bytes, NodeCamera* counted);
  void SendStatuses(double now);
  void PollPtp(const std::atomic<bool>& stop);
  void AddPtp(NodeCameraStatus* s) const;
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
  zmq::socket_t picture_push(Context(), zmq::socket_type::push);
  picture_push.set(zmq::sockopt::linger, 0);
  picture_push.set(zmq::sockopt::sndhwm, 2);
  picture_push.connect(inproc + "-pictures");
  capture::BlobDetector detector(o.detector);
  c.threshold = o.detector.threshold;
  while (!stopping.load()) {
    ApplyControls(c, &detector);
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
    frame->camera = c.index;  // this node's camera index (the recorder's)
    const bool has_image = frame->width() > 0;
    if (has_image) {
      c.width = frame->width();
      c.height = frame->height();
    }
    const BlobList kept = has_image ? blobs : BlobList();  // for the picture and the recording
    Publish(c, *frame, std::move(blobs), push);
    if (!has_image) continue;
    Picture(c, *frame, kept, picture_push);
    Record(c, *frame, kept);
    if (takes) takes->Write(c.index, *frame, kept);
  }
  const capture::SourceState final_state = c.source->state();
  {
    std::lock_guard<std::mutex> lock(c.control_mutex);
    c.finished = true;
  }
  ApplyControls(c, &detector);  // requests that came meanwhile are answered (the camera has ended)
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

// A picture of `frame` when one is due at the rate the latest hello asked for (after the frame itself
// was published: its latency is not the picture's); skipped when the sender has 2 waiting.
void NodeServer::Impl::Picture(NodeCamera& c, const capture::Frame& frame, const BlobList& blobs, zmq::socket_t& push) {
  double rate = 0.0;
  int width = 0;
  {
    std::lock_guard<std::mutex> lock(c.clock_mutex);
    rate = c.picture_rate;
    width = c.picture_width;
  }
  const double now = capture::MonotonicNow();
  if (!(rate > 0.0) || now < c.next_picture) return;
  // Paced at the rate; after a gap (the first picture, a stall) from now on, without a burst to catch up.
  c.next_picture = c.next_picture + 1.0 / rate < now ? now + 1.0 / rate : c.next_picture + 1.0 / rate;
  PictureMessage m;
  m.session = session;
  m.camera = c.name;
  m.picture = capture::MakePicture(frame, width, o.picture_quality, &c.picture_work);
  if (m.picture.jpeg.empty()) return;
  m.picture.blobs = blobs;
  const std::vector<uint8_t> bytes = EncodePicture(m);
  if (!push.send(zmq::buffer(c.name), zmq::send_flags::sndmore | zmq::send_flags::dontwait)) return;
  push.send(zmq::buffer(bytes), zmq::send_flags::none);
  ++c.pictures;
}

// The frame into record_folder; the first refusal (disk full, folder removed) stops recording for
// every camera with one message, and the blobs go on.
void NodeServer::Impl::Record(NodeCamera& c, const capture::Frame& frame, const BlobList& blobs) {
  if (!recording.load()) return;
  try {
    recorder->Write(frame, &blobs);  // Frame::camera is c.index here
    ++c.recorded;
  } catch (const Error& e) {
    if (!recording.exchange(false)) return;
    {
      std::lock_guard<std::mutex> lock(mutex);
      recording_error = e.what();
    }
    std::fprintf(stderr,
                 "glint node: recording stopped: %s; the blobs go on; the %lld frames recorded before stay readable "
                 "in %s\n",
                 e.what(),
                 static_cast<long long>(recorder->frames_written()),
                 recorder->folder().c_str());
  }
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

// From the --host address, when one is given (ZeroMQ's Peer-Address of the message).
bool NodeServer::Impl::FromHost(zmq::message_t& payload) const {
  if (o.host.empty()) return true;
  const char* peer = nullptr;
  try {
    peer = payload.gets("Peer-Address");
  } catch (const zmq::error_t&) {
  }
  return peer && o.host == peer;
}

int NodeServer::Impl::CameraIndex(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i]->name == name) return static_cast<int>(i);
  return -1;
}

void NodeServer::Impl::Hello(const zmq::message_t& id, zmq::message_t& payload, double t2) {
  HelloMessage h;
  if (!FromHost(payload) || !DecodeHello(Bytes(payload), payload.size(), &h) || h.token != o.token) {
    ++foreign;
    return;
  }
  const int camera = CameraIndex(h.camera);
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
      s.pictures = h.picture_rate > 0.0;
      known = true;
    }
  if (!known) {
    Subscriber s;
    s.routing_id = rid;
    s.camera = camera;
    s.last_hello = now;
    s.pictures = h.picture_rate > 0.0;
    subscribers.push_back(std::move(s));
  }
  {
    std::lock_guard<std::mutex> lock(cameras[camera]->clock_mutex);
    cameras[camera]->clock = h.clock;
    cameras[camera]->start_at = h.start_at;
    cameras[camera]->heard = true;
    cameras[camera]->picture_rate = h.picture_rate;
    cameras[camera]->picture_width = h.picture_width;
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (h.clock.valid) last_clock = h.clock;
    if (h.host_realtime != 0.0) host_realtime = h.host_realtime;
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

// A control from a host (checked like a hello: token, camera, the --host address). A repeat of a
// connection's latest request gets the same answer (or none while it is being applied); recording
// is answered here, device controls and detectors by the camera's capture thread.
void NodeServer::Impl::Control(const std::string& rid, const zmq::message_t& payload) {
  ControlMessage m;
  if (!DecodeControl(Bytes(payload), payload.size(), &m) || m.token != o.token) {
    ++foreign;
    return;
  }
  const int camera = CameraIndex(m.camera);
  if (camera < 0) {
    ++foreign;
    return;
  }
  Subscriber* sub = nullptr;
  for (Subscriber& s : subscribers)
    if (s.routing_id == rid) sub = &s;
  if (sub && sub->last_request == m.request) {
    if (sub->last_reply) SendTo(rid, EncodeReply(*sub->last_reply), nullptr);
    return;
  }
  if (sub) {
    sub->last_request = m.request;
    sub->last_reply.reset();
  }
  NodeCamera& c = *cameras[camera];
  if (m.kind == ControlKind::kRecord) {
    ReplyMessage r;
    if (takes) {
      r = m.record_on ? takes->Start(camera, m.take) : takes->Stop(camera);
    } else {
      r.camera = c.name;
      r.text = "node camera " + c.name + ": " +
               (recording.load() || recorder ? "recording from the node's command line (--record) already"
                                             : "this node records on request only with glint node --record-to DIR");
    }
    r.request = m.request;
    r.kind = ControlKind::kRecord;
    ++c.controls_applied;
    Answer(rid, std::move(r));
    return;
  }
  {
    std::lock_guard<std::mutex> lock(c.control_mutex);
    if (!c.finished.load()) {
      c.controls.emplace_back(rid, std::move(m));
      return;
    }
  }
  ReplyMessage r;
  r.camera = c.name;
  r.request = m.request;
  r.kind = m.kind;
  r.text = "node camera " + c.name + " (" + c.source->Describe() + ") is not running (" +
           capture::SourceStateName(static_cast<capture::SourceState>(c.state.load())) + ")";
  Answer(rid, std::move(r));
}

// On the capture thread, between two grabs: the controls that came for this camera.
void NodeServer::Impl::ApplyControls(NodeCamera& c, capture::BlobDetector* detector) {
  std::vector<std::pair<std::string, ControlMessage>> todo;
  {
    std::lock_guard<std::mutex> lock(c.control_mutex);
    todo.swap(c.controls);
  }
  if (todo.empty()) return;
  std::vector<std::pair<std::string, ReplyMessage>> done;
  std::vector<std::pair<std::string, ControlMessage>> later;
  for (auto& [rid, m] : todo) {
    // A mask is checked against the camera's frame size (and only then made): it waits for a frame.
    if (m.kind == ControlKind::kDetector && !m.mask.empty() && c.width == 0 && !c.finished.load()) {
      later.emplace_back(rid, std::move(m));
      continue;
    }
    ReplyMessage r = ApplyControl(c, m, detector);
    r.session = session;
    r.camera = c.name;
    r.request = m.request;
    r.kind = m.kind;
    done.emplace_back(rid, std::move(r));
  }
  std::lock_guard<std::mutex> lock(c.control_mutex);
  for (auto& d : done) c.replies.push_back(std::move(d));
  for (auto& l : later) c.controls.push_back(std::move(l));
}

ReplyMessage NodeServer::Impl::ApplyControl(NodeCamera& c, const ControlMessage& m, capture::BlobDetector* detector) {
  ReplyMessage r;
  const std::string who = "node camera " + c.name;
  if (c.finished.load()) {
    r.text = who + " (" + c.source->Describe() + ") is not running (" +
             capture::SourceStateName(static_cast<capture::SourceState>(c.state.load())) + ")";
    return r;
  }
  try {
    if (m.kind == ControlKind::kDevice) {
      const capture::CameraControlReading reading = c.source->SetControl(m.control, m.value);
      r.value = reading.value;
      r.min = reading.min;
      r.max = reading.max;
    } else {
      capture::BlobDetectorOptions d = o.detector;
      d.threshold = m.threshold;
      if (const std::string why = d.Check(); !why.empty())
        throw Error(who + ": threshold " + std::to_string(m.threshold) + ": " + why);
      if (!m.mask.empty() && (m.mask.width != c.width || m.mask.height != c.height))
        throw Error(who + ": a mask of " + std::to_string(m.mask.width) + "x" + std::to_string(m.mask.height) +
                    " px for frames of " + std::to_string(c.width) + "x" + std::to_string(c.height));
      *detector = capture::DetectorWithMask(d, m.mask.ToImage());
      c.threshold = m.threshold;
      c.masked = detector->MaskedPixels();
      r.value = m.threshold;
      r.min = static_cast<double>(c.masked.load());
    }
    r.ok = true;
    ++c.controls_applied;
  } catch (const std::exception& e) {
    r.text = e.what();
  }
  return r;
}

// A reply to its host, kept as that connection's latest answer (for a repeated request).
void NodeServer::Impl::Answer(const std::string& rid, ReplyMessage reply) {
  reply.session = session;
  for (Subscriber& s : subscribers)
    if (s.routing_id == rid && s.last_request == reply.request) s.last_reply = reply;
  SendTo(rid, EncodeReply(reply), nullptr);
}

void NodeServer::Impl::SendReplies() {
  for (auto& c : cameras) {
    std::vector<std::pair<std::string, ReplyMessage>> replies;
    {
      std::lock_guard<std::mutex> lock(c->control_mutex);
      replies.swap(c->replies);
    }
    for (auto& [rid, r] : replies) Answer(rid, std::move(r));
  }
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
    if (PeekMessageType(Bytes(payload), payload.size()) == MessageType::kControl) {
      if (FromHost(payload))
        Control(std::string(static_cast<const char*>(id.data()), id.size()), payload);
      else
        ++foreign;
      continue;
    }
    Hello(id, payload, t2);
  }
}

// Frames (from `pull`) to every host subscribed to their camera, pictures (from `picture_pull`) to
// those that asked for pictures; at most 256 a call. False once `from` is empty.
bool NodeServer::Impl::Forward(zmq::socket_t& from) {
  const bool pictures = &from == &picture_pull;
  for (int n = 0; n < 256; ++n) {
    zmq::message_t name, payload;
    if (!from.recv(name, zmq::recv_flags::dontwait)) return false;
    if (!name.more() || !from.recv(payload, zmq::recv_flags::dontwait)) continue;
    const std::string camera(static_cast<const char*>(name.data()), name.size());
    int c = -1;
    for (size_t i = 0; i < cameras.size(); ++i)
      if (cameras[i]->name == camera) c = static_cast<int>(i);
    if (c < 0) continue;
    const std::vector<uint8_t> bytes(Bytes(payload), Bytes(payload) + payload.size());
    for (const Subscriber& s : subscribers)
      if (s.camera == c && (!pictures || s.pictures))
        SendTo(s.routing_id, bytes, pictures ? nullptr : cameras[c].get());
  }
  return true;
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
    // The end of a camera's footage goes after its last frame: the capture thread queued that frame
    // before it set the state read here, but the frame may have come after this loop's Forward.
    if (state != static_cast<int>(capture::SourceState::kStreaming) && state != cam.last_sent_state)
      while (Forward(pull)) {
      }
    NodeCameraStatus st = Status(cam);
    AddPtp(&st);
    const std::vector<uint8_t> bytes = EncodeStatus(st);
    for (const Subscriber& s : subscribers)
      if (s.camera == static_cast<int>(c)) SendTo(s.routing_id, bytes, nullptr);
    cam.last_sent_state = state;
    cam.last_status = now;
  }
}

// Asks ptp4l every `ptp.interval` while serving (nothing when its socket is absent: a stat per query).
void NodeServer::Impl::PollPtp(const std::atomic<bool>& stop) {
  double next = 0.0;
  while (!stop.load() && !stopping.load()) {
    if (capture::MonotonicNow() >= next) {
      next = capture::MonotonicNow() + o.ptp.interval;
      PtpReading r = QueryPtp(o.ptp);
      std::lock_guard<std::mutex> lock(mutex);
      ptp = std::move(r);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// The node's clock against the host's by PTP (nodes/ptp_clock.h), once a hello said the host's
// realtime - monotonic difference.
void NodeServer::Impl::AddPtp(NodeCameraStatus* s) const {
  std::lock_guard<std::mutex> lock(mutex);
  if (ptp.state == PtpState::kNone || host_realtime == 0.0) return;
  const capture::RealtimeAtMonotonic now = capture::MeasureRealtimeAtMonotonic();
  const double node_realtime = now.RealtimeMinusMonotonic() - o.clock_offset;  // of this node's clock (Now())
  s->ptp_state = static_cast<uint8_t>(ptp.state);
  s->ptp_offset = ptp.master_offset - node_realtime + host_realtime;
  s->ptp_uncertainty = ptp.Uncertainty() + now.Uncertainty();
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
    c->index = static_cast<int>(i);
    m.cameras.push_back(std::move(c));
  }
  // A number, not this server's address: ZeroMQ unbinds a closed socket's inproc endpoint later, on its
  // reaper thread, and a server made where the last one was freed would find the name still taken.
  static std::atomic<uint64_t> servers{0};
  m.inproc = "inproc://glint-node-" + std::to_string(servers++);
  SetCommonOptions(m.router, options.high_water_mark, 1000);
  m.router.set(zmq::sockopt::router_mandatory, 1);
  m.router.set(zmq::sockopt::sndbuf, options.send_buffer);
  m.pull.set(zmq::sockopt::linger, 0);
  m.pull.set(zmq::sockopt::rcvhwm, 1);
  m.picture_pull.set(zmq::sockopt::linger, 0);
  m.picture_pull.set(zmq::sockopt::rcvhwm, 1);
  try {
    m.router.bind(options.listen);
    m.pull.bind(m.inproc);
    m.picture_pull.bind(m.inproc + "-pictures");
  } catch (const zmq::error_t& e) {
    throw Error("--listen " + options.listen + ": cannot listen there: " + e.what());
  }
  if (!options.record_folder.empty()) {
    capture::RecorderOptions ro;
    ro.folder = options.record_folder;
    ro.camera_names = m.Names();
    ro.record_blobs = true;
    m.recorder = std::make_unique<capture::Recorder>(ro);  // throws naming the folder
    m.recording = true;
  }
  if (!options.record_root.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(options.record_root, ec);
    if (ec || !std::filesystem::is_directory(options.record_root))
      throw Error("--record-to " + options.record_root + ": cannot make the folder" + (ec ? ": " + ec.message() : ""));
    m.takes = std::make_unique<NodeTakes>(options.record_root, m.Names());
  }
}

NodeServer::~NodeServer() {
  impl_->stopping = true;
  for (auto& c : impl_->cameras)
    if (c->thread.joinable()) c->thread.join();
  if (impl_->ptp_thread.joinable()) impl_->ptp_thread.join();
}

std::string NodeServer::endpoint() const { return impl_->router.get(zmq::sockopt::last_endpoint); }

void NodeServer::Run(const std::atomic<bool>& stop, const std::function<void(const NodeServerStats&)>& status) {
  Impl& m = *impl_;
  m.start_time = capture::MonotonicNow();
  for (auto& c : m.cameras) {
    NodeCamera* cam = c.get();
    cam->thread = std::thread([&m, cam] { m.Capture(*cam); });
  }
  if (!m.o.ptp.socket.empty()) m.ptp_thread = std::thread([&m, &stop] { m.PollPtp(stop); });
  double last_report = m.start_time.load();
  while (!stop.load()) {
    zmq::pollitem_t items[] = {{static_cast<void*>(m.router), 0, ZMQ_POLLIN, 0},
                               {static_cast<void*>(m.pull), 0, ZMQ_POLLIN, 0},
                               {static_cast<void*>(m.picture_pull), 0, ZMQ_POLLIN, 0}};
    if (!Poll(items, 3, 20)) continue;  // a signal (SIGTERM: glint node stops at the next status)
    if (items[0].revents & ZMQ_POLLIN) m.Receive();
    if (items[1].revents & ZMQ_POLLIN) m.Forward(m.pull);
    if (items[2].revents & ZMQ_POLLIN) m.Forward(m.picture_pull);
    m.SendReplies();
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
  if (m.ptp_thread.joinable()) m.ptp_thread.join();
  m.SendReplies();
  m.SendStatuses(capture::MonotonicNow());
}

NodeServerStats NodeServer::Stats() const {
  const Impl& m = *impl_;
  NodeServerStats s;
  const double start = m.start_time.load();
  s.elapsed = start > 0.0 ? capture::MonotonicNow() - start : 0.0;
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
    k.pictures = c->pictures;
    k.recorded = c->recorded;
    if (m.takes) {
      k.take = m.takes->recording(c->index);
      k.take_frames = m.takes->frames(c->index);
    }
    k.controls = c->controls_applied;
    k.threshold = c->threshold;
    k.masked = c->masked;
    s.cameras.push_back(k);
  }
  s.foreign = m.foreign;
  s.hosts = m.hosts;
  std::lock_guard<std::mutex> lock(m.mutex);
  s.clock_valid = m.last_clock.valid;
  s.clock_offset = m.last_clock.offset;
  s.clock_uncertainty = m.last_clock.uncertainty;
  s.recording = m.recording.load();
  s.ptp = m.ptp;
  s.recording_error = m.recording_error;
  if (m.takes && s.recording_error.empty()) s.recording_error = m.takes->error();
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
    if (c.take || c.take_frames > 0) {
      std::snprintf(buf,
                    sizeof buf,
                    "take %s %lld frames ",
                    c.take ? "recording" : "stopped",
                    static_cast<long long>(c.take_frames));
      line += buf;
    }
    if (c.pictures > 0 || c.recorded > 0) {
      std::snprintf(buf,
                    sizeof buf,
                    "%lld pictures %lld recorded ",
                    static_cast<long long>(c.pictures),
                    static_cast<long long>(c.recorded));
      line += buf;
    }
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
  if (!s.recording_error.empty()) line += " | recording stopped: " + s.recording_error;
  if (s.ptp.state != PtpState::kNone) {
    std::snprintf(buf,
                  sizeof buf,
                  " | PTP %s, master offset %+.1f us, path delay %.1f us",
                  s.ptp.state == PtpState::kDisciplined ? "disciplined" : "measuring",
                  1e6 * s.ptp.master_offset,
                  1e6 * s.ptp.mean_path_delay);
    line += buf;
  }
  return line;
}

}  // namespace glint::nodes
