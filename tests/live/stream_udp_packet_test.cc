#include "live/stream_udp_packet.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <tuple>

#include <gtest/gtest.h>

#include "core/error.h"
#include "live/stream_synthetic.h"

namespace glint::live {
namespace {

LiveFrame MakeFrame(int markers, int bodies, uint64_t seed = 7) {
  SyntheticLiveFrameOptions options;
  options.markers = markers;
  options.bodies = bodies;
  options.frame_index = 123456789012LL;
  return SyntheticLiveFrame(options, seed);
}

// Every field survives, positions and poses to float32 precision.
void ExpectSameFrame(const LiveFrame& expected, const LiveFrame& actual) {
  EXPECT_EQ(actual.frame_index, expected.frame_index);
  EXPECT_EQ(actual.timestamp, expected.timestamp);
  EXPECT_EQ(actual.capture_host_time, expected.capture_host_time);
  EXPECT_EQ(actual.cameras, expected.cameras);
  ASSERT_EQ(actual.markers.size(), expected.markers.size());
  for (size_t i = 0; i < expected.markers.size(); ++i) {
    const LiveMarker& e = expected.markers[i];
    const LiveMarker& a = actual.markers[i];
    EXPECT_EQ(a.id, e.id);
    EXPECT_EQ(a.position.cast<float>(), e.position.cast<float>()) << "marker " << i;
    EXPECT_EQ(a.residual_m, e.residual_m);
    EXPECT_EQ(a.cameras, e.cameras);
    EXPECT_EQ(a.predicted, e.predicted);
  }
  ASSERT_EQ(actual.bodies.size(), expected.bodies.size());
  for (size_t i = 0; i < expected.bodies.size(); ++i) {
    const LiveRigidBody& e = expected.bodies[i];
    const LiveRigidBody& a = actual.bodies[i];
    EXPECT_EQ(a.id, e.id);
    EXPECT_EQ(a.name, e.name);
    EXPECT_EQ(a.tracked, e.tracked);
    EXPECT_EQ(a.markers, e.markers);
    EXPECT_EQ(a.rms_m, e.rms_m);
    EXPECT_LT(a.world_from_body.rotation.angularDistance(e.world_from_body.rotation), 1e-6);
    EXPECT_LT((a.world_from_body.translation - e.world_from_body.translation).norm(), 1e-6);
  }
}

UdpFrame RoundTrip(const LiveFrame& frame, size_t max_datagram, size_t* datagrams = nullptr) {
  DatagramBatch batch;
  EncodeUdpFrame(frame, 42, 77.5, max_datagram, &batch);
  for (size_t i = 0; i < batch.count(); ++i) EXPECT_LE(batch.size(i), max_datagram);
  if (datagrams != nullptr) *datagrams = batch.count();
  return DecodeUdpFrame(batch);
}

TEST(UdpPacket, Crc32MatchesZlib) {
  const std::string check = "123456789";
  EXPECT_EQ(Crc32(reinterpret_cast<const uint8_t*>(check.data()), check.size()), 0xCBF43926u);
  EXPECT_EQ(Crc32(nullptr, 0), 0u);
  // Against the bit-at-a-time definition, for every length up to 40 and any alignment.
  std::mt19937 rng(5);
  std::vector<uint8_t> bytes(48);
  for (uint8_t& b : bytes) b = static_cast<uint8_t>(rng());
  for (size_t start = 0; start < 8; ++start) {
    for (size_t n = 0; n <= 40; ++n) {
      uint32_t crc = 0xFFFFFFFFu;
      for (size_t i = start; i < start + n; ++i) {
        crc ^= bytes[i];
        for (int k = 0; k < 8; ++k) crc = (crc & 1u) ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
      }
      ASSERT_EQ(Crc32(bytes.data() + start, n), ~crc) << "start " << start << ", " << n << " bytes";
    }
  }
  // Chained: the CRC of a whole equals the CRC of its second part continued from the first's.
  EXPECT_EQ(Crc32(bytes.data() + 13, 35, Crc32(bytes.data(), 13)), Crc32(bytes.data(), 48));
}

TEST(UdpPacket, FiftyMarkersFitOneMtuSafeDatagram) {
  const LiveFrame frame = MakeFrame(50, 2);
  size_t datagrams = 0;
  const UdpFrame decoded = RoundTrip(frame, 1400, &datagrams);
  EXPECT_EQ(datagrams, 1u);
  EXPECT_EQ(decoded.sequence, 42u);
  EXPECT_EQ(decoded.send_host_time, 77.5);
  ExpectSameFrame(frame, decoded.frame);
}

TEST(UdpPacket, DocumentedCapacityOfOneMtuSafeDatagram) {
  // docs/streaming.md: 55 markers (51 with 2 short-named bodies) fit one 1400-byte datagram.
  for (const auto& [markers, bodies, expected] : {std::tuple{55, 0, 1u}, {56, 0, 2u}, {51, 2, 1u}, {52, 2, 2u}}) {
    DatagramBatch batch;
    EncodeUdpFrame(MakeFrame(markers, bodies), 0, 0.0, 1400, &batch);
    EXPECT_EQ(batch.count(), expected) << markers << " markers, " << bodies << " bodies";
  }
}

TEST(UdpPacket, LayoutIsTheDocumentedOne) {
  LiveFrame frame;
  frame.frame_index = 5;
  frame.cameras = 3;
  frame.markers.resize(1);
  frame.markers[0].id = 9;
  frame.markers[0].position = Eigen::Vector3d(1.0, -2.0, 0.5);
  frame.markers[0].cameras = 2;
  DatagramBatch batch;
  EncodeUdpFrame(frame, 0x01020304u, 0.0, 1400, &batch);
  ASSERT_EQ(batch.count(), 1u);
  ASSERT_EQ(batch.size(0), kUdpDatagramHeaderBytes + kUdpFrameHeaderBytes + kUdpMarkerBytes);
  const uint8_t* d = batch.data(0);
  EXPECT_EQ(std::memcmp(d, "GLNT", 4), 0);
  EXPECT_EQ(d[8], 1);   // version
  EXPECT_EQ(d[9], 1);   // type
  EXPECT_EQ(d[12], 1);  // one fragment
  EXPECT_EQ(d[16], 0x04);
  EXPECT_EQ(d[19], 0x01);     // sequence, little-endian
  EXPECT_EQ(d[20], 48 + 24);  // frame bytes
  const uint8_t* p = d + kUdpDatagramHeaderBytes;
  EXPECT_EQ(p[0], 5);   // frame index
  EXPECT_EQ(p[32], 1);  // one marker
  EXPECT_EQ(p[40], 3);  // cameras
  const uint8_t* m = p + kUdpFrameHeaderBytes;
  EXPECT_EQ(m[0], 9);
  float x = 0.0f;
  std::memcpy(&x, m + 4, 4);  // this test runs on a little-endian host
  EXPECT_EQ(x, 1.0f);
  EXPECT_EQ(m[20], 2);
}

TEST(UdpPacket, EmptyFrameRoundTrips) {
  LiveFrame frame;
  frame.frame_index = -1;
  size_t datagrams = 0;
  const UdpFrame decoded = RoundTrip(frame, 1400, &datagrams);
  EXPECT_EQ(datagrams, 1u);
  ExpectSameFrame(frame, decoded.frame);
}

TEST(UdpPacket, FiveHundredMarkersSplitIntoFragmentsAndBack) {
  const LiveFrame frame = MakeFrame(500, 5);
  size_t datagrams = 0;
  const UdpFrame decoded = RoundTrip(frame, 1400, &datagrams);
  EXPECT_EQ(datagrams, 9u);  // 48 + 500 * 24 + 5 * 48 = 12288 bytes in 1372-byte pieces
  ExpectSameFrame(frame, decoded.frame);
  // The same frame in one large datagram.
  ExpectSameFrame(frame, RoundTrip(frame, kUdpMaxDatagramBytes, &datagrams).frame);
  EXPECT_EQ(datagrams, 1u);
  // And in the smallest pieces allowed.
  ExpectSameFrame(frame, RoundTrip(frame, kUdpMinDatagramBytes, &datagrams).frame);
  EXPECT_EQ(datagrams, (12288u + 483u) / 484u);
}

TEST(UdpPacket, NonFiniteValuesAreNeverSent) {
  LiveFrame frame = MakeFrame(4, 2);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  frame.markers[1].position.y() = nan;
  frame.markers[2].position.z() = 1e300;  // finite as double, infinite as float32
  frame.markers[3].residual_m = std::numeric_limits<float>::infinity();
  frame.bodies[0].world_from_body.translation.x() = nan;
  frame.bodies[0].tracked = true;
  frame.bodies[1].rms_m = std::numeric_limits<float>::quiet_NaN();
  frame.timestamp = nan;
  DatagramBatch batch;
  const UdpEncodeResult result = EncodeUdpFrame(frame, 1, 0.0, 1400, &batch);
  EXPECT_EQ(result.markers_omitted, 2u);
  const LiveFrame decoded = DecodeUdpFrame(batch).frame;  // the decoder rejects any non-finite value
  ASSERT_EQ(decoded.markers.size(), 2u);
  EXPECT_EQ(decoded.markers[0].id, frame.markers[0].id);
  EXPECT_EQ(decoded.markers[1].id, frame.markers[3].id);
  EXPECT_EQ(decoded.markers[1].residual_m, 0.0f);
  EXPECT_FALSE(decoded.bodies[0].tracked);
  EXPECT_EQ(decoded.bodies[0].world_from_body.translation, Eigen::Vector3d::Zero());
  EXPECT_EQ(decoded.bodies[1].rms_m, 0.0f);
  EXPECT_EQ(decoded.timestamp, 0.0);
}

TEST(UdpPacket, LongNamesAreCutAtACharacterBoundary) {
  LiveFrame frame = MakeFrame(0, 1);
  frame.bodies[0].name = std::string(254, 'a') + "\xC3\xA9" + "tail";  // é straddles byte 255
  DatagramBatch batch;
  EncodeUdpFrame(frame, 1, 0.0, 1400, &batch);
  EXPECT_EQ(DecodeUdpFrame(batch).frame.bodies[0].name, std::string(254, 'a'));
}

// The error message of decoding `bytes` as one datagram; empty if it decoded.
std::string DecodeError(std::vector<uint8_t> bytes) {
  try {
    UdpFrameAssembler assembler;
    assembler.Add(bytes.data(), bytes.size());
    return "";
  } catch (const Error& e) {
    return e.what();
  }
}

// Recomputes the CRC of a datagram edited by a test, so that a later check is what rejects it.
void Reseal(std::vector<uint8_t>* d) {
  const uint32_t crc = Crc32(d->data() + 8, d->size() - 8);
  for (int i = 0; i < 4; ++i) (*d)[4 + i] = static_cast<uint8_t>(crc >> (8 * i));
}

std::vector<uint8_t> OneDatagram(const LiveFrame& frame) {
  DatagramBatch batch;
  EncodeUdpFrame(frame, 3, 0.0, kUdpMaxDatagramBytes, &batch);
  return std::vector<uint8_t>(batch.data(0), batch.data(0) + batch.size(0));
}

// Version 2 is version 1 followed by each marker's covariance: the same bytes up to the bodies' end,
// the covariances after them, read back exactly (unknown ones as zeros); version 1 leaves them out.
TEST(UdpPacket, Version2CarriesEachMarkersCovariance) {
  LiveFrame frame = MakeFrame(5, 2);
  for (size_t i = 0; i < frame.markers.size(); ++i)
    if (i != 2) frame.markers[i].covariance.upper = {1e-8f * (i + 1), 2e-9f, -3e-9f, 4e-8f, 5e-10f, 6e-8f};
  DatagramBatch v1, v2;
  EncodeUdpFrame(frame, 9, 1.0, 1400, &v1);
  EncodeUdpFrame(frame, 9, 1.0, 1400, &v2, kUdpVersionCovariance);
  ASSERT_EQ(v1.count(), 1u);
  ASSERT_EQ(v2.count(), 1u);
  EXPECT_EQ(v2.data(0)[8], 2);
  EXPECT_EQ(v2.size(0), v1.size(0) + kUdpCovarianceBytes * frame.markers.size());
  EXPECT_EQ(std::memcmp(v1.data(0) + 10, v2.data(0) + 10, 10), 0);               // fragment fields and sequence
  EXPECT_EQ(std::memcmp(v1.data(0) + 24, v2.data(0) + 24, v1.size(0) - 24), 0);  // payload of version 1
  const UdpFrame back = DecodeUdpFrame(v2);
  ExpectSameFrame(frame, back.frame);
  for (size_t i = 0; i < frame.markers.size(); ++i)
    EXPECT_EQ(back.frame.markers[i].covariance.upper, frame.markers[i].covariance.upper) << "marker " << i;
  EXPECT_FALSE(back.frame.markers[2].covariance.Known());
  for (const LiveMarker& m : DecodeUdpFrame(v1).frame.markers) EXPECT_FALSE(m.covariance.Known());
  // Fragmented, too.
  DatagramBatch small;
  EncodeUdpFrame(MakeFrame(60, 1), 10, 1.0, 512, &small, kUdpVersionCovariance);
  EXPECT_GT(small.count(), 1u);
  EXPECT_EQ(DecodeUdpFrame(small).frame.markers.size(), 60u);
}

TEST(UdpPacket, MalformedDatagramsAreRejectedWithAReason) {
  const std::vector<uint8_t> good = OneDatagram(MakeFrame(3, 1));
  EXPECT_EQ(DecodeError(good), "");
  EXPECT_NE(DecodeError({good.begin(), good.begin() + 12}).find("truncated: 12 bytes"), std::string::npos);
  EXPECT_NE(DecodeError({good.begin(), good.end() - 5}).find("CRC mismatch"), std::string::npos);
  std::vector<uint8_t> d = good;
  d[0] = 'X';
  EXPECT_NE(DecodeError(d).find("not a Glint packet"), std::string::npos);
  d = good;
  d[8] = 3;
  EXPECT_NE(DecodeError(d).find("version 3"), std::string::npos);
  d = good;
  d[9] = 7;
  Reseal(&d);
  EXPECT_NE(DecodeError(d).find("packet type 7"), std::string::npos);
  d = good;
  d[12] = 0;  // zero fragments
  Reseal(&d);
  EXPECT_NE(DecodeError(d).find("fragment 0 of 0"), std::string::npos);
  d = good;
  d[20] += 4;  // frame size disagrees with the datagram
  Reseal(&d);
  EXPECT_NE(DecodeError(d).find("do not fit a frame"), std::string::npos);
}

TEST(UdpPacket, EverySingleBitFlipIsRejected) {
  const std::vector<uint8_t> good = OneDatagram(MakeFrame(2, 1));
  for (size_t byte = 0; byte < good.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      std::vector<uint8_t> d = good;
      d[byte] ^= static_cast<uint8_t>(1u << bit);
      EXPECT_NE(DecodeError(d), "") << "byte " << byte << " bit " << bit;
    }
  }
}

TEST(UdpPacket, EveryTruncationIsRejected) {
  const std::vector<uint8_t> good = OneDatagram(MakeFrame(2, 1));
  for (size_t n = 0; n < good.size(); ++n) {
    EXPECT_NE(DecodeError({good.begin(), good.begin() + n}), "") << n << " bytes";
  }
}

TEST(UdpPacket, PayloadWhoseCountsDoNotMatchIsRejected) {
  std::vector<uint8_t> d = OneDatagram(MakeFrame(3, 0));
  uint8_t* p = d.data() + kUdpDatagramHeaderBytes;
  p[32] = 4;  // says 4 markers, holds 3
  Reseal(&d);
  EXPECT_NE(DecodeError(d).find("says 4 markers"), std::string::npos);
  p[32] = 2;  // says 2 markers, holds 3
  Reseal(&d);
  EXPECT_NE(DecodeError(d).find("bytes left over"), std::string::npos);
  p[32] = 3;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(p + kUdpFrameHeaderBytes + 4, &nan, 4);
  Reseal(&d);
  EXPECT_NE(DecodeError(d).find("marker 0: a value is not finite"), std::string::npos);
}

TEST(UdpPacket, AssemblerTakesFragmentsInAnyOrderAndCountsLostFrames) {
  std::mt19937 rng(11);
  const LiveFrame frame = MakeFrame(200, 3);
  DatagramBatch batch;
  EncodeUdpFrame(frame, 10, 0.0, 600, &batch);
  ASSERT_GT(batch.count(), 4u);
  std::vector<size_t> order(batch.count());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);

