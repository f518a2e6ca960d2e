#include "live/stream_udp_packet.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>

#include "core/error.h"
#include "live/stream_values.h"

namespace glint::live {

namespace {

// CRC-32 tables for slicing by 8 bytes (Kounavis & Berry, "A Systematic Approach to Building High
// Performance Software-Based CRC Generators", ISCC 2005): table[0] is the byte-wise table, table[k]
// advances a byte's contribution by k more bytes.
using CrcTables = std::array<std::array<uint32_t, 256>, 8>;
constexpr CrcTables MakeCrcTables() {
  CrcTables t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[0][i] = c;
  }
  for (size_t k = 1; k < 8; ++k) {
    for (uint32_t i = 0; i < 256; ++i) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFu];
  }
  return t;
}
constexpr CrcTables kCrc = MakeCrcTables();

// Little-endian writes and reads, independent of the host's byte order.
void PutU16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
void PutU32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
void PutU64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
void PutF32(uint8_t* p, float v) {
  uint32_t bits;
  std::memcpy(&bits, &v, 4);
  PutU32(p, bits);
}
void PutF64(uint8_t* p, double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, 8);
  PutU64(p, bits);
}
uint16_t GetU16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t GetU32(const uint8_t* p) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
uint64_t GetU64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
float GetF32(const uint8_t* p) {
  const uint32_t bits = GetU32(p);
  float v;
  std::memcpy(&v, &bits, 4);
  return v;
}
double GetF64(const uint8_t* p) {
  const uint64_t bits = GetU64(p);
  double v;
  std::memcpy(&v, &bits, 8);
  return v;
}

template <typename T>
T Clamp(int64_t v, int64_t hi) {
  return static_cast<T>(std::clamp<int64_t>(v, 0, hi));
}

size_t Padded4(size_t n) { return (n + 3) & ~size_t{3}; }

// Writes the frame payload into `p` (exactly `size` bytes, computed by the caller); returns the number
// of markers written.
uint32_t WritePayload(const LiveFrame& frame, double send_host_time, size_t marker_count, uint8_t version, uint8_t* p) {
  PutU64(p + 0, static_cast<uint64_t>(frame.frame_index));
  PutF64(p + 8, detail::FiniteF64(frame.timestamp));
  PutF64(p + 16, detail::FiniteF64(frame.capture_host_time));
  PutF64(p + 24, detail::FiniteF64(send_host_time));
  PutU32(p + 32, static_cast<uint32_t>(marker_count));
  PutU32(p + 36, static_cast<uint32_t>(frame.bodies.size()));
  PutU16(p + 40, Clamp<uint16_t>(frame.cameras, 0xFFFF));
  std::memset(p + 42, 0, 6);
  p += kUdpFrameHeaderBytes;
  for (const LiveMarker& m : frame.markers) {
    if (!detail::MarkerSendable(m)) continue;
    PutU32(p + 0, static_cast<uint32_t>(m.id));
    PutF32(p + 4, static_cast<float>(m.position.x()));
    PutF32(p + 8, static_cast<float>(m.position.y()));
    PutF32(p + 12, static_cast<float>(m.position.z()));
    PutF32(p + 16, detail::FiniteF32(m.residual_m));
    p[20] = Clamp<uint8_t>(m.cameras, 0xFF);
    p[21] = m.predicted ? kUdpMarkerPredicted : 0;
    PutU16(p + 22, 0);
    p += kUdpMarkerBytes;
  }
  for (const LiveRigidBody& b : frame.bodies) {
    const detail::SendablePose sendable = detail::BodyPose(b);
    const Pose& pose = sendable.pose;
    const size_t name_bytes = detail::NameBytes(b.name, kUdpMaxNameBytes);
    PutU32(p + 0, static_cast<uint32_t>(b.id));
    p[4] = sendable.tracked ? kUdpBodyTracked : 0;
    p[5] = static_cast<uint8_t>(name_bytes);
    PutU16(p + 6, Clamp<uint16_t>(b.markers, 0xFFFF));
    const auto& q = pose.rotation.coeffs();  // x, y, z, w
    for (int i = 0; i < 4; ++i) PutF32(p + 8 + 4 * i, static_cast<float>(q[i]));
    for (int i = 0; i < 3; ++i) PutF32(p + 24 + 4 * i, static_cast<float>(pose.translation[i]));
    PutF32(p + 36, detail::FiniteF32(b.rms_m));
    std::memcpy(p + kUdpBodyFixedBytes, b.name.data(), name_bytes);
    const size_t padded = Padded4(name_bytes);
    std::memset(p + kUdpBodyFixedBytes + name_bytes, 0, padded - name_bytes);
    p += kUdpBodyFixedBytes + padded;
  }
  if (version == kUdpVersionCovariance) {
    for (const LiveMarker& m : frame.markers) {
      if (!detail::MarkerSendable(m)) continue;
      for (int i = 0; i < 6; ++i) PutF32(p + 4 * i, detail::FiniteF32(m.covariance.upper[i]));
      p += kUdpCovarianceBytes;
    }
  }
  return static_cast<uint32_t>(marker_count);
}

