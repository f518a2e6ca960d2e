#include "live/natnet_protocol.h"

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include <gtest/gtest.h>

#include "core/error.h"

namespace glint::live::natnet {
namespace {

namespace fs = std::filesystem;

// The real Motive 2.1 packets of the python_natnet peer (../shared/peers/natnet/test_data).
fs::path TestData() { return fs::path(GLINT_PEERS_DIR) / "natnet" / "test_data"; }

std::vector<uint8_t> ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

#define SKIP_WITHOUT_PEER() \
  if (!fs::exists(TestData())) GTEST_SKIP() << "no NatNet peer at " << TestData() << " (GLINT_PEERS)"

// Decodes a packet and encodes what was decoded again.
std::vector<uint8_t> RoundTrip(const std::vector<uint8_t>& bytes) {
  const Packet p = ReadPacket(bytes.data(), bytes.size());
  switch (p.id) {
    case kConnect:
    case kDiscovery:
      return EncodeConnect(static_cast<MessageId>(p.id), DecodeConnect(p));
    case kServerInfo:
      return EncodeServerInfo(DecodeServerInfo(p));
    case kModelDef:
      return EncodeModelDefinitions(DecodeModelDefinitions(p));
    case kFrameOfData:
      return EncodeFrame(DecodeFrame(p));
    case kEchoRequest:
      return EncodeEchoRequest(DecodeEchoRequest(p));
    case kEchoResponse: {
      const auto [a, b] = DecodeEchoResponse(p);
      return EncodeEchoResponse(a, b);
    }
    case kRequestModelDef:
      return EncodeEmpty(kRequestModelDef);
    default:
      ADD_FAILURE() << "unexpected id " << p.id;
      return {};
  }
}

TEST(NatNetProtocol, EveryRealMotivePacketDecodesAndEncodesBackByteForByte) {
  SKIP_WITHOUT_PEER();
  int packets = 0;
  for (const auto& entry : fs::directory_iterator(TestData())) {
    if (entry.path().extension() != ".bin") continue;
    const std::vector<uint8_t> bytes = ReadBytes(entry.path());
    EXPECT_EQ(RoundTrip(bytes), bytes) << entry.path();
    ++packets;
  }
  EXPECT_EQ(packets, 9);
}

TEST(NatNetProtocol, ServerInfoAndModelsAreMotives) {
  SKIP_WITHOUT_PEER();
  const auto info_bytes = ReadBytes(TestData() / "serverinfo_packet_v3.bin");
  const ServerInfo info = DecodeServerInfo(ReadPacket(info_bytes.data(), info_bytes.size()));
  EXPECT_EQ(info.app_name, "Motive");
  EXPECT_EQ(info.app_version, (Version{2, 1, 0, 0}));
  EXPECT_EQ(info.natnet_version, (Version{3, 0, 0, 0}));
  EXPECT_EQ(info.clock_frequency, 3312787u);
  EXPECT_EQ(info.data_port, 1511);
  EXPECT_TRUE(info.multicast);
  EXPECT_EQ(info.multicast_address, (std::array<uint8_t, 4>{239, 255, 42, 99}));
  const auto model_bytes = ReadBytes(TestData() / "modeldef_packet_v3.bin");
  const auto models = DecodeModelDefinitions(ReadPacket(model_bytes.data(), model_bytes.size()));
  ASSERT_GE(models.size(), 1u);
  EXPECT_EQ(models[0].type, 1u);
  EXPECT_EQ(models[0].rigid_body.name, "RaceQuad");
  EXPECT_EQ(models[0].rigid_body.id, 2);
  EXPECT_EQ(models[0].rigid_body.markers.size(), 5u);
  const auto connect_bytes = ReadBytes(TestData() / "connect_packet_v3.bin");
  EXPECT_EQ(DecodeConnect(ReadPacket(connect_bytes.data(), connect_bytes.size())).client_name, "NatNetLib");
}

std::string Format(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string Format(const char* format, ...) {
  char line[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(line, sizeof(line), format, args);
  va_end(args);
  return line;
}

// The lines OptiTrack's SampleClient 3.0 prints for a frame, in its formats.
std::vector<std::string> SampleClientLines(const Frame& f, uint64_t clock_frequency) {
  const double hz = static_cast<double>(clock_frequency);
  std::vector<std::string> lines;
  lines.push_back(Format("FrameID : %u", f.frame_number));
  lines.push_back(Format("Timestamp : %3.2lf", f.timestamp));
  lines.push_back(Format("Software latency : %.2lf milliseconds", (f.transmit - f.data_received) / hz * 1e3));
  lines.push_back(Format("System latency : %.2lf milliseconds", (f.transmit - f.mid_exposure) / hz * 1e3));
  lines.push_back(Format("Other Markers [Count=%zu]", f.other_markers.size()));
  for (size_t i = 0; i < f.other_markers.size(); ++i) {
    const Vec3& m = f.other_markers[i];
    lines.push_back(Format("Other Marker %zu : %3.2f\t%3.2f\t%3.2f", i, m[0], m[1], m[2]));
  }
  lines.push_back(Format("Rigid Bodies [Count=%zu]", f.rigid_bodies.size()));
  for (const FrameRigidBody& b : f.rigid_bodies) {
    lines.push_back(Format(
        "Rigid Body [ID=%d  Error=%3.2f  Valid=%d]", b.id, b.mean_error, (b.flags & kBodyTrackingValid) ? 1 : 0));
    lines.push_back(Format("\t%3.2f\t%3.2f\t%3.2f\t%3.2f\t%3.2f\t%3.2f\t%3.2f",
                           b.position[0],
                           b.position[1],
                           b.position[2],
                           b.rotation[0],
                           b.rotation[1],
                           b.rotation[2],
                           b.rotation[3]));
  }
  lines.push_back(Format("Skeletons [Count=%zu]", f.skeletons.size()));
  lines.push_back(Format("Labeled Markers [Count=%zu]", f.labelled_markers.size()));
  for (const FrameLabelledMarker& m : f.labelled_markers) {
    lines.push_back(
        Format("Labeled Marker [ModelID=%d, MarkerID=%d, Occluded=%d, PCSolved=%d, ModelSolved=%d] "
               "[size=%3.2f] [pos=%3.2f,%3.2f,%3.2f]",
               m.model_id(),
               m.marker_id(),
               (m.flags & kMarkerOccluded) ? 1 : 0,
               (m.flags & kMarkerPointCloudSolved) ? 1 : 0,
               (m.flags & kMarkerModelSolved) ? 1 : 0,
               m.size,
               m.position[0],
               m.position[1],
               m.position[2]));
  }
  lines.push_back(Format("Force Plate [Count=%zu]", f.force_plates.size()));
  lines.push_back(Format("Device [Count=%zu]", f.devices.size()));
  return lines;
}

TEST(NatNetProtocol, TheRealFrameGivesWhatOptiTracksSampleClientPrinted) {
  SKIP_WITHOUT_PEER();
  const auto info_bytes = ReadBytes(TestData() / "serverinfo_packet_v3.bin");
  const ServerInfo info = DecodeServerInfo(ReadPacket(info_bytes.data(), info_bytes.size()));
  const auto bytes = ReadBytes(TestData() / "mocapframe_packet_v3.bin");
  const Frame f = DecodeFrame(ReadPacket(bytes.data(), bytes.size()));
  // SampleClient's block for this frame: from its FrameID line to the next one.
  std::ifstream in(TestData() / "raw" / "SampleClient_output.txt");
  std::vector<std::string> block;
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.rfind("FrameID : ", 0) == 0) inside = line == "FrameID : " + std::to_string(f.frame_number);
    if (inside) block.push_back(line);
  }
  ASSERT_GT(block.size(), 10u) << "frame " << f.frame_number << " is not in SampleClient_output.txt";
  const std::vector<std::string> ours = SampleClientLines(f, info.clock_frequency);
  size_t from = 0;
  for (const std::string& line : ours) {  // every line, in SampleClient's order
    auto it = std::find(block.begin() + from, block.end(), line);
    ASSERT_NE(it, block.end()) << "SampleClient did not print: \"" << line << "\"";
    from = it - block.begin() + 1;
  }
  EXPECT_EQ(f.rigid_bodies.size(), 1u);
  EXPECT_EQ(f.labelled_markers.size(), 6u);
}

TEST(NatNetProtocol, TheOccludedFrameFlagsItsOccludedMarker) {
  SKIP_WITHOUT_PEER();
  const auto bytes = ReadBytes(TestData() / "mocapframe_packet_occluded_v3.bin");
  const Frame f = DecodeFrame(ReadPacket(bytes.data(), bytes.size()));
  EXPECT_EQ(f.frame_number, 269007u);
  EXPECT_EQ(f.marker_sets.size(), 2u);
  int occluded = 0;
  for (const auto& m : f.labelled_markers) occluded += (m.flags & kMarkerOccluded) ? 1 : 0;
  EXPECT_EQ(occluded, 1);
}

TEST(NatNetProtocol, MalformedPacketsAreClearErrors) {
  const uint8_t tiny[3] = {7, 0, 0};
  EXPECT_THROW(ReadPacket(tiny, sizeof(tiny)), Error);
  const uint8_t lying[6] = {7, 0, 200, 0, 1, 2};
  try {
    ReadPacket(lying, sizeof(lying));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("header says 200 payload bytes, the datagram has 2"), std::string::npos);
  }
  // A frame whose marker count cannot fit.
  Frame f;
  f.labelled_markers.resize(2);
  std::vector<uint8_t> bytes = EncodeFrame(f);
  Packet p = ReadPacket(bytes.data(), bytes.size());
  EXPECT_EQ(DecodeFrame(p).labelled_markers.size(), 2u);
  const size_t count_at = 4 + 4 + 4 + 4 + 4 + 4;  // frame, sets, others, bodies, skeletons
  bytes[count_at] = 0xFF;
  bytes[count_at + 1] = 0xFF;
  p = ReadPacket(bytes.data(), bytes.size());
  try {
    DecodeFrame(p);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("labelled markers that cannot fit"), std::string::npos) << e.what();
  }
  bytes.resize(bytes.size() - 3);
  bytes[2] = static_cast<uint8_t>(bytes.size() - 4);
  bytes[3] = 0;
  EXPECT_THROW(DecodeFrame(ReadPacket(bytes.data(), bytes.size())), Error);
}

}  // namespace
}  // namespace glint::live::natnet
