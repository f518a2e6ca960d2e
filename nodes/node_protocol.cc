#include "nodes/node_protocol.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace glint::nodes {
namespace {

constexpr size_t kHeaderBytes = 4;
constexpr size_t kBlobBytes = 16;

class Writer {
 public:
  explicit Writer(MessageType type) { bytes_ = {'G', 'N', kProtocolVersion, static_cast<uint8_t>(type)}; }
  void U8(uint8_t v) { bytes_.push_back(v); }
  void Uint(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) bytes_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  void F64(double v) {
    uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    Uint(bits, 8);
  }
  void F32(float v) {
    uint32_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    Uint(bits, 4);
  }
  void Str(const std::string& s) {
    const size_t n = std::min(s.size(), kMaxNameBytes);
    U8(static_cast<uint8_t>(n));
    bytes_.insert(bytes_.end(), s.begin(), s.begin() + static_cast<std::ptrdiff_t>(n));
  }
  void Text(const std::string& s) {  // u16 length, at most kMaxTextBytes
    const size_t n = std::min(s.size(), kMaxTextBytes);
    Uint(n, 2);
    bytes_.insert(bytes_.end(), s.begin(), s.begin() + static_cast<std::ptrdiff_t>(n));
  }
  void Bytes(const uint8_t* data, size_t n) { bytes_.insert(bytes_.end(), data, data + n); }
  std::vector<uint8_t> Take() { return std::move(bytes_); }

