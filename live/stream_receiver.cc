#include "live/stream_receiver.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <utility>
#include <vector>

#include <arpa/inet.h>
#include <lo/lo.h>
#include <net/if.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include "capture/camera_source.h"
#include "core/error.h"
#include "live/osc_args.h"
#include "live/stream_udp_packet.h"

namespace glint::live {

namespace {

// A UDP fragment this many frames behind the latest delivered one is taken for a restarted sender
// (whose sequence begins at 0 again), not for a late fragment.
constexpr int32_t kRestartWindow = 64;
constexpr size_t kReceiveBytes = 65536;       // larger than any UDP payload
constexpr int kReceiveBufferBytes = 4 << 20;  // SO_RCVBUF asked for (the kernel caps it at rmem_max)
constexpr size_t kReserveItems = 1024;        // OSC: markers or bodies reserved ahead of their arrival
// Sequence steps beyond this are not counted as lost frames but as a restart (resynchronised on).
constexpr int64_t kMaxCountedGap = 1024;
// OSC frames: no real scene has more; a frame announcing more is rejected, and the natnet dialect
// (which announces nothing) stops taking items beyond them.
constexpr size_t kMaxOscMarkers = 65536;
constexpr size_t kMaxOscBodies = 1024;

int32_t ArgI(lo_arg* const* a, int k) { return OscArgAs<int32_t>(a, k); }
float ArgF(lo_arg* const* a, int k) { return OscArgAs<float>(a, k); }
double ArgD(lo_arg* const* a, int k) { return OscArgAs<double>(a, k); }
int64_t ArgH(lo_arg* const* a, int k) { return OscArgAs<int64_t>(a, k); }
const char* ArgS(lo_arg* const* a, int k) { return OscArgString(a, k); }

std::string Endpoint(const StreamReceiverOptions& o) {
  const bool v6 = o.host.find(':') != std::string::npos;
  return (v6 ? "[" + o.host + "]" : o.host) + ":" + std::to_string(o.port);
}

bool IsMulticast(const sockaddr* address) {
  if (address->sa_family == AF_INET) {
    return IN_MULTICAST(ntohl(reinterpret_cast<const sockaddr_in*>(address)->sin_addr.s_addr));
  }
  return IN6_IS_ADDR_MULTICAST(&reinterpret_cast<const sockaddr_in6*>(address)->sin6_addr);
}

bool IsIpv4Multicast(const std::string& host) {
  in_addr a{};
  return inet_pton(AF_INET, host.c_str(), &a) == 1 && IN_MULTICAST(ntohl(a.s_addr));
}

bool Finite(std::initializer_list<double> values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

}  // namespace

std::optional<double> ReceivedFrame::Latency() const {
  const double capture = frame.capture_host_time;
  if (!same_host_clock || !(capture > 0.0) || capture > send_host_time) return std::nullopt;
  return receive_host_time - capture;
}

std::optional<double> ReceivedFrame::TransitTime() const {
  if (!same_host_clock) return std::nullopt;
  return receive_host_time - send_host_time;
}

std::string StreamReceiverOptions::Check() const {
  if (host.empty()) return "host is empty: expected a local address or a multicast group";
  if (port < 0 || port > 65535) return "port " + std::to_string(port) + " is not in 0..65535";
  if (!(same_host_window_s > 0.0) || !std::isfinite(same_host_window_s)) {
    return "same_host_window_s " + std::to_string(same_host_window_s) + " is not a positive number of seconds";
  }
  return "";
}

StreamReceiverOptions ParseStreamReceiverUrl(const std::string& url) {
  const LiveStreamOptions s = ParseLiveStreamUrl(url);
  StreamReceiverOptions o;
  o.protocol = s.protocol;
  o.host = s.host;
  o.port = s.port;
  o.osc_dialect = s.osc_dialect;
  o.multicast_interface = s.multicast_interface;
  return o;
}

// Everything both protocols share: the options, the stop signal, the counters and the frame order.
struct StreamReceiver::Impl {
  explicit Impl(const StreamReceiverOptions& o) : options(o) {}
  virtual ~Impl() {
    if (stop_fd >= 0) close(stop_fd);
  }
  // Receives until stopping; calls Deliver for every complete frame.
  virtual void Receive(const FrameCallback& on_frame) = 0;
  // Decodes one datagram as if it had just arrived (StreamReceiver::Decode).
  virtual void Decode(const uint8_t* data, size_t size, const FrameCallback& on_frame) = 0;

