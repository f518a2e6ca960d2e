#include "live/stream_natnet.h"

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "capture/camera_source.h"
#include "core/error.h"
#include "live/frame_convention.h"
#include "live/natnet_protocol.h"
#include "live/server_socket.h"
#include "live/server_url.h"
#include "live/stream_socket.h"
#include "live/stream_values.h"

namespace glint::live {

namespace {

constexpr uint64_t kClockHz = 1000000000;      // our NatNet clock: CLOCK_MONOTONIC in nanoseconds
constexpr double kModelsChangedSeconds = 1.0;  // frames flag a change of bodies for this long
constexpr int kDatagramsPerTurn = 256;         // requests read per wake-up, at most
constexpr size_t kMaxRateEntries = 1024;       // addresses whose request rate is tracked
constexpr size_t kMaxBodies = 1000;            // rigid bodies per frame (38 bytes each in one datagram)
const natnet::Version kNatNetVersion{3, 0, 0, 0};

uint64_t Ticks(double monotonic_seconds) {
  return monotonic_seconds > 0.0 ? static_cast<uint64_t>(std::llround(monotonic_seconds * 1e9)) : 0;
}

uint64_t Key(const sockaddr_in& a) { return (uint64_t{a.sin_addr.s_addr} << 16) | a.sin_port; }

// The index of the interface that has `address`, 0 if none (or the wildcard address).
unsigned InterfaceIndexOf(const in_addr& address) {
  ifaddrs* list = nullptr;
  if (address.s_addr == htonl(INADDR_ANY) || getifaddrs(&list) != 0) return 0;
  unsigned index = 0;
  for (ifaddrs* a = list; a != nullptr && index == 0; a = a->ifa_next) {
    if (a->ifa_addr == nullptr || a->ifa_addr->sa_family != AF_INET) continue;
    if (reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr.s_addr == address.s_addr)
      index = if_nametoindex(a->ifa_name);
  }
  freeifaddrs(list);
  return index;
}

// "3.0", "3.0.0", "3.0.0.0" (also with spaces), as a Version; false if not a version.
bool ParseVersion(const std::string& text, natnet::Version* out) {
  natnet::Version v{0, 0, 0, 0};
  int parts = 0;
  size_t at = text.find_first_not_of(' ');
  while (at != std::string::npos && at < text.size() && parts < 4) {
    char* end = nullptr;
    const long n = std::strtol(text.c_str() + at, &end, 10);
    if (end == text.c_str() + at || n < 0 || n > 255) return false;
    v[parts++] = static_cast<uint8_t>(n);
    at = static_cast<size_t>(end - text.c_str());
    if (at < text.size() && text[at] == '.')
      ++at;
    else
      break;
  }
  if (parts < 2 || text.find_first_not_of(' ', at) != std::string::npos) return false;
  *out = v;
  return true;
}

struct Counters : ServerCounters {
  std::atomic<uint64_t> requests{0}, flood{0}, connects{0}, echoes{0}, unsent{0};
};

struct UnicastClient {
  sockaddr_in address{};
  double last_heard = 0.0;
};

struct BodyModel {
  int32_t id;
  std::string name;
  bool operator==(const BodyModel& o) const { return id == o.id && name == o.name; }
};

class NatNetServerImpl : public NatNetServer {
 public:
  explicit NatNetServerImpl(const NatNetServerOptions& options) : options_(options) {
    address_ = ResolveBindAddress(options.address, "natnet server");
    CheckUdpPortFree(address_, options.command_port, "natnet server");
    command_.Reset(OpenUdpSocket(address_, options.command_port, "natnet server"));
    port_ = BoundPort(command_.get());
    const int receive_buffer = 1 << 20;  // room for a burst of requests (capped by net.core.rmem_max)
    setsockopt(command_.get(), SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof(receive_buffer));
    OpenDiscoverySocket();
    if (options.multicast) {
      DatagramSenderOptions d;
      d.host = options.multicast_group;
      d.port = options.data_port;
      d.multicast_ttl = options.multicast_ttl;
      d.multicast_loop = true;
      if (address_.s_addr != htonl(INADDR_ANY)) d.multicast_interface = Ipv4Text(address_);
      multicast_ = std::make_unique<DatagramSender>(d);
    }
    wake_.Reset(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));
    if (wake_.get() < 0) throw Error(std::string("natnet server: cannot make an eventfd: ") + std::strerror(errno));
    thread_ = std::thread([this] { Run(); });
  }