 private:
  std::vector<uint8_t> bytes_;
};

// Reads fields in order; the first failure is kept (naming the field and its offset) and every later
// read returns zeros, so that a decoder checks ok() once at the end.
class Reader {
 public:
  Reader(const uint8_t* data, size_t size) : data_(data), size_(size), at_(kHeaderBytes) {}
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  void Fail(const std::string& field, const std::string& what) {
    if (ok()) error_ = field + " at byte " + std::to_string(at_) + ": " + what;
  }
  uint64_t Uint(int n, const char* field) {
    if (!ok()) return 0;
    if (size_ - at_ < static_cast<size_t>(n)) {
      Fail(field, "message ends early (" + std::to_string(size_) + " bytes)");
      return 0;
    }
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<uint64_t>(data_[at_ + i]) << (8 * i);
    at_ += n;
    return v;
  }
  double F64(const char* field) {
    const uint64_t bits = Uint(8, field);
    double v = 0.0;
    std::memcpy(&v, &bits, sizeof v);
    if (ok() && !std::isfinite(v)) Fail(field, "not a finite number");
    return ok() ? v : 0.0;
  }
  float F32(const char* field) {
    const uint32_t bits = static_cast<uint32_t>(Uint(4, field));
    float v = 0.0f;
    std::memcpy(&v, &bits, sizeof v);
    if (ok() && !std::isfinite(v)) Fail(field, "not a finite number");
    return ok() ? v : 0.0f;
  }
  std::string Str(const char* field) {
    const size_t n = Uint(1, field);
    if (!ok()) return {};
    if (size_ - at_ < n) {
      Fail(field, "string of " + std::to_string(n) + " bytes runs past the end");
      return {};
    }
    std::string s(reinterpret_cast<const char*>(data_ + at_), n);
    at_ += n;
    return s;
  }
  std::string Text(const char* field) {
    const size_t n = Uint(2, field);
    if (ok() && n > kMaxTextBytes)
      Fail(field, std::to_string(n) + " bytes, more than " + std::to_string(kMaxTextBytes));
    if (!ok()) return {};
    if (size_ - at_ < n) {
      Fail(field, "text of " + std::to_string(n) + " bytes runs past the end");
      return {};
    }
    std::string s(reinterpret_cast<const char*>(data_ + at_), n);
    at_ += n;
    return s;
  }
  std::vector<uint8_t> Bytes(size_t n, const char* field) {
    if (!ok()) return {};
    if (size_ - at_ < n) {
      Fail(field, std::to_string(n) + " bytes run past the end");
      return {};
    }
    std::vector<uint8_t> v(data_ + at_, data_ + at_ + n);
    at_ += n;
    return v;
  }
  size_t remaining() const { return size_ - at_; }
  bool End() {
    if (ok() && at_ != size_) Fail("end", std::to_string(size_ - at_) + " bytes after the message");
    return ok();
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t at_;
  std::string error_;
};

bool Finish(Reader& r, std::string* error) {
  r.End();
  if (!r.ok() && error) *error = r.error();
  return r.ok();
}

bool CheckHeader(const uint8_t* data, size_t size, MessageType want, std::string* error) {
  const std::optional<MessageType> type = PeekMessageType(data, size, error);
  if (!type) return false;
  if (*type != want) {
    if (error)
      *error = "type " + std::to_string(static_cast<int>(*type)) + " where " + std::to_string(static_cast<int>(want)) +
               " was expected";
    return false;
  }
  return true;
}

void WriteClock(Writer& w, const ClockInfo& c) {
  w.U8(c.valid ? 1 : 0);
  w.F64(c.offset);
  w.F64(c.drift);
  w.F64(c.reference);
  w.F64(c.uncertainty);
}

ClockInfo ReadClock(Reader& r) {
  ClockInfo c;
  const uint64_t valid = r.Uint(1, "clock.valid");
  if (valid > 1) r.Fail("clock.valid", "expected 0 or 1");
  c.valid = valid == 1;
  c.offset = r.F64("clock.offset");
  c.drift = r.F64("clock.drift");
  c.reference = r.F64("clock.reference");
  c.uncertainty = r.F64("clock.uncertainty");
  if (std::abs(c.drift) > 0.01) r.Fail("clock.drift", "beyond 1 % (" + std::to_string(c.drift) + ")");
  if (c.uncertainty < 0.0) r.Fail("clock.uncertainty", "negative");
  return c;
}

void WriteStatus(Writer& w, const NodeCameraStatus& s) {
  w.Uint(s.session, 8);
  w.Str(s.camera);
  w.U8(static_cast<uint8_t>(s.state));
  w.Uint(s.source_dropped, 4);
  w.Uint(s.node_dropped, 4);
  w.Uint(s.rejected, 4);
}

NodeCameraStatus ReadStatus(Reader& r) {
  NodeCameraStatus s;
  s.session = r.Uint(8, "session");
  s.camera = r.Str("camera");
  const uint64_t state = r.Uint(1, "state");
  if (state > static_cast<uint64_t>(capture::SourceState::kFailed))
    r.Fail("state", "unknown state " + std::to_string(state));
  s.state = static_cast<capture::SourceState>(state);
  s.source_dropped = static_cast<uint32_t>(r.Uint(4, "source_dropped"));
  s.node_dropped = static_cast<uint32_t>(r.Uint(4, "node_dropped"));
  s.rejected = static_cast<uint32_t>(r.Uint(4, "rejected"));
  return s;
}

uint32_t Fixed24(double v) {
  const double scaled = std::round((v + 0.5) * 256.0);
  return static_cast<uint32_t>(std::clamp(scaled, 0.0, 16777215.0));
}

uint16_t Clamp16(double v) { return static_cast<uint16_t>(std::clamp(std::round(v), 0.0, 65535.0)); }

// cap_hit, the count and 16 bytes per blob (docs/nodes.md).
void WriteBlobs(Writer& w, const BlobList& blobs) {
  const size_t n = std::min<size_t>(blobs.blobs.size(), kMaxBlobsPerMessage);
  w.U8(blobs.cap_hit || n < blobs.blobs.size() ? 1 : 0);
  w.Uint(n, 2);
  for (size_t i = 0; i < n; ++i) {
    const Blob2D& b = blobs.blobs[i];
    w.Uint(Fixed24(b.x), 3);
    w.Uint(Fixed24(b.y), 3);
    w.Uint(Clamp16(b.area), 2);
    w.Uint(Clamp16(b.peak), 2);
    w.F32(static_cast<float>(std::clamp(b.sum, -3.0e38, 3.0e38)));
    w.U8(static_cast<uint8_t>(std::clamp(std::round(b.roundness * 255.0), 0.0, 255.0)));
    w.U8(static_cast<uint8_t>(b.flags & 0xff));
  }
}

// The blobs of WriteBlobs, followed by exactly `after` more bytes of the message.
BlobList ReadBlobs(Reader& r, size_t after) {
  BlobList out;
  const uint64_t cap = r.Uint(1, "cap_hit");
  if (cap > 1) r.Fail("cap_hit", "expected 0 or 1");
  out.cap_hit = cap == 1;
  const size_t n = r.Uint(2, "blob_count");
  if (r.ok() && n > static_cast<size_t>(kMaxBlobsPerMessage))
    r.Fail("blob_count", std::to_string(n) + " is more than " + std::to_string(kMaxBlobsPerMessage));
  if (r.ok() && r.remaining() != n * kBlobBytes + after)
    r.Fail("blobs",
           std::to_string(n) + " blobs need " + std::to_string(n * kBlobBytes) + " bytes, " +
               std::to_string(r.remaining() - std::min(after, r.remaining())) + " follow");
  if (r.ok()) out.blobs.resize(n);
  for (size_t i = 0; i < n && r.ok(); ++i) {
    Blob2D& b = out.blobs[i];
    b.x = static_cast<double>(r.Uint(3, "blob.x")) / 256.0 - 0.5;
    b.y = static_cast<double>(r.Uint(3, "blob.y")) / 256.0 - 0.5;
    b.area = static_cast<double>(r.Uint(2, "blob.area"));
    b.peak = static_cast<double>(r.Uint(2, "blob.peak"));
    b.sum = r.F32("blob.sum");
    b.roundness = static_cast<double>(r.Uint(1, "blob.roundness")) / 255.0;
    b.flags = static_cast<uint32_t>(r.Uint(1, "blob.flags"));
  }
  if (!r.ok()) out.blobs.clear();
  return out;
}

void WriteMask(Writer& w, const RunLengthMask& mask) {
  w.Uint(static_cast<uint64_t>(std::clamp(mask.width, 0, 65535)), 2);
  w.Uint(static_cast<uint64_t>(std::clamp(mask.height, 0, 65535)), 2);
  w.Uint(mask.runs.size(), 4);
  for (const uint32_t r : mask.runs) w.Uint(r, 4);
}

// The runs are checked against the size without making the image.
RunLengthMask ReadMask(Reader& r) {
  RunLengthMask mask;
  mask.width = static_cast<int>(r.Uint(2, "mask_width"));
  mask.height = static_cast<int>(r.Uint(2, "mask_height"));
  const size_t runs = r.Uint(4, "mask_runs");
  if (!r.ok()) return {};
  if ((mask.width == 0) != (mask.height == 0) || mask.width > kMaxMaskSide || mask.height > kMaxMaskSide) {
    r.Fail("mask_width", "expected both 0 (no mask) or 1 to " + std::to_string(kMaxMaskSide) + " px");
    return {};
  }
  const uint64_t pixels = static_cast<uint64_t>(mask.width) * static_cast<uint64_t>(mask.height);
  if (pixels == 0 ? runs != 0 : (runs == 0 || runs > pixels + 1)) {
    r.Fail("mask_runs", std::to_string(runs) + " runs for " + std::to_string(pixels) + " pixels");
    return {};
  }
  if (r.remaining() < runs * 4) {
    r.Fail("mask_runs", std::to_string(runs) + " runs need " + std::to_string(runs * 4) + " bytes");
    return {};
  }
  uint64_t sum = 0;
  mask.runs.resize(runs);
  for (size_t i = 0; i < runs && r.ok(); ++i) {
    mask.runs[i] = static_cast<uint32_t>(r.Uint(4, "mask_run"));
    sum += mask.runs[i];
    if (mask.runs[i] == 0 && i > 0) r.Fail("mask_run", "an empty run after the first");
    if (r.ok() && sum > pixels) r.Fail("mask_run", "the runs add up to more than the mask's pixels");
  }
  if (r.ok() && sum != pixels) r.Fail("mask_run", "the runs add up to fewer than the mask's pixels");
  return r.ok() ? mask : RunLengthMask();
}

}  // namespace

std::optional<MessageType> PeekMessageType(const uint8_t* data, size_t size, std::string* error) {
  auto fail = [&](const std::string& why) -> std::optional<MessageType> {
    if (error) *error = why;
    return std::nullopt;
  };
  if (size < kHeaderBytes) return fail("shorter than the 4-byte header (" + std::to_string(size) + " bytes)");
  if (data[0] != 'G' || data[1] != 'N') return fail("not a Glint node message (no \"GN\" magic)");
  if (data[2] != kProtocolVersion)
    return fail("protocol version " + std::to_string(data[2]) + ", expected " + std::to_string(kProtocolVersion));
  if (data[3] < static_cast<uint8_t>(MessageType::kHello) || data[3] > static_cast<uint8_t>(MessageType::kReply))
    return fail("unknown message type " + std::to_string(data[3]));
  return static_cast<MessageType>(data[3]);
}

std::vector<uint8_t> EncodeHello(const HelloMessage& m) {
  Writer w(MessageType::kHello);
  w.Str(m.token);
  w.Str(m.camera);
  w.Uint(m.sequence, 4);
  w.F64(m.host_send);
  WriteClock(w, m.clock);
  w.F64(m.start_at);
  w.F32(static_cast<float>(m.picture_rate));
  w.Uint(static_cast<uint64_t>(std::clamp(m.picture_width, 0, 65535)), 2);
  w.F64(m.host_realtime);
  return w.Take();
}

bool DecodeHello(const uint8_t* data, size_t size, HelloMessage* out, std::string* error) {
  if (!CheckHeader(data, size, MessageType::kHello, error)) return false;
  Reader r(data, size);
  HelloMessage m;
  m.token = r.Str("token");
  m.camera = r.Str("camera");
  m.sequence = static_cast<uint32_t>(r.Uint(4, "sequence"));
  m.host_send = r.F64("host_send");
  m.clock = ReadClock(r);
  m.start_at = r.F64("start_at");
  if (r.ok() && m.start_at < 0.0) r.Fail("start_at", "negative");
  m.picture_rate = r.F32("picture_rate");
  if (r.ok() && !(m.picture_rate >= 0.0 && m.picture_rate <= kMaxPictureRate))
    r.Fail("picture_rate", "expected 0 to " + std::to_string(static_cast<int>(kMaxPictureRate)) + " Hz");
  m.picture_width = static_cast<int>(r.Uint(2, "picture_width"));
  if (r.ok() && m.picture_rate > 0.0 && (m.picture_width < 16 || m.picture_width > 4096))
    r.Fail("picture_width", "expected 16 to 4096 px with a picture rate");
  m.host_realtime = r.F64("host_realtime");
  if (!Finish(r, error)) return false;
  *out = std::move(m);
  return true;
}

std::vector<uint8_t> EncodePong(const PongMessage& m) {
  Writer w(MessageType::kPong);
  w.Uint(m.session, 8);
  w.Uint(m.sequence, 4);
  w.F64(m.host_send);
  w.F64(m.node_receive);
  w.F64(m.node_send);
  return w.Take();
}

bool DecodePong(const uint8_t* data, size_t size, PongMessage* out, std::string* error) {
  if (!CheckHeader(data, size, MessageType::kPong, error)) return false;
  Reader r(data, size);
  PongMessage m;
  m.session = r.Uint(8, "session");
  m.sequence = static_cast<uint32_t>(r.Uint(4, "sequence"));
  m.host_send = r.F64("host_send");
  m.node_receive = r.F64("node_receive");
  m.node_send = r.F64("node_send");
  if (r.ok() && m.node_send < m.node_receive) r.Fail("node_send", "earlier than node_receive");
  if (!Finish(r, error)) return false;
  *out = m;
  return true;
}

std::vector<uint8_t> EncodeStatus(const NodeCameraStatus& m) {
  Writer w(MessageType::kStatus);
  WriteStatus(w, m);
  w.U8(m.ptp_state);
  w.F64(m.ptp_offset);
  w.F64(m.ptp_uncertainty);
  return w.Take();
}

bool DecodeStatus(const uint8_t* data, size_t size, NodeCameraStatus* out, std::string* error) {
  if (!CheckHeader(data, size, MessageType::kStatus, error)) return false;
  Reader r(data, size);
  NodeCameraStatus m = ReadStatus(r);
  m.ptp_state = static_cast<uint8_t>(r.Uint(1, "ptp_state"));
  if (r.ok() && m.ptp_state > 2) r.Fail("ptp_state", "expected 0, 1 or 2");
  m.ptp_offset = r.F64("ptp_offset");
  m.ptp_uncertainty = r.F64("ptp_uncertainty");
  if (r.ok() && m.ptp_uncertainty < 0.0) r.Fail("ptp_uncertainty", "negative");
  if (!Finish(r, error)) return false;
  *out = std::move(m);
  return true;
}

std::vector<uint8_t> EncodeFrame(const FrameMessage& m) {
  Writer w(MessageType::kFrame);
  WriteStatus(w, m.status);
  w.Uint(static_cast<uint64_t>(m.frame_id), 8);
  w.F64(m.device_timestamp);
  w.F64(m.node_timestamp);
  w.U8(m.host_estimate_valid ? 1 : 0);
  w.F64(m.host_timestamp);
  WriteBlobs(w, m.blobs);
  return w.Take();
}

bool DecodeFrame(const uint8_t* data, size_t size, FrameMessage* out, std::string* error) {
  if (!CheckHeader(data, size, MessageType::kFrame, error)) return false;
  Reader r(data, size);
  FrameMessage m;
  m.status = ReadStatus(r);
  m.frame_id = static_cast<int64_t>(r.Uint(8, "frame_id"));
  if (r.ok() && m.frame_id < 0) r.Fail("frame_id", "negative");
  m.device_timestamp = r.F64("device_timestamp");
  m.node_timestamp = r.F64("node_timestamp");
  const uint64_t valid = r.Uint(1, "host_estimate_valid");
  if (valid > 1) r.Fail("host_estimate_valid", "expected 0 or 1");
  m.host_estimate_valid = valid == 1;
  m.host_timestamp = r.F64("host_timestamp");
  m.blobs = ReadBlobs(r, 0);
  if (!Finish(r, error)) return false;
  *out = std::move(m);
  return true;
}

// The JPEG's length comes before the blobs and the JPEG after them, so that the blobs' count is
// checked against the bytes left as in a frame.
std::vector<uint8_t> EncodePicture(const PictureMessage& m) {
  Writer w(MessageType::kPicture);
  w.Uint(m.session, 8);
  w.Str(m.camera);
  const capture::EncodedPicture& p = m.picture;
  w.Uint(static_cast<uint64_t>(std::max<int64_t>(p.frame_id, 0)), 8);
  w.Uint(static_cast<uint64_t>(std::clamp(p.width, 0, 65535)), 2);
  w.Uint(static_cast<uint64_t>(std::clamp(p.height, 0, 65535)), 2);
  w.F32(static_cast<float>(p.scale));
  const size_t jpeg = std::min<size_t>(p.jpeg.size(), kMaxPictureBytes);
  w.Uint(jpeg, 4);
  WriteBlobs(w, p.blobs);
  w.Bytes(p.jpeg.data(), jpeg);
  return w.Take();
}

bool DecodePicture(const uint8_t* data, size_t size, PictureMessage* out, std::string* error) {
  if (!CheckHeader(data, size, MessageType::kPicture, error)) return false;
  Reader r(data, size);
  PictureMessage m;
  capture::EncodedPicture& p = m.picture;
  m.session = r.Uint(8, "session");
  m.camera = r.Str("camera");
  p.frame_id = static_cast<int64_t>(r.Uint(8, "frame_id"));
  if (r.ok() && p.frame_id < 0) r.Fail("frame_id", "negative");
  p.width = static_cast<int>(r.Uint(2, "width"));
  p.height = static_cast<int>(r.Uint(2, "height"));
  if (r.ok() && (p.width == 0 || p.height == 0)) r.Fail("width", "an empty image");
  p.scale = r.F32("scale");
  if (r.ok() && !(p.scale > 0.0 && p.scale <= 1.0)) r.Fail("scale", "expected (0, 1]");
  const size_t jpeg = r.Uint(4, "jpeg_bytes");
  if (r.ok() && (jpeg < 4 || jpeg > static_cast<size_t>(kMaxPictureBytes)))
    r.Fail("jpeg_bytes", std::to_string(jpeg) + ", expected 4 to " + std::to_string(kMaxPictureBytes));
  p.blobs = ReadBlobs(r, r.ok() ? jpeg : 0);
  if (r.ok()) {
    p.jpeg = r.Bytes(jpeg, "jpeg");
    if (r.ok() && (p.jpeg[0] != 0xff || p.jpeg[1] != 0xd8)) r.Fail("jpeg", "no JPEG start-of-image marker");
  }
  if (!Finish(r, error)) return false;
  *out = std::move(m);
  return true;
}

RunLengthMask RunLengthMask::FromImage(const Image8& mask) {
  RunLengthMask m;
  if (mask.pixels.empty() || mask.width <= 0 || mask.height <= 0) return m;
  m.width = mask.width;
  m.height = mask.height;
  bool masked = false;
  uint32_t run = 0;
  for (const uint8_t p : mask.pixels) {
    if ((p != 0) != masked) {
      m.runs.push_back(run);
      masked = !masked;
      run = 0;
    }
    ++run;
  }
  m.runs.push_back(run);
  return m;
}

Image8 RunLengthMask::ToImage() const {
  Image8 image;
  if (runs.empty()) return image;
  image.width = width;
  image.height = height;
  image.pixels.reserve(static_cast<size_t>(width) * static_cast<size_t>(height));
  for (size_t i = 0; i < runs.size(); ++i) image.pixels.insert(image.pixels.end(), runs[i], i % 2 == 1 ? 255 : 0);
  image.pixels.resize(static_cast<size_t>(width) * static_cast<size_t>(height), 0);  // runs that do not add up
  return image;
}

std::string CheckTakeName(const std::string& take) {
  if (take.empty()) return "an empty take name";
  if (take.size() > kMaxNameBytes) return "a take name of more than 255 bytes";
  if (take == "." || take == "..") return "take \"" + take + "\": not a folder name";
  for (const char ch : take)
    if (ch == '/' || ch == '\\' || static_cast<unsigned char>(ch) < 0x20)
      return "take \"" + take + "\": a folder name without '/', '\\' or control characters is expected";
  return {};
}

std::vector<uint8_t> EncodeControl(const ControlMessage& m) {
  Writer w(MessageType::kControl);
  w.Str(m.token);
  w.Str(m.camera);
  w.Uint(m.request, 4);
  w.U8(static_cast<uint8_t>(m.kind));
  switch (m.kind) {
    case ControlKind::kRecord:
      w.U8(m.record_on ? 1 : 0);
      w.Str(m.take);
      break;
    case ControlKind::kDevice:
      w.U8(static_cast<uint8_t>(m.control));
      w.F64(m.value);
      break;
    case ControlKind::kDetector:
      w.Uint(static_cast<uint64_t>(std::clamp(m.threshold, 0, 65535)), 2);
      WriteMask(w, m.mask);
      break;
  }
  return w.Take();
}

bool DecodeControl(const uint8_t* data, size_t size, ControlMessage* out, std::string* error) {
  if (!CheckHeader(data, size, MessageType::kControl, error)) return false;
  Reader r(data, size);
  ControlMessage m;
  m.token = r.Str("token");
  m.camera = r.Str("camera");
  m.request = static_cast<uint32_t>(r.Uint(4, "request"));
  if (r.ok() && m.request == 0) r.Fail("request", "0 is not a request number");
  const uint64_t kind = r.Uint(1, "kind");
  if (r.ok() && (kind < 1 || kind > 3)) r.Fail("kind", "unknown control " + std::to_string(kind));
  m.kind = static_cast<ControlKind>(kind);
  if (r.ok() && m.kind == ControlKind::kRecord) {
    const uint64_t on = r.Uint(1, "record_on");
    if (on > 1) r.Fail("record_on", "expected 0 or 1");
    m.record_on = on == 1;
    m.take = r.Str("take");
    if (r.ok() && (m.record_on || !m.take.empty()) && !CheckTakeName(m.take).empty())
      r.Fail("take", CheckTakeName(m.take));
  } else if (r.ok() && m.kind == ControlKind::kDevice) {
    const uint64_t control = r.Uint(1, "control");
    if (control > static_cast<uint64_t>(capture::CameraControl::kFrameRate))
      r.Fail("control", "unknown device control " + std::to_string(control));
    m.control = static_cast<capture::CameraControl>(control);
    m.value = r.F64("value");
  } else if (r.ok()) {
    m.threshold = static_cast<int>(r.Uint(2, "threshold"));
    if (r.ok() && m.threshold < 1) r.Fail("threshold", "expected 1 to 65535");
    m.mask = ReadMask(r);
  }
  if (!Finish(r, error)) return false;
  *out = std::move(m);
  return true;
}

std::vector<uint8_t> EncodeReply(const ReplyMessage& m) {
  Writer w(MessageType::kReply);
  w.Uint(m.session, 8);
  w.Str(m.camera);
  w.Uint(m.request, 4);
  w.U8(static_cast<uint8_t>(m.kind));
  w.U8(m.ok ? 1 : 0);
  w.U8(m.recording ? 1 : 0);
  w.Uint(static_cast<uint64_t>(std::max<int64_t>(m.frames, 0)), 8);
  w.F64(m.value);
  w.F64(m.min);
  w.F64(m.max);
  w.Text(m.text);
  return w.Take();
}

bool DecodeReply(const uint8_t* data, size_t size, ReplyMessage* out, std::string* error) {
  if (!CheckHeader(data, size, MessageType::kReply, error)) return false;
  Reader r(data, size);
  ReplyMessage m;
  m.session = r.Uint(8, "session");
  m.camera = r.Str("camera");
  m.request = static_cast<uint32_t>(r.Uint(4, "request"));
  if (r.ok() && m.request == 0) r.Fail("request", "0 is not a request number");
  const uint64_t kind = r.Uint(1, "kind");
  if (r.ok() && (kind < 1 || kind > 3)) r.Fail("kind", "unknown control " + std::to_string(kind));
  m.kind = static_cast<ControlKind>(kind);
  const uint64_t ok = r.Uint(1, "ok");
  if (ok > 1) r.Fail("ok", "expected 0 or 1");
  m.ok = ok == 1;
  const uint64_t recording = r.Uint(1, "recording");
  if (recording > 1) r.Fail("recording", "expected 0 or 1");
  m.recording = recording == 1;
  m.frames = static_cast<int64_t>(r.Uint(8, "frames"));
  if (r.ok() && m.frames < 0) r.Fail("frames", "negative");
  m.value = r.F64("value");
  m.min = r.F64("min");
  m.max = r.F64("max");
  m.text = r.Text("text");
  if (!Finish(r, error)) return false;
  *out = std::move(m);
  return true;
}

}  // namespace glint::nodes