  std::string Where() const {
    return std::string(options.protocol == StreamProtocol::kUdp ? "udp://" : "osc://") + Endpoint(options);
  }

  // Waits until `fd` is readable (true) or Stop() was called (false).
  bool WaitReadable(int fd) {
    while (!stopping.load()) {
      pollfd fds[2] = {{fd, POLLIN, 0}, {stop_fd, POLLIN, 0}};
      if (poll(fds, 2, -1) < 0) {
        if (errno == EINTR) continue;
        throw Error("listening on " + Where() + ": poll failed: " + std::strerror(errno));
      }
      if (fds[1].revents != 0) return false;
      if (fds[0].revents != 0) return true;
    }
    return false;
  }

  void CountDatagram(size_t bytes) {
    std::lock_guard<std::mutex> lock(mutex);
    ++stats.datagrams;
    stats.bytes += bytes;
  }

  void Reject(const std::string& why) {
    std::lock_guard<std::mutex> lock(mutex);
    ++stats.rejected;
    stats.last_rejection = why;
  }

  // Stamps the arrival, counts the frame and any gap before it; `delta` is the sequence step from the
  // previous frame (1 when none was lost).
  ReceivedFrame Arrived(LiveFrame frame, int64_t sequence, int64_t delta, double send_host_time) {
    ReceivedFrame r;
    r.frame = std::move(frame);
    r.sequence = sequence;
    r.send_host_time = send_host_time;
    r.receive_host_time = capture::MonotonicNow();
    const double transit = r.receive_host_time - send_host_time;
    r.same_host_clock = send_host_time > 0.0 && transit >= 0.0 && transit <= options.same_host_window_s;
    std::lock_guard<std::mutex> lock(mutex);
    ++stats.frames;
    if (any_frame && delta > 1 && delta <= kMaxCountedGap) {
      ++stats.gaps;
      stats.frames_missing += static_cast<uint64_t>(delta - 1);
    } else if (any_frame && (delta <= 0 || delta > kMaxCountedGap)) {
      ++stats.restarts;  // backwards, or a jump no loss explains (a restarted sender, a forged number)
    }
    any_frame = true;
    return r;
  }

  void AddAbandoned(uint64_t n) {
    std::lock_guard<std::mutex> lock(mutex);
    stats.abandoned += n;
  }

  StreamReceiverOptions options;
  int bound_port = 0;
  std::atomic<bool> stopping{false};
  int stop_fd = -1;
  mutable std::mutex mutex;  // guards stats
  StreamReceiverStats stats;
  bool any_frame = false;
};

namespace {

// ---- udp:// --------------------------------------------------------------------------------------

class UdpReceiver : public StreamReceiver::Impl {
 public:
  explicit UdpReceiver(const StreamReceiverOptions& o) : Impl(o) { Open(); }
  ~UdpReceiver() override {
    if (fd_ >= 0) close(fd_);
  }

  void Decode(const uint8_t* data, size_t size, const StreamReceiver::FrameCallback& on_frame) override {
    Handle(data, size, on_frame);
  }

  void Receive(const StreamReceiver::FrameCallback& on_frame) override {
    std::vector<uint8_t> buffer(kReceiveBytes);
    while (WaitReadable(fd_)) {
      while (!stopping.load()) {
        const ssize_t n = recv(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT);
        if (n < 0) {
          if (errno == EAGAIN || errno == EWOULDBLOCK) break;
          if (errno == EINTR) continue;
          throw Error("listening on " + Where() + ": recv failed: " + std::strerror(errno));
        }
        Handle(buffer.data(), static_cast<size_t>(n), on_frame);
      }
    }
  }

 private:
  [[noreturn]] void Fail(const std::string& what, int error) {
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
    throw Error("listening on " + Where() + ": " + what + ": " + std::strerror(error));
  }

