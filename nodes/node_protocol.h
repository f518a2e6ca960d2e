#pragma once
// The messages between a capture node (glint node) and the host that reconstructs, version 4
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
//   kControl  host -> node: a request about one camera (recording on the node's disk, a device
//             control, the detector's threshold and mask), with the token like a hello
//   kReply    node -> host: the answer to a control (what was applied, or why not)
//
// Blobs are 16 bytes each: x and y in 1/256 pixel (unsigned 24 bit, offset by 0.5 px, so
// -0.5 <= x < 65535.5), area and peak clamped to 16 bits, the intensity sum as a float32, roundness
// in 1/255 and the flags' low byte. Decoders refuse anything short, long, of another version, with
// non-finite numbers or impossible counts; they never throw.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "capture/camera_controls.h"
#include "capture/camera_source.h"
#include "core/blob.h"
#include "core/image.h"

namespace glint::nodes {

// 2: hello carries the replays' start instant; 3: pictures, PTP; 4: control requests and replies
constexpr uint8_t kProtocolVersion = 4;
constexpr int kMaxPictureBytes = 1 << 20;  // a picture's JPEG
constexpr double kMaxPictureRate = 30.0;   // Hz, pictures per camera a hello may ask for
constexpr int kMaxBlobsPerMessage = 8192;  // a frame with more blobs is cut (cap_hit set)
constexpr size_t kMaxNameBytes = 255;      // camera names and tokens
constexpr size_t kMaxTextBytes = 4096;     // a reply's text (an error, a folder)
constexpr int kMaxMaskSide = 8192;         // px, a detector mask's width and height

enum class MessageType : uint8_t {
  kHello = 1,
  kPong = 2,
  kFrame = 3,
  kStatus = 4,
  kPicture = 5,
  kControl = 6,
  kReply = 7
};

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

// A static-reflection mask (255 = masked, 0 = not) as run lengths: `runs` alternate unmasked and
// masked pixels in row order from an unmasked run (which may be empty) and add up to width x height;
// 0 x 0 without runs: no mask. Kept as runs in the message, so that a short message never makes a
// large image before the node has checked who sent it and the camera's size.
struct RunLengthMask {
  int width = 0, height = 0;
  std::vector<uint32_t> runs;

  static RunLengthMask FromImage(const Image8& mask);
  Image8 ToImage() const;
  bool empty() const { return runs.empty(); }
};

// What a control asks of one of the node's cameras.
enum class ControlKind : uint8_t {
  kRecord = 1,    // start (record_on) or stop recording raw frames into the node's record root / take
  kDevice = 2,    // set a device control (capture/camera_controls.h) to `value`, in the node source's units
  kDetector = 3,  // the blob detector's threshold and static-reflection mask
};

// Host -> node: a request about `camera`, answered by a ReplyMessage with the same `request`. The
// host sends it again (same request) until it is answered, so a node applies each request once per
// (connection, request) and answers repeats with the same reply.
struct ControlMessage {
  std::string token;     // as in HelloMessage
  std::string camera;    // the camera it is about
  uint32_t request = 0;  // the host's counter (nonzero)
  ControlKind kind = ControlKind::kRecord;
  // kRecord: on or off, and the take: a folder name (no '/', not "." or "..", at most 255 bytes)
  // under the node's record root (glint node --record-to); a host never names a path on the node.
  bool record_on = false;
  std::string take;
  // kDevice
  capture::CameraControl control = capture::CameraControl::kExposure;
  double value = 0.0;
  // kDetector: threshold 1..65535 and the mask, of the camera's size (empty: none); on the wire
  // u16 width, u16 height, u32 number of runs, u32 each run.
  int threshold = 0;
  RunLengthMask mask;
};

// Node -> host: the answer to a ControlMessage.
struct ReplyMessage {
  uint64_t session = 0;  // the node's
  std::string camera;
  uint32_t request = 0;  // the control's
  ControlKind kind = ControlKind::kRecord;
  bool ok = false;
  std::string text;             // !ok: why (naming the camera and the cause); kRecord: the node's folder
  bool recording = false;       // kRecord: the camera is being recorded now
  int64_t frames = 0;           // kRecord: frames of this camera recorded into the take so far (>= 0)
  double value = 0.0;           // kDevice: what the device reads back; kDetector: the threshold applied
  double min = 0.0, max = 0.0;  // kDevice: the device's range; kDetector: min = masked pixels
};

std::vector<uint8_t> EncodeHello(const HelloMessage& m);
std::vector<uint8_t> EncodePong(const PongMessage& m);
std::vector<uint8_t> EncodeFrame(const FrameMessage& m);
std::vector<uint8_t> EncodeStatus(const NodeCameraStatus& m);
std::vector<uint8_t> EncodePicture(const PictureMessage& m);
std::vector<uint8_t> EncodeControl(const ControlMessage& m);
std::vector<uint8_t> EncodeReply(const ReplyMessage& m);

// The type of a message with a valid header of this version; nullopt (and `error` says why) otherwise.
std::optional<MessageType> PeekMessageType(const uint8_t* data, size_t size, std::string* error = nullptr);

// Each returns false (with `error` naming the field or offset) for a malformed message.
bool DecodeHello(const uint8_t* data, size_t size, HelloMessage* out, std::string* error = nullptr);
bool DecodePong(const uint8_t* data, size_t size, PongMessage* out, std::string* error = nullptr);
bool DecodeFrame(const uint8_t* data, size_t size, FrameMessage* out, std::string* error = nullptr);
bool DecodeStatus(const uint8_t* data, size_t size, NodeCameraStatus* out, std::string* error = nullptr);
bool DecodePicture(const uint8_t* data, size_t size, PictureMessage* out, std::string* error = nullptr);
bool DecodeControl(const uint8_t* data, size_t size, ControlMessage* out, std::string* error = nullptr);
bool DecodeReply(const uint8_t* data, size_t size, ReplyMessage* out, std::string* error = nullptr);

// A take name a host may ask a node to record into: empty if it is one, else why not.
std::string CheckTakeName(const std::string& take);

}  // namespace glint::nodes
