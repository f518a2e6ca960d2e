#include "core/rig.h"

#include <Eigen/Eigenvalues>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/rig_covariance.h"
#include "core/text_input.h"

namespace glint {
namespace {

using nlohmann::json;

[[noreturn]] void Fail(const std::string& source, const std::string& where, const std::string& what) {
  throw Error(source + ": " + where + ": " + what);
}

double GetNumber(const json& obj, const char* key, const std::string& source, const std::string& where) {
  if (!obj.contains(key)) Fail(source, where, std::string("missing field \"") + key + "\" (a number)");
  const json& v = obj.at(key);
  if (!v.is_number()) Fail(source, where + "." + key, "expected a number, found " + v.dump());
  const double d = v.get<double>();
  if (!std::isfinite(d)) Fail(source, where + "." + key, "expected a finite number");
  return d;
}

int GetPositiveInt(const json& obj, const char* key, const std::string& source, const std::string& where) {
  if (!obj.contains(key)) Fail(source, where, std::string("missing field \"") + key + "\" (a positive integer)");
  const json& v = obj.at(key);
  if (!v.is_number_integer() || v.get<long long>() <= 0 || v.get<long long>() > 1000000)
    Fail(source, where + "." + key, "expected a positive integer, found " + v.dump());
  return static_cast<int>(v.get<long long>());
}

std::vector<double> GetArray(
    const json& obj, const char* key, size_t n, const std::string& source, const std::string& where) {
  if (!obj.contains(key))
    Fail(source, where, std::string("missing field \"") + key + "\" (an array of " + std::to_string(n) + " numbers)");
  const json& v = obj.at(key);
  if (!v.is_array() || v.size() != n)
    Fail(source, where + "." + key, "expected an array of " + std::to_string(n) + " numbers, found " + v.dump());
  std::vector<double> out;
  for (size_t i = 0; i < n; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
      Fail(source, where + "." + key + "[" + std::to_string(i) + "]", "expected a finite number, found " + v[i].dump());
    out.push_back(v[i].get<double>());
  }
  return out;
}

// Documented maxima of the rig file (README, "The rig file"): beyond them no real camera lies.
constexpr double kMaxFocalPx = 1e6;
constexpr double kMaxDistortion = 1e4;
constexpr double kMaxTranslationM = 1e4;

const std::set<std::string> kKnownCameraKeys = {"name", "width", "height", "fx", "fy", "cx", "cy", "dist", "R", "t"};

// The parameter names of a calibration covariance: the pose's six, then the intrinsics' nine in
// CameraIntrinsics::Params order.
const char* const kCovarianceNames[15] = {
    "wx", "wy", "wz", "tx", "ty", "tz", "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};

// The "calibration_covariance" object, or what is wrong with it (`error` non-empty).
std::optional<CalibrationCovariance> CovarianceFromJson(const json& v, std::string* error) {
  auto fail = [&](const std::string& what) -> std::optional<CalibrationCovariance> {
    *error = what;
    return std::nullopt;
  };
  if (!v.is_object() || !v.contains("parameters") || !v.contains("upper"))
    return fail("expected an object with \"parameters\" (names) and \"upper\" (numbers)");
  const json& names = v["parameters"];
  if (!names.is_array() || names.size() < 6 || names.size() > 15)
    return fail("\"parameters\" must list wx, wy, wz, tx, ty, tz and then refined intrinsics");
  CalibrationCovariance out;
  int previous = 5;
  for (size_t i = 0; i < names.size(); ++i) {
    int index = -1;
    for (int k = 0; k < 15; ++k)
      if (names[i].is_string() && names[i].get<std::string>() == kCovarianceNames[k]) index = k;
    if (i < 6 ? index != static_cast<int>(i) : index <= previous)
      return fail("\"parameters\"[" + std::to_string(i) + "] is " + names[i].dump() +
                  "; expected wx, wy, wz, tx, ty, tz, then intrinsics among fx, fy, cx, cy, k1, k2, p1, p2, k3 "
                  "in that order");
    if (i >= 6) out.intrinsics.push_back(index - 6);
    previous = std::max(previous, index);
  }
  const int n = out.Size();
  const json& upper = v["upper"];
  if (!upper.is_array() || static_cast<int>(upper.size()) != n * (n + 1) / 2)
    return fail("\"upper\" must hold the " + std::to_string(n * (n + 1) / 2) + " numbers of the upper triangle");
  out.matrix.resize(n, n);
  int k = 0;
  for (int r = 0; r < n; ++r)
    for (int c = r; c < n; ++c, ++k) {
      if (!upper[k].is_number() || !std::isfinite(upper[k].get<double>()))
        return fail("\"upper\"[" + std::to_string(k) + "]: expected a finite number, found " + upper[k].dump());
      out.matrix(r, c) = out.matrix(c, r) = upper[k].get<double>();
    }
  const double scale = out.matrix.diagonal().cwiseAbs().maxCoeff();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(out.matrix, Eigen::EigenvaluesOnly);
  if (eig.eigenvalues().minCoeff() < -1e-9 * scale) return fail("not positive semi-definite");
  if (!v.contains("cross")) return out;
  const json& cross = v["cross"];
  if (!cross.is_object()) return fail("\"cross\" must be an object of camera name: numbers (row-major)");
  for (auto it = cross.begin(); it != cross.end(); ++it) {
    const json& values = it.value();
    if (!values.is_array() || values.empty() || values.size() % n != 0)
      return fail("\"cross\".\"" + it.key() + "\" must hold " + std::to_string(n) + " rows of numbers");
    Eigen::MatrixXd block(n, static_cast<int>(values.size()) / n);
    for (size_t i = 0; i < values.size(); ++i) {
      if (!values[i].is_number() || !std::isfinite(values[i].get<double>()))
        return fail("\"cross\".\"" + it.key() + "\"[" + std::to_string(i) + "]: expected a finite number");
      block(static_cast<int>(i) / block.cols(), static_cast<int>(i) % block.cols()) = values[i].get<double>();
    }
    out.cross[it.key()] = block;
  }
  return out;
}

// Each "cross" block names a later camera that has a covariance of the matching size.
void CheckCovarianceCross(const Rig& rig, const std::string& source) {
  for (int i = 0; i < rig.NumCameras(); ++i) {
    const auto cov = GetCalibrationCovariance(rig.cameras[i]);
    if (!cov) continue;
    const std::string where =
        "cameras[" + std::to_string(i) + "] (\"" + rig.cameras[i].name + "\")." + kCalibrationCovarianceKey + ".cross";
    for (const auto& [name, block] : cov->cross) {
      const int j = rig.FindCamera(name);
      if (j <= i) Fail(source, where, "\"" + name + "\" is not the name of a later camera");
      const auto other = GetCalibrationCovariance(rig.cameras[j]);
      if (!other || other->Size() != block.cols())
        Fail(source,
             where + "." + name,
             "expected " + std::to_string(block.rows()) + " x " + std::to_string(other ? other->Size() : 0) +
                 " numbers (that camera's calibration_covariance parameters)");
    }
  }
}

}  // namespace

std::optional<CalibrationCovariance> GetCalibrationCovariance(const Camera& camera) {
  const auto it = camera.extra.find(kCalibrationCovarianceKey);
  if (it == camera.extra.end()) return std::nullopt;
  std::string error;
  auto out = CovarianceFromJson(json::parse(it->second, nullptr, false), &error);
  return error.empty() ? out : std::nullopt;
}

void SetCalibrationCovariance(const CalibrationCovariance& covariance, Camera* camera) {
  const int n = covariance.Size();
  GLINT_CHECK(covariance.matrix.rows() == n && covariance.matrix.cols() == n);
  json names = json::array(), upper = json::array();
  for (int k = 0; k < 6; ++k) names.push_back(kCovarianceNames[k]);
  for (int i : covariance.intrinsics) {
    GLINT_CHECK(i >= 0 && i < 9);
    names.push_back(kCovarianceNames[6 + i]);
  }
  for (int r = 0; r < n; ++r)
    for (int c = r; c < n; ++c) upper.push_back(0.5 * (covariance.matrix(r, c) + covariance.matrix(c, r)));
  json doc = {{"parameters", names}, {"upper", upper}};
  if (!covariance.cross.empty()) {
    json cross = json::object();
    for (const auto& [name, block] : covariance.cross) {
      GLINT_CHECK(block.rows() == n);
      json values = json::array();
      for (int r = 0; r < block.rows(); ++r)
        for (int c = 0; c < block.cols(); ++c) values.push_back(block(r, c));
      cross[name] = values;
    }
    doc["cross"] = cross;
  }
  camera->extra[kCalibrationCovarianceKey] = doc.dump();
}

int Rig::FindCamera(const std::string& name) const {
  for (int i = 0; i < NumCameras(); ++i)
    if (cameras[i].name == name) return i;
  return -1;
}

Rig ParseRig(const std::string& text, const std::string& source) {
  json doc;
  const std::string body = WithoutUtf8Bom(text);
  CheckJsonNesting(body, source);
  try {
    doc = json::parse(body);
  } catch (const json::parse_error& e) {
    Fail(source, "JSON", std::string("not valid JSON (") + e.what() + ")");
  } catch (const json::exception& e) {  // e.g. a number beyond double range such as 1e400
    Fail(source, "JSON", std::string("a value cannot be read (") + std::string(e.what()).substr(0, 120) + ")");
  }
  if (!doc.is_object()) Fail(source, "top level", "expected a JSON object");
  if (!doc.contains("format") || doc["format"] != "glint-rig") Fail(source, "format", "expected \"glint-rig\"");
  if (!doc.contains("version") || !doc["version"].is_number_integer())
    Fail(source, "version", "expected the integer 1");
  if (doc["version"] != 1)
    Fail(source, "version", "this Glint reads version 1, the file has version " + doc["version"].dump());
  if (doc.contains("units") && doc["units"] != "m")
    Fail(source, "units", "expected \"m\", found " + doc["units"].dump());
  if (!doc.contains("cameras") || !doc["cameras"].is_array()) Fail(source, "cameras", "expected an array of cameras");

  Rig rig;
  std::set<std::string> names;
  for (size_t i = 0; i < doc["cameras"].size(); ++i) {
    const json& c = doc["cameras"][i];
    std::string where = "cameras[" + std::to_string(i) + "]";
    if (!c.is_object()) Fail(source, where, "expected an object");
    if (!c.contains("name") || !c["name"].is_string() || c["name"].get<std::string>().empty())
      Fail(source, where + ".name", "expected a non-empty string");
    Camera cam;
    cam.name = c["name"].get<std::string>();
    where += " (\"" + cam.name + "\")";
    if (!names.insert(cam.name).second) Fail(source, where + ".name", "duplicate camera name");
    CameraIntrinsics& in = cam.intrinsics;
    in.width = GetPositiveInt(c, "width", source, where);
    in.height = GetPositiveInt(c, "height", source, where);
    in.fx = GetNumber(c, "fx", source, where);
    in.fy = GetNumber(c, "fy", source, where);
    if (in.fx <= 0 || in.fy <= 0 || in.fx > kMaxFocalPx || in.fy > kMaxFocalPx)
      Fail(source,
           where,
           "fx and fy must be positive and at most 1e6 pixels, found fx " + c["fx"].dump() + ", fy " + c["fy"].dump());
    in.cx = GetNumber(c, "cx", source, where);
    in.cy = GetNumber(c, "cy", source, where);
    if (std::fabs(in.cx) > 10.0 * in.width || std::fabs(in.cy) > 10.0 * in.height)
      Fail(source, where, "the principal point (cx, cy) must lie within 10 image sizes of the image");
    const auto d = GetArray(c, "dist", 5, source, where);
    for (int k = 0; k < 5; ++k) {
      in.dist[k] = d[k];
      if (std::fabs(d[k]) > kMaxDistortion)
        Fail(source, where + ".dist[" + std::to_string(k) + "]", "expected a coefficient within +-1e4");
    }
    const auto R = GetArray(c, "R", 9, source, where);
    const auto t = GetArray(c, "t", 3, source, where);
    Eigen::Matrix3d Rm;
    Rm << R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8];
    const double ortho_err = (Rm * Rm.transpose() - Eigen::Matrix3d::Identity()).norm();
    if (ortho_err > 1e-6 || Rm.determinant() < 0)
      Fail(source,
           where + ".R",
           "expected a rotation matrix (orthonormal, det +1); |R R^T - I| = " + std::to_string(ortho_err));
    for (int k = 0; k < 3; ++k)
      if (std::fabs(t[k]) > kMaxTranslationM)
        Fail(source, where + ".t[" + std::to_string(k) + "]", "expected metres within +-1e4 (10 km)");
    cam.cam_from_world = Pose(Rm, Eigen::Vector3d(t[0], t[1], t[2]));
    if (c.contains(kCalibrationCovarianceKey)) {
      std::string error;
      CovarianceFromJson(c[kCalibrationCovarianceKey], &error);
      if (!error.empty()) Fail(source, where + "." + kCalibrationCovarianceKey, error);
    }
    if (c.contains(kWandNoiseKey) && !(c[kWandNoiseKey].is_number() && std::isfinite(c[kWandNoiseKey].get<double>()) &&
                                       c[kWandNoiseKey].get<double>() > 0.0))
      Fail(source, where + "." + kWandNoiseKey, "expected a positive number (pixels per axis)");
    for (auto it = c.begin(); it != c.end(); ++it)
      if (!kKnownCameraKeys.count(it.key())) cam.extra[it.key()] = it.value().dump();
    // Keep R exactly as written: a round trip must not re-orthonormalise it.
    cam.extra["\x01R"] = c["R"].dump();
    rig.cameras.push_back(std::move(cam));
  }
  CheckCovarianceCross(rig, source);
  return rig;
}

std::string SerializeRig(const Rig& rig) {
  // Written by hand in DESIGN.md's layout (keys in that order, one camera field per line, arrays on
  // one line) so that a person can read it; numbers in the shortest text that reads back exactly.
  const auto num = [](double v) { return json(v).dump(); };
  const auto array = [&](const auto& values) {
    std::string out = "[";
    for (size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + num(values[i]);
    return out + "]";
  };
  std::string text = "{\n  \"format\": \"glint-rig\", \"version\": 1, \"units\": \"m\",\n  \"cameras\": [";
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const Camera& cam = rig.cameras[c];
    const CameraIntrinsics& in = cam.intrinsics;
    const Eigen::Matrix3d R = cam.cam_from_world.RotationMatrix();
    std::string r_text;
    std::vector<double> r_values;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) r_values.push_back(R(i, k));
    r_text = array(r_values);
    // If the pose is unchanged since it was read, write the matrix exactly as it was read.
    const auto raw = cam.extra.find("\x01R");
    if (raw != cam.extra.end()) {
      const json orig = json::parse(raw->second);
      Eigen::Matrix3d Ro;
      for (int k = 0; k < 9; ++k) Ro(k / 3, k % 3) = orig[k].get<double>();
      if ((Pose(Ro, Eigen::Vector3d::Zero()).RotationMatrix() - R).norm() < 1e-15) {
        std::vector<double> o;
        for (int k = 0; k < 9; ++k) o.push_back(orig[k].get<double>());
        r_text = array(o);
      }
    }
    const Eigen::Vector3d& t = cam.cam_from_world.translation;
    text += c ? ",\n    {\n" : "\n    {\n";
    text += "      \"name\": " + json(cam.name).dump() + ", \"width\": " + std::to_string(in.width) +
            ", \"height\": " + std::to_string(in.height) + ",\n";
    text += "      \"fx\": " + num(in.fx) + ", \"fy\": " + num(in.fy) + ", \"cx\": " + num(in.cx) +
            ", \"cy\": " + num(in.cy) + ",\n";
    text += "      \"dist\": " + array(in.dist) + ",\n";
    text += "      \"R\": " + r_text + ",\n";
    text += "      \"t\": " + array(std::array<double, 3>{t.x(), t.y(), t.z()});
    for (const auto& [key, value] : cam.extra)
      if (!key.empty() && key[0] != '\x01') text += ",\n      " + json(key).dump() + ": " + json::parse(value).dump();
    text += "\n    }";
  }
  text += rig.cameras.empty() ? "]\n}\n" : "\n  ]\n}\n";
  return text;
}

Rig ReadRig(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open rig file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseRig(ss.str(), path);
}

void WriteRig(const std::string& path, const Rig& rig) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error(path + ": cannot write rig file");
  out << SerializeRig(rig);
  if (!out) throw Error(path + ": write failed");
}

}  // namespace glint
