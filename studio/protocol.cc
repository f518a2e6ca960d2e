#include "studio/protocol.h"

#include <Eigen/Eigenvalues>
#include <cctype>
#include <cmath>
#include <cstring>
#include <set>

#include <nlohmann/json.hpp>

#include "calibration/board.h"
#include "calibration/wand.h"

namespace glint::studio {
namespace {

using nlohmann::json;

// Finite numbers only: a NaN or inf never reaches a browser (JSON has no such values).
double Finite(double v) { return std::isfinite(v) ? v : 0.0; }
double Ms(const live::LatencyHistogram& h, double q) { return Finite(1e3 * h.Quantile(q)); }
double Round(double v, double step) { return Finite(std::round(v / step) * step); }

// The 95 % ellipsoid of a position covariance as the 3×3 matrix whose columns are its semi-axes (m,
// row-major: [a0x, a1x, a2x, a0y, ...]): semi-axis i is sqrt(7.815 λ_i) along eigenvector i (χ² with
// 3 degrees of freedom). Null where the covariance is unknown.
json EllipsoidJson(const PositionCovariance& covariance) {
  if (!covariance.Known()) return nullptr;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance.Matrix());
  if (eigen.info() != Eigen::Success || !(eigen.eigenvalues().minCoeff() >= 0.0)) return nullptr;
  const Eigen::Matrix3d axes = eigen.eigenvectors() * (7.8147 * eigen.eigenvalues()).cwiseSqrt().asDiagonal();
  json out = json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.push_back(Round(axes(r, c), 1e-6));
  return out;
}

// One camera's camera-monitor state: "moved" while it is left out and its pose re-estimated,
// "confirming" once its residuals are normal against the re-estimated pose (clean pairs collected
// for the final one), "re-estimated" when it is used again with that pose.
json WatchEntry(const std::string& name, const reconstruct::CameraDriftState& w) {
  const bool moved = w.status == reconstruct::DriftStatus::kDrifted;
  return {{"name", name},
          {"state", moved && w.confirming ? "confirming" : reconstruct::DriftStatusName(w.status)},
          {"left_out", moved},
          {"excess_px", Round(w.excess_px, 0.001)},
          {"baseline_px", Round(w.baseline_px, 0.001)},
          {"since_s", Round(w.since_s, 0.01)},
          {"moved_mm", Round(w.moved_mm, 0.001)},
          {"turned_deg", Round(w.turned_deg, 0.0001)},
          {"pose_pairs", w.pose_pairs},
          {"window_pairs", w.window_pairs}};
}

json WatchArray(const std::vector<std::string>& names, const std::vector<reconstruct::CameraDriftState>& watched) {
  json out = json::array();
  for (size_t c = 0; c < watched.size() && c < names.size(); ++c) out.push_back(WatchEntry(names[c], watched[c]));
  return out;
}

json LatencyJson(const live::LatencyHistogram& h) {
  return {{"count", h.count()}, {"median_ms", Ms(h, 0.5)}, {"p99_ms", Ms(h, 0.99)}, {"max_ms", Finite(1e3 * h.max())}};
}

// The camera a "camera" field names (-1 for "all" where allowed, for null where allowed).
bool ReadCamera(const json& j, const Rig& rig, bool all_ok, bool null_ok, int* camera, std::string* error) {
  if (!j.contains("camera")) {
    *error = "camera: missing; expected a camera name";
    return false;
  }
  const json& c = j["camera"];
  if (c.is_null() && null_ok) {
    *camera = -1;
    return true;
  }
  if (!c.is_string()) {
    *error = "camera: expected a camera name (string), found " + c.dump();
    return false;
  }
  const std::string name = c.get<std::string>();
  if (name == "all" && all_ok) {
    *camera = -1;
    return true;
  }
  *camera = rig.FindCamera(name);
  if (*camera < 0) {
    std::string names;
    for (const Camera& cam : rig.cameras) names += (names.empty() ? "" : ", ") + cam.name;
    *error = "camera \"" + name.substr(0, 64) + "\": no such camera; expected one of " + names +
             (all_ok ? " or \"all\"" : "");
    return false;
  }
  return true;
}

bool ReadInteger(const json& j, const char* key, int64_t lo, int64_t hi, int64_t* out, std::string* error) {
  if (!j.contains(key)) {
    *error = std::string(key) + ": missing; expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi);
    return false;
  }
  const json& v = j[key];
  if (!v.is_number_integer()) {
    *error = std::string(key) + ": expected an integer, found " + v.dump().substr(0, 64);
    return false;
  }
  const int64_t x = v.get<int64_t>();
  if (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(hi)) {
    *error = std::string(key) + " " + v.dump() + ": out of range; expected " + std::to_string(lo) + ".." +
             std::to_string(hi);
    return false;
  }
  if (x < lo || x > hi) {
    *error = std::string(key) + " " + std::to_string(x) + ": out of range; expected " + std::to_string(lo) + ".." +
             std::to_string(hi);
    return false;
  }
  *out = x;
  return true;
}

bool ReadNumber(const json& j, const char* key, double lo, double hi, double* out, std::string* error) {
  if (!j.contains(key) || !j[key].is_number()) {
    *error = std::string(key) + ": expected a number in " + json(lo).dump() + ".." + json(hi).dump() +
             (j.contains(key) ? ", found " + j[key].dump().substr(0, 64) : "");
    return false;
  }
  const double x = j[key].get<double>();
  if (!(x >= lo && x <= hi)) {
    *error = std::string(key) + " " + j[key].dump().substr(0, 64) + ": out of range; expected " + json(lo).dump() +
             ".." + json(hi).dump();
    return false;
  }
  *out = x;
  return true;
}

bool IsPlainName(const std::string& s) {
  if (s.empty() || s.size() > 32) return false;
  for (char ch : s)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-')) return false;
  return true;
}

bool OnlyFields(const json& j, const std::set<std::string>& allowed, std::string* error);

// make_rig's cameras: 2..32, unique plain names, a backend, a device, a size.
bool ReadNewCameras(const json& j, std::vector<ControlRequest::NewCamera>* out, std::string* error) {
  if (!j.contains("cameras") || !j["cameras"].is_array() || j["cameras"].size() < 2 || j["cameras"].size() > 32) {
    *error = "cameras: expected an array of 2..32 cameras";
    return false;
  }
  std::set<std::string> names, devices;
  for (size_t i = 0; i < j["cameras"].size(); ++i) {
    const json& c = j["cameras"][i];
    const std::string at = "cameras[" + std::to_string(i) + "].";
    if (!c.is_object()) {
      *error = at.substr(0, at.size() - 1) + ": expected an object";
      return false;
    }
    std::string why;
    if (!OnlyFields(c, {"name", "backend", "device", "width", "height", "frame_rate"}, &why)) {
      *error = at + why;
      return false;
    }
    ControlRequest::NewCamera n;
    const auto text = [&](const char* key) {
      return c.contains(key) && c[key].is_string() ? c[key].get<std::string>() : "";
    };
    n.name = text("name");
    n.backend = text("backend");
    n.device = text("device");
    if (!IsPlainName(n.name)) {
      *error = at + "name: expected 1..32 letters, digits, _ or -";
      return false;
    }
    if (!names.insert(n.name).second) {
      *error = at + "name \"" + n.name + "\": named twice";
      return false;
    }
    if (n.backend != "v4l2" && n.backend != "aravis") {
      *error = at + "backend: expected \"v4l2\" or \"aravis\"";
      return false;
    }
    if (n.device.empty() || n.device.size() > 200) {
      *error = at + "device: expected the device (a /dev/video node, serial:..., an Aravis id, serial or address)";
      return false;
    }
    if (!devices.insert(n.backend + ":" + n.device).second) {
      *error = at + "device \"" + n.device + "\": named twice";
      return false;
    }
    int64_t w = 0, h = 0;
    if (!ReadInteger(c, "width", 16, 16384, &w, &why) || !ReadInteger(c, "height", 16, 16384, &h, &why)) {
      *error = at + why;
      return false;
    }
    n.width = static_cast<int>(w);
    n.height = static_cast<int>(h);
    if (c.contains("frame_rate") && !ReadNumber(c, "frame_rate", 0.0, 10000.0, &n.frame_rate, &why)) {
      *error = at + why;
      return false;
    }
    out->push_back(n);
  }
  return true;
}

bool OnlyFields(const json& j, const std::set<std::string>& allowed, std::string* error) {
  for (const auto& [key, value] : j.items()) {
    if (!allowed.count(key)) {
      std::string names;
      for (const std::string& a : allowed) names += (names.empty() ? "" : ", ") + a;
      *error = "field \"" + key.substr(0, 64) + "\": not expected here; the fields are " + names;
      return false;
    }
  }
  return true;
}

// The wizard's requests: an action and the fields it takes (protocol.h).
bool ReadWizard(const json& j, ControlRequest* r, std::string* error) {
  r->kind = ControlRequest::Kind::kWizard;
  r->action = j.contains("action") && j["action"].is_string() ? j["action"].get<std::string>() : "";
  const std::set<std::string> plain = {"type", "id", "action"};
  if (r->action == "record_wand") {
    if (!OnlyFields(j, {"type", "id", "action", "wand"}, error)) return false;
    if (j.contains("wand")) {
      if (!j["wand"].is_string() || j["wand"].get<std::string>().size() > 64) {
        *error = "wand: expected \"3:A,B\" (three markers at 0, A and B metres) or \"1\" (one marker)";
        return false;
      }
      r->wand = j["wand"].get<std::string>();
      try {
        calibration::ParseWandSpec(r->wand);
      } catch (const std::exception& e) {
        *error = e.what();
        return false;
      }
    }
    return true;
  }
  if (r->action == "calibrate") {
    if (!OnlyFields(j, {"type", "id", "action", "focal"}, error)) return false;
    return !j.contains("focal") || ReadNumber(j, "focal", 1.0, 100000.0, &r->number, error);
  }
  if (r->action == "lframe") {
    if (!OnlyFields(j, {"type", "id", "action", "frames"}, error)) return false;
    return !j.contains("frames") || ReadInteger(j, "frames", 1, 10000, &r->frame, error);
  }
  if (r->action == "calibrate_board") {
    if (!OnlyFields(j, {"type", "id", "action", "board", "intrinsics"}, error)) return false;
    if (!j.contains("board") || !j["board"].is_string() || j["board"].get<std::string>().size() > 128) {
      *error =
          "board: expected the board as glint calibrate board takes it (\"charuco:COLSxROWS:SQUARE[:RATIO[:DICT]]\" "
          "or \"chess:COLSxROWS:SQUARE\")";
      return false;
    }
    r->board = j["board"].get<std::string>();
    try {
      calibration::ParseBoardSpec(r->board);
    } catch (const std::exception& e) {
      *error = e.what();
      return false;
    }
    if (j.contains("intrinsics") && !j["intrinsics"].is_boolean()) {
      *error = "intrinsics: expected true (the rig's intrinsics as known) or false (calibrated from the board views)";
      return false;
    }
    r->on = j.contains("intrinsics") && j["intrinsics"].get<bool>();
    return true;
  }
  if (r->action == "stop_wand" || r->action == "save") return OnlyFields(j, plain, error);
  *error =
      "action: expected \"record_wand\", \"stop_wand\", \"calibrate\", \"calibrate_board\", \"lframe\" or \"save\"";
  return false;
}

}  // namespace

