#pragma once
// Glint's NatNet server: `--stream natnet://[ADDR][:COMMAND_PORT][?multicast=0&data=1511&frame=yup]`
// serves the live frames as OptiTrack's Motive does, in NatNet 3.0 (live/natnet_protocol.h;
// docs/streaming.md), to NatNet SDK clients, python_natnet, mocap_optitrack and motion_capture_tracking:
//
//   - commands on UDP ADDR:1510 (default 127.0.0.1, Motive's default local interface; an address, host
//     or interface name): discovery (also broadcast, on ADDR's interface) and connect are answered
//     with server info ("Glint", NatNet 3.0.0.0, a 1 GHz clock: CLOCK_MONOTONIC in ns); model
//     definitions (a rigid body per tracked body: its name, id = body id + 1, no parent); echo (clock
//     sync: the client's time and ours); keep-alive; "Bitstream,3.0" (accepted; any other version
//     is refused with a response saying so), "FrameRate", "UnitsToMillimeters"; request frame of data;
//     disconnect. Anything else gets "unrecognized request" and is counted;
//   - frames of mocap data to the multicast group 239.255.42.99:1511 (on ADDR's interface), or with
//     `multicast=0` to every client that connected (at the address its requests come from), until it
//     disconnects or is silent for client_timeout_s (clients send keep-alives);
//   - per frame: the rigid bodies (position m, quaternion x y z w, mean error = fit RMS in m, flag
//     tracking valid), the labelled markers (id = the track id, model 0; residual in m; a predicted
//     marker flagged occluded and model solved, a measured one point-cloud solved), no marker sets or
//     "other" markers; times: timestamp = the frame's instant (s), camera mid-exposure = camera data
//     received = the frame's capture instant, transmit = now (so system latency is Glint's own);
//     flag "tracked models changed" for a second after the set of bodies changes;
//   - the rig's world frame (z up), or with frame=yup turned -90 degrees about x into y up (Motive's
//     default), as the VRPN server does.
//
// Send encodes and sends without blocking (datagrams the kernel cannot take are dropped and counted);
// requests are answered by the server's own thread. Malformed requests and floods (more than
// max_requests_per_second from one address) are counted and dropped.

#include <memory>
#include <string>

#include "live/stream.h"

namespace glint::live {

struct NatNetServerOptions {
  std::string address = "127.0.0.1";  // IPv4 address, host or interface name to serve on
  int command_port = 1510;            // UDP, 0..65535 (0: a free one)
  int data_port = 1511;               // UDP destination port of the frames
  bool multicast = true;              // frames to multicast_group; false: to each connected client
  std::string multicast_group = "239.255.42.99";
  int multicast_ttl = 1;              // hops
  bool y_up = false;                  // y-up frame (x, z, -y) instead of the rig's z-up one
  double client_timeout_s = 10.0;     // unicast: a client silent this long gets no more frames
  int max_clients = 32;               // unicast clients served at once
  int max_requests_per_second = 500;  // per client address; more are dropped and counted

  std::string Check() const;
};

// Parses "natnet://", "natnet://ADDR[:PORT]" with query keys multicast (0/1 or a group address), data
// (port), ttl, frame (zup/yup). Throws glint::Error naming the URL and what was expected.
NatNetServerOptions ParseNatNetUrl(const std::string& url);
std::string NatNetUrl(const NatNetServerOptions& options);

struct NatNetServerStats {
  uint64_t requests = 0;     // requests answered
  uint64_t bad_input = 0;    // malformed or unknown requests, refused versions, flood drops
  uint64_t flood_drops = 0;  // of those: requests over the rate limit
  uint64_t connects = 0;     // connect and discovery requests answered
  uint64_t echoes = 0;
  uint64_t unsent = 0;  // answers the socket did not take (its send buffer full): lost, not retried
  int clients = 0;      // unicast clients now
};

class NatNetServer : public LiveStream {
 public:
  ~NatNetServer() override = default;
  virtual NatNetServerStats ServerStats() const = 0;
  virtual int command_port() const = 0;  // the bound port
};

// Binds the sockets and starts the request thread. Throws glint::Error for options that fail Check(),
// an address that does not resolve, or a command port that is taken.
std::unique_ptr<NatNetServer> OpenNatNetServer(const NatNetServerOptions& options);

}  // namespace glint::live
