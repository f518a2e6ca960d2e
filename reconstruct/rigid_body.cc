#include "reconstruct/rigid_body.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/text_input.h"
#include "geometry/align.h"

namespace glint::reconstruct {

bool EstimateRigidTransform(const std::vector<Eigen::Vector3d>& a,
                            const std::vector<Eigen::Vector3d>& b,
                            const std::vector<double>& weights,
                            Pose* b_from_a) {
  GLINT_CHECK(a.size() == b.size());
  const auto t = geometry::AlignPoints(a, b, /*with_scale=*/false, weights);
  if (!t) return false;
  *b_from_a = Pose(t->R, t->t);
  return true;
}

namespace {

void CheckPattern(const std::vector<Eigen::Vector3d>& markers, const std::string& what) {
  if (markers.size() < 3)
    throw Error(what + ": a rigid body needs at least 3 markers (got " + std::to_string(markers.size()) + ")");
  for (size_t i = 0; i < markers.size(); ++i) {
    if (!markers[i].allFinite()) throw Error(what + ": marker " + std::to_string(i) + " is not finite");
    for (size_t j = 0; j < i; ++j)
      if ((markers[i] - markers[j]).norm() < 1e-4)
        throw Error(what + ": markers " + std::to_string(j) + " and " + std::to_string(i) +
                    " coincide (closer than 0.1 mm)");
  }
  Pose p;
  if (!EstimateRigidTransform(markers, markers, {}, &p))
    throw Error(what + ": the markers are collinear; the rotation about their line would be undetermined");
}

}  // namespace

RigidBodyDefinition DefineRigidBody(const std::string& name, const std::vector<Eigen::Vector3d>& markers_in_world) {
  CheckPattern(markers_in_world, "rigid body \"" + name + "\"");
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& m : markers_in_world) c += m;
  c /= static_cast<double>(markers_in_world.size());
  RigidBodyDefinition body;
  body.name = name;
  for (const auto& m : markers_in_world) body.markers_in_body.push_back(m - c);
  return body;
}