[[noreturn]] void Reject(const std::string& what) { throw Error("glint UDP packet: " + what); }

}  // namespace

uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc) {
  crc = ~crc;
  for (; size >= 8; size -= 8, data += 8) {
    const uint32_t lo = GetU32(data) ^ crc;
    const uint32_t hi = GetU32(data + 4);
    crc = kCrc[7][lo & 0xFFu] ^ kCrc[6][(lo >> 8) & 0xFFu] ^ kCrc[5][(lo >> 16) & 0xFFu] ^ kCrc[4][lo >> 24] ^
          kCrc[3][hi & 0xFFu] ^ kCrc[2][(hi >> 8) & 0xFFu] ^ kCrc[1][(hi >> 16) & 0xFFu] ^ kCrc[0][hi >> 24];
  }
  for (; size > 0; --size, ++data) crc = kCrc[0][(crc ^ *data) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

UdpEncodeResult EncodeUdpFrame(const LiveFrame& frame,
                               uint32_t sequence,
                               double send_host_time,
                               size_t max_datagram_bytes,
                               DatagramBatch* out,
                               uint8_t version) {
  GLINT_CHECK(out != nullptr);
  GLINT_CHECK_MSG(version == kUdpVersion || version == kUdpVersionCovariance, "UDP version " << int{version});
  GLINT_CHECK_MSG(max_datagram_bytes >= kUdpMinDatagramBytes && max_datagram_bytes <= kUdpMaxDatagramBytes,
                  "max_datagram_bytes " << max_datagram_bytes);
  UdpEncodeResult result;
  size_t marker_count = 0;
  for (const LiveMarker& m : frame.markers) marker_count += detail::MarkerSendable(m) ? 1 : 0;
  result.markers_omitted = frame.markers.size() - marker_count;
  size_t payload_bytes = kUdpFrameHeaderBytes + kUdpMarkerBytes * marker_count;
  if (version == kUdpVersionCovariance) payload_bytes += kUdpCovarianceBytes * marker_count;
  for (const LiveRigidBody& b : frame.bodies)
    payload_bytes += kUdpBodyFixedBytes + Padded4(detail::NameBytes(b.name, kUdpMaxNameBytes));
  result.payload_bytes = payload_bytes;

  const size_t chunk = max_datagram_bytes - kUdpDatagramHeaderBytes;
  const size_t fragments = (payload_bytes + chunk - 1) / chunk;
  GLINT_CHECK_MSG(fragments <= 0xFFFF && payload_bytes <= kUdpMaxFrameBytes, "frame of " << payload_bytes << " bytes");

  if (fragments == 1) {
    // The common case: the payload is written in place behind the header, no copy.
    uint8_t* d = out->Append(kUdpDatagramHeaderBytes + payload_bytes);
    WritePayload(frame, send_host_time, marker_count, version, d + kUdpDatagramHeaderBytes);
  } else {
    thread_local std::vector<uint8_t> payload;
    payload.resize(payload_bytes);
    WritePayload(frame, send_host_time, marker_count, version, payload.data());
    for (size_t i = 0; i < fragments; ++i) {
      const size_t offset = i * chunk;
      const size_t n = std::min(chunk, payload_bytes - offset);
      uint8_t* d = out->Append(kUdpDatagramHeaderBytes + n);
      std::memcpy(d + kUdpDatagramHeaderBytes, payload.data() + offset, n);
    }
  }
  const size_t first = out->count() - fragments;
  for (size_t i = 0; i < fragments; ++i) {
    uint8_t* d = out->data(first + i);
    std::memcpy(d, kUdpMagic, 4);
    d[8] = version;
    d[9] = kUdpTypeFrame;
    PutU16(d + 10, static_cast<uint16_t>(i));
    PutU16(d + 12, static_cast<uint16_t>(fragments));
    PutU16(d + 14, 0);
    PutU32(d + 16, sequence);
    PutU32(d + 20, static_cast<uint32_t>(payload_bytes));
    PutU32(d + 24, static_cast<uint32_t>(i * chunk));
    PutU32(d + 4, Crc32(d + 8, out->size(first + i) - 8));
  }
  return result;
}

UdpDatagramHeader ParseUdpDatagramHeader(const uint8_t* data, size_t size) {
  if (size < kUdpDatagramHeaderBytes) {
    Reject("truncated: " + std::to_string(size) + " bytes, a datagram header needs " +
           std::to_string(kUdpDatagramHeaderBytes));
  }
  if (std::memcmp(data, kUdpMagic, 4) != 0) Reject("not a Glint packet: the first 4 bytes are not \"GLNT\"");
  if (data[8] != kUdpVersion && data[8] != kUdpVersionCovariance) {
    Reject("version " + std::to_string(data[8]) + ", this decoder reads versions " + std::to_string(kUdpVersion) +
           " and " + std::to_string(kUdpVersionCovariance));
  }
  const uint32_t crc = Crc32(data + 8, size - 8);
  if (crc != GetU32(data + 4)) {
    Reject("CRC mismatch in a datagram of " + std::to_string(size) + " bytes (garbled or truncated)");
  }
  UdpDatagramHeader h;
  h.version = data[8];
  h.type = data[9];
  h.fragment_index = GetU16(data + 10);
  h.fragment_count = GetU16(data + 12);
  h.sequence = GetU32(data + 16);
  h.frame_bytes = GetU32(data + 20);
  h.fragment_offset = GetU32(data + 24);
  if (h.type != kUdpTypeFrame) Reject("packet type " + std::to_string(h.type) + ", expected 1 (frame)");
  if (h.fragment_count == 0 || h.fragment_index >= h.fragment_count) {
    Reject("fragment " + std::to_string(h.fragment_index) + " of " + std::to_string(h.fragment_count));
  }
  if (h.frame_bytes < kUdpFrameHeaderBytes || h.frame_bytes > kUdpMaxFrameBytes) {
    Reject("frame size " + std::to_string(h.frame_bytes) + " bytes, expected " + std::to_string(kUdpFrameHeaderBytes) +
           ".." + std::to_string(kUdpMaxFrameBytes));
  }
  if (h.frame_bytes > size_t{h.fragment_count} * (kUdpMaxDatagramBytes - kUdpDatagramHeaderBytes)) {
    Reject("frame size " + std::to_string(h.frame_bytes) + " bytes cannot be carried by " +
           std::to_string(h.fragment_count) + " fragments");
  }
  const size_t n = size - kUdpDatagramHeaderBytes;
  const bool last = h.fragment_index + 1 == h.fragment_count;
  if (size_t{h.fragment_offset} + n > h.frame_bytes || (last && h.fragment_offset + n != h.frame_bytes) ||
      (h.fragment_index == 0 && h.fragment_offset != 0) || (!last && n == 0)) {
    Reject("fragment " + std::to_string(h.fragment_index) + " of " + std::to_string(h.fragment_count) + ": " +
           std::to_string(n) + " bytes at offset " + std::to_string(h.fragment_offset) + " do not fit a frame of " +
           std::to_string(h.frame_bytes) + " bytes");
  }
  return h;
}

namespace {
// Decodes a complete frame payload (the fragments' payloads put together). Throws glint::Error for a
// payload whose size does not match its counts or whose fields are out of range.
UdpFrame DecodeUdpFramePayload(const uint8_t* data, size_t size, uint32_t sequence, uint8_t version) {
  if (size < kUdpFrameHeaderBytes) {
    Reject("frame payload truncated: " + std::to_string(size) + " bytes, its header needs " +
           std::to_string(kUdpFrameHeaderBytes));
  }
  UdpFrame out;
  out.sequence = sequence;
  LiveFrame& f = out.frame;
  f.frame_index = static_cast<int64_t>(GetU64(data + 0));
  f.timestamp = GetF64(data + 8);
  f.capture_host_time = GetF64(data + 16);
  out.send_host_time = GetF64(data + 24);
  const uint32_t markers = GetU32(data + 32);
  const uint32_t bodies = GetU32(data + 36);
  f.cameras = GetU16(data + 40);
  if (!std::isfinite(f.timestamp) || !std::isfinite(f.capture_host_time) || !std::isfinite(out.send_host_time)) {
    Reject("frame " + std::to_string(f.frame_index) + ": a time is not finite");
  }
  const size_t covariance_bytes = version == kUdpVersionCovariance ? size_t{markers} * kUdpCovarianceBytes : 0;
  const size_t fixed =
      kUdpFrameHeaderBytes + size_t{markers} * kUdpMarkerBytes + size_t{bodies} * kUdpBodyFixedBytes + covariance_bytes;
  if (fixed > size) {
    Reject("frame " + std::to_string(f.frame_index) + " says " + std::to_string(markers) + " markers and " +
           std::to_string(bodies) + " bodies, which need at least " + std::to_string(fixed) + " bytes; it has " +
           std::to_string(size));
  }
  const uint8_t* p = data + kUdpFrameHeaderBytes;
  f.markers.resize(markers);
  for (uint32_t i = 0; i < markers; ++i, p += kUdpMarkerBytes) {
    LiveMarker& m = f.markers[i];
    m.id = static_cast<int32_t>(GetU32(p));
    const float x = GetF32(p + 4), y = GetF32(p + 8), z = GetF32(p + 12);
    m.residual_m = GetF32(p + 16);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) || !std::isfinite(m.residual_m)) {
      Reject("frame " + std::to_string(f.frame_index) + ", marker " + std::to_string(i) + ": a value is not finite");
    }
    m.position = Eigen::Vector3d(x, y, z);
    m.cameras = p[20];
    m.predicted = (p[21] & kUdpMarkerPredicted) != 0;
  }
  const uint8_t* end = data + size;
  f.bodies.resize(bodies);
  for (uint32_t i = 0; i < bodies; ++i) {
    LiveRigidBody& b = f.bodies[i];
    const std::string where = "frame " + std::to_string(f.frame_index) + ", body " + std::to_string(i);
    if (end - p < static_cast<ptrdiff_t>(kUdpBodyFixedBytes)) Reject(where + ": truncated");
    const size_t record = kUdpBodyFixedBytes + Padded4(p[5]);
    if (end - p < static_cast<ptrdiff_t>(record)) Reject(where + ": truncated in its name");
    b.id = static_cast<int32_t>(GetU32(p));
    b.tracked = (p[4] & kUdpBodyTracked) != 0;
    b.markers = GetU16(p + 6);
    float v[8];
    for (int k = 0; k < 8; ++k) {
      v[k] = GetF32(p + 8 + 4 * k);
      if (!std::isfinite(v[k])) Reject(where + ": a value is not finite");
    }
    const Eigen::Quaterniond q(v[3], v[0], v[1], v[2]);
    if (q.norm() < 0.5 || q.norm() > 1.5) Reject(where + ": the quaternion is not a rotation");
    b.world_from_body = Pose(q, Eigen::Vector3d(v[4], v[5], v[6]));
    b.rms_m = v[7];
    b.name.assign(reinterpret_cast<const char*>(p + kUdpBodyFixedBytes), p[5]);
    p += record;
  }
  if (covariance_bytes > 0 && end - p >= static_cast<ptrdiff_t>(covariance_bytes)) {
    for (uint32_t i = 0; i < markers; ++i, p += kUdpCovarianceBytes) {
      PositionCovariance& c = f.markers[i].covariance;
      for (int k = 0; k < 6; ++k) c.upper[k] = GetF32(p + 4 * k);
      const bool finite = std::all_of(c.upper.begin(), c.upper.end(), [](float v) { return std::isfinite(v); });
      if (!finite)
        Reject("frame " + std::to_string(f.frame_index) + ", marker " + std::to_string(i) +
               ": a covariance is not finite");
    }
  }
  if (p != end) {
    Reject("frame " + std::to_string(f.frame_index) + ": " + std::to_string(end - p) +
           " bytes left over after its markers and bodies");
  }
  return out;
}
}  // namespace

