#pragma once
// glint bench streams: what sending one live frame costs the pipeline's thread with each stream, beside a
// raw sendto of a datagram the size of the udp:// frame, all in one run on loopback with a receiver
// reading everything. The servers have a client each: vrpn:// one that offered a UDP port (the server
// thread sends), natnet:// a unicast client. Protocols are measured in turn, round after round, so that
// a change of the machine's speed shows in all of them alike.

#include <string>
#include <vector>

namespace glint::live {

struct StreamBenchOptions {
  int markers = 50;            // markers per frame
  int bodies = 2;              // rigid bodies per frame
  int frames_per_round = 300;  // frames per protocol and round
  int rounds = 4;              // rounds over all protocols
  double rate_hz = 1000.0;     // frames per second while measuring (the pipeline's pace, not as fast as possible)

  std::string Check() const;
};

struct StreamBenchRow {
  std::string protocol;    // "sendto", "udp", "osc", "vrpn", "natnet"
  double median_us = 0.0;  // per frame, on the sending thread
  double p99_us = 0.0;
  double ratio_to_sendto = 0.0;  // median / sendto's median
  size_t bytes_per_frame = 0;    // payload bytes one client receives per frame
  uint64_t frames = 0;           // frames sent
  uint64_t received = 0;         // datagrams or stream bytes' frames the receiver got (see docs)
  uint64_t errors = 0;           // send errors and dropped frames the stream counted
};

// Throws glint::Error for options that fail Check() or sockets that cannot be set up.
std::vector<StreamBenchRow> RunStreamBench(const StreamBenchOptions& options);

}  // namespace glint::live