  void Open() {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    hints.ai_protocol = IPPROTO_UDP;
    hints.ai_flags = AI_NUMERICSERV | AI_PASSIVE;
    addrinfo* found = nullptr;
    const std::string port = std::to_string(options.port);
    if (const int rc = getaddrinfo(options.host.c_str(), port.c_str(), &hints, &found); rc != 0 || !found) {
      throw Error("listening on " + Where() + ": cannot resolve '" + options.host + "': " + gai_strerror(rc));
    }
    std::vector<uint8_t> address(reinterpret_cast<const uint8_t*>(found->ai_addr),
                                 reinterpret_cast<const uint8_t*>(found->ai_addr) + found->ai_addrlen);
    const int family = found->ai_family;
    freeaddrinfo(found);
    const auto* sa = reinterpret_cast<const sockaddr*>(address.data());
    const bool multicast = IsMulticast(sa);

    fd_ = socket(family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, IPPROTO_UDP);
    if (fd_ < 0) Fail("cannot open a UDP socket", errno);
    const int one = 1;
    if (multicast && setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one)) != 0) {
      Fail("cannot set SO_REUSEADDR", errno);
    }
    // Best effort: a larger buffer rides out bursts of fragments; the kernel caps what it grants.
    const int buffer = kReceiveBufferBytes;
    setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof(buffer));
    // Bound to the group itself, the socket hears that group only, not others on the same port.
    if (bind(fd_, sa, static_cast<socklen_t>(address.size())) != 0) {
      const int error = errno;
      Fail(error == EADDRNOTAVAIL ? "cannot bind: '" + options.host +
                                        "' is not an address of this host (0.0.0.0 listens on every interface)"
                                  : "cannot bind",
           error);
    }
    if (multicast) Join(sa, family);
    sockaddr_storage bound{};
    socklen_t length = sizeof(bound);
    if (getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &length) != 0) Fail("getsockname failed", errno);
    bound_port = ntohs(family == AF_INET ? reinterpret_cast<sockaddr_in*>(&bound)->sin_port
                                         : reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port);
  }

  // Joins the multicast group (IP_ADD_MEMBERSHIP, IPV6_JOIN_GROUP) on the chosen interface.
  void Join(const sockaddr* group, int family) {
    const std::string& iface = options.multicast_interface;
    const unsigned index = iface.empty() ? 0 : if_nametoindex(iface.c_str());
    in_addr iface_address{};
    const bool by_address =
        family == AF_INET && !iface.empty() && inet_pton(AF_INET, iface.c_str(), &iface_address) == 1;
    if (!iface.empty() && index == 0 && !by_address) {
      Fail("multicast interface '" + iface + "' is not an interface name or an IPv4 address of this host", ENODEV);
    }
    int rc = 0;
    if (family == AF_INET) {
      ip_mreqn request{};
      request.imr_multiaddr = reinterpret_cast<const sockaddr_in*>(group)->sin_addr;
      request.imr_address = iface_address;
      request.imr_ifindex = by_address ? 0 : static_cast<int>(index);
      rc = setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &request, sizeof(request));
    } else {
      ipv6_mreq request{};
      request.ipv6mr_multiaddr = reinterpret_cast<const sockaddr_in6*>(group)->sin6_addr;
      request.ipv6mr_interface = index;
      rc = setsockopt(fd_, IPPROTO_IPV6, IPV6_JOIN_GROUP, &request, sizeof(request));
    }
    if (rc != 0) Fail("cannot join multicast group " + options.host + (iface.empty() ? "" : " on " + iface), errno);
  }

  void Handle(const uint8_t* data, size_t size, const StreamReceiver::FrameCallback& on_frame) {
    CountDatagram(size);
    std::optional<UdpFrame> frame;
    try {
      frame = assembler_.Add(data, size);
      if (!frame && assembler_.fragments_ignored() != ignored_seen_) {
        ignored_seen_ = assembler_.fragments_ignored();
        if (SenderRestarted(data)) {
          abandoned_before_ += assembler_.frames_abandoned();
          assembler_ = UdpFrameAssembler();
          ignored_seen_ = 0;
          frame = assembler_.Add(data, size);
        }
      }
    } catch (const Error& e) {
      Reject(e.what());
    }
    const uint64_t abandoned = abandoned_before_ + assembler_.frames_abandoned();
    if (abandoned != abandoned_counted_) {
      AddAbandoned(abandoned - abandoned_counted_);
      abandoned_counted_ = abandoned;
    }
    if (!frame) return;
    const int64_t delta = static_cast<int32_t>(frame->sequence - last_sequence_);  // modulo 2^32
    last_sequence_ = frame->sequence;
    on_frame(Arrived(std::move(frame->frame), frame->sequence, delta, frame->send_host_time));
  }

  // An ignored fragment (its header is valid: Add accepted it) far behind the latest frame.
  bool SenderRestarted(const uint8_t* data) const {
    if (assembler_.frames_completed() == 0) return false;
    uint32_t sequence = 0;
    for (int i = 3; i >= 0; --i) sequence = (sequence << 8) | data[16 + i];  // little-endian u32 at 16
    return static_cast<int32_t>(sequence - last_sequence_) < -kRestartWindow;
  }

  int fd_ = -1;
  UdpFrameAssembler assembler_;
  uint64_t ignored_seen_ = 0;
  uint64_t abandoned_before_ = 0;   // frames abandoned by assemblers replaced after a restart
  uint64_t abandoned_counted_ = 0;  // already added to the stats
  uint32_t last_sequence_ = 0;
};

