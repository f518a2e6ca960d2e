#include "reconstruct/body_occlusion.h"

#include <algorithm>
#include <map>
#include <sstream>

#include "core/error.h"
#include "geometry/statistics.h"

namespace glint::reconstruct {

using Eigen::Vector3d;

std::string BodyOcclusionOptions::Check() const {
  std::ostringstream os;
  auto positive = [&os](const char* name, double v) {
    if (!(v > 0.0)) os << name << " must be > 0 (got " << v << "); ";
  };
  positive("torso_radius_scale", torso_radius_scale);
  positive("head_radius_scale", head_radius_scale);
  positive("upper_arm_radius", upper_arm_radius);
  positive("forearm_radius", forearm_radius);
  positive("hand_radius", hand_radius);
  positive("thigh_radius", thigh_radius);
  positive("shank_radius", shank_radius);
  positive("foot_radius", foot_radius);
  return os.str();
}

double SegmentSegmentDistanceSquared(const Vector3d& p0, const Vector3d& p1, const Vector3d& q0, const Vector3d& q1) {
  // Ericson 2005, 5.1.9: minimise |p0 + s d1 - (q0 + t d2)|² over s, t in [0, 1].
  const Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kEps = 1e-18;
  double s = 0.0, t = 0.0;
  if (a <= kEps && e <= kEps) return r.squaredNorm();
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kEps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p0 + s * d1 - (q0 + t * d2)).squaredNorm();
}

namespace {

std::string BareName(const std::string& label) {
  const size_t colon = label.rfind(':');
  return colon == std::string::npos ? label : label.substr(colon + 1);
}

// The mean of the markers `idx`; nullopt if one is missing.
std::optional<Vector3d> Mean(const std::vector<std::optional<Vector3d>>& markers, const std::vector<int>& idx) {
  Vector3d sum = Vector3d::Zero();
  for (int i : idx) {
    if (!markers[i]) return std::nullopt;
    sum += *markers[i];
  }
  return sum / static_cast<double>(idx.size());
}

}  // namespace

BodyOcclusion::BodyOcclusion(const BodyOcclusionOptions& options, const std::vector<std::string>& labels)
    : options_(options) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("body occlusion options: " + why);
  std::map<std::string, int> index;
  for (size_t i = 0; i < labels.size(); ++i) index.emplace(BareName(labels[i]), static_cast<int>(i));
  // Indices of all the names, or empty if one is not in the marker set.
  auto find = [&index](std::initializer_list<const char*> names) {
    std::vector<int> out;
    for (const char* n : names) {
      const auto it = index.find(n);
      if (it == index.end()) return std::vector<int>();
      out.push_back(it->second);
    }
    return out;
  };
  auto add = [this](Kind kind, std::vector<int> a, std::vector<int> b, double radius, std::vector<int> surface = {}) {
    if (a.empty() || (kind != Kind::kHead && b.empty())) return;
    parts_.push_back(Part{kind, std::move(a), std::move(b), std::move(surface), radius});
  };
  std::vector<int> torso_surface;
  for (const char* n : {"LFWT", "RFWT", "LBWT", "RBWT", "C7", "T10", "CLAV", "STRN", "RBAC"}) {
    const auto it = index.find(n);
    if (it != index.end()) torso_surface.push_back(it->second);
  }
  add(Kind::kTorso, find({"LFWT", "RFWT", "LBWT", "RBWT"}), find({"C7", "CLAV"}), 0.0, torso_surface);
  add(Kind::kHead, find({"LFHD", "RFHD", "LBHD", "RBHD"}), {}, 0.0);
  for (const std::string side : {"L", "R"}) {
    auto n = [&side](const char* s) { return side + s; };
    auto one = [&](const char* s) { return find({n(s).c_str()}); };
    const std::vector<int> wrist = find({n("WRA").c_str(), n("WRB").c_str()});
    const std::vector<int> hip = find({n("FWT").c_str(), n("BWT").c_str()});
    add(Kind::kLimb, one("SHO"), one("ELB"), options_.upper_arm_radius);
    add(Kind::kLimb, one("ELB"), wrist, options_.forearm_radius);
    add(Kind::kLimb, wrist, one("FIN"), options_.hand_radius);
    add(Kind::kLimb, hip, one("KNE"), options_.thigh_radius);
    add(Kind::kLimb, one("KNE"), one("ANK"), options_.shank_radius);
    add(Kind::kLimb, one("HEE"), one("TOE"), options_.foot_radius);
  }
}

std::vector<Capsule> BodyOcclusion::Occluders(const std::vector<std::optional<Vector3d>>& markers) const {
  std::vector<Capsule> out;
  out.reserve(parts_.size());
  for (const Part& p : parts_) {
    const auto a = Mean(markers, p.a);
    if (!a) continue;
    Capsule cap;
    cap.a = *a;
    if (p.kind == Kind::kHead) {
      cap.b = *a;
      double sum = 0.0;
      for (int i : p.a) sum += (*markers[i] - *a).norm();
      cap.radius = options_.head_radius_scale * sum / static_cast<double>(p.a.size());
    } else {
      const auto b = Mean(markers, p.b);
      if (!b) continue;
      cap.b = *b;
      cap.radius = p.radius;
      if (p.kind == Kind::kTorso) {
        std::vector<double> d;
        for (int i : p.surface)
          if (markers[i]) d.push_back(std::sqrt(SegmentSegmentDistanceSquared(*markers[i], *markers[i], cap.a, cap.b)));
        if (d.empty()) continue;
        cap.radius = options_.torso_radius_scale * geometry::Median(std::move(d));
      }
    }
    if (cap.radius > 0.0) out.push_back(cap);
  }
  return out;
}

bool BodyOcclusion::Hidden(const std::vector<Capsule>& occluders,
                           const Vector3d& camera_centre,
                           const Vector3d& marker) {
  for (const Capsule& c : occluders) {
    const double r2 = c.radius * c.radius;
    if (SegmentSegmentDistanceSquared(marker, marker, c.a, c.b) <= r2) continue;  // on (in) this part
    if (SegmentSegmentDistanceSquared(camera_centre, marker, c.a, c.b) < r2) return true;
  }
  return false;
}

}  // namespace glint::reconstruct
