#include "studio/ws_client.h"

#include <cstring>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "core/error.h"
#include "studio/web_server.h"

namespace glint::studio {

WsClient::WsClient(const std::string& host, int port, const std::string& path, Mode mode) {
  const std::string where = "ws://" + host + ":" + std::to_string(port) + path;
  fd_ = socket(AF_INET, SOCK_STREAM, 0);
  if (fd_ < 0) throw Error(where + ": socket: " + std::strerror(errno));
  if (mode == Mode::kStalled) {
    const int small = 4096;
    setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
  }
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1 || (ntohl(a.sin_addr.s_addr) >> 24) != 127) {
    close(fd_);
    throw Error(where + ": only 127.x.x.x addresses are used");
  }
  if (connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
    const std::string why = std::strerror(errno);
    close(fd_);
    throw Error(where + ": connect: " + why);
  }
  // The key is 16 random bytes in base64 (RFC 6455 section 4.1); 24 hex-derived characters of the
  // base64 alphabet that end in "==" are a valid encoding of 16 bytes.
  const std::string key = RandomToken(11).substr(0, 21) + "A==";
  const std::string request = "GET " + path + " HTTP/1.1\r\nHost: " + host + ":" + std::to_string(port) +
                              "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: " + key +
                              "\r\nSec-WebSocket-Version: 13\r\n\r\n";
  if (write(fd_, request.data(), request.size()) != static_cast<ssize_t>(request.size())) {
    close(fd_);
    throw Error(where + ": handshake write failed");
  }
  std::string response;
  char buf[1024];
  while (response.find("\r\n\r\n") == std::string::npos) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, 5000) <= 0) break;
    const ssize_t n = read(fd_, buf, sizeof(buf));
    if (n <= 0) break;
    response.append(buf, static_cast<size_t>(n));
  }
  const size_t end = response.find("\r\n\r\n");
  if (end == std::string::npos || response.rfind("HTTP/1.1 101", 0) != 0) {
    close(fd_);
    throw Error(where + ": handshake refused: " + response.substr(0, response.find("\r\n")));
  }
  pending_ = response.substr(end + 4);
  if (mode == Mode::kReader) thread_ = std::thread([this] { ReadLoop(); });
}

WsClient::~WsClient() {
  stop_ = true;
  if (fd_ >= 0) shutdown(fd_, SHUT_RDWR);
  if (thread_.joinable()) thread_.join();
  if (fd_ >= 0) close(fd_);
}

void WsClient::ReadLoop() {
  // Frames from a server are unmasked (RFC 6455 section 5.2): 2 header bytes, a 16- or 64-bit
  // extended length, the payload. Fragments count once, at their final frame.
  std::string buf = std::move(pending_);
  char chunk[65536];
  size_t at = 0;
  while (!stop_) {
    for (;;) {
      if (buf.size() - at < 2) break;
      const uint8_t b0 = static_cast<uint8_t>(buf[at]), b1 = static_cast<uint8_t>(buf[at + 1]);
      uint64_t len = b1 & 0x7f;
      size_t header = 2;
      if (len == 126) {
        if (buf.size() - at < 4) break;
        len = (static_cast<uint64_t>(static_cast<uint8_t>(buf[at + 2])) << 8) | static_cast<uint8_t>(buf[at + 3]);
        header = 4;
      } else if (len == 127) {
        if (buf.size() - at < 10) break;
        len = 0;
        for (int i = 0; i < 8; ++i) len = (len << 8) | static_cast<uint8_t>(buf[at + 2 + i]);
        header = 10;
      }
      if (buf.size() - at < header + len) break;
      const int opcode = b0 & 0x0f;
      if ((b0 & 0x80) && opcode != 0x9 && opcode != 0xa && opcode != 0x8) {
        ++messages_;
        if (opcode == 0x2) ++binary_;
      }
      bytes_ += static_cast<int64_t>(header + len);
      at += header + len;
    }
    if (at > 0) {
      buf.erase(0, at);
      at = 0;
    }
    const ssize_t n = read(fd_, chunk, sizeof(chunk));
    if (n <= 0) return;
    buf.append(chunk, static_cast<size_t>(n));
  }
}

}  // namespace glint::studio