// ---- osc:// --------------------------------------------------------------------------------------

// liblo reports bad datagrams through a handler without user data: this names the receiver whose
// server is being created or read on this thread.
thread_local class OscReceiver* tls_osc_receiver = nullptr;
thread_local std::string tls_lo_error;

class OscReceiver : public StreamReceiver::Impl {
 public:
  explicit OscReceiver(const StreamReceiverOptions& o) : Impl(o) {
    const std::string port = options.port == 0 ? "" : std::to_string(options.port);
    const char* port_arg = port.empty() ? nullptr : port.c_str();
    tls_lo_error.clear();
    const ScopedReceiver scope(this);
    if (IsIpv4Multicast(options.host)) {
      in_addr a{};
      const std::string& iface = options.multicast_interface;
      const bool by_address = inet_pton(AF_INET, iface.c_str(), &a) == 1;
      server_ = lo_server_new_multicast_iface(options.host.c_str(),
                                              port_arg,
                                              by_address || iface.empty() ? nullptr : iface.c_str(),
                                              by_address ? iface.c_str() : nullptr,
                                              &OscReceiver::OnLoError);
    } else {
      server_ = lo_server_new_with_proto(port_arg, LO_UDP, &OscReceiver::OnLoError);
    }
    if (server_ == nullptr) {
      throw Error("listening on " + Where() + ": liblo cannot open the OSC server" +
                  (tls_lo_error.empty() ? "" : ": " + tls_lo_error) + " (is the port in use?)");
    }
    lo_server_add_method(server_, nullptr, nullptr, &OscReceiver::OnMessage, this);
    const int buffer = kReceiveBufferBytes;  // best effort, as for udp://
    setsockopt(lo_server_get_socket_fd(server_), SOL_SOCKET, SO_RCVBUF, &buffer, sizeof(buffer));
    bound_port = lo_server_get_port(server_);
  }
  ~OscReceiver() override {
    if (server_ != nullptr) lo_server_free(server_);
  }

  void Decode(const uint8_t* data, size_t size, const StreamReceiver::FrameCallback& on_frame) override {
    CountDatagram(size);
    {
      const ScopedReceiver scope(this);
      std::vector<uint8_t> copy(data, data + size);  // liblo may rewrite the buffer it parses
      if (lo_server_dispatch_data(server_, copy.data(), copy.size()) < 0) Reject("invalid OSC datagram");
    }
    std::vector<ReceivedFrame> ready = std::move(ready_);
    ready_.clear();
    for (const ReceivedFrame& r : ready) on_frame(r);
  }

