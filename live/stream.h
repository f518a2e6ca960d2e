#pragma once
// The live outputs: one small interface that the pipeline calls once per frame, and the options that
// say where the frames go. Two protocols, both over UDP (docs/streaming.md has them byte by byte):
//
//   udp://HOST:PORT   Glint's own versioned binary packets (live/stream_udp_packet.h holds the encoder
//                     and the decoder a receiving tool uses);
//   osc://HOST:PORT   Open Sound Control: a bundle per frame built with liblo (live/stream_osc.h).
//
// HOST is a name or an address: unicast, multicast (224.0.0.0/4, ff00::/8; `ttl` and `loop` apply) or
// broadcast (needs `broadcast=1`). Options ride in the query: `udp://239.0.0.7:9870?ttl=2&iface=eth1`.
//
// Sending never blocks the pipeline: the socket is non-blocking, a datagram the kernel cannot take at
// once (send buffer full, no route) is dropped and counted, and an absent receiver costs nothing.

#include <cstdint>
#include <memory>
#include <string>

#include "live/live_frame.h"

namespace glint::live {

enum class StreamProtocol { kUdp, kOsc };

// The OSC address space (live/stream_osc.h).
enum class OscDialect {
  kGlint,      // /glint/frame, /glint/marker, /glint/rigid: everything in one message per item
  kNatNetOsc,  // /frame/start, /marker, /rigidbody ... /frame/end as the NatNet-to-OSC bridges send them
};

struct LiveStreamOptions {
  StreamProtocol protocol = StreamProtocol::kUdp;
  std::string host = "127.0.0.1";  // destination name or address (IPv4 or IPv6)
  int port = 9870;                 // destination UDP port, 1..65535
  // Largest UDP payload per datagram, bytes; 0 picks the protocol's default: 1400 for udp (under a
  // 1500-byte Ethernet MTU, so no IP fragmentation), 8192 for osc. At most 65507. A UDP frame larger
  // than this is split into numbered fragments, an OSC frame into several bundles.
  int max_datagram_bytes = 0;
  int multicast_ttl = 1;            // multicast hops (1 = this subnet)
  bool multicast_loop = true;       // multicast: receivers on this host get the stream too
  bool broadcast = false;           // allow a broadcast destination (SO_BROADCAST)
  std::string multicast_interface;  // multicast: send on this interface (name, or IPv4 address); empty: default
  OscDialect osc_dialect = OscDialect::kGlint;
  int send_buffer_bytes = 0;  // SO_SNDBUF to ask for; 0 keeps the system default
  int udp_version = 1;        // udp: packet version, 1 or 2 (2 adds each marker's covariance; docs/streaming.md)

  // max_datagram_bytes with 0 resolved to the protocol's default.
  int DatagramLimit() const;
  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

// Parses "udp://HOST:PORT" or "osc://HOST:PORT" with optional query keys mtu (max_datagram_bytes), ttl,
// loop (0/1), iface (multicast_interface), broadcast (0/1), sndbuf (bytes), for udp version (1 | 2)
// and, for osc, dialect (glint | natnet). An IPv6 address
// goes in brackets: "udp://[ff02::1]:9870". Throws glint::Error naming the URL and the part that is
// wrong, and what was expected.
LiveStreamOptions ParseLiveStreamUrl(const std::string& url);

// The options written as a URL that ParseLiveStreamUrl reads back; keys at their defaults are left out.
std::string LiveStreamUrl(const LiveStreamOptions& options);

// What a stream has done so far.
struct LiveStreamStats {
  uint64_t frames = 0;           // frames given to Send
  uint64_t frames_sent = 0;      // frames whose every datagram the kernel accepted
  uint64_t datagrams_sent = 0;   // datagrams the kernel accepted
  uint64_t bytes_sent = 0;       // UDP payload bytes the kernel accepted
  uint64_t send_errors = 0;      // datagrams not sent: send buffer full (would block) or a network error
  uint64_t markers_omitted = 0;  // markers left out because their position was not finite
  int last_error = 0;            // errno of the latest failed send, 0 if none
  // Server streams (vrpn://, natnet://; live/stream_vrpn.h, live/stream_natnet.h):
  uint64_t clients = 0;         // clients connected now
  uint64_t frames_dropped = 0;  // frames a client did not get (server behind, or the client's backlog full)
  uint64_t bad_input = 0;       // malformed or unwanted input from clients, counted and dropped
};

// What the pipeline calls: one Send per frame, from one thread.
class LiveStream {
 public:
  virtual ~LiveStream() = default;
  // Encodes and sends one frame. Never blocks; never throws for network trouble (counted in Stats()).
  // Non-finite values are never sent: a marker whose position is not finite is left out, a body whose
  // pose is not finite is sent untracked with the identity pose, other non-finite numbers become 0.
  virtual void Send(const LiveFrame& frame) = 0;
  // The counters so far; safe to call from another thread while Send runs.
  virtual LiveStreamStats Stats() const = 0;
  // Where the stream goes, as a URL.
  virtual std::string Url() const = 0;
};

// Opens the stream the options describe: resolves the host and opens a non-blocking socket. Throws
// glint::Error for options that fail Check(), a host that does not resolve or a socket that cannot be
// set up. (A broadcast destination without `broadcast` opens, and every send fails with EACCES.)
std::unique_ptr<LiveStream> OpenLiveStream(const LiveStreamOptions& options);
// The URL form also opens the servers: vrpn://... (live/stream_vrpn.h) and natnet://... (live/stream_natnet.h).
std::unique_ptr<LiveStream> OpenLiveStream(const std::string& url);

}  // namespace glint::live
