#pragma once
// The node's side (glint node): runs some of a rig's cameras on this computer (any CameraSource:
// V4L2, Aravis, recorded footage), detects their blobs, and publishes every frame to the hosts that
// subscribed to it over ZeroMQ (a ROUTER socket bound at `listen`; messages: docs/nodes.md).
//
// Threads: one capture thread per camera (grab -> detect -> encode -> an in-process queue of
// `queue` messages; full: the frame is dropped and counted), and the sender, which answers hellos
// (subscriptions and clock probes, stamping t2 on receipt and t3 just before sending), forwards
// frames to each subscribed host (`high_water_mark` messages per host; full: dropped and counted),
// and sends each camera's status every `status_interval` and on a change. Only hellos with the
// right token, for a camera this node runs, from `host` when it is set, subscribe; every other
// message is ignored and counted. The cameras start with the first valid hello; replays deliver their
// first frame at the host's start instant (HelloMessage::start_at), so that nodes run them in step.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "capture/blobs/blob_detector.h"
#include "capture/camera_source.h"

namespace glint::nodes {

struct NodeServerOptions {
  std::string listen = "tcp://127.0.0.1:7300";  // ZeroMQ endpoint to bind
  std::string token;                            // hellos must carry it (empty: no token)
  std::string host;                             // only this peer IP address may subscribe (empty: any)
  int queue = 16;                               // frames between the capture threads and the sender
  int high_water_mark = 32;                     // frames queued per host connection before dropping
  int send_buffer = 65536;                      // bytes of the kernel's TCP send buffer per connection
  double subscription_timeout = 3.0;            // s without a hello before a host is forgotten
  double status_interval = 0.5;                 // s between status messages per camera
  double clock_offset = 0.0;  // s added to this node's clock (tests: a simulated offset between computers)
  double start_wait = 3.0;    // s a replay waits for the host's start instant and clock estimate
  capture::BlobDetectorOptions detector;

  std::string Check() const;  // empty if usable, else what is wrong, naming the field
};

struct NodeCameraCounters {
  std::string name;
  capture::SourceState state = capture::SourceState::kStopped;
  int64_t frames = 0;          // grabbed and detected
  int64_t sent = 0;            // messages handed to a host's connection
  int64_t node_dropped = 0;    // dropped: the queue or a host's link was full
  int64_t source_dropped = 0;  // the source's count
  int64_t rejected = 0;        // frames the source or the detector refused
  int64_t blobs = 0;
};

struct NodeServerStats {
  double elapsed = 0.0;  // s since Run started
  std::vector<NodeCameraCounters> cameras;
  int64_t foreign = 0;             // messages ignored: malformed, foreign, wrong token or address, unknown camera
  int hosts = 0;                   // connections subscribed now
  bool clock_valid = false;        // a host has told this node its clock estimate
  double clock_offset = 0.0;       // s, this node's clock - the host's (the host's latest estimate)
  double clock_uncertainty = 0.0;  // s
};

class NodeServer {
 public:
  // `names[i]` is the rig name of `sources[i]` (what hosts subscribe to). Throws glint::Error when
  // the options are unusable or `listen` cannot be bound.
  NodeServer(const NodeServerOptions& options,
             std::vector<std::string> names,
             std::vector<std::unique_ptr<capture::CameraSource>> sources);
  ~NodeServer();
  NodeServer(const NodeServer&) = delete;
  NodeServer& operator=(const NodeServer&) = delete;

  // Serves until `stop` is set; `status` (may be empty) is called about once a second from this thread.
  void Run(const std::atomic<bool>& stop, const std::function<void(const NodeServerStats&)>& status = {});
  NodeServerStats Stats() const;
  std::string endpoint() const;  // the bound endpoint (the real port when `listen` asked for port 0 / *)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One line for a node's status (glint node): per camera fps-free counters, hosts, foreign, clock.
std::string FormatNodeStatus(const NodeServerStats& s);

}  // namespace glint::nodes
