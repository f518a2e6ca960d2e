#pragma once
// Sockets of the stream servers (VRPN, NatNet): the address a server binds, given as an IPv4 address,
// a host name or an interface name; non-blocking TCP listening and UDP sockets bound to it; and the
// wall clock of an instant on CLOCK_MONOTONIC (the clock of LiveFrame::capture_host_time), which the
// protocols' timestamps are on.

#include <cstdint>
#include <string>

#include <netinet/in.h>

namespace glint::live {

// The IPv4 address `where` names: a dotted address ("127.0.0.1", "0.0.0.0" for every interface), an
// interface name ("eth0", "lo": its first IPv4 address) or a host name. Throws glint::Error naming
// `what` (e.g. "vrpn server") and `where` when it names none of these.
in_addr ResolveBindAddress(const std::string& where, const std::string& what);

// "a.b.c.d" or "a.b.c.d:port".
std::string Ipv4Text(const in_addr& address);
std::string Ipv4Text(const sockaddr_in& address);

// A non-blocking, close-on-exec socket bound to address:port (port 0: the system picks one), with
// SO_REUSEADDR; a TCP one also listening. Throws glint::Error naming `what` and the address.
int OpenTcpListener(const in_addr& address, int port, const std::string& what);
int OpenUdpSocket(const in_addr& address, int port, const std::string& what);

// Throws glint::Error naming `what` if a UDP socket is already bound to address:port (the sockets above
// share ports by SO_REUSEADDR, so that a second server would otherwise bind the same port silently).
void CheckUdpPortFree(const in_addr& address, int port, const std::string& what);

// The port a bound socket has.
int BoundPort(int fd);

// Makes fd non-blocking and close-on-exec; false if that fails.
bool SetNonBlocking(int fd);

// CLOCK_REALTIME minus CLOCK_MONOTONIC now, seconds: a monotonic instant plus this is its wall clock.
double RealtimeMinusMonotonic();

// A closing-on-destruction file descriptor.
class FileDescriptor {
 public:
  FileDescriptor() = default;
  explicit FileDescriptor(int fd) : fd_(fd) {}
  ~FileDescriptor() { Reset(); }
  FileDescriptor(FileDescriptor&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  FileDescriptor& operator=(FileDescriptor&& other) noexcept;
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  int get() const { return fd_; }
  void Reset(int fd = -1);

 private:
  int fd_ = -1;
};

}  // namespace glint::live
