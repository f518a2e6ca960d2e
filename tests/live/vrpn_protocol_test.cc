#include "live/vrpn_protocol.h"

#include <cstring>

#include <gtest/gtest.h>

namespace glint::live::vrpn {
namespace {

TEST(VrpnProtocol, CookieIsTheMagicTwoSpacesAndTheLogMode) {
  const auto c = Cookie();
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(c.data()), 19), "vrpn: ver. 07.38  0");
  for (size_t i = 19; i < kCookieBytes; ++i) EXPECT_EQ(c[i], 0);
  EXPECT_EQ(CheckCookie(c.data()), "");
  auto older = c;
  std::memcpy(older.data(), "vrpn: ver. 07.35", 16);  // minor versions interoperate
  EXPECT_EQ(CheckCookie(older.data()), "");
  auto other = c;
  std::memcpy(other.data(), "vrpn: ver. 08.00", 16);
  EXPECT_NE(CheckCookie(other.data()).find("not a VRPN 07 cookie"), std::string::npos);
  auto garbage = c;
  std::memcpy(garbage.data(), "GET / HTTP/1.1\r\n", 16);
  EXPECT_NE(CheckCookie(garbage.data()), "");
}

TEST(VrpnProtocol, MessagesAreBigEndianWithAPaddedHeaderAndPayload) {
  std::vector<uint8_t> out;
  const uint8_t payload[5] = {1, 2, 3, 4, 5};
  AppendMessage(&out, {1700000000, 250000}, 3, 7, 42, payload, sizeof(payload));
  ASSERT_EQ(out.size(), 24u + 8u);
  EXPECT_EQ(GetU32(out.data()), 24u + 5u);  // the length leaves out the padding
  EXPECT_EQ(GetU32(out.data() + 4), 1700000000u);
  EXPECT_EQ(GetU32(out.data() + 8), 250000u);
  EXPECT_EQ(GetU32(out.data() + 12), 3u);
  EXPECT_EQ(GetU32(out.data() + 16), 7u);
  EXPECT_EQ(GetU32(out.data() + 20), 42u);
  EXPECT_EQ(out[24], 1);
  EXPECT_EQ(out[28], 5);
  EXPECT_EQ(out[29], 0);
  std::string why;
  const Header h = ReadHeader(out.data(), &why);
  EXPECT_EQ(why, "");
  EXPECT_EQ(h.payload_bytes(), 5u);
  EXPECT_EQ(h.message_bytes(), 32u);
  EXPECT_EQ(h.sender, 3);
  EXPECT_EQ(h.type, 7);
}

TEST(VrpnProtocol, DescriptionsCarryTheNameWithItsNul) {
  std::vector<uint8_t> out;
  AppendDescription(&out, {}, kSenderDescription, 2, "wand");
  std::string why;
  const Header h = ReadHeader(out.data(), &why);
  EXPECT_EQ(h.type, kSenderDescription);
  EXPECT_EQ(h.sender, 2);
  EXPECT_EQ(h.payload_bytes(), 4u + 5u);
  EXPECT_EQ(GetU32(out.data() + 24), 5u);
  EXPECT_EQ(ReadDescriptionName(out.data() + 24, h.payload_bytes()), "wand");
  const uint8_t lying[8] = {0, 0, 0, 200, 'a', 'b', 'c', 0};  // says 200 bytes, has 4
  EXPECT_FALSE(ReadDescriptionName(lying, sizeof(lying)));
}

TEST(VrpnProtocol, PosQuatIsSensorPaddingPositionAndQuaternionXyzw) {
  uint8_t p[kPosQuatPayloadBytes];
  const Eigen::Quaterniond q(0.5, -0.5, 0.5, 0.5);  // w x y z
  WritePosQuat(p, 4, Eigen::Vector3d(0.1, -2.5, 1.25), q);
  EXPECT_EQ(GetU32(p), 4u);
  EXPECT_EQ(GetF64(p + 8), 0.1);
  EXPECT_EQ(GetF64(p + 16), -2.5);
  EXPECT_EQ(GetF64(p + 24), 1.25);
  EXPECT_EQ(GetF64(p + 32), -0.5);  // x first
  EXPECT_EQ(GetF64(p + 56), 0.5);   // w last
  const PosQuat r = ReadPosQuat(p);
  EXPECT_EQ(r.sensor, 4);
  EXPECT_EQ(r.rotation.coeffs(), q.coeffs());
  // 1.0 as a big-endian double.
  WritePosQuat(p, 0, Eigen::Vector3d(1.0, 0, 0), Eigen::Quaterniond::Identity());
  EXPECT_EQ(p[8], 0x3F);
  EXPECT_EQ(p[9], 0xF0);
}

TEST(VrpnProtocol, HeadersOfImpossibleLengthAreRefused) {
  uint8_t h[kHeaderBytes] = {0};
  std::string why;
  ReadHeader(h, &why);
  EXPECT_NE(why, "");
  PutU32(h, 0x7fffffff);
  ReadHeader(h, &why);
  EXPECT_NE(why.find("not in 24.."), std::string::npos);
}

TEST(VrpnProtocol, TimesAreRoundedToTheMicrosecond) {
  const Time t = TimeFromSeconds(1700000000.9999996);
  EXPECT_EQ(t.sec, 1700000001u);
  EXPECT_EQ(t.usec, 0u);
  EXPECT_EQ(TimeFromSeconds(-1.0).sec, 0u);
  EXPECT_EQ(TimeFromSeconds(std::nan("")).usec, 0u);
}

}  // namespace
}  // namespace glint::live::vrpn