void UdpFrameAssembler::Start(const UdpDatagramHeader& header) {
  if (active_) ++frames_abandoned_;
  active_ = true;
  any_frame_ = true;
  current_ = header;
  last_sequence_ = header.sequence;
  // The buffer only grows (to kUdpMaxFrameBytes at most): frames of alternating sizes cost no
  // allocation or clearing each.
  if (payload_.size() < header.frame_bytes) payload_.resize(header.frame_bytes);
  received_.assign(header.fragment_count, false);
  fragments_received_ = 0;
  bytes_received_ = 0;
}

std::optional<UdpFrame> UdpFrameAssembler::Add(const uint8_t* data, size_t size) {
  const UdpDatagramHeader h = ParseUdpDatagramHeader(data, size);
  const int32_t age = static_cast<int32_t>(h.sequence - last_sequence_);  // modulo 2^32
  if (!any_frame_ || age > 0 || age < -kUdpResyncWindow) {
    // Newer, or so much older that the sequence was forged or the sender restarted: resynchronise on
    // it rather than ignore every genuine frame until the numbers catch up.
    if (any_frame_ && age < -kUdpResyncWindow) ++resyncs_;
    Start(h);
  } else if (age < 0 || !active_) {
    ++fragments_ignored_;  // an older frame, or a repeat of one already delivered
    return std::nullopt;
  } else if (h.fragment_count != current_.fragment_count || h.frame_bytes != current_.frame_bytes) {
    Reject("fragment " + std::to_string(h.fragment_index) + " of frame sequence " + std::to_string(h.sequence) +
           " disagrees with the earlier fragments on the fragment count or the frame size");
  }
  if (received_[h.fragment_index]) {
    ++fragments_ignored_;
    return std::nullopt;
  }
  const size_t n = size - kUdpDatagramHeaderBytes;
  std::memcpy(payload_.data() + h.fragment_offset, data + kUdpDatagramHeaderBytes, n);
  received_[h.fragment_index] = true;
  ++fragments_received_;
  bytes_received_ += n;
  if (fragments_received_ < current_.fragment_count) return std::nullopt;
  active_ = false;
  if (bytes_received_ != current_.frame_bytes) {
    Reject("the fragments of frame sequence " + std::to_string(h.sequence) + " hold " +
           std::to_string(bytes_received_) + " bytes, the frame has " + std::to_string(current_.frame_bytes));
  }
  UdpFrame frame = DecodeUdpFramePayload(payload_.data(), current_.frame_bytes, current_.sequence, current_.version);
  ++frames_completed_;
  return frame;
}

UdpFrame DecodeUdpFrame(const DatagramBatch& datagrams) {
  UdpFrameAssembler assembler;
  for (size_t i = 0; i < datagrams.count(); ++i) {
    std::optional<UdpFrame> frame = assembler.Add(datagrams.data(i), datagrams.size(i));
    if (frame && i + 1 == datagrams.count()) return std::move(*frame);
    if (frame) Reject("datagrams left over after a complete frame");
  }
  Reject("the " + std::to_string(datagrams.count()) + " datagrams do not make one complete frame");
}

}  // namespace glint::live