std::optional<ControlRequest> ParseControl(
    const std::string& text, const Rig& rig, int64_t review_frames, std::string* error, std::string* id_json) {
  *id_json = "null";
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    *error = "not valid JSON";
    return std::nullopt;
  }
  if (!j.is_object()) {
    *error = "expected a JSON object {\"type\": ...}";
    return std::nullopt;
  }
  if (j.contains("id")) {
    const json& id = j["id"];
    if (!(id.is_number_integer() || (id.is_string() && id.get<std::string>().size() <= 64))) {
      *error = "id: expected an integer or a string of at most 64 characters";
      return std::nullopt;
    }
    *id_json = id.dump();
  }
  if (!j.contains("type") || !j["type"].is_string()) {
    *error =
        "type: missing or not a string; expected set_threshold, set_control, mask, view, review_frame, record, "
        "list_cameras, make_rig, wizard or save_refined_rig";
    return std::nullopt;
  }
  const std::string type = j["type"].get<std::string>();
  ControlRequest r;
  r.id_json = *id_json;
  if (type == "set_threshold") {
    r.kind = ControlRequest::Kind::kSetThreshold;
    int64_t value = 0;
    if (!OnlyFields(j, {"type", "id", "camera", "value"}, error) ||
        !ReadCamera(j, rig, true, false, &r.camera, error) || !ReadInteger(j, "value", 1, 65535, &value, error))
      return std::nullopt;
    r.value = static_cast<int>(value);
  } else if (type == "view") {
    r.kind = ControlRequest::Kind::kView;
    if (!OnlyFields(j, {"type", "id", "camera"}, error) || !ReadCamera(j, rig, false, true, &r.camera, error))
      return std::nullopt;
  } else if (type == "review_frame") {
    r.kind = ControlRequest::Kind::kReviewFrame;
    if (review_frames <= 0) {
      *error = "review_frame: no recorded footage to review (start glint studio with --recording DIR)";
      return std::nullopt;
    }
    if (!OnlyFields(j, {"type", "id", "frame"}, error) ||
        !ReadInteger(j, "frame", 0, review_frames - 1, &r.frame, error))
      return std::nullopt;
  } else if (type == "record") {
    r.kind = ControlRequest::Kind::kRecord;
    if (!OnlyFields(j, {"type", "id", "on"}, error)) return std::nullopt;
    if (!j.contains("on") || !j["on"].is_boolean()) {
      *error = "on: expected true (start a take) or false (stop)";
      return std::nullopt;
    }
    r.on = j["on"].get<bool>();
  } else if (type == "set_control") {
    r.kind = ControlRequest::Kind::kSetControl;
    if (!OnlyFields(j, {"type", "id", "camera", "control", "value"}, error) ||
        !ReadCamera(j, rig, false, false, &r.camera, error))
      return std::nullopt;
    const std::optional<capture::CameraControl> control =
        j.contains("control") && j["control"].is_string() ? capture::ParseCameraControl(j["control"].get<std::string>())
                                                          : std::nullopt;
    if (!control) {
      *error = "control: expected \"exposure\", \"gain\" or \"frame_rate\"";
      return std::nullopt;
    }
    r.control = *control;
    if (!ReadNumber(j, "value", 0.0, 1e7, &r.number, error)) return std::nullopt;
  } else if (type == "list_cameras") {
    r.kind = ControlRequest::Kind::kListCameras;
    if (!OnlyFields(j, {"type", "id", "aravis"}, error)) return std::nullopt;
    if (j.contains("aravis") && !j["aravis"].is_boolean()) {
      *error = "aravis: expected true (also scan for GigE Vision / USB3 Vision cameras) or false";
      return std::nullopt;
    }
    r.on = j.value("aravis", false);
  } else if (type == "make_rig") {
    r.kind = ControlRequest::Kind::kMakeRig;
    if (!OnlyFields(j, {"type", "id", "cameras"}, error) || !ReadNewCameras(j, &r.new_cameras, error))
      return std::nullopt;
  } else if (type == "mask") {
    r.kind = ControlRequest::Kind::kMask;
    if (!OnlyFields(j, {"type", "id", "camera", "action", "frames"}, error) ||
        !ReadCamera(j, rig, true, false, &r.camera, error))
      return std::nullopt;
    const std::string action = j.contains("action") && j["action"].is_string() ? j["action"].get<std::string>() : "";
    if (action != "learn" && action != "clear") {
      *error = "action: expected \"learn\" or \"clear\"";
      return std::nullopt;
    }
    r.on = action == "learn";
    r.frame = 30;
    if (j.contains("frames") && !ReadInteger(j, "frames", 1, 600, &r.frame, error)) return std::nullopt;
  } else if (type == "wizard") {
    if (!ReadWizard(j, &r, error)) return std::nullopt;
  } else if (type == "save_refined_rig") {
    r.kind = ControlRequest::Kind::kSaveRefinedRig;
    if (!OnlyFields(j, {"type", "id"}, error)) return std::nullopt;
  } else {
    *error = "type \"" + type.substr(0, 64) +
             "\": unknown; expected set_threshold, set_control, mask, view, review_frame, record, list_cameras, "
             "make_rig, wizard or save_refined_rig";
    return std::nullopt;
  }
  return r;
}

