#include "live/stream.h"

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <string>

#include "capture/camera_source.h"
#include "core/error.h"
#include "live/stream_natnet.h"
#include "live/stream_osc.h"
#include "live/stream_socket.h"
#include "live/stream_udp_packet.h"
#include "live/stream_vrpn.h"

namespace glint::live {

namespace {

constexpr int kDefaultUdpDatagramBytes = 1400;
constexpr int kDefaultOscDatagramBytes = 8192;

const char* Scheme(StreamProtocol protocol) { return protocol == StreamProtocol::kUdp ? "udp" : "osc"; }

// Every scheme OpenLiveStream accepts, as the user writes them.
constexpr const char* kEveryStreamScheme = "udp://HOST:PORT, osc://HOST:PORT, vrpn://[ADDR][:PORT] or natnet://[ADDR]";

bool StartsWith(const std::string& text, const char* prefix) { return text.rfind(prefix, 0) == 0; }

[[noreturn]] void BadUrl(const std::string& url, const std::string& what) {
  throw Error("live stream URL '" + url + "': " + what);
}

// A whole decimal integer in [lo, hi], else a glint::Error naming the URL and the field.
int ParseInt(const std::string& url, const std::string& field, const std::string& text, int lo, int hi) {
  char* end = nullptr;
  errno = 0;
  const long v = text.empty() ? 0 : std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0 || v < lo || v > hi) {
    BadUrl(url, field + " '" + text + "' is not a whole number in " + std::to_string(lo) + ".." + std::to_string(hi));
  }
  return static_cast<int>(v);
}

void ParseQuery(const std::string& url, const std::string& query, LiveStreamOptions* o) {
  size_t begin = 0;
  while (begin <= query.size()) {
    const size_t end = std::min(query.find('&', begin), query.size());
    const std::string item = query.substr(begin, end - begin);
    begin = end + 1;
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    const std::string key = item.substr(0, eq);
    const std::string value = eq == std::string::npos ? "" : item.substr(eq + 1);
    if (key == "mtu") {
      // Checked here rather than by LiveStreamOptions::Check so that the message names the URL's key.
      const int min_bytes =
          static_cast<int>(o->protocol == StreamProtocol::kUdp ? kUdpMinDatagramBytes : kOscMinDatagramBytes);
      o->max_datagram_bytes = ParseInt(url, "mtu", value, 0, static_cast<int>(kUdpMaxDatagramBytes));
      if (o->max_datagram_bytes != 0 && o->max_datagram_bytes < min_bytes) {
        BadUrl(url,
               "mtu '" + value + "' is not 0 (the default) or a number of bytes in " + std::to_string(min_bytes) +
                   ".." + std::to_string(kUdpMaxDatagramBytes) + " for " + Scheme(o->protocol));
      }
    } else if (key == "ttl") {
      o->multicast_ttl = ParseInt(url, "ttl", value, 0, 255);
    } else if (key == "loop") {
      o->multicast_loop = ParseInt(url, "loop", value, 0, 1) == 1;
    } else if (key == "iface") {
      if (value.empty()) BadUrl(url, "iface is empty: expected an interface name or an IPv4 address");
      o->multicast_interface = value;
    } else if (key == "broadcast") {
      o->broadcast = ParseInt(url, "broadcast", value, 0, 1) == 1;
    } else if (key == "sndbuf") {
      o->send_buffer_bytes = ParseInt(url, "sndbuf", value, 0, 1 << 30);
    } else if (key == "version" && o->protocol == StreamProtocol::kUdp) {
      o->udp_version = ParseInt(url, "version", value, kUdpVersion, kUdpVersionCovariance);
    } else if (key == "dialect" && o->protocol == StreamProtocol::kOsc) {
      if (value == "glint") {
        o->osc_dialect = OscDialect::kGlint;
      } else if (value == "natnet") {
        o->osc_dialect = OscDialect::kNatNetOsc;
      } else {
        BadUrl(url, "dialect '" + value + "': expected glint or natnet");
      }
    } else {
      BadUrl(url,
             "unknown option '" + key + "' (expected mtu, ttl, loop, iface, broadcast, sndbuf" +
                 (o->protocol == StreamProtocol::kOsc ? ", dialect)" : ", version)"));
    }
  }
}

// The counters of one stream; written by the sending thread, read by any.
struct AtomicStats {
  std::atomic<uint64_t> frames{0};
  std::atomic<uint64_t> frames_sent{0};
  std::atomic<uint64_t> datagrams_sent{0};
  std::atomic<uint64_t> bytes_sent{0};
  std::atomic<uint64_t> send_errors{0};
  std::atomic<uint64_t> markers_omitted{0};
  std::atomic<int> last_error{0};
};

void Bump(std::atomic<uint64_t>& counter, uint64_t by) { counter.fetch_add(by, std::memory_order_relaxed); }

// Both protocols: encode the frame into datagrams, send them without waiting, count what happened.
class DatagramStream : public LiveStream {
 public:
  explicit DatagramStream(const LiveStreamOptions& options)
      : options_(options),
        limit_(static_cast<size_t>(options.DatagramLimit())),
        sender_(DatagramSenderOptions{options.host,
                                      options.port,
                                      options.multicast_ttl,
                                      options.multicast_loop,
                                      options.broadcast,
                                      options.multicast_interface,
                                      options.send_buffer_bytes}) {}

