#pragma once
// A minimal WebSocket client (RFC 6455) for benchmarks and tests of glint studio on this machine: it
// connects to 127.0.0.x, performs the opening handshake, and then either reads and counts every
// message as fast as it can on its own thread (kReader), or never reads again (kStalled: a browser
// that stopped; its socket's receive buffer is made small so that the server's sends back up soon).

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

namespace glint::studio {

class WsClient {
 public:
  enum class Mode { kReader, kStalled };

  // Connects to ws://host:port/path and completes the handshake; throws glint::Error saying why not.
  WsClient(const std::string& host, int port, const std::string& path, Mode mode);
  ~WsClient();  // closes the socket (and stops the reader)
  WsClient(const WsClient&) = delete;
  WsClient& operator=(const WsClient&) = delete;

  int64_t messages() const { return messages_.load(); }  // complete messages read
  int64_t binary_messages() const { return binary_.load(); }
  int64_t bytes() const { return bytes_.load(); }

 private:
  void ReadLoop();

  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::atomic<int64_t> messages_{0}, binary_{0}, bytes_{0};
  std::string pending_;  // bytes read past the handshake
  std::thread thread_;
};

}  // namespace glint::studio