  void Receive(const StreamReceiver::FrameCallback& on_frame) override {
    const int fd = lo_server_get_socket_fd(server_);
    while (WaitReadable(fd)) {
      while (!stopping.load()) {
        int pending = 0;  // the size of the next datagram, which liblo does not tell for a bad one
        if (ioctl(fd, FIONREAD, &pending) != 0) pending = 0;
        int bytes = 0;
        {
          const ScopedReceiver scope(this);
          bytes = lo_server_recv_noblock(server_, 0);  // < 0: a bad datagram, reported to OnLoError
        }
        if (bytes == 0) break;
        CountDatagram(static_cast<size_t>(bytes > 0 ? bytes : pending));
        // Delivered here, outside liblo's handler, so that an exception from on_frame never crosses C.
        std::vector<ReceivedFrame> ready = std::move(ready_);
        ready_.clear();
        for (const ReceivedFrame& r : ready) on_frame(r);
      }
    }
  }

 private:
  struct ScopedReceiver {
    explicit ScopedReceiver(OscReceiver* r) { tls_osc_receiver = r; }
    ~ScopedReceiver() { tls_osc_receiver = nullptr; }
    ScopedReceiver(const ScopedReceiver&) = delete;
    ScopedReceiver& operator=(const ScopedReceiver&) = delete;
  };

  static void OnLoError(int number, const char* message, const char* where) {
    const std::string text = std::string(message ? message : "error") + (where ? std::string(" (") + where + ")" : "") +
                             " [liblo " + std::to_string(number) + "]";
    if (tls_osc_receiver != nullptr && tls_osc_receiver->server_ != nullptr) {
      tls_osc_receiver->Reject("invalid OSC datagram: " + text);
    } else {
      tls_lo_error = text;
    }
  }

  static int OnMessage(const char* path, const char* types, lo_arg** argv, int, lo_message, void* self) {
    auto* receiver = static_cast<OscReceiver*>(self);
    try {
      const std::string why = receiver->options.osc_dialect == OscDialect::kGlint
                                  ? receiver->GlintMessage(path, types, argv)
                                  : receiver->NatNetMessage(path, types, argv);
      if (!why.empty()) receiver->Reject(std::string(path) + " " + types + ": " + why);
    } catch (const std::exception& e) {  // nothing may unwind through liblo
      receiver->Reject(std::string(path) + ": " + e.what());
    }
    return 0;
  }

  // Opens a frame, abandoning an unfinished one.
  void Begin(LiveFrame frame) {
    if (active_) AddAbandoned(1);
    active_ = true;
    pending_ = std::move(frame);
    // Capped: the counts come off the network and are only believed as the items arrive.
    pending_.markers.reserve(std::min<size_t>(expect_markers_, kReserveItems));
    pending_.bodies.reserve(std::min<size_t>(expect_bodies_, kReserveItems));
  }

  void Complete() {
    active_ = false;
    const int64_t sequence = pending_.frame_index;
    // The frame index comes off the network: a step that does not fit int64 is a jump (a restart).
    int64_t delta = 0;
    if (__builtin_sub_overflow(sequence, last_index_, &delta)) delta = std::numeric_limits<int64_t>::max();
    last_index_ = sequence;
    ready_.push_back(Arrived(std::move(pending_), sequence, delta, pending_send_time_));
    pending_ = LiveFrame();
  }

  void CompleteWhenFull() {
    if (pending_.markers.size() == expect_markers_ && pending_.bodies.size() == expect_bodies_) Complete();
  }

