#include "live/natnet_protocol.h"

#include <cstring>

#include "core/error.h"

namespace glint::live::natnet {

namespace {

// Appends little-endian fields to a packet and fills in its size at the end.
class Writer {
 public:
  explicit Writer(uint16_t id) { U16(id), U16(0); }
  void U8(uint8_t v) { bytes_.push_back(v); }
  void U16(uint16_t v) { Raw(&v, 2); }
  void I16(int16_t v) { Raw(&v, 2); }
  void U32(uint32_t v) { Raw(&v, 4); }
  void I32(int32_t v) { Raw(&v, 4); }
  void U64(uint64_t v) { Raw(&v, 8); }
  void F32(float v) { Raw(&v, 4); }
  void F64(double v) { Raw(&v, 8); }
  void Vec(const Vec3& v) { Raw(v.data(), 12); }
  void Count(size_t n) { U32(static_cast<uint32_t>(n)); }
  void Cstr(const std::string& s) {
    Raw(s.data(), s.size());
    U8(0);
  }
  // `s` NUL-padded to `size` bytes (at least one NUL), the padding taken from `after_nul` when it fits.
  void Fixed(const std::string& s, const std::string& after_nul, size_t size) {
    const size_t n = std::min(s.size(), size - 1);
    Raw(s.data(), n);
    const size_t begin = bytes_.size();
    bytes_.resize(begin + size - n, 0);
    if (n == s.size() && after_nul.size() == size - n - 1) {
      std::memcpy(bytes_.data() + begin + 1, after_nul.data(), after_nul.size());
    }
  }
  void Raw(const void* p, size_t n) {
    static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "NatNet is little-endian, as this host");
    const uint8_t* b = static_cast<const uint8_t*>(p);
    bytes_.insert(bytes_.end(), b, b + n);
  }
  std::vector<uint8_t> Finish() {
    const size_t payload = bytes_.size() - kHeaderBytes;
    GLINT_CHECK_MSG(payload <= kMaxPayloadBytes, "NatNet payload of " << payload << " bytes");
    const uint16_t size = static_cast<uint16_t>(payload);
    std::memcpy(bytes_.data() + 2, &size, 2);
    return std::move(bytes_);
  }

