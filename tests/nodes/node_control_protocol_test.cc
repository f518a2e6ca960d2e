// The control messages of protocol version 4 (docs/nodes.md): host -> node requests (recording,
// device controls, the detector with its mask) and the node's replies.

#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "nodes/node_protocol.h"

namespace glint::nodes {
namespace {

Image8 MakeMask(int w, int h) {
  Image8 m;
  m.width = w;
  m.height = h;
  m.pixels.assign(static_cast<size_t>(w) * h, 0);
  for (int y = 10; y < 14; ++y)
    for (int x = 20; x < 30; ++x) m.pixels[static_cast<size_t>(y) * w + x] = 255;
  m.pixels[0] = 255;  // the first pixel masked: the runs begin with an empty unmasked one
  m.pixels.back() = 255;
  return m;
}

ControlMessage Detector() {
  ControlMessage m;
  m.token = "s3cret";
  m.camera = "cam3";
  m.request = 7;
  m.kind = ControlKind::kDetector;
  m.threshold = 140;
  m.mask = RunLengthMask::FromImage(MakeMask(64, 48));
  return m;
}

TEST(NodeControlProtocol, EachControlKindRoundTrips) {
  ControlMessage rec;
  rec.camera = "cam1";
  rec.request = 1;
  rec.kind = ControlKind::kRecord;
  rec.record_on = true;
  rec.take = "take003";
  ControlMessage dev;
  dev.token = "t";
  dev.camera = "cam2";
  dev.request = 0xfffffffe;
  dev.kind = ControlKind::kDevice;
  dev.control = capture::CameraControl::kGain;
  dev.value = -3.25;
  for (const ControlMessage& m : {rec, dev, Detector()}) {
    const std::vector<uint8_t> bytes = EncodeControl(m);
    EXPECT_EQ(*PeekMessageType(bytes.data(), bytes.size()), MessageType::kControl);
    ControlMessage out;
    std::string why;
    ASSERT_TRUE(DecodeControl(bytes.data(), bytes.size(), &out, &why)) << why;
    EXPECT_EQ(out.token, m.token);
    EXPECT_EQ(out.camera, m.camera);
    EXPECT_EQ(out.request, m.request);
    EXPECT_EQ(out.kind, m.kind);
    EXPECT_EQ(out.record_on, m.record_on);
    EXPECT_EQ(out.take, m.take);
    if (m.kind == ControlKind::kDevice) {
      EXPECT_EQ(out.control, m.control);
      EXPECT_EQ(out.value, m.value);
    }
    EXPECT_EQ(out.threshold, m.threshold);
    EXPECT_EQ(out.mask.width, m.mask.width);
    EXPECT_EQ(out.mask.runs, m.mask.runs);
    EXPECT_EQ(out.mask.ToImage().pixels, m.mask.ToImage().pixels);
    EXPECT_EQ(EncodeControl(out), bytes);
  }
  // The mask goes as run lengths: 12 runs of 4 bytes for 64 x 48 px (3072 bytes raw): 79 bytes in all.
  EXPECT_EQ(EncodeControl(Detector()).size(), 79u);
  ControlMessage none = Detector();
  none.mask = RunLengthMask();
  const auto nb = EncodeControl(none);
  ControlMessage out;
  ASSERT_TRUE(DecodeControl(nb.data(), nb.size(), &out));
  EXPECT_TRUE(out.mask.empty());
  EXPECT_TRUE(out.mask.ToImage().pixels.empty());
  // The image comes back pixel for pixel.
  EXPECT_EQ(RunLengthMask::FromImage(MakeMask(64, 48)).ToImage().pixels, MakeMask(64, 48).pixels);
}

TEST(NodeControlProtocol, ReplyRoundTrips) {
  ReplyMessage r;
  r.session = 0xabcdef0123456789ULL;
  r.camera = "cam3";
  r.request = 9;
  r.kind = ControlKind::kRecord;
  r.ok = true;
  r.recording = true;
  r.frames = 1234;
  r.text = std::string(300, 'f');  // a folder longer than a name
  r.value = 1.5;
  r.min = 0.0;
  r.max = 10.0;
  const auto bytes = EncodeReply(r);
  ReplyMessage out;
  std::string why;
  ASSERT_TRUE(DecodeReply(bytes.data(), bytes.size(), &out, &why)) << why;
  EXPECT_EQ(out.session, r.session);
  EXPECT_EQ(out.text, r.text);
  EXPECT_EQ(out.frames, 1234);
  EXPECT_TRUE(out.ok && out.recording);
  EXPECT_EQ(out.max, 10.0);
  EXPECT_EQ(EncodeReply(out), bytes);
}

TEST(NodeControlProtocol, MalformedControlsAreRefusedNamingTheField) {
  std::string why;
  ControlMessage out;
  auto expect_refused = [&](const std::vector<uint8_t>& bytes, const std::string& field) {
    why.clear();
    EXPECT_FALSE(DecodeControl(bytes.data(), bytes.size(), &out, &why)) << field;
    EXPECT_NE(why.find(field), std::string::npos) << why;
  };
  ControlMessage rec;
  rec.request = 3;
  rec.kind = ControlKind::kRecord;
  rec.record_on = true;
  for (const char* take : {"../etc", "/tmp/x", "..", "", "a\\b"}) {
    rec.take = take;
    expect_refused(EncodeControl(rec), "take");
  }
  rec.take = "take001";
  rec.request = 0;
  expect_refused(EncodeControl(rec), "request");
  ControlMessage dev;
  dev.request = 4;
  dev.kind = ControlKind::kDevice;
  dev.value = std::numeric_limits<double>::infinity();
  expect_refused(EncodeControl(dev), "value");
  dev.value = 1.0;
  auto control = EncodeControl(dev);
  control[4 + 1 + 1 + 4 + 1] = 9;  // the control byte after token, camera, request, kind
  expect_refused(control, "control");
  auto kind = control;
  kind[4 + 1 + 1 + 4] = 4;
  expect_refused(kind, "kind");
  ControlMessage det = Detector();
  det.threshold = 0;
  expect_refused(EncodeControl(det), "threshold");
  // Runs that do not add up to the mask's pixels, either way, and an empty run inside.
  const auto good = EncodeControl(Detector());
  auto more = good;
  more[more.size() - 4] += 1;  // the last run one pixel longer
  expect_refused(more, "mask_run");
  auto fewer = good;
  fewer[fewer.size() - 4] -= 1;
  expect_refused(fewer, "mask_run");
  auto truncated = good;
  truncated.resize(good.size() - 2);
  expect_refused(truncated, "mask_run");
  auto extra = good;
  extra.push_back(0);
  expect_refused(extra, "end");
  // Version 3 (before controls) is refused as another version.
  auto v3 = good;
  v3[2] = 3;
  expect_refused(v3, "version 3");
  // A reply with a text longer than the bytes left, or a bad flag.
  ReplyMessage r;
  r.request = 1;
  r.text = "x";
  auto rb = EncodeReply(r);
  rb[rb.size() - 3] = 9;  // the text's length
  ReplyMessage ro;
  EXPECT_FALSE(DecodeReply(rb.data(), rb.size(), &ro, &why));
  EXPECT_NE(why.find("text"), std::string::npos) << why;
  auto flag = EncodeReply(r);
  flag[4 + 8 + 1 + 4 + 1] = 2;  // ok
  EXPECT_FALSE(DecodeReply(flag.data(), flag.size(), &ro, &why));
  EXPECT_NE(why.find("ok"), std::string::npos) << why;
}

TEST(NodeControlProtocol, RandomBytesNeverDecodeIntoAMaskOfTheWrongSize) {
  std::mt19937 rng(12);
  const auto good = EncodeControl(Detector());
  int decoded = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    auto bytes = good;
    for (int f = 0; f < 1 + trial % 3; ++f) bytes[rng() % bytes.size()] = static_cast<uint8_t>(rng());
    ControlMessage out;
    if (!DecodeControl(bytes.data(), bytes.size(), &out)) continue;
    ++decoded;
    uint64_t sum = 0;
    for (uint32_t r : out.mask.runs) sum += r;
    EXPECT_EQ(sum, static_cast<uint64_t>(out.mask.width) * out.mask.height);
  }
  EXPECT_GT(decoded, 0);
}

TEST(NodeControlProtocol, AHugeMaskInAShortMessageIsOnlyItsRuns) {
  ControlMessage m = Detector();
  m.mask.width = m.mask.height = kMaxMaskSide;
  m.mask.runs = {static_cast<uint32_t>(kMaxMaskSide) * kMaxMaskSide};
  const auto bytes = EncodeControl(m);
  EXPECT_LT(bytes.size(), 40u);
  ControlMessage out;
  ASSERT_TRUE(DecodeControl(bytes.data(), bytes.size(), &out));
  EXPECT_EQ(out.mask.runs.size(), 1u);  // no 64 MB image: the node checks the size before making it
  m.mask.width = kMaxMaskSide + 1;
  const auto wide = EncodeControl(m);
  std::string why;
  EXPECT_FALSE(DecodeControl(wide.data(), wide.size(), &out, &why));
  EXPECT_NE(why.find("mask_width"), std::string::npos) << why;
}

TEST(NodeControlProtocol, TakeNames) {
  EXPECT_EQ(CheckTakeName("take001"), "");
  EXPECT_EQ(CheckTakeName("session 2 (wand).v1"), "");
  EXPECT_NE(CheckTakeName("a/b"), "");
  EXPECT_NE(CheckTakeName(std::string(256, 'a')), "");
}

}  // namespace
}  // namespace glint::nodes