  void Send(const LiveFrame& frame) override {
    batch_.Clear();
    const double now = capture::MonotonicNow();
    size_t omitted = 0;
    if (options_.protocol == StreamProtocol::kUdp) {
      omitted = EncodeUdpFrame(frame, sequence_++, now, limit_, &batch_, static_cast<uint8_t>(options_.udp_version))
                    .markers_omitted;
    } else {
      omitted = EncodeOscFrame(frame, options_.osc_dialect, now, limit_, &batch_).markers_omitted;
    }
    // The first datagram the kernel refuses drops the rest of the frame: a fragmented frame is lost
    // anyway, and a full send buffer will not have room a microsecond later.
    size_t sent = 0;
    size_t bytes = 0;
    int error = 0;
    for (; sent < batch_.count(); ++sent) {
      error = sender_.Send(batch_.data(sent), batch_.size(sent));
      if (error != 0) break;
      bytes += batch_.size(sent);
    }
    Bump(stats_.frames, 1);
    Bump(stats_.datagrams_sent, sent);
    Bump(stats_.bytes_sent, bytes);
    Bump(stats_.markers_omitted, omitted);
    if (error == 0) {
      Bump(stats_.frames_sent, 1);
    } else {
      Bump(stats_.send_errors, batch_.count() - sent);
      stats_.last_error.store(error, std::memory_order_relaxed);
    }
  }

  LiveStreamStats Stats() const override {
    LiveStreamStats s;
    s.frames = stats_.frames.load(std::memory_order_relaxed);
    s.frames_sent = stats_.frames_sent.load(std::memory_order_relaxed);
    s.datagrams_sent = stats_.datagrams_sent.load(std::memory_order_relaxed);
    s.bytes_sent = stats_.bytes_sent.load(std::memory_order_relaxed);
    s.send_errors = stats_.send_errors.load(std::memory_order_relaxed);
    s.markers_omitted = stats_.markers_omitted.load(std::memory_order_relaxed);
    s.last_error = stats_.last_error.load(std::memory_order_relaxed);
    return s;
  }

  std::string Url() const override { return LiveStreamUrl(options_); }

 private:
  LiveStreamOptions options_;
  size_t limit_;
  DatagramSender sender_;
  DatagramBatch batch_;
  uint32_t sequence_ = 0;
  AtomicStats stats_;
};

}  // namespace

int LiveStreamOptions::DatagramLimit() const {
  if (max_datagram_bytes != 0) return max_datagram_bytes;
  return protocol == StreamProtocol::kUdp ? kDefaultUdpDatagramBytes : kDefaultOscDatagramBytes;
}

std::string LiveStreamOptions::Check() const {
  if (host.empty()) return "host is empty: expected a host name or an IP address";
  if (port < 1 || port > 65535) return "port " + std::to_string(port) + " is not in 1..65535";
  const int min_bytes =
      static_cast<int>(protocol == StreamProtocol::kUdp ? kUdpMinDatagramBytes : kOscMinDatagramBytes);
  const int limit = DatagramLimit();
  if (limit < min_bytes || limit > static_cast<int>(kUdpMaxDatagramBytes)) {
    return "max_datagram_bytes " + std::to_string(max_datagram_bytes) + " is not 0 or in " + std::to_string(min_bytes) +
           ".." + std::to_string(kUdpMaxDatagramBytes) + " for " + Scheme(protocol);
  }
  if (multicast_ttl < 0 || multicast_ttl > 255)
    return "multicast_ttl " + std::to_string(multicast_ttl) + " is not in 0..255";
  if (send_buffer_bytes < 0) return "send_buffer_bytes " + std::to_string(send_buffer_bytes) + " is negative";
  if (udp_version != kUdpVersion && udp_version != kUdpVersionCovariance)
    return "udp_version " + std::to_string(udp_version) + " is not 1 or 2";
  return "";
}