std::string OkJson(const std::string& id_json, const std::string& message) {
  json j = {{"type", "ok"}, {"id", json::parse(id_json)}, {"message", message}};
  return j.dump();
}

std::string OkJson(const std::string& id_json, const std::string& message, const std::string& data_json) {
  json j = {{"type", "ok"}, {"id", json::parse(id_json)}, {"message", message}, {"data", json::parse(data_json)}};
  return j.dump();
}

std::string ErrorJson(const std::string& id_json, const std::string& message) {
  json j = {{"type", "error"}, {"id", json::parse(id_json)}, {"message", message}};
  return j.dump();
}

std::string CameraViewJson(const Camera& cam, int index) {
  const Eigen::Matrix3d R = cam.cam_from_world.RotationMatrix();
  const Eigen::Vector3d centre = cam.CentreInWorld();
  json r = json::array();
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) r.push_back(Finite(R(i, k)));
  return json({{"name", cam.name},
               {"index", index},
               {"width", cam.intrinsics.width},
               {"height", cam.intrinsics.height},
               {"fx", Finite(cam.intrinsics.fx)},
               {"fy", Finite(cam.intrinsics.fy)},
               {"cx", Finite(cam.intrinsics.cx)},
               {"cy", Finite(cam.intrinsics.cy)},
               {"R", r},
               {"centre", {Finite(centre.x()), Finite(centre.y()), Finite(centre.z())}}})
      .dump();
}