  ~NatNetServerImpl() override {
    stop_ = true;
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = write(wake_.get(), &one, sizeof(one));
    thread_.join();
  }

  void Send(const LiveFrame& frame) override {
    size_t omitted = 0;
    const double now = capture::MonotonicNow();
    const natnet::Frame f = Convert(frame, now, &omitted);
    const std::vector<uint8_t> packet = natnet::EncodeFrame(f);
    std::vector<sockaddr_in> to;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      latest_ = packet;
      for (const UnicastClient& c : clients_) to.push_back(c.address);
    }
    int error = 0;
    size_t sent = 0;
    if (multicast_) {
      error = multicast_->Send(packet.data(), packet.size());
      sent = error == 0 ? 1 : 0;
    } else {
      for (const sockaddr_in& a : to) {
        if (sendto(command_.get(),
                   packet.data(),
                   packet.size(),
                   MSG_DONTWAIT | MSG_NOSIGNAL,
                   reinterpret_cast<const sockaddr*>(&a),
                   sizeof(a)) < 0) {
          error = errno;
        } else {
          ++sent;
        }
      }
    }
    Bump(counters_.frames);
    Bump(counters_.omitted, omitted);
    Bump(counters_.datagrams, sent);
    Bump(counters_.bytes, sent * packet.size());
    if (error != 0) {
      Bump(counters_.send_errors, (multicast_ ? 1 : to.size()) - sent);
      counters_.last_error.store(error);
    } else {
      Bump(counters_.frames_sent);
    }
  }

  LiveStreamStats Stats() const override {
    LiveStreamStats s = counters_.ToStats();
    s.clients = static_cast<uint64_t>(ClientCount());
    return s;
  }

  NatNetServerStats ServerStats() const override {
    NatNetServerStats s;
    s.requests = counters_.requests.load();
    s.bad_input = counters_.bad_input.load();
    s.flood_drops = counters_.flood.load();
    s.connects = counters_.connects.load();
    s.echoes = counters_.echoes.load();
    s.unsent = counters_.unsent.load();
    s.clients = ClientCount();
    return s;
  }

  std::string Url() const override {
    NatNetServerOptions o = options_;
    o.command_port = port_;
    return NatNetUrl(o);
  }
  int command_port() const override { return port_; }

