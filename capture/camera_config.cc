#include "capture/camera_config.h"

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace glint::capture {
namespace {

using nlohmann::json;

// Field access with errors that name the file, the camera and the field.
struct Fields {
  const json& obj;
  std::string where;

  [[noreturn]] void Fail(const std::string& field, const std::string& what) const {
    throw Error(where + ".source." + field + ": " + what);
  }
  bool Has(const char* key) const { return obj.contains(key); }
  std::string String(const char* key) const {
    if (!obj.at(key).is_string()) Fail(key, "expected a string, found " + obj.at(key).dump());
    return obj.at(key).get<std::string>();
  }
  double Number(const char* key) const {
    if (!obj.at(key).is_number()) Fail(key, "expected a number, found " + obj.at(key).dump());
    return obj.at(key).get<double>();
  }
  int Integer(const char* key) const {
    if (!obj.at(key).is_number_integer()) Fail(key, "expected an integer, found " + obj.at(key).dump());
    return obj.at(key).get<int>();
  }
  bool Bool(const char* key) const {
    if (!obj.at(key).is_boolean()) Fail(key, "expected true or false, found " + obj.at(key).dump());
    return obj.at(key).get<bool>();
  }
};

const char* TriggerName(AravisTrigger t) {
  switch (t) {
    case AravisTrigger::kFreeRunning:
      return "free";
    case AravisTrigger::kSoftware:
      return "software";
    case AravisTrigger::kHardware:
      return "line";
  }
  return "free";
}

NodeSourceFactory& NodeFactory() {
  static NodeSourceFactory factory;
  return factory;
}

NodeSourceOptions ParseNodeSource(const Fields& f, const json& obj, const Camera& cam, int index) {
  NodeSourceOptions o;
  o.camera_index = index;
  if (!f.Has("address")) f.Fail("address", "missing; expected the node's \"tcp://HOST:PORT\"");
  o.address = f.String("address");
  o.camera = f.Has("camera") ? f.String("camera") : cam.name;
  if (f.Has("token")) o.token = f.String("token");
  if (f.Has("frame_rate")) o.frame_rate = f.Number("frame_rate");
  if (f.Has("local")) {
    if (!obj["local"].is_object()) f.Fail("local", "expected the node's own source object");
    o.local_source = obj["local"].dump();
  }
  return o;
}

}  // namespace

int SourceThreshold(const Rig& rig, int index, const std::string& rig_path) {
  GLINT_CHECK(index >= 0 && index < rig.NumCameras());
  const Camera& cam = rig.cameras[index];
  const auto it = cam.extra.find("source");
  if (it == cam.extra.end()) return 0;
  const json obj = json::parse(it->second, nullptr, false);
  if (!obj.is_object() || !obj.contains("threshold")) return 0;
  const json& t = obj["threshold"];
  if (!t.is_number_integer() || t.get<int64_t>() < 1 || t.get<int64_t>() > 65535)
    throw Error(rig_path + ": camera \"" + cam.name + "\".source.threshold: expected an integer 1..65535, found " +
                t.dump());
  return t.get<int>();
}

std::string NodeSourceOptions::Check() const {
  if (address.rfind("tcp://", 0) != 0 || address.size() <= 6)
    return "address \"" + address + "\": expected \"tcp://HOST:PORT\"";
  if (camera.empty() || camera.size() > 255) return "camera: expected a name of 1 to 255 bytes";
  if (token.size() > 255) return "token: at most 255 bytes";
  if (!(frame_rate >= 0.0 && frame_rate <= 100000.0)) return "frame_rate must be in [0, 100000] Hz";
  return "";
}

void SetNodeSourceFactory(NodeSourceFactory factory) { NodeFactory() = std::move(factory); }

CameraSourceConfig ParseCameraSource(const Rig& rig, int index, const std::string& rig_path) {
  GLINT_CHECK(index >= 0 && index < rig.NumCameras());
  const Camera& cam = rig.cameras[index];
  const std::string where = rig_path + ": camera \"" + cam.name + "\"";
  const auto it = cam.extra.find("source");
  if (it == cam.extra.end())
    throw Error(where +
                ": no \"source\" field (which camera to open: {\"backend\": \"v4l2\"|\"aravis\"|\"playback\", ...})");
  const json obj = json::parse(it->second);
  if (!obj.is_object()) throw Error(where + ".source: expected an object, found " + obj.dump());
  const Fields f{obj, where};
  if (!f.Has("backend")) f.Fail("backend", "missing; expected \"v4l2\", \"aravis\", \"playback\" or \"node\"");
  const std::string backend = f.String("backend");
  CameraSourceConfig c;
  if (backend == "v4l2") {
    c.backend = CameraSourceConfig::Backend::kV4l2;
    V4l2SourceOptions& o = c.v4l2;
    o.width = cam.intrinsics.width;
    o.height = cam.intrinsics.height;
    o.camera_index = index;
    if (f.Has("device")) o.device = f.String("device");
    if (f.Has("format") && !ParseV4l2PixelFormat(f.String("format"), &o.format))
      f.Fail("format", "expected auto, GREY, Y10, Y16, YUYV or MJPG, found " + obj["format"].dump());
    if (f.Has("frame_rate")) o.frame_rate = f.Number("frame_rate");
    if (f.Has("exposure")) o.exposure = f.Integer("exposure");
    if (f.Has("gain")) o.gain = f.Integer("gain");
    if (f.Has("buffers")) o.num_buffers = f.Integer("buffers");
    const std::string why = o.Check();
    if (!why.empty()) throw Error(where + ".source: " + why);
  } else if (backend == "aravis") {
    c.backend = CameraSourceConfig::Backend::kAravis;
    AravisSourceOptions& o = c.aravis;
    o.roi_width = cam.intrinsics.width;
    o.roi_height = cam.intrinsics.height;
    o.camera_index = index;
    if (f.Has("camera")) o.camera = f.String("camera");
    if (f.Has("pixel_format")) o.pixel_format = f.String("pixel_format");
    if (f.Has("roi_x")) o.roi_x = f.Integer("roi_x");
    if (f.Has("roi_y")) o.roi_y = f.Integer("roi_y");
    if (f.Has("exposure_us")) o.exposure_us = f.Number("exposure_us");
    if (f.Has("gain")) o.gain = f.Number("gain");
    if (f.Has("frame_rate")) o.frame_rate = f.Number("frame_rate");
    if (f.Has("trigger")) {
      const std::string t = f.String("trigger");
      if (t == "free")
        o.trigger = AravisTrigger::kFreeRunning;
      else if (t == "software")
        o.trigger = AravisTrigger::kSoftware;
      else if (t == "line")
        o.trigger = AravisTrigger::kHardware;
      else
        f.Fail("trigger", "expected \"free\", \"software\" or \"line\", found \"" + t + "\"");
    }
    if (f.Has("trigger_line")) o.trigger_line = f.String("trigger_line");
    if (f.Has("packet_size")) o.packet_size = f.Integer("packet_size");
    if (f.Has("buffers")) o.num_buffers = f.Integer("buffers");
    const std::string why = o.Check();
    if (!why.empty()) throw Error(where + ".source: " + why);
  } else if (backend == "playback") {
    c.backend = CameraSourceConfig::Backend::kPlayback;
    PlaybackSourceOptions& o = c.playback;
    o.camera = cam.name;
    o.camera_index = index;
    if (!f.Has("folder")) f.Fail("folder", "missing; expected the recording folder");
    o.folder = f.String("folder");
    if (f.Has("realtime")) o.realtime = f.Bool("realtime");
    if (f.Has("speed")) o.speed = f.Number("speed");
    if (f.Has("preload")) o.preload = f.Bool("preload");
    const std::string why = o.Check();
    if (!why.empty()) throw Error(where + ".source: " + why);
  } else if (backend == "node") {
    c.backend = CameraSourceConfig::Backend::kNode;
    c.node = ParseNodeSource(f, obj, cam, index);
    const std::string why = c.node.Check();
    if (!why.empty()) throw Error(where + ".source: " + why);
  } else {
    f.Fail("backend", "expected \"v4l2\", \"aravis\", \"playback\" or \"node\", found \"" + backend + "\"");
  }
  return c;
}

void SetCameraSource(const CameraSourceConfig& c, int index, Rig* rig) {
  GLINT_CHECK(index >= 0 && index < rig->NumCameras());
  Camera& cam = rig->cameras[index];
  json j;
  switch (c.backend) {
    case CameraSourceConfig::Backend::kV4l2:
      j = {{"backend", "v4l2"}, {"device", c.v4l2.device}, {"format", V4l2PixelFormatName(c.v4l2.format)}};
      if (c.v4l2.frame_rate > 0) j["frame_rate"] = c.v4l2.frame_rate;
      if (c.v4l2.exposure >= 0) j["exposure"] = c.v4l2.exposure;
      if (c.v4l2.gain >= 0) j["gain"] = c.v4l2.gain;
      cam.intrinsics.width = c.v4l2.width;
      cam.intrinsics.height = c.v4l2.height;
      break;
    case CameraSourceConfig::Backend::kAravis:
      j = {{"backend", "aravis"},
           {"camera", c.aravis.camera},
           {"pixel_format", c.aravis.pixel_format},
           {"trigger", TriggerName(c.aravis.trigger)}};
      if (c.aravis.exposure_us >= 0) j["exposure_us"] = c.aravis.exposure_us;
      if (c.aravis.gain >= 0) j["gain"] = c.aravis.gain;
      if (c.aravis.frame_rate > 0) j["frame_rate"] = c.aravis.frame_rate;
      if (c.aravis.trigger == AravisTrigger::kHardware) j["trigger_line"] = c.aravis.trigger_line;
      if (c.aravis.packet_size != 0) j["packet_size"] = c.aravis.packet_size;
      if (c.aravis.roi_x) j["roi_x"] = c.aravis.roi_x;
      if (c.aravis.roi_y) j["roi_y"] = c.aravis.roi_y;
      if (c.aravis.roi_width > 0 && c.aravis.roi_height > 0) {
        cam.intrinsics.width = c.aravis.roi_width;
        cam.intrinsics.height = c.aravis.roi_height;
      }
      break;
    case CameraSourceConfig::Backend::kPlayback:
      j = {{"backend", "playback"}, {"folder", c.playback.folder}, {"realtime", c.playback.realtime}};
      if (c.playback.speed != 1.0) j["speed"] = c.playback.speed;
      if (c.playback.preload) j["preload"] = true;
      break;
    case CameraSourceConfig::Backend::kNode:
      j = {{"backend", "node"}, {"address", c.node.address}, {"camera", c.node.camera}};
      if (!c.node.token.empty()) j["token"] = c.node.token;
      if (c.node.frame_rate > 0.0) j["frame_rate"] = c.node.frame_rate;
      if (!c.node.local_source.empty()) j["local"] = json::parse(c.node.local_source);
      break;
  }
  cam.extra["source"] = j.dump();
}

std::unique_ptr<CameraSource> OpenCameraSource(const CameraSourceConfig& c) {
  switch (c.backend) {
    case CameraSourceConfig::Backend::kV4l2:
      return std::make_unique<V4l2Source>(c.v4l2);
    case CameraSourceConfig::Backend::kAravis:
      return std::make_unique<AravisSource>(c.aravis);
    case CameraSourceConfig::Backend::kPlayback:
      return std::make_unique<PlaybackSource>(c.playback);
    case CameraSourceConfig::Backend::kNode:
      if (!NodeFactory())
        throw Error("camera source of backend \"node\" (" + c.node.address + "): this program has no node backend");
      return NodeFactory()(c.node);
  }
  return nullptr;
}

}  // namespace glint::capture