  // The glint dialect (live/stream_osc.h): a frame is complete once its announced markers and bodies came.
  std::string GlintMessage(const std::string& path, const std::string& types, lo_arg** a) {
    if (path == "/glint/frame") {
      if (types != "hdddiii") return "expected types hdddiii";
      if (!Finite({ArgD(a, 1), ArgD(a, 2), ArgD(a, 3)})) return "a time is not finite";
      if (ArgI(a, 4) < 0 || ArgI(a, 5) < 0 || ArgI(a, 6) < 0) return "a count is negative";
      if (static_cast<size_t>(ArgI(a, 5)) > kMaxOscMarkers || static_cast<size_t>(ArgI(a, 6)) > kMaxOscBodies)
        return "announces more than 65536 markers or 1024 bodies";
      LiveFrame f;
      f.frame_index = ArgH(a, 0);
      f.timestamp = ArgD(a, 1);
      f.capture_host_time = ArgD(a, 2);
      f.cameras = ArgI(a, 4);
      expect_markers_ = static_cast<size_t>(ArgI(a, 5));
      expect_bodies_ = static_cast<size_t>(ArgI(a, 6));
      pending_send_time_ = ArgD(a, 3);
      Begin(std::move(f));
      CompleteWhenFull();
      return "";
    }
    const bool marker = path == "/glint/marker";
    if (!marker && path != "/glint/rigid") return "not a message of the glint dialect";
    if (!active_) return "outside a frame (its /glint/frame was lost)";
    if (marker) {
      if (types != "iffffii") return "expected types iffffii";
      if (!Finite({ArgF(a, 1), ArgF(a, 2), ArgF(a, 3), ArgF(a, 4)})) return "a value is not finite";
      if (pending_.markers.size() >= expect_markers_) return "more markers than the frame announced";
      LiveMarker m;
      m.id = ArgI(a, 0);
      m.position = Eigen::Vector3d(ArgF(a, 1), ArgF(a, 2), ArgF(a, 3));
      m.residual_m = ArgF(a, 4);
      m.cameras = ArgI(a, 5);
      m.predicted = ArgI(a, 6) != 0;
      pending_.markers.push_back(m);
    } else {
      if (types != "isfffffffifi") return "expected types isfffffffifi";
      float v[7];
      for (int k = 0; k < 7; ++k) v[k] = ArgF(a, 2 + k);
      if (!Finite({v[0], v[1], v[2], v[3], v[4], v[5], v[6], ArgF(a, 10)})) return "a value is not finite";
      const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
      if (q.norm() < 0.5 || q.norm() > 1.5) return "the quaternion is not a rotation";
      if (pending_.bodies.size() >= expect_bodies_) return "more bodies than the frame announced";
      LiveRigidBody b;
      b.id = ArgI(a, 0);
      b.name = ArgS(a, 1);
      b.world_from_body = Pose(q, Eigen::Vector3d(v[0], v[1], v[2]));
      b.tracked = ArgI(a, 9) != 0;
      b.rms_m = ArgF(a, 10);
      b.markers = ArgI(a, 11);
      pending_.bodies.push_back(std::move(b));
    }
    CompleteWhenFull();
    return "";
  }

  // The natnet dialect: /frame/start ... /frame/end, bodies in three messages each (no times, no
  // counts: the frame is complete at /frame/end).
  std::string NatNetMessage(const std::string& path, const std::string& types, lo_arg** a) {
    if (path == "/frame/start") {
      if (types != "i") return "expected types i";
      LiveFrame f;
      f.frame_index = ArgI(a, 0);
      expect_markers_ = expect_bodies_ = 0;
      pending_send_time_ = 0.0;
      Begin(std::move(f));
      return "";
    }
    if (path != "/frame/end" && path != "/marker" && path != "/rigidbody") return "not a message of the natnet dialect";
    if (!active_) return "outside a frame (its /frame/start was lost)";
    if (path == "/frame/end") {
      if (types != "i" || ArgI(a, 0) != static_cast<int32_t>(pending_.frame_index))
        return "does not close the open frame";
      Complete();
      return "";
    }
    if (types.size() < 2 || types[0] != 'i' || types[1] != 's') return "expected an id and a string first";
    const std::string what = ArgS(a, 1);
    std::vector<float> v;
    for (size_t k = 2; k < types.size(); ++k) {
      if (types[k] != 'f' && types[k] != 'i') return "unexpected argument types";
      v.push_back(types[k] == 'f' ? ArgF(a, k) : static_cast<float>(ArgI(a, k)));
      if (!std::isfinite(v.back())) return "a value is not finite";
    }
    if (path == "/marker") {
      if (what != "position" || types != "isfff") return "expected isfff with \"position\"";
      if (pending_.markers.size() >= kMaxOscMarkers) return "more than 65536 markers in one frame";
      LiveMarker m;
      m.id = ArgI(a, 0);
      m.position = Eigen::Vector3d(v[0], v[1], v[2]);
      pending_.markers.push_back(m);
      return "";
    }
    LiveRigidBody* body = Body(ArgI(a, 0));
    if (!body) return "more than 1024 rigid bodies in one frame";
    LiveRigidBody& b = *body;
    if (what == "tracked" && types == "isi") {
      b.tracked = ArgI(a, 2) != 0;
    } else if (what == "position" && types == "isfff") {
      b.world_from_body.translation = Eigen::Vector3d(v[0], v[1], v[2]);
    } else if (what == "quat" && types == "isffff") {
      const Eigen::Quaterniond q(v[3], v[0], v[1], v[2]);
      if (q.norm() < 0.5 || q.norm() > 1.5) return "the quaternion is not a rotation";
      b.world_from_body.rotation = q.normalized();
    } else {
      return "expected \"tracked\" (isi), \"position\" (isfff) or \"quat\" (isffff)";
    }
    return "";
  }

