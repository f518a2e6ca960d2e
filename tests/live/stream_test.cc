#include "live/stream.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "core/error.h"
#include "live/stream_osc.h"
#include "live/stream_synthetic.h"
#include "live/stream_udp_packet.h"

namespace glint::live {
namespace {

// The glint::Error message of parsing `url`; empty if it parsed.
std::string UrlError(const std::string& url) {
  try {
    ParseLiveStreamUrl(url);
    return "";
  } catch (const Error& e) {
    return e.what();
  }
}

TEST(LiveStreamUrl, ParsesProtocolHostPortAndOptions) {
  LiveStreamOptions o = ParseLiveStreamUrl("udp://192.168.1.5:9000");
  EXPECT_EQ(o.protocol, StreamProtocol::kUdp);
  EXPECT_EQ(o.host, "192.168.1.5");
  EXPECT_EQ(o.port, 9000);
  EXPECT_EQ(o.DatagramLimit(), 1400);

  o = ParseLiveStreamUrl("osc://localhost:57120?dialect=natnet&mtu=1400");
  EXPECT_EQ(o.protocol, StreamProtocol::kOsc);
  EXPECT_EQ(o.host, "localhost");
  EXPECT_EQ(o.osc_dialect, OscDialect::kNatNetOsc);
  EXPECT_EQ(o.DatagramLimit(), 1400);
  EXPECT_EQ(ParseLiveStreamUrl("osc://h:1").DatagramLimit(), 8192);

  o = ParseLiveStreamUrl("udp://[ff02::1]:9870?ttl=4&loop=0&broadcast=1&sndbuf=65536");
  EXPECT_EQ(o.host, "ff02::1");
  EXPECT_EQ(o.multicast_ttl, 4);
  EXPECT_FALSE(o.multicast_loop);
  EXPECT_TRUE(o.broadcast);
  EXPECT_EQ(o.send_buffer_bytes, 65536);
}

TEST(LiveStreamUrl, WritesWhatItReads) {
  for (const std::string url : {"udp://127.0.0.1:9870",
                                "osc://[::1]:5000?mtu=1400&dialect=natnet",
                                "udp://239.0.0.7:9000?ttl=3&loop=0&iface=lo",
                                "udp://10.0.0.255:1?broadcast=1&sndbuf=4096",
                                "udp://127.0.0.1:9870?version=2"}) {
    EXPECT_EQ(LiveStreamUrl(ParseLiveStreamUrl(url)), url);
  }
}

TEST(LiveStreamUrl, BadUrlsSayWhatIsWrong) {
  EXPECT_NE(UrlError("tcp://host:1").find("expected udp://HOST:PORT or osc://HOST:PORT"), std::string::npos);
  EXPECT_NE(UrlError("vrpn://host:1").find("vrpn:// is a server"), std::string::npos);
  EXPECT_NE(UrlError("udp://host").find("expected HOST:PORT"), std::string::npos);
  EXPECT_NE(UrlError("udp://::1:9000").find("IPv6 address goes in brackets"), std::string::npos);
  EXPECT_NE(UrlError("udp://:9000").find("the host is empty"), std::string::npos);
  EXPECT_NE(UrlError("udp://h:0").find("port '0' is not a whole number in 1..65535"), std::string::npos);
  EXPECT_NE(UrlError("udp://h:12x").find("port '12x'"), std::string::npos);
  // The key the user wrote, not the options field behind it.
  EXPECT_NE(UrlError("udp://h:1?mtu=20").find("mtu '20' is not 0 (the default) or a number of bytes in 512..65507"),
            std::string::npos);
  EXPECT_NE(UrlError("osc://h:1?mtu=100")
                .find("mtu '100' is not 0 (the default) or a number of bytes in 512..65507 "
                      "for osc"),
            std::string::npos);
  EXPECT_EQ(UrlError("osc://h:1?mtu=100").find("max_datagram_bytes"), std::string::npos);
  EXPECT_NE(UrlError("udp://h:1?colour=red").find("unknown option 'colour'"), std::string::npos);
  EXPECT_NE(UrlError("udp://h:1?version=3").find("version"), std::string::npos);
  EXPECT_NE(UrlError("osc://h:1?version=2").find("unknown option 'version'"), std::string::npos);
  EXPECT_NE(UrlError("udp://h:1?dialect=natnet").find("unknown option 'dialect'"), std::string::npos);
  EXPECT_NE(UrlError("osc://h:1?dialect=vicon").find("expected glint or natnet"), std::string::npos);
  EXPECT_NE(UrlError("udp://[::1:9000").find("[IPV6]:PORT"), std::string::npos);
  EXPECT_EQ(UrlError("udp://h:1"), "");
}

TEST(LiveStream, UnknownSchemeListsEveryStream) {
  for (const std::string url : {"tcp://host:1", "host:1", "VRPN://host"}) {
    try {
      OpenLiveStream(url);
      FAIL() << "expected glint::Error for " << url;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()),
                "live stream URL '" + url +
                    "': expected udp://HOST:PORT, osc://HOST:PORT, vrpn://[ADDR][:PORT] or "
                    "natnet://[ADDR]");
    }
  }
}

