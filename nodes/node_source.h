#pragma once
// The host's side of a capture node: a CameraSource of backend "node" (capture/camera_config.h)
// that connects to the node (ZeroMQ DEALER), subscribes to one of its cameras with a hello every
// `ping_interval` (each also a clock probe: nodes/clock_filter.h), and delivers the node's frames as
// frames without an image whose blobs are set (Frame::blobs). Timestamps: device_timestamp is the
// camera's clock as on the node; host_timestamp is the instant the frame reached the node, on the
// host's clock by the filtered estimate (so that the grouper sees a node's camera as a local one).
// Messages: docs/nodes.md.
//
// State: streaming from Start (the grouper waits for it), disconnected after `silence_timeout`
// without a message from the node (or when the node says its camera is gone), streaming again with
// the next frame; ended when the node says the camera's footage ended. A new node session (the node
// restarted) restarts the clock estimate and the frame counter. Malformed, foreign and other
// cameras' messages are ignored and counted (Stats().foreign). Frames lost on the way (gaps in the
// frame ids of a session) and frames that arrive older than `max_age` (they queued in buffers behind
// a slow link or a host that did not read) count as dropped. With `picture_rate` the hellos ask the
// node for downscaled pictures; each one that arrives rides on the next frame delivered
// (Frame::picture, with the blobs of the frame it shows).
//
// Controls (ControlMessage): SetControl sends a device control to the node and waits for its answer;
// with a NodeHub, the host's wishes for recording on the node and for the camera's detector
// (threshold, mask) are sent once the node is connected, again every `control_resend` until
// answered, and again to a node that restarted; the answers go back to the hub. Stop stops a
// recording the node runs for this camera and reports how many frames it recorded.
//
// PTP: when the node's status says PTP measures or disciplines its clock (nodes/ptp_clock.h), that
// estimate is used (timestamps, Stats) as long as it agrees with the round trips' within both
// uncertainties (plus `ptp_tolerance`); else the round trips' is used and Stats says they disagree.

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "capture/camera_config.h"
#include "capture/camera_source.h"
#include "nodes/clock_filter.h"
#include "nodes/node_hub.h"
#include "nodes/node_protocol.h"

namespace zmq {
class socket_t;
}

namespace glint::nodes {

struct NodeConnectionOptions {
  double ping_interval = 0.1;    // s between hellos (subscription and clock probe)
  double silence_timeout = 1.0;  // s without a message before the camera counts as disconnected
  int receive_hwm = 64;          // frames ZeroMQ holds for this camera before dropping
  int receive_buffer = 65536;    // bytes of the kernel's TCP receive buffer (bounds what a slow host queues)
  double max_age = 0.5;          // s: a frame that reached the node longer ago than this is dropped (counted)
  // s after the first hello of the first node camera of this process: the host instant at which every
  // node's replays deliver their first frame (HelloMessage::start_at; node cameras that send their
  // first hello within this time share it); 0: none (each node starts its replays when it hears from
  // the host)
  double replay_start_delay = 0.7;
  double ptp_tolerance = 100e-6;  // s added to both uncertainties when PTP's offset is checked against the round trips'
  double picture_rate = 0.0;      // Hz, pictures asked of the node (glint studio: its tiles); 0: none
  int picture_width = 320;        // px, their width at most
  double control_timeout = 1.5;   // s SetControl (and Stop's end of a recording) waits for the node's answer
  double control_resend = 0.25;   // s between sendings of a control not answered yet
  ClockFilterOptions clock;

  std::string Check() const;  // empty if usable, else what is wrong, naming the field
};

class NodeSource : public capture::CameraSource {
 public:
  // `hub` (may be null): what the host wants of the node besides frames (recording, detector).
  explicit NodeSource(const capture::NodeSourceOptions& options,
                      const NodeConnectionOptions& connection = {},
                      std::shared_ptr<NodeHub> hub = nullptr);
  ~NodeSource() override;

