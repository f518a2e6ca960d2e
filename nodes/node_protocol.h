#pragma once
// The messages between a capture node (glint node) and the host that reconstructs, version 3
// (docs/nodes.md). Each message is one ZeroMQ frame of little-endian binary:
//
//   header    'G' 'N' version type        4 bytes
//   kHello    host -> node, every ping interval: subscribes the connection to one camera (with the
//             node's token) and carries an NTP-style clock probe (t1) and the host's current
//             estimate of the node's clock
//   kPong     node -> host: the answer to a probe (t1 echoed, t2 received, t3 sent, node clock)
//   kFrame    node -> host: one camera frame: ids, timestamps, counters, state, the blobs
//   kStatus   node -> host: a camera's state and counters without a frame (ended, disconnected)
//   kPicture  node -> host, at the rate a hello asked for: a downscaled JPEG of one frame with its blobs
//
// Blobs are 16 bytes each: x and y in 1/256 pixel (unsigned 24 bit, offset by 0.5 px, so
// -0.5 <= x < 65535.5), area and peak clamped to 16 bits, the intensity sum as a float32, roundness
// in 1/255 and the flags' low byte. Decoders refuse anything short, long, of another version, with
// non-finite numbers or impossible counts; they never throw.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "capture/camera_source.h"
#include "core/blob.h"

namespace glint::nodes {

constexpr uint8_t kProtocolVersion = 3;    // 2: hello carries the replays' start instant; 3: pictures, PTP
constexpr int kMaxPictureBytes = 1 << 20;  // a picture's JPEG
constexpr double kMaxPictureRate = 30.0;   // Hz, pictures per camera a hello may ask for
constexpr int kMaxBlobsPerMessage = 8192;  // a frame with more blobs is cut (cap_hit set)
constexpr size_t kMaxNameBytes = 255;      // camera names and tokens

enum class MessageType : uint8_t { kHello = 1, kPong = 2, kFrame = 3, kStatus = 4, kPicture = 5 };

// The host's estimate of a node's clock, sent back to the node in every kHello so that the node can
// stamp its frames with host-clock times: host ≈ node - (offset + drift · (node - reference)).
struct ClockInfo {
  bool valid = false;
  double offset = 0.0;       // s, node clock - host clock at `reference`
  double drift = 0.0;        // s/s, d(offset)/dt
  double reference = 0.0;    // s, node clock
  double uncertainty = 0.0;  // s, bound on the offset's error
  double ToHost(double node_time) const { return node_time - offset - drift * (node_time - reference); }
  // The inverse of ToHost.
  double ToNode(double host_time) const { return (host_time + offset - drift * reference) / (1.0 - drift); }
};

struct HelloMessage {
  std::string token;       // must equal the node's token (empty when the node has none)
  std::string camera;      // the rig camera this connection wants
  uint32_t sequence = 0;   // of this probe
  double host_send = 0.0;  // t1, s, the host's CLOCK_MONOTONIC
  ClockInfo clock;         // the host's estimate of this node's clock
  // s, host clock: the instant the node's replays (recorded footage) deliver their first frame, the
  // same for every node of the host, so that they run in step as cameras on one trigger do (0: none)
  double start_at = 0.0;
  double picture_rate = 0.0;   // Hz, pictures of this camera wanted (0: none; at most kMaxPictureRate)
  int picture_width = 0;       // px, their width at most (16..4096 when picture_rate > 0)
  double host_realtime = 0.0;  // s, the host's CLOCK_REALTIME - CLOCK_MONOTONIC at t1 (for PTP; 0: unknown)
};

struct PongMessage {
  uint64_t session = 0;       // random per node process: a new value means the node restarted
  uint32_t sequence = 0;      // the probe's
  double host_send = 0.0;     // t1 echoed
  double node_receive = 0.0;  // t2, s, the node's CLOCK_MONOTONIC
  double node_send = 0.0;     // t3
};

// A camera's counters and state as the node sees them (cumulative since the node started it).
struct NodeCameraStatus {
  uint64_t session = 0;
  std::string camera;
  capture::SourceState state = capture::SourceState::kStopped;
  uint32_t source_dropped = 0;  // lost before they reached the node (the source's count)
  uint32_t node_dropped = 0;    // dropped on the node: its send queue or the link was full
  uint32_t rejected = 0;        // frames the node's source or detector rejected
  // Status messages only (frames carry 0): the node's clock by PTP (nodes/ptp_clock.h).
  uint8_t ptp_state = 0;         // 0 none, 1 measured, 2 disciplined (PtpState)
  double ptp_offset = 0.0;       // s, node clock - host clock by PTP
  double ptp_uncertainty = 0.0;  // s
};

struct FrameMessage {
  NodeCameraStatus status;
  int64_t frame_id = -1;
  double device_timestamp = 0.0;  // s, the camera's clock
  double node_timestamp = 0.0;    // s, CLOCK_MONOTONIC of the node when the frame reached it
  bool host_estimate_valid = false;
  double host_timestamp = 0.0;  // s, node_timestamp on the host's clock (the node's estimate)
  BlobList blobs;
};

// A downscaled picture of one of a camera's frames and that frame's blobs (capture/picture.h).
struct PictureMessage {
  uint64_t session = 0;
  std::string camera;
  capture::EncodedPicture picture;  // jpeg: at most kMaxPictureBytes, starting with a JPEG SOI marker
};

std::vector<uint8_t> EncodeHello(const HelloMessage& m);
std::vector<uint8_t> EncodePong(const PongMessage& m);
std::vector<uint8_t> EncodeFrame(const FrameMessage& m);
std::vector<uint8_t> EncodeStatus(const NodeCameraStatus& m);
std::vector<uint8_t> EncodePicture(const PictureMessage& m);

// The type of a message with a valid header of this version; nullopt (and `error` says why) otherwise.
std::optional<MessageType> PeekMessageType(const uint8_t* data, size_t size, std::string* error = nullptr);

// Each returns false (with `error` naming the field or offset) for a malformed message.
bool DecodeHello(const uint8_t* data, size_t size, HelloMessage* out, std::string* error = nullptr);
bool DecodePong(const uint8_t* data, size_t size, PongMessage* out, std::string* error = nullptr);
bool DecodeFrame(const uint8_t* data, size_t size, FrameMessage* out, std::string* error = nullptr);
bool DecodeStatus(const uint8_t* data, size_t size, NodeCameraStatus* out, std::string* error = nullptr);
bool DecodePicture(const uint8_t* data, size_t size, PictureMessage* out, std::string* error = nullptr);

}  // namespace glint::nodes
