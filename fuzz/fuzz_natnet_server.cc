// libFuzzer harness: the NatNet server's request path (live/stream_natnet.cc), over real UDP on
// loopback. The input is a sequence of request datagrams, each prefixed by its 2-byte little-endian
// size, sent to the server's command port; then an echo request whose answer says the server has
// handled all of them (one socket, one server thread: loopback keeps the order). No answer within
// 5 s while the server handles nothing and nothing is lost is a hang (see WaitForEcho); a
// crash of the server thread is the process's.

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "core/error.h"
#include "live/natnet_protocol.h"
#include "live/stream_natnet.h"

namespace natnet = glint::live::natnet;

namespace {

struct Loopback {
  std::unique_ptr<glint::live::NatNetServer> server;
  int fd = -1;
  sockaddr_in to{};
};

Loopback& Connection() {
  static Loopback* loopback = [] {
    auto* l = new Loopback;
    glint::live::NatNetServerOptions o;
    o.command_port = 0;  // any free port
    o.multicast = false;
    o.max_requests_per_second = 1 << 30;
    l->server = glint::live::OpenNatNetServer(o);
    l->fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    l->to.sin_family = AF_INET;
    l->to.sin_port = htons(static_cast<uint16_t>(l->server->command_port()));
    l->to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return l;
  }();
  return *loopback;
}

void SendTo(const Loopback& l, const uint8_t* data, size_t size) {
  sendto(l.fd, data, size, 0, reinterpret_cast<const sockaddr*>(&l.to), sizeof(l.to));
}

// The kernel's count of datagrams dropped on the UDP sockets bound to `port` (the drops column of
// /proc/net/udp, the 13th field after the slot: a full receive buffer), or -1 when none is listed.
long KernelDrops(int port) {
  std::FILE* f = std::fopen("/proc/net/udp", "r");
  if (f == nullptr) return -1;
  char line[512];
  long drops = -1;
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    unsigned local_port = 0;
    long count = 0;
    const int read =
        std::sscanf(line, " %*d: %*8x:%4x %*s %*s %*s %*s %*s %*s %*s %*s %*s %*s %ld", &local_port, &count);
    if (read != 2 || static_cast<int>(local_port) != port) continue;
    drops = std::max(drops, 0L) + count;
  }
  std::fclose(f);
  return drops;
}

int LocalPort(int fd) {
  sockaddr_in a{};
  socklen_t n = sizeof(a);
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
  return ntohs(a.sin_port);
}

long DropsOfBoth(const Loopback& l) { return KernelDrops(l.server->command_port()) + KernelDrops(LocalPort(l.fd)); }

uint64_t SendEcho(const Loopback& l) {
  static uint64_t serial = 0;
  const uint64_t mine = ++serial | (uint64_t{0xF022} << 48);
  const std::vector<uint8_t> echo = natnet::EncodeEchoRequest(mine);
  SendTo(l, echo.data(), echo.size());
  return mine;
}

// Reads answers until the echo response carrying `mine` comes back (true), or 5 s pass without any.
// poll is resumed after a signal: libFuzzer's -timeout timer sends SIGALRM about every 31 s, and an
// interrupted wait is not a silent server (it was this harness's first "hang", 2026-12-21).
bool EchoAnswered(const Loopback& l, uint64_t mine) {
  std::vector<uint8_t> buffer(natnet::kMaxPacketBytes);
  for (;;) {
    pollfd p{l.fd, POLLIN, 0};
    const int ready = poll(&p, 1, 5000);
    if (ready < 0 && errno == EINTR) continue;
    if (ready != 1) return false;
    const ssize_t n = recv(l.fd, buffer.data(), buffer.size(), 0);
    if (n < 0) continue;
    try {
      const natnet::Packet packet = natnet::ReadPacket(buffer.data(), static_cast<size_t>(n));
      if (packet.id == natnet::kEchoResponse && natnet::DecodeEchoResponse(packet).first == mine) return true;
    } catch (const glint::Error&) {
      std::fprintf(stderr, "fuzz finding: the NatNet server sent a packet that does not decode\n");
      std::abort();
    }
  }
}

uint64_t Handled(const Loopback& l) {
  const glint::live::NatNetServerStats s = l.server->ServerStats();
  return s.requests + s.bad_input + s.echoes;
}

// Datagrams lost on the way and counted: by the kernel (a full receive buffer) or by the server (an
// answer its full send buffer did not take).
long Lost(const Loopback& l) { return DropsOfBoth(l) + static_cast<long>(l.server->ServerStats().unsent); }

// The server has handled everything sent before when it answers an echo. Two things delay or lose the
// answer without being the server's fault, and are told apart from a hang: a slow server thread (it
// runs at nice 10, and a malformed request costs a thrown exception) still counts what it handles; a
// datagram lost and counted (Lost: a flood of 40,000 requests in one input overflows the server's
// receive buffer) is followed by a new echo. A server that handles nothing and loses nothing for 5 s
// has hung.
void WaitForEcho(const Loopback& l) {
  long drops = Lost(l);
  uint64_t handled = Handled(l);
  uint64_t mine = SendEcho(l);
  for (int silent_turns = 0; silent_turns < 12; ++silent_turns) {
    if (EchoAnswered(l, mine)) return;
    const long drops_now = Lost(l);
    const uint64_t handled_now = Handled(l);
    if (handled_now != handled) silent_turns = 0;  // slow, not stuck
    if (drops_now != drops) mine = SendEcho(l);    // the echo or its answer may be the one dropped
    if (handled_now == handled && drops_now == drops) break;
    drops = drops_now;
    handled = handled_now;
  }
  std::fprintf(stderr,
               "fuzz finding: the NatNet server did not answer an echo within 5 s and handled nothing "
               "meanwhile (%llu handled, %ld lost)\n",
               static_cast<unsigned long long>(handled),
               drops);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const Loopback& l = Connection();
  size_t at = 0;
  while (at + 2 <= size) {
    const size_t n = std::min<size_t>(static_cast<size_t>(data[at] | (data[at + 1] << 8)), size - at - 2);
    at += 2;
    SendTo(l, data + at, n);
    at += n;
  }
  WaitForEcho(l);
  return 0;
}