  std::string Describe() const override;
  bool Start() override;
  void Stop() override;
  std::optional<capture::Frame> Grab(double timeout_s) override;
  capture::CameraSourceStats Stats() const override;
  capture::SourceState state() const override { return state_; }
  std::string last_error() const override { return last_error_; }
  // Sets the control on the node's camera (in the units of the node's source) and returns what the
  // device reads back there. Throws glint::Error with the node's reason, or when it did not answer
  // within control_timeout.
  capture::CameraControlReading SetControl(capture::CameraControl control, double value) override;

 private:
  // A control sent until answered (the hub's wishes).
  struct InFlight {
    bool active = false;
    ControlMessage message;
    uint64_t version = 0;  // the hub's, that it carries out
    double next_send = 0.0;
  };
  std::optional<capture::Frame> Receive(double timeout_s);
  bool SendControl(const ControlMessage& m);
  // Handles messages until `done` or `deadline`, sending `resend` again every control_resend;
  // frames that come meanwhile are kept for the next Grabs.
  bool WaitFor(double deadline, const std::function<bool()>& done, const ControlMessage* resend);
  void SyncControls(double now);
  void HandleReply(const ReplyMessage& r);
  void StopNodeRecording();
  bool SendHello(double now);  // false: the connection is not up yet
  std::optional<capture::Frame> HandleMessage(const uint8_t* data, size_t size, double received);
  std::optional<capture::Frame> HandleFrame(const uint8_t* data, size_t size, double received);
  void HandleStatus(const NodeCameraStatus& status);
  void HandlePicture(const uint8_t* data, size_t size);
  ControlMessage NewControl(ControlKind kind);
  // The node's offset by PTP when it has one that agrees with the round trips' (else nullopt).
  std::optional<double> PtpOffset(double now) const;
  void CountDropped(const NodeCameraStatus& status);
  bool SameSession(uint64_t session);

  capture::NodeSourceOptions options_;
  NodeConnectionOptions connection_;
  std::unique_ptr<zmq::socket_t> socket_;
  ClockFilter clock_;
  capture::CameraSourceStats stats_;
  capture::SourceState state_ = capture::SourceState::kStopped;
  std::string last_error_;
  uint64_t session_ = 0;  // the node's, 0 before its first message
  int64_t last_frame_id_ = -1;
  int64_t dropped_before_ = 0;    // Stats().dropped of the node's earlier sessions
  int64_t observed_dropped_ = 0;  // this session: gaps in the frame ids and stale frames
  int64_t reported_dropped_ = 0;  // this session: the node's source_dropped + node_dropped
  uint32_t sequence_ = 0;
  std::deque<std::pair<uint32_t, double>> probes_;  // recent hellos: sequence, t1
  double next_ping_ = 0.0;
  double last_message_ = 0.0;                               // CLOCK_MONOTONIC of the node's last message
  double start_at_ = 0.0;                                   // HelloMessage::start_at
  std::shared_ptr<const capture::EncodedPicture> picture_;  // the latest picture, until the next frame
  NodeCameraStatus ptp_;                                    // the node's latest status with its PTP fields
  double ptp_time_ = 0.0;                                   // CLOCK_MONOTONIC when it came
  std::shared_ptr<NodeHub> hub_;
  std::deque<capture::Frame> pending_;  // frames that came while a control was awaited
  uint32_t request_ = 0;                // the latest control's number
  uint32_t awaited_ = 0;                // SetControl's request
  std::optional<ReplyMessage> awaited_reply_;
  InFlight record_, detector_;
  uint64_t record_done_ = 0, detector_done_ = 0;  // the hub's versions the node has answered
  bool node_recording_ = false;                   // the node's latest answer: it records this camera
  NodeRecording report_;                          // of the node's recording of this camera
};

// Lets OpenCameraSource open sources of backend "node" (capture/camera_config.h), with `connection`
// (glint studio asks for pictures). Idempotent; a later call replaces the options of an earlier one.
// With `hub`, the sources carry out what it is told (recording on the nodes, detectors).
void RegisterNodeBackend(const NodeConnectionOptions& connection = {}, std::shared_ptr<NodeHub> hub = nullptr);

}  // namespace glint::nodes
