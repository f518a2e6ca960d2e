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
//
// Pictures: when a host's hellos ask for them (HelloMessage::picture_rate), the capture thread makes
// a downscaled JPEG of a frame at that rate after publishing the frame (capture/picture.h) and hands
// it to the sender through a second queue of 2 pictures (full: the picture is skipped), so that
// pictures never push frames out. Controls (ControlMessage, with the token and from `host` like a
// hello): a device control or a new detector (threshold, mask) is applied by the camera's capture
// thread between two grabs and answered from there; recording a take is started and stopped by the
// sender (nodes/node_takes.h, under `record_root`); each is answered with a ReplyMessage, and a
// repeated request (the host resends until answered) gets the same answer without being applied
// again. Recording (`record_folder`): every frame with an image is written
// there after it was published (capture/recorder.h, the folder format of glint live --record); when
// the disk refuses (full, removed) recording stops with one message and the blobs go on. PTP: where
// ptp4l answers at `ptp.socket`, a thread asks it every `ptp.interval` and the status messages carry
// the node's clock against the host's by PTP (nodes/ptp_clock.h).

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "capture/blobs/blob_detector.h"
#include "capture/camera_source.h"
#include "nodes/ptp_clock.h"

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
  int picture_quality = 75;   // JPEG quality of the pictures hosts ask for (1..100)
  std::string record_folder;  // non-empty: record the cameras' raw frames and blobs there (a new folder)
  std::string record_root;    // non-empty: record the takes hosts ask for (ControlKind::kRecord) under it
  PtpOptions ptp;             // where linuxptp's ptp4l runs: its state, sent to the hosts (socket empty: off)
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
  int64_t pictures = 0;     // pictures handed to the sender
  int64_t recorded = 0;     // frames written to record_folder
  bool take = false;        // recording a take a host asked for (record_root)
  int64_t take_frames = 0;  // frames of it recorded so far
  int64_t controls = 0;     // control requests applied (device controls, detectors, recording)
  int threshold = 0;        // the detector's threshold now
  int64_t masked = 0;       // pixels of its static-reflection mask (0: none)
};

struct NodeServerStats {
  double elapsed = 0.0;  // s since Run started
  std::vector<NodeCameraCounters> cameras;
  int64_t foreign = 0;             // messages ignored: malformed, foreign, wrong token or address, unknown camera
  int hosts = 0;                   // connections subscribed now
  bool clock_valid = false;        // a host has told this node its clock estimate
  double clock_offset = 0.0;       // s, this node's clock - the host's (the host's latest estimate)
  double clock_uncertainty = 0.0;  // s
  PtpReading ptp;                  // the latest answer of ptp4l (state kNone: no PTP)
  bool recording = false;          // record_folder is being written
  std::string recording_error;     // why recording stopped (empty: it did not)
};

class NodeServer {
 public:
  // `names[i]` is the rig name of `sources[i]` (what hosts subscribe to). Throws glint::Error when
  // the options are unusable, `listen` cannot be bound or `record_folder` cannot be made.
  NodeServer(const NodeServerOptions& options,
             std::vector<std::string> names,
             std::vector<std::unique_ptr<capture::CameraSource>> sources);
  ~NodeServer();
  NodeServer(const NodeServer&) = delete;
  NodeServer& operator=(const NodeServer&) = delete;

  // Serves until `stop` is set; `status` (may be empty) is called about once a second from this thread.
  void Run(const std::atomic<bool>& stop, const std::function<void(const NodeServerStats&)>& status = {});
  // Thread-safe: may be called while Run serves on another thread.
  NodeServerStats Stats() const;
  std::string endpoint() const;  // the bound endpoint (the real port when `listen` asked for port 0 / *)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One line for a node's status (glint node): per camera fps-free counters, hosts, foreign, clock.
std::string FormatNodeStatus(const NodeServerStats& s);

}  // namespace glint::nodes