LiveStreamOptions ParseLiveStreamUrl(const std::string& url) {
  LiveStreamOptions o;
  const size_t sep = url.find("://");
  const std::string scheme = sep == std::string::npos ? "" : url.substr(0, sep);
  if (scheme == "udp") {
    o.protocol = StreamProtocol::kUdp;
  } else if (scheme == "osc") {
    o.protocol = StreamProtocol::kOsc;
  } else if (scheme == "vrpn" || scheme == "natnet") {
    BadUrl(url,
           scheme +
               ":// is a server that clients connect to, not a datagram stream: expected udp://HOST:PORT "
               "or osc://HOST:PORT");
  } else {
    // The datagram streams only (glint listen receives these); OpenLiveStream lists every stream.
    BadUrl(url, "expected udp://HOST:PORT or osc://HOST:PORT");
  }
  std::string rest = url.substr(sep + 3);
  const size_t question = rest.find('?');
  const std::string query = question == std::string::npos ? "" : rest.substr(question + 1);
  rest = rest.substr(0, question);
  std::string port;
  if (!rest.empty() && rest[0] == '[') {
    const size_t close = rest.find(']');
    if (close == std::string::npos || close + 1 >= rest.size() || rest[close + 1] != ':') {
      BadUrl(url, "expected [IPV6]:PORT after " + scheme + "://");
    }
    o.host = rest.substr(1, close - 1);
    port = rest.substr(close + 2);
  } else {
    const size_t colon = rest.find(':');
    if (colon == std::string::npos || rest.find(':', colon + 1) != std::string::npos) {
      BadUrl(url, "expected HOST:PORT after " + scheme + ":// (an IPv6 address goes in brackets)");
    }
    o.host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  if (o.host.empty()) BadUrl(url, "the host is empty");
  o.port = ParseInt(url, "port", port, 1, 65535);
  ParseQuery(url, query, &o);
  if (const std::string problem = o.Check(); !problem.empty()) BadUrl(url, problem);
  return o;
}

std::string LiveStreamUrl(const LiveStreamOptions& o) {
  const LiveStreamOptions d;
  const bool v6 = o.host.find(':') != std::string::npos;
  std::string url =
      std::string(Scheme(o.protocol)) + "://" + (v6 ? "[" + o.host + "]" : o.host) + ":" + std::to_string(o.port);
  std::string query;
  const auto add = [&query](const std::string& item) { query += (query.empty() ? "?" : "&") + item; };
  if (o.max_datagram_bytes != d.max_datagram_bytes) add("mtu=" + std::to_string(o.max_datagram_bytes));
  if (o.multicast_ttl != d.multicast_ttl) add("ttl=" + std::to_string(o.multicast_ttl));
  if (o.multicast_loop != d.multicast_loop) add(std::string("loop=") + (o.multicast_loop ? "1" : "0"));
  if (!o.multicast_interface.empty()) add("iface=" + o.multicast_interface);
  if (o.broadcast != d.broadcast) add(std::string("broadcast=") + (o.broadcast ? "1" : "0"));
  if (o.send_buffer_bytes != d.send_buffer_bytes) add("sndbuf=" + std::to_string(o.send_buffer_bytes));
  if (o.protocol == StreamProtocol::kOsc && o.osc_dialect != d.osc_dialect) add("dialect=natnet");
  if (o.protocol == StreamProtocol::kUdp && o.udp_version != d.udp_version)
    add("version=" + std::to_string(o.udp_version));
  return url + query;
}

std::unique_ptr<LiveStream> OpenLiveStream(const LiveStreamOptions& options) {
  if (const std::string problem = options.Check(); !problem.empty()) {
    throw Error("live stream " + LiveStreamUrl(options) + ": " + problem);
  }
  return std::make_unique<DatagramStream>(options);
}

std::unique_ptr<LiveStream> OpenLiveStream(const std::string& url) {
  if (StartsWith(url, "vrpn://")) return OpenVrpnServer(ParseVrpnUrl(url));
  if (StartsWith(url, "natnet://")) return OpenNatNetServer(ParseNatNetUrl(url));
  if (!StartsWith(url, "udp://") && !StartsWith(url, "osc://"))
    BadUrl(url, std::string("expected ") + kEveryStreamScheme);
  return OpenLiveStream(ParseLiveStreamUrl(url));
}

}  // namespace glint::live