 private:
  int ClientCount() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return static_cast<int>(clients_.size());
  }

  // ---- the pipeline's side --------------------------------------------------------------------

  natnet::Frame Convert(const LiveFrame& frame, double now, size_t* omitted) {
    natnet::Frame f;
    f.frame_number = static_cast<uint32_t>(frame.frame_index);
    f.timestamp = detail::FiniteF64(frame.timestamp);
    f.mid_exposure = f.data_received = Ticks(frame.capture_host_time > 0.0 ? frame.capture_host_time : now);
    std::vector<BodyModel> bodies;
    for (const LiveRigidBody& b : frame.bodies) {
      if (f.rigid_bodies.size() >= kMaxBodies) break;  // one datagram (a run has a handful)
      const detail::SendablePose sendable = detail::BodyPose(b);
      const Pose pose = options_.y_up ? YUpFromZUp(sendable.pose) : sendable.pose;
      natnet::FrameRigidBody out;
      out.id = b.id + 1;  // Motive's streaming ids start at 1; 0 is "no model"
      for (int i = 0; i < 3; ++i) out.position[i] = static_cast<float>(pose.translation[i]);
      const Eigen::Vector4d q = pose.rotation.coeffs();  // x y z w
      for (int i = 0; i < 4; ++i) out.rotation[i] = static_cast<float>(q[i]);
      out.mean_error = detail::FiniteF32(b.rms_m);
      out.flags = sendable.tracked ? natnet::kBodyTrackingValid : 0;
      f.rigid_bodies.push_back(out);
      bodies.push_back({out.id, b.name});
    }
    // One datagram: markers beyond what fits are left out (and counted).
    const size_t fixed = 200 + 40 * f.rigid_bodies.size();  // header fields and bodies, generously
    const size_t room = fixed < natnet::kMaxPayloadBytes ? (natnet::kMaxPayloadBytes - fixed) / 26 : 0;
    for (const LiveMarker& m : frame.markers) {
      if (!detail::MarkerSendable(m) || f.labelled_markers.size() >= room) {
        ++*omitted;
        continue;
      }
      natnet::FrameLabelledMarker out;
      out.id = static_cast<uint32_t>(m.id) & 0xFFFF;  // model 0: not a marker of a body's model
      const Eigen::Vector3d p = options_.y_up ? YUpFromZUp(m.position) : m.position;
      for (int i = 0; i < 3; ++i) out.position[i] = static_cast<float>(p[i]);
      // NatNet has one residual per marker: the marker's RMS 3D uncertainty where known (docs/streaming.md).
      const double rms = m.covariance.RmsError();
      out.residual = detail::FiniteF32(rms > 0.0 ? static_cast<float>(rms) : m.residual_m);
      out.flags = m.predicted ? natnet::kMarkerOccluded | natnet::kMarkerModelSolved : natnet::kMarkerPointCloudSolved;
      f.labelled_markers.push_back(out);
    }
    if (!(bodies == bodies_)) {
      bodies_ = bodies;
      models_changed_until_ = now + kModelsChangedSeconds;
      std::lock_guard<std::mutex> lock(mutex_);
      models_ = bodies;
    }
    if (now < models_changed_until_) f.flags |= natnet::kFrameModelsChanged;
    if (frame.frame_index > last_index_ && last_index_ >= 0 && frame.timestamp > last_timestamp_) {
      rate_hz_.store(static_cast<float>((frame.frame_index - last_index_) / (frame.timestamp - last_timestamp_)));
    }
    last_index_ = frame.frame_index;
    last_timestamp_ = frame.timestamp;
    f.transmit = Ticks(capture::MonotonicNow());
    return f;
  }

  // ---- the request thread ---------------------------------------------------------------------

  void OpenDiscoverySocket() {
    // Discovery comes as a broadcast, which a socket bound to one address does not see: a second
    // socket on the wildcard address takes discovery requests that arrived on ADDR's interface only.
    interface_ = InterfaceIndexOf(address_);
    if (interface_ == 0) return;
    in_addr any{};
    any.s_addr = htonl(INADDR_ANY);
    try {
      discovery_.Reset(OpenUdpSocket(any, port_, "natnet discovery"));
    } catch (const Error&) {
      return;  // another server holds the wildcard port: unicast discovery and connect still work
    }
    const int one = 1;
    setsockopt(discovery_.get(), IPPROTO_IP, IP_PKTINFO, &one, sizeof(one));
  }

  void Run() {
    setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);  // below the pipeline's threads
    while (!stop_) {
      pollfd fds[3] = {{wake_.get(), POLLIN, 0}, {command_.get(), POLLIN, 0}, {discovery_.get(), POLLIN, 0}};
      const int n = discovery_.get() >= 0 ? 3 : 2;
      if (poll(fds, n, 200) < 0 && errno != EINTR) break;
      if (fds[0].revents & POLLIN) {
        uint64_t v = 0;
        [[maybe_unused]] const ssize_t r = read(wake_.get(), &v, sizeof(v));
      }
      if (fds[1].revents & POLLIN) Receive(command_.get(), false);
      if (n == 3 && (fds[2].revents & POLLIN)) Receive(discovery_.get(), true);
      DropSilentClients();
    }
  }

  void Receive(int fd, bool discovery_socket) {
    std::vector<uint8_t> buffer(natnet::kMaxPacketBytes);
    for (int k = 0; k < kDatagramsPerTurn; ++k) {
      sockaddr_in from{};
      iovec io{buffer.data(), buffer.size()};
      char control[CMSG_SPACE(sizeof(in_pktinfo))];
      msghdr message{};
      message.msg_name = &from;
      message.msg_namelen = sizeof(from);
      message.msg_iov = &io;
      message.msg_iovlen = 1;
      message.msg_control = control;
      message.msg_controllen = sizeof(control);
      const ssize_t size = recvmsg(fd, &message, MSG_DONTWAIT);
      if (size < 0) return;
      if (discovery_socket) {
        unsigned arrived_on = 0;
        for (cmsghdr* c = CMSG_FIRSTHDR(&message); c != nullptr; c = CMSG_NXTHDR(&message, c)) {
          if (c->cmsg_level == IPPROTO_IP && c->cmsg_type == IP_PKTINFO)
            arrived_on = reinterpret_cast<const in_pktinfo*>(CMSG_DATA(c))->ipi_ifindex;
        }
        const bool discovery = size >= 2 && buffer[0] == natnet::kDiscovery && buffer[1] == 0;
        if (arrived_on != interface_ || !discovery) continue;  // not for us: another interface or port use
      }
      if (!Allowed(from)) continue;
      Handle(buffer.data(), static_cast<size_t>(size), from);
    }
  }

  // The per-address rate limit: a flood is dropped and counted, never answered.
  bool Allowed(const sockaddr_in& from) {
    const double now = capture::MonotonicNow();
    if (rates_.size() > kMaxRateEntries) {
      for (auto it = rates_.begin(); it != rates_.end();) it = now - it->second.first > 2.0 ? rates_.erase(it) : ++it;
    }
    auto& [window, count] = rates_[Key(from)];
    if (now - window >= 1.0) {
      window = now;
      count = 0;
    }
    if (++count > options_.max_requests_per_second) {
      Bump(counters_.flood);
      Bump(counters_.bad_input);
      return false;
    }
    return true;
  }

  void Reply(const std::vector<uint8_t>& packet, const sockaddr_in& to) {
    if (sendto(command_.get(),
               packet.data(),
               packet.size(),
               MSG_DONTWAIT | MSG_NOSIGNAL,
               reinterpret_cast<const sockaddr*>(&to),
               sizeof(to)) >= 0) {
      Bump(counters_.requests);
    } else {
      Bump(counters_.unsent);  // the socket's send buffer was full (a flood of replies on a loaded machine)
    }
  }

  void Refuse(const sockaddr_in& to) {
    Bump(counters_.bad_input);
    Reply(natnet::EncodeEmpty(natnet::kUnrecognizedRequest), to);
  }

  void Handle(const uint8_t* data, size_t size, const sockaddr_in& from) {
    try {
      const natnet::Packet p = natnet::ReadPacket(data, size);
      switch (p.id) {
        case natnet::kConnect:
        case natnet::kDiscovery:
          natnet::DecodeConnect(p);
          Bump(counters_.connects);
          if (p.id == natnet::kConnect) Heard(from, true);
          return Reply(natnet::EncodeServerInfo(Info()), from);
        case natnet::kRequestModelDef:
          Heard(from, false);
          return Reply(natnet::EncodeModelDefinitions(Models()), from);
        case natnet::kEchoRequest: {
          const uint64_t client_time = natnet::DecodeEchoRequest(p);
          Heard(from, false);
          Bump(counters_.echoes);
          return Reply(natnet::EncodeEchoResponse(client_time, Ticks(capture::MonotonicNow())), from);
        }
        case natnet::kKeepAlive:
          Heard(from, false);
          return;
        case natnet::kRequest:
          return Command(natnet::DecodeString(p), from);
        case natnet::kRequestFrameOfData: {
          std::vector<uint8_t> latest;
          {
            std::lock_guard<std::mutex> lock(mutex_);
            latest = latest_;
          }
          if (!latest.empty()) Reply(latest, from);
          return;
        }
        case natnet::kDisconnect:
          Forget(from);
          return;
        default:
          return Refuse(from);
      }
    } catch (const Error&) {
      Bump(counters_.bad_input);  // malformed: dropped without an answer
    }
  }

  // A NatNet command string ("Bitstream,3.0", "FrameRate", ...).
  void Command(const std::string& text, const sockaddr_in& from) {
    Heard(from, false);
    const size_t comma = text.find_first_of(", ");
    const std::string name = text.substr(0, comma);
    const std::string argument = comma == std::string::npos ? "" : text.substr(comma + 1);
    if (name == "Bitstream") {
      natnet::Version v{};
      if (ParseVersion(argument, &v) && v[0] == kNatNetVersion[0] && v[1] == kNatNetVersion[1] && v[2] == 0 &&
          v[3] == 0) {
        return Reply(natnet::EncodeResponseCode(0), from);
      }
      Bump(counters_.bad_input);
      return Reply(
          natnet::EncodeString(natnet::kResponse,
                               "Bitstream '" + argument + "' refused: Glint serves NatNet 3.0 only (Bitstream,3.0)"),
          from);
    }
    if (name == "FrameRate") return Reply(natnet::EncodeResponseFloat(rate_hz_.load()), from);
    if (name == "UnitsToMillimeters") return Reply(natnet::EncodeResponseFloat(1000.0f), from);
    Refuse(from);
  }

  natnet::ServerInfo Info() const {
    natnet::ServerInfo info;
    info.app_name = "Glint";
    info.app_version = {0, 1, 0, 0};
    info.natnet_version = kNatNetVersion;
    info.clock_frequency = kClockHz;
    info.data_port = static_cast<uint16_t>(options_.data_port);
    info.multicast = options_.multicast;
    in_addr group{};
    inet_pton(AF_INET, options_.multicast_group.c_str(), &group);
    std::memcpy(info.multicast_address.data(), &group, 4);
    return info;
  }

  std::vector<natnet::Model> Models() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<natnet::Model> models;
    for (const BodyModel& b : models_) {
      natnet::Model m;
      m.type = 1;
      m.rigid_body.name = b.name;
      m.rigid_body.id = b.id;
      models.push_back(m);
    }
    return models;
  }

  // Unicast: a client is served from its connect on, as long as it is heard from.
  void Heard(const sockaddr_in& from, bool connect) {
    if (options_.multicast) return;
    std::lock_guard<std::mutex> lock(mutex_);
    for (UnicastClient& c : clients_) {
      if (Key(c.address) == Key(from)) {
        c.last_heard = capture::MonotonicNow();
        return;
      }
    }
    if (connect && static_cast<int>(clients_.size()) < options_.max_clients)
      clients_.push_back({from, capture::MonotonicNow()});
  }

  void Forget(const sockaddr_in& from) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = clients_.begin(); it != clients_.end(); ++it) {
      if (Key(it->address) == Key(from)) {
        clients_.erase(it);
        return;
      }
    }
  }

  void DropSilentClients() {
    const double now = capture::MonotonicNow();
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = clients_.begin(); it != clients_.end();) {
      it = now - it->last_heard > options_.client_timeout_s ? clients_.erase(it) : it + 1;
    }
  }

  NatNetServerOptions options_;
  in_addr address_{};
  unsigned interface_ = 0;
  int port_ = 0;
  FileDescriptor command_, discovery_, wake_;
  std::unique_ptr<DatagramSender> multicast_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  Counters counters_;
  std::atomic<float> rate_hz_{0.0f};

  // The pipeline's side only.
  std::vector<BodyModel> bodies_;
  double models_changed_until_ = 0.0;
  int64_t last_index_ = -1;
  double last_timestamp_ = 0.0;

  // The request thread's only.
  std::unordered_map<uint64_t, std::pair<double, int>> rates_;

  // Shared, under mutex_.
  mutable std::mutex mutex_;
  std::vector<BodyModel> models_;
  std::vector<UnicastClient> clients_;
  std::vector<uint8_t> latest_;
};

}  // namespace