TEST(LiveStream, UnresolvableHostIsAClearError) {
  try {
    OpenLiveStream("udp://no-such-host.invalid:9000");
    FAIL() << "expected glint::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot resolve host 'no-such-host.invalid'"), std::string::npos) << e.what();
  }
}

// A UDP socket bound to a free port on the loopback address, with a receive timeout.
class LoopbackReceiver {
 public:
  LoopbackReceiver() {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_ANY);  // loopback unicast and multicast groups joined below
    address.sin_port = 0;
    EXPECT_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
    socklen_t length = sizeof(address);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length);
    port_ = ntohs(address.sin_port);
    timeval timeout{2, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  }
  ~LoopbackReceiver() { close(fd_); }
  // Joins an IPv4 multicast group on the loopback interface; false if this host does not allow it.
  bool JoinMulticast(const char* group) {
    ip_mreqn request{};
    inet_pton(AF_INET, group, &request.imr_multiaddr);
    request.imr_address.s_addr = htonl(INADDR_LOOPBACK);
    return setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &request, sizeof(request)) == 0;
  }
  int port() const { return port_; }
  // The next datagram; empty after the timeout.
  std::vector<uint8_t> Receive() {
    std::vector<uint8_t> buffer(65536);
    const ssize_t n = recv(fd_, buffer.data(), buffer.size(), 0);
    buffer.resize(n > 0 ? static_cast<size_t>(n) : 0);
    return buffer;
  }

 private:
  int fd_ = -1;
  int port_ = 0;
};

LiveFrame MakeFrame(int markers, int64_t index) {
  SyntheticLiveFrameOptions options;
  options.markers = markers;
  options.frame_index = index;
  return SyntheticLiveFrame(options, static_cast<uint64_t>(index));
}

TEST(LiveStream, UdpFramesArriveOverLoopbackAndDecode) {
  LoopbackReceiver receiver;
  auto stream = OpenLiveStream("udp://127.0.0.1:" + std::to_string(receiver.port()));
  EXPECT_EQ(stream->Url(), "udp://127.0.0.1:" + std::to_string(receiver.port()));
  const std::vector<int> sizes = {0, 50, 500};  // 500 markers: 9 fragments of at most 1400 bytes
  for (size_t k = 0; k < sizes.size(); ++k) stream->Send(MakeFrame(sizes[k], 100 + static_cast<int64_t>(k)));

  UdpFrameAssembler assembler;
  std::vector<UdpFrame> frames;
  while (frames.size() < sizes.size()) {
    const std::vector<uint8_t> d = receiver.Receive();
    ASSERT_FALSE(d.empty()) << "timed out after " << frames.size() << " frames";
    EXPECT_LE(d.size(), 1400u);
    if (auto frame = assembler.Add(d.data(), d.size())) frames.push_back(std::move(*frame));
  }
  for (size_t k = 0; k < sizes.size(); ++k) {
    const LiveFrame expected = MakeFrame(sizes[k], 100 + static_cast<int64_t>(k));
    EXPECT_EQ(frames[k].sequence, k);
    EXPECT_EQ(frames[k].frame.frame_index, expected.frame_index);
    ASSERT_EQ(frames[k].frame.markers.size(), expected.markers.size());
    for (size_t i = 0; i < expected.markers.size(); ++i) {
      EXPECT_LT((frames[k].frame.markers[i].position - expected.markers[i].position).norm(), 1e-6);
    }
    EXPECT_GT(frames[k].send_host_time, 0.0);
  }
  const LiveStreamStats stats = stream->Stats();
  EXPECT_EQ(stats.frames, 3u);
  EXPECT_EQ(stats.frames_sent, 3u);
  EXPECT_EQ(stats.datagrams_sent, 1u + 1u + 9u);
  EXPECT_EQ(stats.send_errors, 0u);
}