std::string HelloJson(const Rig& rig, const HelloInfo& info) {
  json cams = json::array();
  for (int c = 0; c < rig.NumCameras(); ++c) {
    json cam = json::parse(CameraViewJson(rig.cameras[c], c));
    cam.update({{"threshold", c < static_cast<int>(info.thresholds.size()) ? info.thresholds[c] : 0},
                {"backend", c < static_cast<int>(info.backends.size()) ? info.backends[c] : ""},
                {"controls",
                 c < static_cast<int>(info.controls.size()) ? json::parse(info.controls[c], nullptr, false)
                                                            : json::object()}});
    cams.push_back(cam);
  }
  json j = {{"type", "hello"},
            {"mode", info.mode},
            {"rig", info.rig_path},
            {"recording", info.recording},
            {"record_root", info.record_root},
            {"cameras", cams},
            {"review_frames", info.review_frames},
            {"rate_hz", Finite(info.rate_hz)}};
  return j.dump();
}

std::string StatusJson(const live::LiveStats& s,
                       const std::vector<int>& thresholds,
                       const std::vector<ClientStats>& clients,
                       const PictureStats& pictures,
                       const std::string& review_state,
                       int64_t pipeline_runs) {
  json cams = json::array();
  for (size_t c = 0; c < s.cameras.size(); ++c) {
    const live::LiveCameraStats& k = s.cameras[c];
    cams.push_back({{"name", k.name},
                    {"state", k.stalled ? "stalled" : capture::SourceStateName(k.state)},
                    {"frames", k.frames},
                    {"fps", Round(k.fps, 0.1)},
                    {"drops", k.source_dropped + k.queue_dropped},
                    {"source_dropped", k.source_dropped},
                    {"queue_dropped", k.queue_dropped},
                    {"wrong_size", k.wrong_size},
                    {"blobs_per_frame", Round(k.blobs_per_frame, 0.01)},
                    {"threshold", c < thresholds.size() ? thresholds[c] : 0},
                    {"detection", LatencyJson(k.detection)}});
  }
  json cl = json::array();
  for (const ClientStats& c : clients)
    cl.push_back({{"id", c.id}, {"sent", c.sent}, {"dropped", c.dropped}, {"queued", c.queued}, {"bytes", c.bytes}});
  json j = {
      {"type", "status"},
      {"elapsed", Round(s.elapsed, 0.01)},
      {"cameras", cams},
      {"frames_output", s.frames_output},
      {"sets_dropped", s.sets_dropped},
      {"frames_skipped", s.frames_skipped},
      {"markers", s.markers},
      {"predicted", s.predicted},
      {"recording", s.recording},
      {"latency",
       {{"grouping", LatencyJson(s.grouping)},
        {"reconstruction", LatencyJson(s.reconstruction)},
        {"fill", LatencyJson(s.fill)},
        {"end_to_end", LatencyJson(s.end_to_end)},
        {"end_to_end_recent", LatencyJson(s.end_to_end_recent)}}},
      {"clients", cl},
      {"pictures",
       {{"encoded", pictures.encoded}, {"skipped", pictures.skipped}, {"encode_ms", Round(pictures.encode_ms, 0.01)}}},
      {"review", review_state},
      {"runs", pipeline_runs}};
  std::vector<std::string> names;
  for (const live::LiveCameraStats& k : s.cameras) names.push_back(k.name);
  j["watch"] = WatchArray(names, s.watched);
  return j.dump();
}

