// Writes seed inputs for the network harnesses, made by Glint's own encoders (the harnesses' input
// layouts: see each fuzz_*.cc), into OUTDIR/<harness>/: real frames and requests, so that the fuzzers
// start from messages that pass the first checks instead of from random bytes.
//   fuzz_seeds OUTDIR

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "live/natnet_protocol.h"
#include "live/stream_osc.h"
#include "live/stream_socket.h"
#include "live/stream_synthetic.h"
#include "live/stream_udp_packet.h"
#include "live/vrpn_protocol.h"
#include "nodes/node_protocol.h"

namespace live = glint::live;
namespace fs = std::filesystem;
using Bytes = std::vector<uint8_t>;

namespace {

void Write(const fs::path& dir, const std::string& name, const Bytes& bytes) {
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

// Appends a datagram with its 2-byte little-endian size, as the datagram harnesses read them.
void AppendSized(Bytes* out, const uint8_t* data, size_t size) {
  out->push_back(static_cast<uint8_t>(size & 0xff));
  out->push_back(static_cast<uint8_t>((size >> 8) & 0x7f));
  out->insert(out->end(), data, data + size);
}
void AppendSized(Bytes* out, const Bytes& datagram) { AppendSized(out, datagram.data(), datagram.size()); }

live::LiveFrame Frame(int markers, int bodies, int64_t index) {
  live::SyntheticLiveFrameOptions o;
  o.markers = markers;
  o.bodies = bodies;
  o.frame_index = index;
  return live::SyntheticLiveFrame(o, static_cast<uint64_t>(index) + 7);
}

void OscSeeds(const fs::path& dir) {
  for (int dialect = 0; dialect < 2; ++dialect) {
    for (int markers : {0, 3, 40}) {
      Bytes seed{static_cast<uint8_t>(dialect)};
      live::DatagramBatch batch;
      live::EncodeOscFrame(Frame(markers, 2, markers),
                           dialect ? live::OscDialect::kNatNetOsc : live::OscDialect::kGlint,
                           1.0,
                           1400,
                           &batch);
      for (size_t i = 0; i < batch.count(); ++i) AppendSized(&seed, batch.data(i), batch.size(i));
      Write(dir, "osc-" + std::to_string(dialect) + "-" + std::to_string(markers), seed);
    }
  }
}

void UdpSeeds(const fs::path& dir) {
  for (int markers : {0, 5, 200}) {
    Bytes seed;
    for (uint32_t sequence = 1; sequence <= 2; ++sequence) {
      live::DatagramBatch batch;
      live::EncodeUdpFrame(Frame(markers, 2, sequence), sequence, 1.0, live::kUdpMinDatagramBytes, &batch);
      for (size_t i = 0; i < batch.count(); ++i) AppendSized(&seed, batch.data(i), batch.size(i));
    }
    Write(dir, "udp-" + std::to_string(markers), seed);
  }
}

live::natnet::Frame NatNetFrame() {
  live::natnet::Frame f;
  f.frame_number = 42;
  f.rigid_bodies.push_back({1, {0.1f, 0.2f, 1.0f}, {0, 0, 0, 1}, 0.0005f, live::natnet::kBodyTrackingValid});
  f.labelled_markers.push_back({7, {0.5f, 0.5f, 1.5f}, 0.014f, live::natnet::kMarkerPointCloudSolved, 0.0002f});
  f.labelled_markers.push_back({8, {0.6f, 0.5f, 1.5f}, 0.014f, live::natnet::kMarkerOccluded, 0.0f});
  f.timestamp = 12.5;
  f.mid_exposure = f.data_received = f.transmit = 12500000000ull;
  return f;
}

void NatNetSeeds(const fs::path& dir, const fs::path& server_dir) {
  namespace nn = live::natnet;
  live::natnet::ConnectRequest connect;
  connect.client_name = "seed";
  const Bytes packets[] = {nn::EncodeConnect(nn::kConnect, connect),
                           nn::EncodeServerInfo({}),
                           nn::EncodeFrame(NatNetFrame()),
                           nn::EncodeEchoRequest(5),
                           nn::EncodeEchoResponse(5, 6),
                           nn::EncodeString(nn::kRequest, "Bitstream,3.0"),
                           nn::EncodeEmpty(nn::kRequestModelDef)};
  for (size_t i = 0; i < std::size(packets); ++i) Write(dir, "natnet-" + std::to_string(i), packets[i]);
  // The requests a client sends, in a session's order.
  Bytes session;
  for (const Bytes& p : {nn::EncodeConnect(nn::kConnect, connect),
                         nn::EncodeString(nn::kRequest, "Bitstream,3.0"),
                         nn::EncodeString(nn::kRequest, "FrameRate"),
                         nn::EncodeEmpty(nn::kRequestModelDef),
                         nn::EncodeEmpty(nn::kRequestFrameOfData),
                         nn::EncodeEmpty(nn::kKeepAlive),
                         nn::EncodeEmpty(nn::kDisconnect)}) {
    AppendSized(&session, p);
  }
  Write(server_dir, "session", session);
}

void VrpnSeeds(const fs::path& dir) {
  namespace v = live::vrpn;
  Bytes seed{0};  // first byte even: the harness sends the cookie
  v::AppendDescription(&seed, {}, v::kTypeDescription, 0, v::kPingType);
  v::AppendDescription(&seed, {}, v::kSenderDescription, 0, "markers");
  v::AppendMessage(&seed, {}, 0, 0, 1, nullptr, 0);  // a ping from "markers"
  v::AppendMessage(&seed, {}, 50000, v::kUdpDescription, 2, reinterpret_cast<const uint8_t*>("127.0.0.1"), 10);
  Write(dir, "session", seed);
  Bytes own{1};
  const auto cookie = v::Cookie();
  own.insert(own.end(), cookie.begin(), cookie.end());
  own.insert(own.end(), seed.begin() + 1, seed.end());
  Write(dir, "own-cookie", own);
}

// One message of each type of the capture nodes' protocol (version 4), with PTP and picture fields
// set, and a control of each kind (the detector's with a mask).
void NodeSeeds(const fs::path& dir) {
  namespace n = glint::nodes;
  n::HelloMessage hello;
  hello.token = "seed";
  hello.camera = "cam3";
  hello.clock = {true, 1.5, 1e-6, 100.0, 2e-5};
  hello.start_at = 12.5;
  hello.picture_rate = 15;
  hello.picture_width = 320;
  hello.host_realtime = 1.7e9;
  n::FrameMessage frame;
  frame.status.camera = "cam3";
  frame.frame_id = 42;
  for (int i = 0; i < 3; ++i) {
    glint::Blob2D b;
    b.x = 10.5 + i;
    b.y = 20.25;
    b.area = 9;
    frame.blobs.blobs.push_back(b);
  }
  n::NodeCameraStatus status = frame.status;
  status.ptp_state = 1;
  status.ptp_offset = 1000.123;
  status.ptp_uncertainty = 2e-6;
  n::PictureMessage picture;
  picture.camera = "cam3";
  picture.picture.width = 640;
  picture.picture.height = 512;
  picture.picture.scale = 0.5;
  picture.picture.jpeg = {0xff, 0xd8, 0xff, 0xd9};
  picture.picture.blobs = frame.blobs;
  Write(dir, "hello", n::EncodeHello(hello));
  Write(dir, "pong", n::EncodePong({7, 1, 2.0, 3.0, 3.5}));
  Write(dir, "frame", n::EncodeFrame(frame));
  Write(dir, "status", n::EncodeStatus(status));
  Write(dir, "picture", n::EncodePicture(picture));
  n::ControlMessage control;
  control.token = "seed";
  control.camera = "cam3";
  control.request = 1;
  control.kind = n::ControlKind::kRecord;
  control.record_on = true;
  control.take = "take001";
  Write(dir, "control-record", n::EncodeControl(control));
  control.kind = n::ControlKind::kDevice;
  control.value = 120.0;
  Write(dir, "control-device", n::EncodeControl(control));
  control.kind = n::ControlKind::kDetector;
  control.threshold = 150;
  glint::Image8 mask;
  mask.width = 8;
  mask.height = 4;
  mask.pixels.assign(32, 0);
  mask.pixels[9] = mask.pixels[10] = 255;
  control.mask = n::RunLengthMask::FromImage(mask);
  Write(dir, "control-detector", n::EncodeControl(control));
  n::ReplyMessage reply;
  reply.session = 7;
  reply.camera = "cam3";
  reply.request = 1;
  reply.ok = true;
  reply.recording = true;
  reply.frames = 90;
  reply.text = "/srv/takes/take001";
  Write(dir, "reply", n::EncodeReply(reply));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_seeds OUTDIR\n");
    return 1;
  }
  const fs::path out = argv[1];
  OscSeeds(out / "fuzz_osc");
  UdpSeeds(out / "fuzz_udp_packet");
  NatNetSeeds(out / "fuzz_natnet", out / "fuzz_natnet_server");
  VrpnSeeds(out / "fuzz_vrpn_server");
  NodeSeeds(out / "fuzz_node_messages");
  return 0;
}
