#pragma once
// Glint's VRPN server: `--stream vrpn://[ADDR][:PORT][?markers=1&frame=yup]` serves the live frames to
// VRPN clients (vrpn_print_devices, ROS 2 vrpn_mocap and motion_capture_tracking, Unity and Blender
// add-ons), written from the protocol of VRPN 07 (live/vrpn_protocol.h; docs/streaming.md).
//
//   - TCP and UDP on one port (3883 by default) of ADDR (default 127.0.0.1; an address, a host name or
//     an interface name). A client either connects by TCP ("tcp://" names) or asks over UDP to be
//     called back ("HOST PORT"), and the server connects to it. Cookies are exchanged, then the
//     server describes its senders and types;
//   - every rigid body is a vrpn_Tracker named after the body, sensor 0, with a Pos_Quat report per
//     frame while it is tracked; with `markers=1` a tracker "markers" has one sensor per labelled
//     marker (sensor = the marker's track id, identity rotation), measured and predicted alike;
//   - positions in metres, quaternions x y z w (VRPN's order), in the rig's world frame (z up); with
//     `frame=yup` turned -90 degrees about x into y up (x, z, -y), the convention of Unity and of
//     Motive's VRPN; the time of a report is the frame's capture instant on the wall clock
//     (LiveFrame::capture_host_time), not the time of sending;
//   - reports go over UDP to a client that offered a UDP port, else over TCP; pings are answered with
//     pongs (on TCP), everything else a client sends is read and ignored.
//
// Send encodes the frame once and hands it to the server's own thread through a bounded queue; that
// thread sends to every client without blocking (a client's TCP backlog is bounded; a stalled
// client loses frames, counted, and is dropped when it stays stalled). Garbage from a client (a bad
// cookie, a message of impossible length, a flood of requests) is counted and the client dropped.

#include <cstdint>
#include <memory>
#include <string>

#include "live/stream.h"

namespace glint::live {

struct VrpnServerOptions {
  std::string address = "127.0.0.1";  // IPv4 address, host or interface name to bind ("0.0.0.0": all)
  int port = 3883;                    // TCP and UDP port, 1..65535 (0: a free one, see VrpnServer::port)
  bool markers = false;               // also serve the labelled markers as tracker "markers"
  bool y_up = false;                  // y-up frame (x, z, -y) instead of the rig's z-up one
  int max_clients = 32;               // connections served at once; more are refused and counted
  int queue_frames = 16;              // frames waiting for the server thread; the oldest is dropped
  int client_buffer_bytes = 1 << 20;  // TCP backlog per client; a frame that does not fit is dropped
  double stall_timeout_s = 10.0;      // a client that reads nothing for this long (backlog full) is dropped
  double handshake_timeout_s = 5.0;   // to connect back and exchange cookies

  // Empty if usable, else what is wrong.
  std::string Check() const;
};

// Parses "vrpn://", "vrpn://ADDR", "vrpn://ADDR:PORT", "vrpn://:PORT" with query keys markers (0/1),
// frame (zup/yup), clients (max_clients). Throws glint::Error naming the URL and what was expected.
VrpnServerOptions ParseVrpnUrl(const std::string& url);
std::string VrpnUrl(const VrpnServerOptions& options);

// The server's counters beyond LiveStreamStats.
struct VrpnServerStats {
  uint64_t connections = 0;   // clients that completed the cookie exchange
  uint64_t callbacks = 0;     // UDP requests to be called back that were acted on
  uint64_t refused = 0;       // connections refused: max_clients reached
  uint64_t bad_input = 0;     // bad cookies, malformed messages or requests; the client is dropped
  uint64_t pings = 0;         // pings answered
  uint64_t queue_drops = 0;   // frames dropped because the server thread was behind
  uint64_t client_drops = 0;  // frames a client did not get (its TCP backlog full)
  uint64_t stalled = 0;       // clients dropped for reading nothing for stall_timeout_s
  uint64_t disconnects = 0;   // clients that went away
  int clients = 0;            // connected now
};

class VrpnServer : public LiveStream {
 public:
  ~VrpnServer() override = default;
  virtual VrpnServerStats ServerStats() const = 0;
  virtual int port() const = 0;  // the bound port
};

// Binds the sockets and starts the server thread. Throws glint::Error for options that fail Check(),
// an address that does not resolve, or a port that is taken.
std::unique_ptr<VrpnServer> OpenVrpnServer(const VrpnServerOptions& options);

}  // namespace glint::live