std::string WatchJson(const Rig& rig, const std::vector<reconstruct::CameraDriftState>& watched) {
  std::vector<std::string> names;
  for (const Camera& c : rig.cameras) names.push_back(c.name);
  return json({{"type", "watch"}, {"cameras", WatchArray(names, watched)}}).dump();
}

std::string MarkersJson(const live::LiveFrame& f) {
  json markers = json::array();
  for (const live::LiveMarker& m : f.markers) {
    markers.push_back({{"id", m.id},
                       {"p", {Round(m.position.x(), 1e-5), Round(m.position.y(), 1e-5), Round(m.position.z(), 1e-5)}},
                       {"prov", m.predicted ? "predicted" : "measured"},
                       {"cameras", m.cameras},
                       {"ell", EllipsoidJson(m.covariance)}});
  }
  json bodies = json::array();
  for (const live::LiveRigidBody& b : f.bodies) {
    const Eigen::Quaterniond& q = b.world_from_body.rotation;
    const Eigen::Vector3d& t = b.world_from_body.translation;
    bodies.push_back({{"id", b.id},
                      {"name", b.name},
                      {"tracked", b.tracked},
                      {"q", {Finite(q.w()), Finite(q.x()), Finite(q.y()), Finite(q.z())}},
                      {"t", {Finite(t.x()), Finite(t.y()), Finite(t.z())}},
                      {"markers", b.markers}});
  }
  json j = {{"type", "markers"},
            {"frame", f.frame_index},
            {"t", Finite(f.timestamp)},
            {"cameras", f.cameras},
            {"markers", markers},
            {"bodies", bodies}};
  return j.dump();
}