RigidBodyDefinition ParseRigidBody(const std::string& json_text, const std::string& source) {
  nlohmann::json j;
  try {
    const std::string text = WithoutUtf8Bom(json_text);
    CheckJsonNesting(text, source);
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(source + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw Error(source + ": expected a JSON object");
  if (j.value("format", std::string()) != "glint-rigid-body")
    throw Error(source + ": field \"format\" must be \"glint-rigid-body\"");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
    throw Error(source + ": field \"version\" must be 1");
  if (j.contains("units") && j["units"] != "m") throw Error(source + ": field \"units\" must be \"m\"");
  RigidBodyDefinition body;
  if (j.contains("name")) {
    if (!j["name"].is_string()) throw Error(source + ": field \"name\" must be a string");
    body.name = j["name"].get<std::string>();
  }
  if (!j.contains("markers") || !j["markers"].is_array())
    throw Error(source + ": field \"markers\" must be an array of [x, y, z] (metres)");
  for (size_t i = 0; i < j["markers"].size(); ++i) {
    const auto& m = j["markers"][i];
    if (!m.is_array() || m.size() != 3 || !m[0].is_number() || !m[1].is_number() || !m[2].is_number())
      throw Error(source + ": markers[" + std::to_string(i) + "] must be [x, y, z] numbers (metres)");
    body.markers_in_body.emplace_back(m[0].get<double>(), m[1].get<double>(), m[2].get<double>());
  }
  CheckPattern(body.markers_in_body, source);
  return body;
}

std::string SerializeRigidBody(const RigidBodyDefinition& body) {
  nlohmann::json j;
  j["format"] = "glint-rigid-body";
  j["version"] = 1;
  j["units"] = "m";
  j["name"] = body.name;
  j["markers"] = nlohmann::json::array();
  for (const auto& m : body.markers_in_body) j["markers"].push_back({m.x(), m.y(), m.z()});
  return j.dump(2) + "\n";
}

RigidBodyDefinition ReadRigidBody(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the rigid-body file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseRigidBody(ss.str(), path);
}

void WriteRigidBody(const std::string& path, const RigidBodyDefinition& body) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error(path + ": cannot write the rigid-body file");
  out << SerializeRigidBody(body);
  if (!out) throw Error(path + ": write failed");
}

std::string RigidBodyOptions::Check() const {
  std::ostringstream os;
  if (!(distance_tolerance > 0.0)) os << "distance_tolerance must be > 0 m (got " << distance_tolerance << "); ";
  if (min_markers < 3) os << "min_markers must be >= 3 (got " << min_markers << "); ";
  if (!(max_rms > 0.0)) os << "max_rms must be > 0 m (got " << max_rms << "); ";
  if (!(search_radius > 0.0)) os << "search_radius must be > 0 m (got " << search_radius << "); ";
  return os.str();
}

namespace {

// Re-matches every body marker to its nearest unused point within tol under `pose`, solves the pose
// again and fills *out. False if fewer than min_markers match or the fit is too poor.
bool FitFromPose(const RigidBodyOptions& options,
                 const RigidBodyDefinition& body,
                 const std::vector<Eigen::Vector3d>& points,
                 const std::vector<int>& candidates,
                 const Pose& pose,
                 RigidBodyPose* out) {
  const int nb = static_cast<int>(body.markers_in_body.size());
  // All (marker, point) pairs within the tolerance, nearest first, taken greedily.
  struct Pair {
    double d;
    int marker, point;
  };
  std::vector<Pair> pairs;
  for (int m = 0; m < nb; ++m) {
    const Eigen::Vector3d placed = pose * body.markers_in_body[m];
    for (int p : candidates) {
      const double d = (points[p] - placed).norm();
      if (d <= options.distance_tolerance) pairs.push_back({d, m, p});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) { return x.d < y.d; });
  std::vector<int> point_of_marker(nb, -1);
  std::vector<int> used;
  for (const Pair& pr : pairs) {
    if (point_of_marker[pr.marker] >= 0 || std::find(used.begin(), used.end(), pr.point) != used.end()) continue;
    point_of_marker[pr.marker] = pr.point;
    used.push_back(pr.point);
  }
  std::vector<Eigen::Vector3d> a, b;
  for (int m = 0; m < nb; ++m) {
    if (point_of_marker[m] < 0) continue;
    a.push_back(body.markers_in_body[m]);
    b.push_back(points[point_of_marker[m]]);
  }
  if (static_cast<int>(a.size()) < options.min_markers) return false;
  Pose refined;
  if (!EstimateRigidTransform(a, b, {}, &refined)) return false;
  double sq = 0.0;
  for (size_t i = 0; i < a.size(); ++i) sq += (refined * a[i] - b[i]).squaredNorm();
  const double rms = std::sqrt(sq / static_cast<double>(a.size()));
  if (!(rms <= options.max_rms)) return false;
  out->world_from_body = refined;
  out->point_of_marker = std::move(point_of_marker);
  out->num_matched = static_cast<int>(a.size());
  out->rms = rms;
  return true;
}

}  // namespace

std::optional<RigidBodyPose> TrackRigidBody(const RigidBodyOptions& options,
                                            const RigidBodyDefinition& body,
                                            const std::vector<Eigen::Vector3d>& points,
                                            const std::optional<Pose>& previous) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("rigid body options: " + why);
  const int nb = static_cast<int>(body.markers_in_body.size());
  GLINT_CHECK(nb >= 3);
  const double tol = options.distance_tolerance;
  double radius = 0.0;
  for (const auto& m : body.markers_in_body) radius = std::max(radius, m.norm());
  std::vector<int> candidates;
  for (int p = 0; p < static_cast<int>(points.size()); ++p) {
    if (!points[p].allFinite()) continue;
    if (previous && (points[p] - previous->translation).norm() > radius + options.search_radius) continue;
    candidates.push_back(p);
  }
  std::vector<double> D(static_cast<size_t>(nb) * nb);
  for (int a = 0; a < nb; ++a)
    for (int b = 0; b < nb; ++b) D[a * nb + b] = (body.markers_in_body[a] - body.markers_in_body[b]).norm();

  std::optional<RigidBodyPose> best;
  auto better = [&](const RigidBodyPose& x) {
    return !best || x.num_matched > best->num_matched || (x.num_matched == best->num_matched && x.rms < best->rms);
  };
  // A pose from the previous frame is tried first: it is usually right, and then the search is short.
  if (previous) {
    RigidBodyPose fit;
    if (FitFromPose(options, body, points, candidates, *previous, &fit)) best = fit;
    if (best && best->num_matched == nb) return best;
  }
  std::vector<Eigen::Vector3d> a_pts, b_pts;
  for (int a = 0; a < nb; ++a) {
    for (int b = a + 1; b < nb; ++b) {
      const double dab = D[a * nb + b];
      for (int p : candidates) {
        for (int q : candidates) {
          if (p == q) continue;
          if (std::abs((points[p] - points[q]).norm() - dab) > tol) continue;
          a_pts = {body.markers_in_body[a], body.markers_in_body[b]};
          b_pts = {points[p], points[q]};
          for (int m = 0; m < nb; ++m) {
            if (m == a || m == b) continue;
            int best_r = -1;
            double best_e = tol;
            for (int r : candidates) {
              if (r == p || r == q) continue;
              const double e = std::max(std::abs((points[r] - points[p]).norm() - D[m * nb + a]),
                                        std::abs((points[r] - points[q]).norm() - D[m * nb + b]));
              if (e <= best_e) {
                best_e = e;
                best_r = r;
              }
            }
            if (best_r >= 0) {
              a_pts.push_back(body.markers_in_body[m]);
              b_pts.push_back(points[best_r]);
            }
          }
          if (static_cast<int>(a_pts.size()) < std::max(3, options.min_markers)) continue;
          if (best && static_cast<int>(a_pts.size()) < best->num_matched) continue;
          Pose pose;
          if (!EstimateRigidTransform(a_pts, b_pts, {}, &pose)) continue;
          RigidBodyPose fit;
          if (!FitFromPose(options, body, points, candidates, pose, &fit)) continue;
          if (better(fit)) best = fit;
          if (best->num_matched == nb && best->rms < 0.25 * tol) return best;
        }
      }
    }
  }
  return best;
}

}  // namespace glint::reconstruct
