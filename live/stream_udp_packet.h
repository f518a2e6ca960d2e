#pragma once
// Glint's binary UDP packet, versions 1 and 2: the encoder the udp:// stream uses and the decoder a
// receiving tool (or a test) uses. Everything is little-endian; docs/streaming.md lays it out byte by
// byte. Version 2 (udp://...?version=2) is version 1 followed by each marker's position covariance.
//
// A frame is encoded into one payload:
//   frame header (48 bytes): frame index, timestamp, capture host time, send host time, counts, cameras;
//   markers (24 bytes each): id, x, y, z (float32, m), residual (m), cameras, flags (bit 0: predicted);
//   bodies (40 bytes + name, padded to 4): id, flags (bit 0: tracked), markers, quaternion x y z w,
//   translation (m), rms (m), name (UTF-8);
//   version 2 only, after the bodies: per marker (same order) 24 bytes, its 3×3 position covariance
//   (float32 ×6, m², upper triangle xx xy xz yy yz zz; all 0 where unknown).
// The payload travels in one or more datagrams (fragments), each with a 28-byte header: magic "GLNT",
// a CRC-32 of the rest of the datagram, version, type, fragment index and count, the stream's frame
// sequence number, the payload size and this fragment's offset in it.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "live/live_frame.h"
#include "live/stream_socket.h"

namespace glint::live {

inline constexpr uint8_t kUdpMagic[4] = {'G', 'L', 'N', 'T'};
inline constexpr uint8_t kUdpVersion = 1;            // what a stream sends unless asked for another
inline constexpr uint8_t kUdpVersionCovariance = 2;  // version 1 + the markers' covariances
inline constexpr size_t kUdpCovarianceBytes = 24;    // per marker, version 2
inline constexpr uint8_t kUdpTypeFrame = 1;
inline constexpr size_t kUdpDatagramHeaderBytes = 28;
inline constexpr size_t kUdpFrameHeaderBytes = 48;
inline constexpr size_t kUdpMarkerBytes = 24;
inline constexpr size_t kUdpBodyFixedBytes = 40;     // plus the name, padded to a multiple of 4
inline constexpr size_t kUdpMaxNameBytes = 255;      // longer body names are cut (at a UTF-8 boundary)
inline constexpr size_t kUdpMinDatagramBytes = 512;  // so that 65535 fragments hold the largest frame
inline constexpr size_t kUdpMaxDatagramBytes = kMaxDatagramBytes;
inline constexpr size_t kUdpMaxFrameBytes = size_t{16} << 20;  // a receiver never allocates more per frame
// A sequence number this far behind the frame being assembled is not a late fragment but a restart of
// the sender (or a forged number ahead): the receiver resynchronises on it.
inline constexpr int32_t kUdpResyncWindow = 1024;

inline constexpr uint8_t kUdpMarkerPredicted = 1;  // marker flags
inline constexpr uint8_t kUdpBodyTracked = 1;      // body flags

// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), the same as zlib's crc32 and Python's
// zlib.crc32; `crc` is the CRC of the bytes before these, to continue a running one. Sliced by 8 bytes.
uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc = 0);

// What the encoder reports beyond the datagrams.
struct UdpEncodeResult {
  size_t payload_bytes = 0;    // size of the frame payload before fragmentation
  size_t markers_omitted = 0;  // markers left out for a non-finite position
};

// Encodes `frame` as the datagrams of one frame (appended to `out`), each at most `max_datagram_bytes`
// (kUdpMinDatagramBytes..kUdpMaxDatagramBytes). `sequence` numbers the stream's frames (a receiver
// sees a gap when frames are lost); `send_host_time` is CLOCK_MONOTONIC seconds at sending. Never
// writes a non-finite number (see LiveStream::Send for what happens to them). A frame larger than
// kUdpMaxFrameBytes (about 690 000 markers) is a bug of the caller (GLINT_CHECK).
// `version` is kUdpVersion or kUdpVersionCovariance.
UdpEncodeResult EncodeUdpFrame(const LiveFrame& frame,
                               uint32_t sequence,
                               double send_host_time,
                               size_t max_datagram_bytes,
                               DatagramBatch* out,
                               uint8_t version = kUdpVersion);

// The header of one datagram.
struct UdpDatagramHeader {
  uint8_t version = kUdpVersion;
  uint8_t type = kUdpTypeFrame;
  uint16_t fragment_index = 0;
  uint16_t fragment_count = 1;
  uint32_t sequence = 0;
  uint32_t frame_bytes = 0;      // size of the whole frame payload
  uint32_t fragment_offset = 0;  // where this fragment's payload goes in the frame payload
};

// Checks one datagram (size, magic, CRC, version, type, fragment fields) and returns its header. Throws
// glint::Error saying what is wrong ("truncated: 12 bytes, a header needs 28", "CRC mismatch", ...).
UdpDatagramHeader ParseUdpDatagramHeader(const uint8_t* data, size_t size);

// A decoded frame.
struct UdpFrame {
  uint32_t sequence = 0;
  double send_host_time = 0.0;  // s, CLOCK_MONOTONIC of the sender when it encoded the frame
  LiveFrame frame;              // LiveMarker::position and the body poses came as float32
};

// Decodes the datagrams of one frame, in any order (all of them, nothing else). Throws glint::Error.
UdpFrame DecodeUdpFrame(const DatagramBatch& datagrams);

// Puts fragments back together on the receiving side. It holds one frame at a time: a datagram of a
// newer sequence number abandons the frame being assembled (counted), one of an older one is ignored.
class UdpFrameAssembler {
 public:
  // Adds one received datagram. Returns the frame when it completes one, nullopt while fragments are
  // missing or for a stale or repeated fragment. Throws glint::Error for a datagram that is not a valid
  // Glint packet (it is ignored; the caller may count it and go on) and for a frame whose fragments do
  // not fit together or whose payload does not decode (that frame is dropped).
  std::optional<UdpFrame> Add(const uint8_t* data, size_t size);

  uint64_t frames_completed() const { return frames_completed_; }
  uint64_t frames_abandoned() const { return frames_abandoned_; }  // a fragment never came
  uint64_t fragments_ignored() const { return fragments_ignored_; }
  uint64_t resyncs() const { return resyncs_; }  // sequence jumps back beyond kUdpResyncWindow

 private:
  void Start(const UdpDatagramHeader& header);

  bool active_ = false;
  bool any_frame_ = false;
  UdpDatagramHeader current_;
  std::vector<uint8_t> payload_;
  std::vector<bool> received_;
  size_t fragments_received_ = 0;
  size_t bytes_received_ = 0;
  uint32_t last_sequence_ = 0;
  uint64_t frames_completed_ = 0;
  uint64_t frames_abandoned_ = 0;
  uint64_t fragments_ignored_ = 0;
  uint64_t resyncs_ = 0;
};

}  // namespace glint::live
