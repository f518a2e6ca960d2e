#pragma once
// The NatNet 3.0 wire format (OptiTrack's protocol, as Motive 2.x serves it; layouts as in the NatNet
// SDK 3.0 documentation and python_natnet's protocol modules), little-endian, written from the protocol
// for Glint's NatNet server (live/stream_natnet.h) and checked byte for byte against packets captured
// from Motive 2.1 (tests/live/natnet_protocol_test.cc):
//
//   packet      = uint16 message id, uint16 payload size, payload (one UDP datagram)
//   connect / discovery (ids 0, 14) = 256-byte NUL-padded client name, two 4-byte NatNet versions
//   server info (1) = 256-byte app name, app version, NatNet version, uint64 clock frequency (Hz),
//                 uint16 data port, uint8 multicast, 4-byte multicast address
//   request / response (2, 3) = a NUL-terminated command ("Bitstream,3.0") / its answer
//   model definitions (5) = uint32 count, then per model uint32 type (0 marker set, 1 rigid body) and
//                 the model: a marker set's name and marker names; a rigid body's name, int32 id,
//                 int32 parent id, float32 x3 offset, uint32 marker count, float32 x3 positions and
//                 int32 active labels
//   frame of mocap data (7) = uint32 frame number; marker sets (name, points); "other" markers;
//                 rigid bodies (int32 id, float32 x3 position, float32 x4 quaternion x y z w, float32
//                 mean error, int16 flags: bit 0 tracking valid); skeletons (id, rigid bodies);
//                 labelled markers (uint32 id = model id << 16 | marker id, float32 x3, float32 size,
//                 int16 flags: occluded 1, point-cloud solved 2, model solved 4, has model 8, unlabelled
//                 16, active 32; float32 residual); force plates and devices (id, channels of float32
//                 samples); uint32 timecode and subframe; float64 timestamp (s); uint64 camera
//                 mid-exposure, camera data received and transmit times (clock ticks); int16 flags
//                 (bit 0 recording, bit 1 tracked models changed); uint32 0
//   echo request (12) = uint64 client time; echo response (13) = that, uint64 server time (ticks)

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace glint::live::natnet {

enum MessageId : uint16_t {
  kConnect = 0,
  kServerInfo = 1,
  kRequest = 2,
  kResponse = 3,
  kRequestModelDef = 4,
  kModelDef = 5,
  kRequestFrameOfData = 6,
  kFrameOfData = 7,
  kMessageString = 8,
  kDisconnect = 9,
  kKeepAlive = 10,
  kDisconnectByTimeout = 11,
  kEchoRequest = 12,
  kEchoResponse = 13,
  kDiscovery = 14,
  kUnrecognizedRequest = 0x100,
};

inline constexpr size_t kHeaderBytes = 4;
inline constexpr size_t kNameFieldBytes = 256;    // fixed name fields of connect and server info
inline constexpr size_t kMaxPacketBytes = 65507;  // one IPv4 UDP datagram
inline constexpr size_t kMaxPayloadBytes = kMaxPacketBytes - kHeaderBytes;

inline constexpr int16_t kMarkerOccluded = 0x01;
inline constexpr int16_t kMarkerPointCloudSolved = 0x02;
inline constexpr int16_t kMarkerModelSolved = 0x04;
inline constexpr int16_t kMarkerHasModel = 0x08;
inline constexpr int16_t kMarkerUnlabelled = 0x10;
inline constexpr int16_t kMarkerActive = 0x20;
inline constexpr int16_t kBodyTrackingValid = 0x01;
inline constexpr int16_t kFrameRecording = 0x01;
inline constexpr int16_t kFrameModelsChanged = 0x02;

using Version = std::array<uint8_t, 4>;  // major, minor, build, revision
using Vec3 = std::array<float, 3>;

// A fixed 256-byte name field: the name up to its NUL, and what follows the NUL (Motive leaves bytes
// of its own there; kept so that a decoded packet encodes back identical; empty: zeros).
struct NameField {
  std::string name;
  std::string after_nul;
};

struct ConnectRequest {  // connect and discovery
  std::string client_name;
  std::string client_name_padding;  // NameField::after_nul
  Version version1{3, 0, 0, 0};
  Version version2{3, 0, 0, 0};
};

struct ServerInfo {
  std::string app_name;
  std::string app_name_padding;  // NameField::after_nul
  Version app_version{};
  Version natnet_version{3, 0, 0, 0};
  uint64_t clock_frequency = 0;  // ticks per second of the frame and echo times
  uint16_t data_port = 1511;
  bool multicast = true;
  std::array<uint8_t, 4> multicast_address{239, 255, 42, 99};
};

struct MarkerSetModel {
  std::string name;
  std::vector<std::string> marker_names;
};

struct RigidBodyModel {
  std::string name;
  int32_t id = 0;
  int32_t parent_id = -1;
  Vec3 offset{};
  std::vector<Vec3> markers;           // in the body frame
  std::vector<int32_t> active_labels;  // one per marker, 0 for passive markers
};

// A model definition: a marker set (type 0) or a rigid body (type 1); other types are not decoded.
struct Model {
  uint32_t type = 1;
  MarkerSetModel marker_set;
  RigidBodyModel rigid_body;
};

struct FrameMarkerSet {
  std::string name;
  std::vector<Vec3> markers;
};

struct FrameRigidBody {
  int32_t id = 0;
  Vec3 position{};
  std::array<float, 4> rotation{0, 0, 0, 1};  // x y z w
  float mean_error = 0.0f;                    // m
  int16_t flags = 0;
};

struct FrameSkeleton {
  int32_t id = 0;
  std::vector<FrameRigidBody> bodies;
};

struct FrameLabelledMarker {
  uint32_t id = 0;  // model id << 16 | marker id
  Vec3 position{};
  float size = 0.0f;  // m
  int16_t flags = 0;
  float residual = 0.0f;  // m
  int model_id() const { return static_cast<int>(id >> 16); }
  int marker_id() const { return static_cast<int>(id & 0xFFFF); }
};

struct FrameDevice {  // force plates and devices
  int32_t id = 0;
  std::vector<std::vector<float>> channels;
};

struct Frame {
  uint32_t frame_number = 0;
  std::vector<FrameMarkerSet> marker_sets;
  std::vector<Vec3> other_markers;
  std::vector<FrameRigidBody> rigid_bodies;
  std::vector<FrameSkeleton> skeletons;
  std::vector<FrameLabelledMarker> labelled_markers;
  std::vector<FrameDevice> force_plates;
  std::vector<FrameDevice> devices;
  uint32_t timecode = 0;
  uint32_t timecode_subframe = 0;
  double timestamp = 0.0;                                      // s
  uint64_t mid_exposure = 0, data_received = 0, transmit = 0;  // ticks
  int16_t flags = 0;
  uint32_t end_of_data = 0;  // the last word, 0 in every packet seen
};

// Packets. Each Encode* returns the whole packet (header and payload).
std::vector<uint8_t> EncodeConnect(MessageId id, const ConnectRequest& request);  // kConnect or kDiscovery
std::vector<uint8_t> EncodeServerInfo(const ServerInfo& info);
std::vector<uint8_t> EncodeModelDefinitions(const std::vector<Model>& models);
std::vector<uint8_t> EncodeFrame(const Frame& frame);
std::vector<uint8_t> EncodeEchoRequest(uint64_t client_time);
std::vector<uint8_t> EncodeEchoResponse(uint64_t client_time, uint64_t server_time);
std::vector<uint8_t> EncodeString(MessageId id, const std::string& text);  // request, response, message
std::vector<uint8_t> EncodeEmpty(MessageId id);         // request model definitions, keep-alive, unrecognized
std::vector<uint8_t> EncodeResponseCode(int32_t code);  // a command's numeric answer (0: done)
std::vector<uint8_t> EncodeResponseFloat(float value);

// A packet's id and payload. Throws glint::Error when the datagram is shorter than a header or its size
// field disagrees with the datagram ("header says 200 payload bytes, the datagram has 12").
struct Packet {
  uint16_t id = 0;
  const uint8_t* payload = nullptr;
  size_t size = 0;
};
Packet ReadPacket(const uint8_t* data, size_t size);

// Payload decoders; each throws glint::Error naming the message, the byte offset and what was expected
// when the payload is short, has bytes left over, or has counts that cannot fit.
ConnectRequest DecodeConnect(const Packet& packet);
ServerInfo DecodeServerInfo(const Packet& packet);
std::vector<Model> DecodeModelDefinitions(const Packet& packet);
Frame DecodeFrame(const Packet& packet);
uint64_t DecodeEchoRequest(const Packet& packet);
std::pair<uint64_t, uint64_t> DecodeEchoResponse(const Packet& packet);
std::string DecodeString(const Packet& packet);  // up to the first NUL (or the end)

}  // namespace glint::live::natnet
