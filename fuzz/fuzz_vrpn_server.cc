// libFuzzer harness: the VRPN server's TCP request path (live/stream_vrpn.cc), over a real loopback
// connection. Per input: connect, send a valid VRPN 07 cookie unless the first byte is odd (then the
// input starts with its own 24-byte cookie), the input's bytes as the client's messages, and close
// our side; the server must close the connection (bad input, or our end of stream) within 5 s. A
// crash of the server thread is the process's.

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
#include "live/live_frame.h"
#include "live/stream_synthetic.h"
#include "live/stream_vrpn.h"
#include "live/vrpn_protocol.h"

namespace vrpn = glint::live::vrpn;

namespace {

glint::live::VrpnServer& Server() {
  static glint::live::VrpnServer* server = [] {
    glint::live::VrpnServerOptions o;
    o.port = 0;  // any free port
    o.markers = true;
    auto* s = glint::live::OpenVrpnServer(o).release();
    glint::live::SyntheticLiveFrameOptions frame;
    frame.markers = 4;
    frame.bodies = 2;
    s->Send(glint::live::SyntheticLiveFrame(frame, 1));  // trackers for the client's pings to name
    return s;
  }();
  return *server;
}

bool SendAll(int fd, const uint8_t* data, size_t size) {
  while (size > 0) {
    const ssize_t n = send(fd, data, size, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;  // libFuzzer's -timeout timer (SIGALRM)
    if (n <= 0) return false;               // the server closed on us: fine
    data += n;
    size -= static_cast<size_t>(n);
  }
  return true;
}

// Reads (and discards) what the server sends until it closes the connection.
void WaitForClose(int fd) {
  uint8_t buffer[4096];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    const int ready = poll(&p, 1, 5000);
    if (ready < 0 && errno == EINTR) continue;  // libFuzzer's -timeout timer (SIGALRM), not a silence
    if (ready != 1) {
      std::fprintf(stderr, "fuzz finding: the VRPN server kept a finished connection open for 5 s\n");
      std::abort();
    }
    const ssize_t n = recv(fd, buffer, sizeof(buffer), 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
  }
}

// connect, finished in the background when libFuzzer's -timeout timer (SIGALRM) interrupts it.
bool Connected(int fd, const sockaddr_in& to) {
  if (connect(fd, reinterpret_cast<const sockaddr*>(&to), sizeof(to)) == 0) return true;
  if (errno != EINTR) return false;
  pollfd p{fd, POLLOUT, 0};
  while (poll(&p, 1, 5000) < 0 && errno == EINTR) {
  }
  int error = 0;
  socklen_t length = sizeof(error);
  if (getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &length) != 0) return false;
  errno = error;
  return error == 0 && (p.revents & POLLOUT) != 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  glint::live::VrpnServer& server = Server();
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(static_cast<uint16_t>(server.port()));
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (!Connected(fd, to)) {
    std::fprintf(stderr, "fuzz: cannot connect to the VRPN server on loopback: %s\n", std::strerror(errno));
    std::abort();
  }
  const bool own_cookie = size > 0 && (data[0] & 1);
  if (size > 0) ++data, --size;
  if (!own_cookie) {
    const auto cookie = vrpn::Cookie();
    SendAll(fd, cookie.data(), cookie.size());
  }
  SendAll(fd, data, size);
  shutdown(fd, SHUT_WR);
  WaitForClose(fd);
  close(fd);
  return 0;
}