std::string NatNetServerOptions::Check() const {
  if (address.empty()) return "address is empty: expected an IPv4 address, a host or an interface name";
  if (command_port < 0 || command_port > 65535)
    return "command_port " + std::to_string(command_port) + " is not in 0..65535";
  if (data_port < 1 || data_port > 65535) return "data_port " + std::to_string(data_port) + " is not in 1..65535";
  in_addr group{};
  if (inet_pton(AF_INET, multicast_group.c_str(), &group) != 1 || (ntohl(group.s_addr) >> 28) != 0xE)
    return "multicast_group '" + multicast_group + "' is not an IPv4 multicast address (224.0.0.0/4)";
  if (multicast_ttl < 0 || multicast_ttl > 255)
    return "multicast_ttl " + std::to_string(multicast_ttl) + " is not in 0..255";
  if (!(client_timeout_s > 0.0)) return "client_timeout_s must be positive";
  if (max_clients < 1) return "max_clients must be at least 1";
  if (max_requests_per_second < 1) return "max_requests_per_second must be at least 1";
  return "";
}

NatNetServerOptions ParseNatNetUrl(const std::string& url) {
  const ServerUrl u = ParseServerUrl(url, "natnet");
  NatNetServerOptions o;
  if (!u.address.empty()) o.address = u.address;
  if (u.port >= 0) o.command_port = u.port;
  for (const auto& [key, value] : u.query) {
    if (key == "multicast") {
      if (value == "0" || value == "1") {
        o.multicast = value == "1";
      } else {
        o.multicast = true;
        o.multicast_group = value;
      }
    } else if (key == "data") {
      o.data_port = ParseUrlInt(url, "data", value, 1, 65535);
    } else if (key == "ttl") {
      o.multicast_ttl = ParseUrlInt(url, "ttl", value, 0, 255);
    } else if (key == "frame") {
      o.y_up = ParseYUp(url, value);
    } else {
      BadServerUrl(url, "unknown option '" + key + "' (expected multicast, data, ttl, frame)");
    }
  }
  if (const std::string problem = o.Check(); !problem.empty()) BadServerUrl(url, problem);
  return o;
}

std::string NatNetUrl(const NatNetServerOptions& o) {
  const NatNetServerOptions d;
  std::vector<std::string> items;
  if (!o.multicast) items.push_back("multicast=0");
  if (o.multicast && o.multicast_group != d.multicast_group) items.push_back("multicast=" + o.multicast_group);
  if (o.data_port != d.data_port) items.push_back("data=" + std::to_string(o.data_port));
  if (o.multicast_ttl != d.multicast_ttl) items.push_back("ttl=" + std::to_string(o.multicast_ttl));
  if (o.y_up) items.push_back("frame=yup");
  return WriteServerUrl("natnet", o.address, o.command_port, items);
}

std::unique_ptr<NatNetServer> OpenNatNetServer(const NatNetServerOptions& options) {
  if (const std::string problem = options.Check(); !problem.empty())
    throw Error("natnet server " + NatNetUrl(options) + ": " + problem);
  return std::make_unique<NatNetServerImpl>(options);
}

}  // namespace glint::live