TEST(LiveStream, MulticastReachesAGroupMemberOnThisHost) {
  LoopbackReceiver receiver;
  if (!receiver.JoinMulticast("239.255.42.99")) GTEST_SKIP() << "this host cannot join a multicast group on lo";
  auto stream = OpenLiveStream("udp://239.255.42.99:" + std::to_string(receiver.port()) + "?iface=lo");
  stream->Send(MakeFrame(10, 7));
  const std::vector<uint8_t> d = receiver.Receive();
  ASSERT_FALSE(d.empty()) << "nothing arrived; last error " << stream->Stats().last_error;
  UdpFrameAssembler assembler;
  const std::optional<UdpFrame> frame = assembler.Add(d.data(), d.size());
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->frame.frame_index, 7);
  EXPECT_EQ(frame->frame.markers.size(), 10u);
}

TEST(LiveStream, Ipv6LoopbackWorksToo) {
  const int fd = socket(AF_INET6, SOCK_DGRAM, 0);
  sockaddr_in6 address{};
  address.sin6_family = AF_INET6;
  address.sin6_addr = in6addr_loopback;
  if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    if (fd >= 0) close(fd);
    GTEST_SKIP() << "no IPv6 loopback here";
  }
  socklen_t length = sizeof(address);
  getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  timeval timeout{2, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  auto stream = OpenLiveStream("udp://[::1]:" + std::to_string(ntohs(address.sin6_port)));
  stream->Send(MakeFrame(3, 9));
  std::vector<uint8_t> d(2048);
  const ssize_t n = recv(fd, d.data(), d.size(), 0);
  close(fd);
  ASSERT_GT(n, 0) << "nothing arrived; last error " << stream->Stats().last_error;
  UdpFrameAssembler assembler;
  const std::optional<UdpFrame> frame = assembler.Add(d.data(), static_cast<size_t>(n));
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->frame.frame_index, 9);
}

TEST(LiveStream, UnknownMulticastInterfaceIsAClearError) {
  try {
    OpenLiveStream("udp://239.255.42.99:9000?iface=nosuchif0");
    FAIL() << "expected glint::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("multicast interface 'nosuchif0' is not"), std::string::npos) << e.what();
  }
}

// Microseconds of the fastest of `rounds` rounds of `per_round` Sends, per Send.
template <typename SendFn>
double MinMicrosecondsPerCall(int rounds, int per_round, SendFn send) {
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < rounds; ++r) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < per_round; ++i) send(i);
    const std::chrono::duration<double, std::micro> took = std::chrono::steady_clock::now() - start;
    best = std::min(best, took.count() / per_round);
  }
  return best;
}

TEST(LiveStream, SlowOrAbsentReceiversNeverBlock) {
  const LiveFrame big = MakeFrame(500, 1);
  int absent_port = 0;
  {
    LoopbackReceiver closed;  // bound, then closed: nobody listens on the port any more
    absent_port = closed.port();
  }
  LoopbackReceiver slow;  // never reads: its receive buffer fills and the kernel drops the rest
  for (const int port : {absent_port, slow.port()}) {
    auto stream = OpenLiveStream("udp://127.0.0.1:" + std::to_string(port) + "?mtu=65507&sndbuf=4096");
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < 2000; ++i) stream->Send(big);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const LiveStreamStats stats = stream->Stats();
    EXPECT_EQ(stats.frames, 2000u);
    EXPECT_EQ(stats.frames_sent + stats.send_errors, 2000u);  // one datagram per frame
    EXPECT_LT(seconds, 1.0) << "port " << port;               // 24 MB offered, none of it waited for
  }
}

TEST(LiveStream, BroadcastNeedsTheOption) {
  LoopbackReceiver receiver;  // bound to every address, so it hears the loopback net's broadcast
  const std::string where = "udp://127.255.255.255:" + std::to_string(receiver.port());
  auto refused = OpenLiveStream(where);
  refused->Send(MakeFrame(5, 1));
  EXPECT_EQ(refused->Stats().last_error, EACCES);
  auto allowed = OpenLiveStream(where + "?broadcast=1");
  allowed->Send(MakeFrame(5, 2));
  EXPECT_EQ(allowed->Stats().frames_sent, 1u);
  const std::vector<uint8_t> d = receiver.Receive();
  ASSERT_FALSE(d.empty());
  UdpFrameAssembler assembler;
  const std::optional<UdpFrame> frame = assembler.Add(d.data(), d.size());
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->frame.frame_index, 2);
}

