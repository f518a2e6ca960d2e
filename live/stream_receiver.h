#pragma once
// The receiving end of Glint's own live streams (live/stream.h, docs/streaming.md): binds a UDP port,
// decodes what arrives into LiveFrames and hands each complete frame to a callback, counting what was
// lost on the way.
//
//   udp://HOST:PORT   Glint's binary packets, put back together by live::UdpFrameAssembler. HOST is the
//                     local address to bind (0.0.0.0 or [::] for every interface, 127.0.0.1, ...) or a
//                     multicast group, which is joined (on `iface` if given) and bound.
//   osc://HOST:PORT   OSC bundles received by a liblo server, in the glint or the natnet dialect
//                     (`dialect=` in the query). A multicast HOST is joined; any other HOST receives on
//                     every interface (liblo binds the wildcard address).
//
// Losses are counted three ways: datagrams that are not a valid packet of the protocol (rejected),
// frames begun but never completed (abandoned: a fragment or a message went missing) and gaps in the
// frame sequence (the UDP packet sequence number; for OSC, which carries none, the frame index).

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "live/live_frame.h"
#include "live/stream.h"

namespace glint::live {

struct StreamReceiverOptions {
  StreamProtocol protocol = StreamProtocol::kUdp;
  std::string host = "0.0.0.0";  // local address to bind, or a multicast group to join
  int port = 9870;               // UDP port, 1..65535; 0 = any free port (see StreamReceiver::port)
  OscDialect osc_dialect = OscDialect::kGlint;
  std::string multicast_interface;  // multicast: join on this interface (name or IPv4 address); empty: default
  // A sender on this host is recognised when its send time is within this many seconds before the
  // arrival on this host's CLOCK_MONOTONIC (another host's monotonic clock is far off, by its uptime).
  double same_host_window_s = 1.0;

  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

// Reads a stream URL as ParseLiveStreamUrl does (udp:// or osc://, iface and dialect apply; the
// sending keys mtu, ttl, loop, broadcast, sndbuf are accepted and ignored). Throws glint::Error naming
// the URL and what is wrong.
StreamReceiverOptions ParseStreamReceiverUrl(const std::string& url);

// One frame as it arrived.
struct ReceivedFrame {
  LiveFrame frame;                 // positions and poses came as float32
  int64_t sequence = 0;            // udp: the packet sequence number; osc: the frame index
  double send_host_time = 0.0;     // s, the sender's CLOCK_MONOTONIC when it encoded the frame; 0 if not sent
  double receive_host_time = 0.0;  // s, this host's CLOCK_MONOTONIC when the frame's last datagram came
  bool same_host_clock = false;    // send_host_time (and capture_host_time) are on this host's clock

  // End-to-end latency, s: arrival minus the capture host time of the frame's images, when both are on
  // this host's clock; nullopt otherwise (another host, or a dialect without times).
  std::optional<double> Latency() const;
  // Transport latency, s: arrival minus send time, under the same condition.
  std::optional<double> TransitTime() const;
};

struct StreamReceiverStats {
  uint64_t datagrams = 0;       // datagrams received
  uint64_t bytes = 0;           // their UDP payload bytes
  uint64_t frames = 0;          // complete frames handed to the callback
  uint64_t rejected = 0;        // datagrams (osc: messages) that were not valid for the protocol
  uint64_t abandoned = 0;       // frames begun and never completed
  uint64_t gaps = 0;            // places where the frame sequence skipped forward
  uint64_t frames_missing = 0;  // frames skipped over by those gaps
  uint64_t restarts = 0;        // the sequence went backwards (a sender restarted, or reordering)
  std::string last_rejection;   // why the latest rejected datagram was rejected
};

// Binds on construction, receives in Run on the caller's thread, stops on Stop from anywhere.
class StreamReceiver {
 public:
  using FrameCallback = std::function<void(const ReceivedFrame&)>;

  // Opens and binds the socket (joins the multicast group). Throws glint::Error naming the URL and the
  // reason: options that fail Check(), a port in use, a host that is not an address of this host.
  explicit StreamReceiver(const StreamReceiverOptions& options);
  explicit StreamReceiver(const std::string& url);
  ~StreamReceiver();
  StreamReceiver(const StreamReceiver&) = delete;
  StreamReceiver& operator=(const StreamReceiver&) = delete;

  // Receives until Stop(), calling `on_frame` on this thread for every complete frame in order of
  // arrival. A bad datagram is counted, never thrown. Returns at once if Stop() was called before.
  // May be called again after it returned (datagrams that came meanwhile wait in the socket buffer).
  // An exception from `on_frame` leaves Run. Throws glint::Error if the socket fails.
  void Run(const FrameCallback& on_frame);

  // Decodes one datagram as if it had just arrived on the socket, calling `on_frame` for a frame it
  // completes: for fuzzing and for tests of forged traffic. Not while Run runs (same state).
  void Decode(const uint8_t* data, size_t size, const FrameCallback& on_frame);
  // Makes the running Run return (after the callback it may be in), or the next one if none runs.
  // Safe from any thread, from `on_frame`, and from a signal handler (an atomic store and a write to
  // an eventfd).
  void Stop();

  // The counters so far; safe from another thread while Run runs.
  StreamReceiverStats Stats() const;
  // The bound UDP port (the one picked when the options said 0).
  int port() const;
  // What is received, as a URL.
  std::string Url() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace glint::live