  UdpFrameAssembler assembler;
  std::optional<UdpFrame> done;
  for (size_t k = 0; k < order.size(); ++k) {
    done = assembler.Add(batch.data(order[k]), batch.size(order[k]));
    if (k + 1 < order.size()) {
      EXPECT_FALSE(done) << "completed early at " << k;
    }
    if (k == 1) {
      EXPECT_FALSE(assembler.Add(batch.data(order[0]), batch.size(order[0])));  // a repeat
    }
  }
  ASSERT_TRUE(done);
  ExpectSameFrame(frame, done->frame);
  EXPECT_EQ(assembler.fragments_ignored(), 1u);
  // A repeat of the delivered frame is ignored.
  EXPECT_FALSE(assembler.Add(batch.data(0), batch.size(0)));

  // Frame 11 loses its last fragment; frame 12 arrives whole and frame 11 is counted as abandoned.
  DatagramBatch next;
  EncodeUdpFrame(frame, 11, 0.0, 600, &next);
  for (size_t i = 0; i + 1 < next.count(); ++i) EXPECT_FALSE(assembler.Add(next.data(i), next.size(i)));
  next.Clear();
  EncodeUdpFrame(frame, 12, 0.0, 600, &next);
  for (size_t i = 0; i < next.count(); ++i) done = assembler.Add(next.data(i), next.size(i));
  ASSERT_TRUE(done);
  EXPECT_EQ(done->sequence, 12u);
  EXPECT_EQ(assembler.frames_abandoned(), 1u);
  EXPECT_EQ(assembler.frames_completed(), 2u);
  // A late fragment of frame 11 is stale now.
  EXPECT_FALSE(assembler.Add(batch.data(0), batch.size(0)));
}