TEST(LiveStream, SendErrorsAreCountedNotThrown) {
  // A broadcast destination without broadcast=1: the kernel refuses every datagram (EACCES).
  auto stream = OpenLiveStream("udp://255.255.255.255:9");
  for (int i = 0; i < 10; ++i) stream->Send(MakeFrame(500, i));  // 9 datagrams each; the first fails
  const LiveStreamStats stats = stream->Stats();
  EXPECT_EQ(stats.frames, 10u);
  EXPECT_EQ(stats.frames_sent, 0u);
  EXPECT_EQ(stats.datagrams_sent, 0u);
  EXPECT_EQ(stats.send_errors, 90u);
  EXPECT_EQ(stats.last_error, EACCES);
}

TEST(LiveStream, NonFiniteMarkersAreCounted) {
  LoopbackReceiver receiver;
  auto stream = OpenLiveStream("osc://127.0.0.1:" + std::to_string(receiver.port()));
  LiveFrame frame = MakeFrame(5, 1);
  frame.markers[2].position.x() = std::numeric_limits<double>::quiet_NaN();
  stream->Send(frame);
  EXPECT_EQ(stream->Stats().markers_omitted, 1u);
  EXPECT_FALSE(receiver.Receive().empty());
}

TEST(LiveStream, SendCostsMicrosecondsFor50Markers) {
  LoopbackReceiver receiver;  // receives nothing: the kernel drops what overflows its buffer
  const std::string where = "127.0.0.1:" + std::to_string(receiver.port());
  auto udp = OpenLiveStream("udp://" + where);
  auto osc = OpenLiveStream("osc://" + where);
  auto natnet = OpenLiveStream("osc://" + where + "?dialect=natnet");
  const LiveFrame frame = MakeFrame(50, 1);
  // The floor: the same datagram size sent raw through a socket, no encoding.
  DatagramBatch raw;
  EncodeUdpFrame(frame, 0, 0.0, 1400, &raw);
  DatagramSenderOptions raw_options;
  raw_options.port = receiver.port();
  DatagramSender sender(raw_options);
  DatagramBatch batch;
  const int rounds = 15, per_round = 200;
  const double raw_us = MinMicrosecondsPerCall(rounds, per_round, [&](int) { sender.Send(raw.data(0), raw.size(0)); });
  const double encode_udp_us = MinMicrosecondsPerCall(rounds, per_round, [&](int i) {
    batch.Clear();
    EncodeUdpFrame(frame, static_cast<uint32_t>(i), 0.0, 1400, &batch);
  });
  const double encode_osc_us = MinMicrosecondsPerCall(rounds, per_round, [&](int) {
    batch.Clear();
    EncodeOscFrame(frame, OscDialect::kGlint, 0.0, 8192, &batch);
  });
  const double udp_us = MinMicrosecondsPerCall(rounds, per_round, [&](int) { udp->Send(frame); });
  const double osc_us = MinMicrosecondsPerCall(rounds, per_round, [&](int) { osc->Send(frame); });
  const double natnet_us = MinMicrosecondsPerCall(rounds, per_round, [&](int) { natnet->Send(frame); });
  std::printf(
      "50 markers, 2 bodies, min of %d x %d: raw sendto %.2f us; encode udp %.2f us, osc %.2f us; "
      "Send udp %.2f us (%.2fx raw), osc %.2f us (%.2fx), osc natnet %.2f us (%.2fx)\n",
      rounds,
      per_round,
      raw_us,
      encode_udp_us,
      encode_osc_us,
      udp_us,
      udp_us / raw_us,
      osc_us,
      osc_us / raw_us,
      natnet_us,
      natnet_us / raw_us);
  // At 120 Hz a frame has 8333 us; a stream may take a small fraction of one core's share.
  EXPECT_LT(udp_us, 100.0);
  EXPECT_LT(osc_us, 400.0);
  EXPECT_LT(encode_udp_us, udp_us + 1.0);
}

}  // namespace
}  // namespace glint::live