std::string ReviewJson(const Trajectories& t, int frame, int64_t recording_frame) {
  json markers = json::array();
  if (frame >= 0 && frame < t.NumFrames()) {
    for (int m = 0; m < t.NumMarkers(); ++m) {
      const Sample& s = t.At(frame, m);
      if (!s.Valid()) continue;
      markers.push_back({{"id", m},
                         {"label", t.Label(m)},
                         {"p", {Round(s.position.x(), 1e-5), Round(s.position.y(), 1e-5), Round(s.position.z(), 1e-5)}},
                         {"prov", ProvenanceName(s.provenance)},
                         {"ell", EllipsoidJson(s.covariance)}});
    }
  }
  json j = {{"type", "review"}, {"frame", frame}, {"recording_frame", recording_frame}, {"markers", markers}};
  return j.dump();
}

std::string PictureMessage(const PictureHeader& h, const BlobList& blobs, const std::vector<uint8_t>& jpeg) {
  json list = json::array();
  for (const Blob2D& b : blobs.blobs) list.push_back({Round(b.x, 0.01), Round(b.y, 0.01), Round(b.area, 0.1), b.flags});
  json j = {{"type", "picture"},
            {"camera", h.camera},
            {"name", h.name},
            {"frame", h.frame},
            {"width", h.width},
            {"height", h.height},
            {"scale", Finite(h.scale)},
            {"blobs", list},
            {"cap_hit", blobs.cap_hit},
            {"review", h.review}};
  const std::string header = j.dump();
  std::string out(4, '\0');
  const uint32_t n = static_cast<uint32_t>(header.size());
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  out += header;
  out.append(reinterpret_cast<const char*>(jpeg.data()), jpeg.size());
  return out;
}

}  // namespace glint::studio