TEST(UdpPacket, SequenceNumbersWrapAround) {
  const LiveFrame frame = MakeFrame(1, 0);
  UdpFrameAssembler assembler;
  for (uint32_t sequence : {0xFFFFFFFEu, 0xFFFFFFFFu, 0u, 1u}) {
    DatagramBatch batch;
    EncodeUdpFrame(frame, sequence, 0.0, 1400, &batch);
    EXPECT_TRUE(assembler.Add(batch.data(0), batch.size(0))) << sequence;
  }
}

TEST(UdpPacket, DecodeFrameNeedsEveryFragment) {
  DatagramBatch batch;
  EncodeUdpFrame(MakeFrame(100, 0), 1, 0.0, 512, &batch);
  DatagramBatch missing;
  for (size_t i = 1; i < batch.count(); ++i) {
    std::memcpy(missing.Append(batch.size(i)), batch.data(i), batch.size(i));
  }
  EXPECT_THROW(DecodeUdpFrame(missing), Error);
}

}  // namespace
}  // namespace glint::live

// --- Forged datagrams (../shared/data/faults/README.md, issue 17): valid CRCs, hostile numbers.

namespace glint::live {
namespace {

std::vector<DatagramBatch> Encoded(int count, uint32_t first_sequence, int markers, size_t max_datagram) {
  std::vector<DatagramBatch> out(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i)
    EncodeUdpFrame(MakeFrame(markers, 0, static_cast<uint64_t>(i)),
                   first_sequence + static_cast<uint32_t>(i),
                   0.0,
                   max_datagram,
                   &out[static_cast<size_t>(i)]);
  return out;
}

int AddAll(UdpFrameAssembler* assembler, const DatagramBatch& batch) {
  int completed = 0;
  for (size_t i = 0; i < batch.count(); ++i) completed += assembler->Add(batch.data(i), batch.size(i)) ? 1 : 0;
  return completed;
}

TEST(UdpAssemblerForged, AFragmentFarAheadDoesNotSilenceTheGenuineFrames) {
  const std::vector<DatagramBatch> genuine = Encoded(60, 0, 5, 1400);
  const std::vector<DatagramBatch> forged = Encoded(1, 10u + (1u << 30), 200, 512);
  ASSERT_GT(forged[0].count(), 1u);
  UdpFrameAssembler assembler;
  int completed = 0;
  for (int i = 0; i < 10; ++i) completed += AddAll(&assembler, genuine[i]);
  EXPECT_FALSE(assembler.Add(forged[0].data(0), forged[0].size(0)));  // one fragment of a forged frame
  for (int i = 10; i < 60; ++i) completed += AddAll(&assembler, genuine[i]);
  EXPECT_EQ(completed, 60);
  EXPECT_EQ(assembler.resyncs(), 1u);
  EXPECT_EQ(assembler.frames_abandoned(), 1u);  // the forged one
}

TEST(UdpAssemblerForged, AForgedCompleteFrameAheadIsFollowedByTheGenuineOnes) {
  const std::vector<DatagramBatch> genuine = Encoded(20, 0, 5, 1400);
  const std::vector<DatagramBatch> forged = Encoded(1, 1u << 30, 5, 1400);
  UdpFrameAssembler assembler;
  int completed = 0;
  for (int i = 0; i < 10; ++i) completed += AddAll(&assembler, genuine[i]);
  EXPECT_EQ(AddAll(&assembler, forged[0]), 1);
  for (int i = 10; i < 20; ++i) completed += AddAll(&assembler, genuine[i]);
  EXPECT_EQ(completed, 20);
}

TEST(UdpAssemblerForged, AlternatingHugeAndTinyFramesCostNoReallocation) {
  // A 14 MB frame's first fragment, then a one-datagram frame, over and over: the buffer keeps its
  // size, so each costs a header check and a copy, not a 14 MB clear (147 us each before).
  const std::vector<DatagramBatch> huge = Encoded(1, 0, 600000, kUdpMaxDatagramBytes);
  ASSERT_GT(huge[0].count(), 1u);
  const std::vector<DatagramBatch> tiny = Encoded(1, 0, 1, 1400);
  std::vector<uint8_t> big(huge[0].data(0), huge[0].data(0) + huge[0].size(0));
  std::vector<uint8_t> small(tiny[0].data(0), tiny[0].data(0) + tiny[0].size(0));
  constexpr int kRounds = 300;
  std::vector<std::vector<uint8_t>> datagrams;
  for (int k = 0; k < kRounds; ++k) {
    // New sequence numbers (little-endian u32 at byte 16) and CRCs (bytes 4..7, over bytes 8..).
    for (const std::vector<uint8_t>* d : {&big, &small}) {
      std::vector<uint8_t> copy = *d;
      const uint32_t sequence = static_cast<uint32_t>(2 * k + (d == &small ? 1 : 0));
      for (int b = 0; b < 4; ++b) copy[16 + b] = static_cast<uint8_t>(sequence >> (8 * b));
      const uint32_t crc = Crc32(copy.data() + 8, copy.size() - 8);
      for (int b = 0; b < 4; ++b) copy[4 + b] = static_cast<uint8_t>(crc >> (8 * b));
      datagrams.push_back(std::move(copy));
    }
  }
  // The same work without the assembler's buffer: checking the two datagrams (their CRCs dominate).
  auto start = std::chrono::steady_clock::now();
  for (size_t i = 2; i < datagrams.size(); ++i) ParseUdpDatagramHeader(datagrams[i].data(), datagrams[i].size());
  const double check = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // The first round, untimed, grows the buffer to the huge frame's size once: its first touch of 14 MB
  // costs 3,500 page faults (40 ms on a virtual machine whose faults are slow), the rounds after none.
  UdpFrameAssembler assembler;
  assembler.Add(datagrams[0].data(), datagrams[0].size());
  ASSERT_TRUE(assembler.Add(datagrams[1].data(), datagrams[1].size()));
  start = std::chrono::steady_clock::now();
  for (int k = 1; k < kRounds; ++k) {
    assembler.Add(datagrams[2 * k].data(), datagrams[2 * k].size());
    ASSERT_TRUE(assembler.Add(datagrams[2 * k + 1].data(), datagrams[2 * k + 1].size())) << k;
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // Measured against the datagram checks in the same run: a 14 MB clear per round (147 us) would add
  // 44 ms, 4.4x their cost; copying the 64 kB fragment is about one CRC (measured: 1.0x the checks,
  // 10 ms).
  EXPECT_LT(total, 2.5 * check + 0.005) << "checks " << check << " s, assembling " << total << " s";
}

}  // namespace
}  // namespace glint::live