  // The pending frame's body with this id, added on first mention; null beyond kMaxOscBodies (so the
  // search stays bounded).
  LiveRigidBody* Body(int id) {
    for (LiveRigidBody& b : pending_.bodies) {
      if (b.id == id) return &b;
    }
    if (pending_.bodies.size() >= kMaxOscBodies) return nullptr;
    pending_.bodies.emplace_back();
    pending_.bodies.back().id = id;
    return &pending_.bodies.back();
  }

  lo_server server_ = nullptr;
  bool active_ = false;
  LiveFrame pending_;
  size_t expect_markers_ = 0;
  size_t expect_bodies_ = 0;
  double pending_send_time_ = 0.0;
  int64_t last_index_ = 0;
  std::vector<ReceivedFrame> ready_;  // completed by the handler, delivered by Receive
};

}  // namespace

StreamReceiver::StreamReceiver(const StreamReceiverOptions& options) {
  if (const std::string problem = options.Check(); !problem.empty()) {
    throw Error("listening on " + Endpoint(options) + ": " + problem);
  }
  if (options.protocol == StreamProtocol::kUdp) {
    impl_ = std::make_unique<UdpReceiver>(options);
  } else {
    impl_ = std::make_unique<OscReceiver>(options);
  }
  impl_->stop_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (impl_->stop_fd < 0) throw Error("listening on " + impl_->Where() + ": eventfd failed: " + std::strerror(errno));
}

StreamReceiver::StreamReceiver(const std::string& url) : StreamReceiver(ParseStreamReceiverUrl(url)) {}

StreamReceiver::~StreamReceiver() = default;

void StreamReceiver::Decode(const uint8_t* data, size_t size, const FrameCallback& on_frame) {
  impl_->Decode(data, size, on_frame);
}

void StreamReceiver::Run(const FrameCallback& on_frame) {
  impl_->Receive(on_frame);
  // Stopped: the stop is used up, so that a later Run receives again.
  impl_->stopping.store(false);
  uint64_t count = 0;
  if (read(impl_->stop_fd, &count, sizeof(count)) < 0) {
    // EAGAIN: Stop's write had not landed, or it was drained already; nothing is left to consume.
  }
}

void StreamReceiver::Stop() {
  impl_->stopping.store(true);
  const uint64_t one = 1;
  if (write(impl_->stop_fd, &one, sizeof(one)) < 0) {
    // The eventfd is non-blocking and only ever counts up: it cannot fail in a way that matters, and
    // Run sees `stopping` at its next datagram anyway.
  }
}

StreamReceiverStats StreamReceiver::Stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

int StreamReceiver::port() const { return impl_->bound_port; }

std::string StreamReceiver::Url() const {
  LiveStreamOptions o;
  o.protocol = impl_->options.protocol;
  o.host = impl_->options.host;
  o.port = impl_->bound_port;
  o.osc_dialect = impl_->options.osc_dialect;
  o.multicast_interface = impl_->options.multicast_interface;
  return LiveStreamUrl(o);
}

}  // namespace glint::live
