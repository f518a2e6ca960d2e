#include "nodes/node_protocol.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace glint::nodes {
namespace {

FrameMessage MakeFrame(int blobs, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> px(-0.5, 1279.4);
  FrameMessage m;
  m.status.session = 0x1234567890abcdefULL;
  m.status.camera = "cam3";
  m.status.state = capture::SourceState::kStreaming;
  m.status.source_dropped = 2;
  m.status.node_dropped = 5;
  m.status.rejected = 1;
  m.frame_id = 123456789012LL;
  m.device_timestamp = 1234.5678;
  m.node_timestamp = 99.125;
  m.host_estimate_valid = true;
  m.host_timestamp = 42.0625;
  for (int i = 0; i < blobs; ++i) {
    Blob2D b;
    b.x = px(rng);
    b.y = px(rng);
    b.area = 12 + i;
    b.peak = 200;
    b.sum = 1500.25;
    b.roundness = 0.8;
    b.flags = Blob2D::kSaturated | Blob2D::kRefined;
    m.blobs.blobs.push_back(b);
  }
  return m;
}

TEST(NodeProtocol, FrameRoundTripKeepsEverythingToTheEncodingsResolution) {
  const FrameMessage in = MakeFrame(50, 1);
  const std::vector<uint8_t> bytes = EncodeFrame(in);
  EXPECT_EQ(bytes.size(), 4u + 8 + 1 + 4 + 1 + 12 + 8 + 8 + 8 + 1 + 8 + 1 + 2 + 50 * 16);
  FrameMessage out;
  std::string error;
  ASSERT_TRUE(DecodeFrame(bytes.data(), bytes.size(), &out, &error)) << error;
  EXPECT_EQ(out.status.session, in.status.session);
  EXPECT_EQ(out.status.camera, "cam3");
  EXPECT_EQ(out.status.state, capture::SourceState::kStreaming);
  EXPECT_EQ(out.status.source_dropped, 2u);
  EXPECT_EQ(out.status.node_dropped, 5u);
  EXPECT_EQ(out.status.rejected, 1u);
  EXPECT_EQ(out.frame_id, in.frame_id);
  EXPECT_EQ(out.device_timestamp, in.device_timestamp);
  EXPECT_EQ(out.node_timestamp, in.node_timestamp);
  EXPECT_TRUE(out.host_estimate_valid);
  EXPECT_EQ(out.host_timestamp, in.host_timestamp);
  ASSERT_EQ(out.blobs.blobs.size(), 50u);
  EXPECT_FALSE(out.blobs.cap_hit);
  for (size_t i = 0; i < 50; ++i) {
    const Blob2D& a = in.blobs.blobs[i];
    const Blob2D& b = out.blobs.blobs[i];
    EXPECT_LE(std::abs(a.x - b.x), 1.0 / 512 + 1e-12);  // half of 1/256 px
    EXPECT_LE(std::abs(a.y - b.y), 1.0 / 512 + 1e-12);
    EXPECT_EQ(b.area, a.area);
    EXPECT_EQ(b.peak, a.peak);
    EXPECT_FLOAT_EQ(static_cast<float>(b.sum), static_cast<float>(a.sum));
    EXPECT_NEAR(b.roundness, a.roundness, 1.0 / 510);
    EXPECT_EQ(b.flags, a.flags);
  }
}

TEST(NodeProtocol, BlobsAtTheEncodingsLimitsAreClamped) {
  FrameMessage in = MakeFrame(0, 2);
  Blob2D b;
  b.x = -0.5;
  b.y = 65535.49;
  b.area = 1e9;  // clamped to 16 bits
  b.peak = -4;
  in.blobs.blobs.push_back(b);
  const auto bytes = EncodeFrame(in);
  FrameMessage out;
  ASSERT_TRUE(DecodeFrame(bytes.data(), bytes.size(), &out));
  EXPECT_EQ(out.blobs.blobs[0].x, -0.5);
  EXPECT_NEAR(out.blobs.blobs[0].y, 65535.49, 1.0 / 256);
  EXPECT_EQ(out.blobs.blobs[0].area, 65535.0);
  EXPECT_EQ(out.blobs.blobs[0].peak, 0.0);
}

TEST(NodeProtocol, HelloPongAndStatusRoundTrip) {
  HelloMessage h;
  h.token = "s3cret";
  h.camera = "cam4";
  h.sequence = 77;
  h.host_send = 1000.000123;
  h.clock = {true, -3.25, 2e-6, 500.0, 4e-5};
  h.start_at = 1001.5;
  const auto hb = EncodeHello(h);
  HelloMessage h2;
  ASSERT_TRUE(DecodeHello(hb.data(), hb.size(), &h2));
  EXPECT_EQ(h2.token, h.token);
  EXPECT_EQ(h2.camera, h.camera);
  EXPECT_EQ(h2.sequence, 77u);
  EXPECT_EQ(h2.host_send, h.host_send);
  EXPECT_TRUE(h2.clock.valid);
  EXPECT_EQ(h2.clock.offset, -3.25);
  EXPECT_EQ(h2.clock.drift, 2e-6);
  EXPECT_EQ(h2.clock.uncertainty, 4e-5);
  EXPECT_DOUBLE_EQ(h2.clock.ToHost(503.25), 503.25 + 3.25 - 2e-6 * 3.25);
  EXPECT_NEAR(h2.clock.ToHost(h2.clock.ToNode(1001.5)), 1001.5, 1e-9);
  EXPECT_EQ(h2.start_at, 1001.5);
  EXPECT_EQ(h2.picture_rate, 0.0);
  EXPECT_EQ(h2.host_realtime, 0.0);
  auto pictures = h;
  pictures.picture_rate = 12.5;
  pictures.picture_width = 320;
  pictures.host_realtime = 1.7e9 + 0.25;
  const auto pib = EncodeHello(pictures);
  ASSERT_TRUE(DecodeHello(pib.data(), pib.size(), &h2));
  EXPECT_EQ(h2.picture_rate, 12.5);
  EXPECT_EQ(h2.picture_width, 320);
  EXPECT_EQ(h2.host_realtime, 1.7e9 + 0.25);
  std::string error;
  pictures.picture_rate = 31.0;
  const auto fast = EncodeHello(pictures);
  EXPECT_FALSE(DecodeHello(fast.data(), fast.size(), &h2, &error));
  EXPECT_NE(error.find("picture_rate"), std::string::npos) << error;
  pictures.picture_rate = 10.0;
  pictures.picture_width = 8;
  const auto narrow = EncodeHello(pictures);
  EXPECT_FALSE(DecodeHello(narrow.data(), narrow.size(), &h2, &error));
  EXPECT_NE(error.find("picture_width"), std::string::npos) << error;
  auto negative = h;
  negative.start_at = -1.0;
  const auto nb = EncodeHello(negative);
  std::string why;
  EXPECT_FALSE(DecodeHello(nb.data(), nb.size(), &h2, &why));
  EXPECT_NE(why.find("start_at"), std::string::npos) << why;

  PongMessage p{42, 77, 1000.000123, 2000.5, 2000.5001};
  const auto pb = EncodePong(p);
  PongMessage p2;
  ASSERT_TRUE(DecodePong(pb.data(), pb.size(), &p2));
  EXPECT_EQ(p2.session, 42u);
  EXPECT_EQ(p2.node_send, p.node_send);

  NodeCameraStatus s;
  s.session = 9;
  s.camera = "cam3";
  s.state = capture::SourceState::kEnded;
  s.ptp_state = 2;
  s.ptp_offset = 1000.000123;
  s.ptp_uncertainty = 2e-6;
  const auto sb = EncodeStatus(s);
  NodeCameraStatus s2;
  ASSERT_TRUE(DecodeStatus(sb.data(), sb.size(), &s2));
  EXPECT_EQ(s2.state, capture::SourceState::kEnded);
  EXPECT_EQ(s2.ptp_state, 2);
  EXPECT_EQ(s2.ptp_offset, 1000.000123);
  EXPECT_EQ(s2.ptp_uncertainty, 2e-6);
  auto bad_ptp = sb;
  bad_ptp[sb.size() - 17] = 3;
  EXPECT_FALSE(DecodeStatus(bad_ptp.data(), bad_ptp.size(), &s2, &why));
  EXPECT_NE(why.find("ptp_state"), std::string::npos) << why;
  EXPECT_EQ(*PeekMessageType(sb.data(), sb.size()), MessageType::kStatus);
}

TEST(NodeProtocol, EveryTruncationAndEveryExtraByteIsRefused) {
  const auto bytes = EncodeFrame(MakeFrame(3, 3));
  FrameMessage out;
  for (size_t n = 0; n < bytes.size(); ++n) {
    std::string error;
    EXPECT_FALSE(DecodeFrame(bytes.data(), n, &out, &error)) << n;
    EXPECT_FALSE(error.empty());
  }
  auto longer = bytes;
  longer.push_back(0);
  std::string error;
  EXPECT_FALSE(DecodeFrame(longer.data(), longer.size(), &out, &error));
  EXPECT_NE(error.find("48 bytes, 49 follow"), std::string::npos) << error;
  auto status = EncodeStatus(NodeCameraStatus{});
  status.push_back(7);
  NodeCameraStatus s;
  EXPECT_FALSE(DecodeStatus(status.data(), status.size(), &s, &error));
  EXPECT_NE(error.find("1 bytes after the message"), std::string::npos) << error;
}

TEST(NodeProtocol, ForeignVersionsTypesAndNumbersAreRefusedNamingTheField) {
  auto bytes = EncodeFrame(MakeFrame(1, 4));
  std::string error;
  FrameMessage out;
  auto v1 = bytes;
  v1[2] = 1;
  EXPECT_FALSE(DecodeFrame(v1.data(), v1.size(), &out, &error));
  EXPECT_NE(error.find("version 1"), std::string::npos) << error;
  auto foreign = bytes;
  foreign[0] = 'X';
  EXPECT_FALSE(PeekMessageType(foreign.data(), foreign.size(), &error));
  EXPECT_NE(error.find("magic"), std::string::npos) << error;
  // A pong is not a frame.
  const auto pong = EncodePong(PongMessage{});
  EXPECT_FALSE(DecodeFrame(pong.data(), pong.size(), &out, &error));
  // A NaN timestamp: the device timestamp sits after session (8), camera (1 + 4), state, 3 counters, id.
  FrameMessage nan = MakeFrame(0, 5);
  nan.device_timestamp = std::numeric_limits<double>::quiet_NaN();
  const auto nb = EncodeFrame(nan);
  EXPECT_FALSE(DecodeFrame(nb.data(), nb.size(), &out, &error));
  EXPECT_NE(error.find("device_timestamp"), std::string::npos) << error;
  // A blob count that the bytes do not hold.
  auto count = bytes;
  count[count.size() - 16 - 2] = 3;
  EXPECT_FALSE(DecodeFrame(count.data(), count.size(), &out, &error));
  EXPECT_NE(error.find("blobs"), std::string::npos) << error;
}

PictureMessage MakePicture() {
  PictureMessage m;
  m.session = 77;
  m.camera = "cam2";
  m.picture.frame_id = 1234;
  m.picture.width = 1280;
  m.picture.height = 1024;
  m.picture.scale = 0.25;
  m.picture.jpeg = {0xff, 0xd8, 0xff, 0xe0, 1, 2, 3, 0xff, 0xd9};
  m.picture.blobs = MakeFrame(4, 9).blobs;
  return m;
}

TEST(NodeProtocol, PictureRoundTripAndItsSizesAreChecked) {
  const PictureMessage m = MakePicture();
  const auto bytes = EncodePicture(m);
  EXPECT_EQ(bytes.size(), 4u + 8 + 5 + 8 + 2 + 2 + 4 + 4 + 3 + 4 * 16 + 9);
  EXPECT_EQ(*PeekMessageType(bytes.data(), bytes.size()), MessageType::kPicture);
  PictureMessage out;
  ASSERT_TRUE(DecodePicture(bytes.data(), bytes.size(), &out));
  EXPECT_EQ(out.session, 77u);
  EXPECT_EQ(out.camera, "cam2");
  EXPECT_EQ(out.picture.frame_id, 1234);
  EXPECT_EQ(out.picture.width, 1280);
  EXPECT_EQ(out.picture.height, 1024);
  EXPECT_EQ(out.picture.scale, 0.25);
  EXPECT_EQ(out.picture.jpeg, m.picture.jpeg);
  ASSERT_EQ(out.picture.blobs.blobs.size(), 4u);
  EXPECT_NEAR(out.picture.blobs.blobs[3].x, m.picture.blobs.blobs[3].x, 0.002);
  EXPECT_EQ(EncodePicture(out), bytes);
  std::string error;
  for (size_t n = 0; n < bytes.size(); ++n) EXPECT_FALSE(DecodePicture(bytes.data(), n, &out, &error)) << n;
  auto longer = bytes;
  longer.push_back(0);
  EXPECT_FALSE(DecodePicture(longer.data(), longer.size(), &out, &error));
  // Not a JPEG, an impossible scale, an empty image: refused naming the field.
  PictureMessage bad = MakePicture();
  bad.picture.jpeg[0] = 0x89;
  auto b = EncodePicture(bad);
  EXPECT_FALSE(DecodePicture(b.data(), b.size(), &out, &error));
  EXPECT_NE(error.find("jpeg"), std::string::npos) << error;
  bad = MakePicture();
  bad.picture.scale = 2.0;
  b = EncodePicture(bad);
  EXPECT_FALSE(DecodePicture(b.data(), b.size(), &out, &error));
  EXPECT_NE(error.find("scale"), std::string::npos) << error;
  bad = MakePicture();
  bad.picture.width = 0;
  b = EncodePicture(bad);
  EXPECT_FALSE(DecodePicture(b.data(), b.size(), &out, &error));
  EXPECT_NE(error.find("width"), std::string::npos) << error;
  // A JPEG length that the bytes do not hold.
  auto cut = bytes;
  cut[4 + 8 + 5 + 8 + 2 + 2 + 4] = 200;
  EXPECT_FALSE(DecodePicture(cut.data(), cut.size(), &out, &error));
  EXPECT_NE(error.find("blobs"), std::string::npos) << error;
}

TEST(NodeProtocol, RandomBytesNeverDecodeIntoGarbage) {
  std::mt19937 rng(11);
  const auto good = EncodeFrame(MakeFrame(5, 6));
  int decoded = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    auto bytes = good;
    const int flips = 1 + trial % 4;
    for (int f = 0; f < flips; ++f) bytes[rng() % bytes.size()] = static_cast<uint8_t>(rng());
    FrameMessage out;
    if (!DecodeFrame(bytes.data(), bytes.size(), &out)) continue;
    ++decoded;
    EXPECT_TRUE(std::isfinite(out.device_timestamp) && std::isfinite(out.host_timestamp));
    EXPECT_GE(out.frame_id, 0);
    for (const Blob2D& b : out.blobs.blobs) EXPECT_TRUE(std::isfinite(b.x) && std::isfinite(b.sum));
  }
  EXPECT_GT(decoded, 0);  // flips inside blob values still decode: they are valid numbers
}

}  // namespace
}  // namespace glint::nodes