 private:
  std::vector<uint8_t> bytes_;
};

// Reads little-endian fields of one payload; every read is checked against its end.
class Reader {
 public:
  Reader(const Packet& p, const char* what) : data_(p.payload), size_(p.size), what_(what) {}
  template <typename T>
  T Get() {
    Need(sizeof(T), "a field");
    T v;
    std::memcpy(&v, data_ + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  Vec3 Vec() {
    Vec3 v;
    for (float& f : v) f = Get<float>();
    return v;
  }
  // A count of items of at least `item_bytes` each that must fit in what is left.
  size_t Count(size_t item_bytes, const char* of) {
    const uint32_t n = Get<uint32_t>();
    if (item_bytes > 0 && n > (size_ - at_) / item_bytes) {
      Fail(std::string("a count of ") + std::to_string(n) + " " + of + " that cannot fit in the " +
           std::to_string(size_ - at_) + " bytes left");
    }
    return n;
  }
  std::string Cstr() {
    const void* end = std::memchr(data_ + at_, 0, size_ - at_);
    if (end == nullptr) Fail("a NUL-terminated string");
    const size_t n = static_cast<const uint8_t*>(end) - (data_ + at_);
    std::string s(reinterpret_cast<const char*>(data_ + at_), n);
    at_ += n + 1;
    return s;
  }
  NameField Fixed(size_t size) {
    Need(size, "a fixed-size name");
    const char* p = reinterpret_cast<const char*>(data_ + at_);
    at_ += size;
    NameField f;
    f.name.assign(p, strnlen(p, size));
    if (f.name.size() < size) {
      f.after_nul.assign(p + f.name.size() + 1, size - f.name.size() - 1);
      if (f.after_nul.find_first_not_of('\0') == std::string::npos) f.after_nul.clear();
    }
    return f;
  }
  Version Ver() {
    Version v;
    for (uint8_t& b : v) b = Get<uint8_t>();
    return v;
  }
  void End() {
    if (at_ != size_) Fail(std::to_string(size_ - at_) + " bytes left over");
  }
  size_t left() const { return size_ - at_; }

  [[noreturn]] void Fail(const std::string& what) const {
    throw Error(std::string("NatNet ") + what_ + " payload of " + std::to_string(size_) + " bytes, at byte " +
                std::to_string(at_) + ": " + what);
  }

 private:
  void Need(size_t n, const char* what) {
    if (size_ - at_ < n) Fail(std::string("truncated: expected ") + what + " of " + std::to_string(n) + " bytes");
  }
  const uint8_t* data_;
  size_t size_;
  size_t at_ = 0;
  const char* what_;
};

void WriteBody(Writer& w, const FrameRigidBody& b) {
  w.I32(b.id);
  w.Vec(b.position);
  for (float q : b.rotation) w.F32(q);
  w.F32(b.mean_error);
  w.I16(b.flags);
}

FrameRigidBody ReadBody(Reader& r) {
  FrameRigidBody b;
  b.id = r.Get<int32_t>();
  b.position = r.Vec();
  for (float& q : b.rotation) q = r.Get<float>();
  b.mean_error = r.Get<float>();
  b.flags = r.Get<int16_t>();
  return b;
}

constexpr size_t kBodyBytes = 4 + 12 + 16 + 4 + 2;
constexpr size_t kLabelledMarkerBytes = 4 + 12 + 4 + 2 + 4;

void WriteDevices(Writer& w, const std::vector<FrameDevice>& devices) {
  w.Count(devices.size());
  for (const FrameDevice& d : devices) {
    w.I32(d.id);
    w.Count(d.channels.size());
    for (const auto& c : d.channels) {
      w.Count(c.size());
      for (float v : c) w.F32(v);
    }
  }
}

std::vector<FrameDevice> ReadDevices(Reader& r) {
  std::vector<FrameDevice> devices(r.Count(8, "devices"));
  for (FrameDevice& d : devices) {
    d.id = r.Get<int32_t>();
    d.channels.resize(r.Count(4, "channels"));
    for (auto& c : d.channels) {
      c.resize(r.Count(4, "samples"));
      for (float& v : c) v = r.Get<float>();
    }
  }
  return devices;
}

void Expect(const Packet& p, uint16_t id, const char* what) {
  if (p.id != id) throw Error(std::string("NatNet packet of id ") + std::to_string(p.id) + " is not " + what);
}

}  // namespace

std::vector<uint8_t> EncodeConnect(MessageId id, const ConnectRequest& request) {
  GLINT_CHECK(id == kConnect || id == kDiscovery);
  Writer w(id);
  w.Fixed(request.client_name, request.client_name_padding, kNameFieldBytes);
  w.Raw(request.version1.data(), 4);
  w.Raw(request.version2.data(), 4);
  return w.Finish();
}

std::vector<uint8_t> EncodeServerInfo(const ServerInfo& info) {
  Writer w(kServerInfo);
  w.Fixed(info.app_name, info.app_name_padding, kNameFieldBytes);
  w.Raw(info.app_version.data(), 4);
  w.Raw(info.natnet_version.data(), 4);
  w.U64(info.clock_frequency);
  w.U16(info.data_port);
  w.U8(info.multicast ? 1 : 0);
  w.Raw(info.multicast_address.data(), 4);
  return w.Finish();
}

std::vector<uint8_t> EncodeModelDefinitions(const std::vector<Model>& models) {
  Writer w(kModelDef);
  w.Count(models.size());
  for (const Model& m : models) {
    GLINT_CHECK(m.type == 0 || m.type == 1);
    w.U32(m.type);
    if (m.type == 0) {
      w.Cstr(m.marker_set.name);
      w.Count(m.marker_set.marker_names.size());
      for (const std::string& n : m.marker_set.marker_names) w.Cstr(n);
    } else {
      const RigidBodyModel& b = m.rigid_body;
      GLINT_CHECK(b.active_labels.size() == b.markers.size());
      w.Cstr(b.name);
      w.I32(b.id);
      w.I32(b.parent_id);
      w.Vec(b.offset);
      w.Count(b.markers.size());
      for (const Vec3& p : b.markers) w.Vec(p);
      for (int32_t l : b.active_labels) w.I32(l);
    }
  }
  return w.Finish();
}

std::vector<uint8_t> EncodeFrame(const Frame& f) {
  Writer w(kFrameOfData);
  w.U32(f.frame_number);
  w.Count(f.marker_sets.size());
  for (const FrameMarkerSet& s : f.marker_sets) {
    w.Cstr(s.name);
    w.Count(s.markers.size());
    for (const Vec3& p : s.markers) w.Vec(p);
  }
  w.Count(f.other_markers.size());
  for (const Vec3& p : f.other_markers) w.Vec(p);
  w.Count(f.rigid_bodies.size());
  for (const FrameRigidBody& b : f.rigid_bodies) WriteBody(w, b);
  w.Count(f.skeletons.size());
  for (const FrameSkeleton& s : f.skeletons) {
    w.I32(s.id);
    w.Count(s.bodies.size());
    for (const FrameRigidBody& b : s.bodies) WriteBody(w, b);
  }
  w.Count(f.labelled_markers.size());
  for (const FrameLabelledMarker& m : f.labelled_markers) {
    w.U32(m.id);
    w.Vec(m.position);
    w.F32(m.size);
    w.I16(m.flags);
    w.F32(m.residual);
  }
  WriteDevices(w, f.force_plates);
  WriteDevices(w, f.devices);
  w.U32(f.timecode);
  w.U32(f.timecode_subframe);
  w.F64(f.timestamp);
  w.U64(f.mid_exposure);
  w.U64(f.data_received);
  w.U64(f.transmit);
  w.I16(f.flags);
  w.U32(f.end_of_data);
  return w.Finish();
}

std::vector<uint8_t> EncodeEchoRequest(uint64_t client_time) {
  Writer w(kEchoRequest);
  w.U64(client_time);
  return w.Finish();
}

std::vector<uint8_t> EncodeEchoResponse(uint64_t client_time, uint64_t server_time) {
  Writer w(kEchoResponse);
  w.U64(client_time);
  w.U64(server_time);
  return w.Finish();
}

std::vector<uint8_t> EncodeString(MessageId id, const std::string& text) {
  Writer w(id);
  w.Cstr(text.substr(0, text.find('\0')));
  return w.Finish();
}

std::vector<uint8_t> EncodeEmpty(MessageId id) { return Writer(id).Finish(); }

std::vector<uint8_t> EncodeResponseCode(int32_t code) {
  Writer w(kResponse);
  w.I32(code);
  return w.Finish();
}

std::vector<uint8_t> EncodeResponseFloat(float value) {
  Writer w(kResponse);
  w.F32(value);
  return w.Finish();
}

Packet ReadPacket(const uint8_t* data, size_t size) {
  if (size < kHeaderBytes) {
    throw Error("NatNet packet of " + std::to_string(size) + " bytes: shorter than the 4-byte header");
  }
  Packet p;
  std::memcpy(&p.id, data, 2);
  uint16_t declared = 0;
  std::memcpy(&declared, data + 2, 2);
  if (declared != size - kHeaderBytes) {
    throw Error("NatNet packet of id " + std::to_string(p.id) + ": header says " + std::to_string(declared) +
                " payload bytes, the datagram has " + std::to_string(size - kHeaderBytes));
  }
  p.payload = data + kHeaderBytes;
  p.size = declared;
  return p;
}

ConnectRequest DecodeConnect(const Packet& p) {
  if (p.id != kConnect && p.id != kDiscovery) Expect(p, kConnect, "a connect or discovery request");
  Reader r(p, p.id == kConnect ? "connect" : "discovery");
  ConnectRequest c;
  NameField name = r.Fixed(kNameFieldBytes);
  c.client_name = std::move(name.name);
  c.client_name_padding = std::move(name.after_nul);
  c.version1 = r.Ver();
  c.version2 = r.Ver();
  r.End();
  return c;
}

ServerInfo DecodeServerInfo(const Packet& p) {
  Expect(p, kServerInfo, "server info");
  Reader r(p, "server info");
  ServerInfo s;
  NameField name = r.Fixed(kNameFieldBytes);
  s.app_name = std::move(name.name);
  s.app_name_padding = std::move(name.after_nul);
  s.app_version = r.Ver();
  s.natnet_version = r.Ver();
  s.clock_frequency = r.Get<uint64_t>();
  s.data_port = r.Get<uint16_t>();
  s.multicast = r.Get<uint8_t>() != 0;
  for (uint8_t& b : s.multicast_address) b = r.Get<uint8_t>();
  r.End();
  return s;
}

std::vector<Model> DecodeModelDefinitions(const Packet& p) {
  Expect(p, kModelDef, "model definitions");
  Reader r(p, "model definitions");
  std::vector<Model> models(r.Count(4, "models"));
  for (Model& m : models) {
    m.type = r.Get<uint32_t>();
    if (m.type == 0) {
      m.marker_set.name = r.Cstr();
      m.marker_set.marker_names.resize(r.Count(1, "marker names"));
      for (std::string& n : m.marker_set.marker_names) n = r.Cstr();
    } else if (m.type == 1) {
      RigidBodyModel& b = m.rigid_body;
      b.name = r.Cstr();
      b.id = r.Get<int32_t>();
      b.parent_id = r.Get<int32_t>();
      b.offset = r.Vec();
      b.markers.resize(r.Count(16, "rigid body markers"));
      for (Vec3& v : b.markers) v = r.Vec();
      b.active_labels.resize(b.markers.size());
      for (int32_t& l : b.active_labels) l = r.Get<int32_t>();
    } else {
      r.Fail("model type " + std::to_string(m.type) + " (only marker sets 0 and rigid bodies 1 are read)");
    }
  }
  r.End();
  return models;
}

Frame DecodeFrame(const Packet& p) {
  Expect(p, kFrameOfData, "a frame of mocap data");
  Reader r(p, "frame of mocap data");
  Frame f;
  f.frame_number = r.Get<uint32_t>();
  f.marker_sets.resize(r.Count(5, "marker sets"));
  for (FrameMarkerSet& s : f.marker_sets) {
    s.name = r.Cstr();
    s.markers.resize(r.Count(12, "marker set markers"));
    for (Vec3& v : s.markers) v = r.Vec();
  }
  f.other_markers.resize(r.Count(12, "other markers"));
  for (Vec3& v : f.other_markers) v = r.Vec();
  f.rigid_bodies.resize(r.Count(kBodyBytes, "rigid bodies"));
  for (FrameRigidBody& b : f.rigid_bodies) b = ReadBody(r);
  f.skeletons.resize(r.Count(8, "skeletons"));
  for (FrameSkeleton& s : f.skeletons) {
    s.id = r.Get<int32_t>();
    s.bodies.resize(r.Count(kBodyBytes, "skeleton bodies"));
    for (FrameRigidBody& b : s.bodies) b = ReadBody(r);
  }
  f.labelled_markers.resize(r.Count(kLabelledMarkerBytes, "labelled markers"));
  for (FrameLabelledMarker& m : f.labelled_markers) {
    m.id = r.Get<uint32_t>();
    m.position = r.Vec();
    m.size = r.Get<float>();
    m.flags = r.Get<int16_t>();
    m.residual = r.Get<float>();
  }
  f.force_plates = ReadDevices(r);
  f.devices = ReadDevices(r);
  f.timecode = r.Get<uint32_t>();
  f.timecode_subframe = r.Get<uint32_t>();
  f.timestamp = r.Get<double>();
  f.mid_exposure = r.Get<uint64_t>();
  f.data_received = r.Get<uint64_t>();
  f.transmit = r.Get<uint64_t>();
  f.flags = r.Get<int16_t>();
  f.end_of_data = r.Get<uint32_t>();
  r.End();
  return f;
}

uint64_t DecodeEchoRequest(const Packet& p) {
  Expect(p, kEchoRequest, "an echo request");
  Reader r(p, "echo request");
  const uint64_t t = r.Get<uint64_t>();
  r.End();
  return t;
}

std::pair<uint64_t, uint64_t> DecodeEchoResponse(const Packet& p) {
  Expect(p, kEchoResponse, "an echo response");
  Reader r(p, "echo response");
  const uint64_t a = r.Get<uint64_t>();
  const uint64_t b = r.Get<uint64_t>();
  r.End();
  return {a, b};
}

std::string DecodeString(const Packet& p) {
  const char* s = reinterpret_cast<const char*>(p.payload);
  return std::string(s, strnlen(s, p.size));
}

}  // namespace glint::live::natnet
