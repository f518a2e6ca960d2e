#include "capture/synthetic/scenes.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>

#include "core/error.h"
#include "core/options.h"
#include "core/trc.h"

namespace glint::synthetic {
namespace {

using Eigen::Vector3d;
using PositionsAt = std::function<std::vector<Vector3d>(double t)>;

constexpr double kGravity = 9.81;  // m/s²

Trajectories SampleScene(const std::vector<std::string>& labels,
                         const SceneOptions& options,
                         double duration,
                         const PositionsAt& positions) {
  const int n = std::max(1, static_cast<int>(std::lround(duration * options.rate_hz)));
  Trajectories traj(labels, n, options.rate_hz);
  for (int k = 0; k < n; ++k) {
    const std::vector<Vector3d> p = positions(k / options.rate_hz);
    GLINT_CHECK(p.size() == labels.size());
    for (size_t m = 0; m < p.size(); ++m) traj.SetMeasured(k, static_cast<int>(m), p[m]);
  }
  return traj;
}

double DurationOr(const SceneOptions& options, double fallback) {
  return options.duration > 0 ? options.duration : fallback;
}

const std::vector<SceneInfo>& Catalogue() {
  static const std::vector<SceneInfo> scenes = {
      {"circle", "one marker on a horizontal circle, radius 0.3 m at 1 m height, a revolution every 2 s", 4.0},
      {"groove", "a 30 mm ball rolled down a 10 degree sloped groove, then across the floor", 3.2},
      {"car", "a toy car with 3 markers driving in a straight line at 0.8 m/s", 3.5},
      {"arm", "a two-marker arm spinning at 1 rev/s about a vibrating hub marker", 4.0},
      {"walker", "a 7-marker walking person (head, hips, knees, ankles); the left ankle is lost 0.8-1.2 s", 2.0},
      {"wand", "a 3-marker calibration wand (Glint's: 0, 0.20, 0.50 m along the rod) waved through the volume", 10.0},
      {"wand1", "a 1-marker calibration wand waved through the volume", 10.0},
      {"lframe", "an L-frame on the floor at the origin: 4 markers at known positions", 1.0},
  };
  return scenes;
}

Scene Circle(const SceneOptions& o) {
  Scene s;
  const double radius = 0.3, height = 1.0, omega = 2.0 * M_PI / 2.0;
  s.trajectories = SampleScene({"circle"}, o, DurationOr(o, 4.0), [&](double t) {
    return std::vector<Vector3d>{{radius * std::cos(omega * t), radius * std::sin(omega * t), height}};
  });
  return s;
}

Scene Groove(const SceneOptions& o) {
  Scene s;
  s.marker_diameter = 0.03;
  const double r = 0.5 * s.marker_diameter;
  const double slope = 10.0 * M_PI / 180.0, length = 1.2, rest = 0.25;
  const double accel = 5.0 / 7.0 * kGravity * std::sin(slope);  // solid sphere rolling without slipping
  const double x_end = -0.8, x_start = x_end - length * std::cos(slope);
  const double t_end = std::sqrt(2.0 * length / accel), v_end = accel * t_end;
  const double decel = 0.3;  // m/s², rolling resistance on the floor
  s.trajectories = SampleScene({"ball"}, o, DurationOr(o, 3.2), [&](double t) {
    const double tau = std::max(0.0, t - rest);
    if (tau < t_end) {
      const double along = 0.5 * accel * tau * tau;
      return std::vector<Vector3d>{{x_start + along * std::cos(slope), 0.0, r + (length - along) * std::sin(slope)}};
    }
    const double roll = std::min(tau - t_end, v_end / decel);
    return std::vector<Vector3d>{{x_end + v_end * roll - 0.5 * decel * roll * roll, 0.0, r}};
  });
  return s;
}

Scene Car(const SceneOptions& o) {
  Scene s;
  const std::vector<Vector3d> body = {{0.12, 0.0, 0.12}, {-0.12, 0.08, 0.12}, {-0.12, -0.08, 0.12}};
  const double speed = 0.8, x0 = -1.5, lane = 0.3;
  s.trajectories = SampleScene({"front", "rear_left", "rear_right"}, o, DurationOr(o, 3.5), [&](double t) {
    std::vector<Vector3d> p;
    for (const Vector3d& b : body) p.push_back(b + Vector3d(x0 + speed * t, lane, 0.0));
    return p;
  });
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) s.rigid_distances.push_back({a, b, (body[a] - body[b]).norm()});
  return s;
}

Scene Arm(const SceneOptions& o) {
  Scene s;
  const double length = 0.35, omega = 2.0 * M_PI, tilt = 20.0 * M_PI / 180.0, amp = 0.003;
  s.trajectories = SampleScene({"hub", "tip"}, o, DurationOr(o, 4.0), [&](double t) {
    const Vector3d hub = Vector3d(0.0, 0.0, 1.2) + amp * Vector3d(std::sin(2 * M_PI * 11 * t),
                                                                  std::sin(2 * M_PI * 13 * t + 1.0),
                                                                  std::sin(2 * M_PI * 17 * t + 2.0));
    const Vector3d arm(std::cos(omega * t), std::sin(omega * t) * std::cos(tilt), std::sin(omega * t) * std::sin(tilt));
    return std::vector<Vector3d>{hub, hub + length * arm};
  });
  s.rigid_distances.push_back({0, 1, length});
  return s;
}

Scene Walker(const SceneOptions& o) {
  Scene s;
  const double speed = 1.1, x0 = -1.1, cadence = 0.9;  // m/s, m, strides per second
  const double thigh = 0.44, shank = 0.42, half_hip = 0.1;
  s.trajectories = SampleScene(
      {"head", "hip_l", "hip_r", "knee_l", "knee_r", "ankle_l", "ankle_r"}, o, DurationOr(o, 2.0), [&](double t) {
        const double phase = 2.0 * M_PI * cadence * t;
        const Vector3d pelvis(x0 + speed * t, 0.0, 0.93 + 0.02 * std::cos(2.0 * phase));
        std::vector<Vector3d> p(7);
        p[0] = pelvis + Vector3d(0.03, 0.02 * std::sin(phase), 0.75);
        for (int side = 0; side < 2; ++side) {  // 0: left (+y when walking along +x), 1: right
          const double ph = phase + side * M_PI;
          const double hip_flex = 0.35 * std::sin(ph);
          const double knee_flex = 0.1 + 0.55 * std::pow(0.5 + 0.5 * std::sin(ph + 1.0), 3);
          const Vector3d hip = pelvis + Vector3d(0.0, side == 0 ? half_hip : -half_hip, 0.0);
          const Vector3d knee = hip + thigh * Vector3d(std::sin(hip_flex), 0.0, -std::cos(hip_flex));
          const Vector3d ankle =
              knee + shank * Vector3d(std::sin(hip_flex - knee_flex), 0.0, -std::cos(hip_flex - knee_flex));
          p[1 + side] = hip;
          p[3 + side] = knee;
          p[5 + side] = ankle;
        }
        return p;
      });
  s.rigid_distances = {{1, 3, thigh}, {2, 4, thigh}, {3, 5, shank}, {4, 6, shank}, {1, 2, 2 * half_hip}};
  const int n = s.trajectories.NumFrames();
  const int first = static_cast<int>(std::lround(0.8 * o.rate_hz));
  const int last = std::min(n - 1, static_cast<int>(std::lround(1.2 * o.rate_hz)) - 1);
  if (first <= last) s.occlusions.push_back({-1, 5, first, last});
  return s;
}

// The wand's path: centre on a Lissajous curve inside the volume, rod direction turning and tilting.
void WandPose(double t, Vector3d* centre, Vector3d* direction) {
  const double w = 2.0 * M_PI;
  *centre = Vector3d(
      1.0 * std::sin(w * 0.11 * t), 0.9 * std::sin(w * 0.17 * t + 0.7), 1.1 + 0.5 * std::sin(w * 0.23 * t + 0.3));
  const double yaw = w * 0.31 * t + 0.4 * std::sin(w * 0.07 * t);
  const double pitch = 0.7 * std::sin(w * 0.19 * t);
  *direction = Vector3d(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch));
}

Scene Wand(const SceneOptions& o) {
  Scene s;
  const std::vector<double>& spacing = o.wand_offsets;
  const double mid = 0.5 * spacing.back();
  s.trajectories = SampleScene({"wand_0", "wand_1", "wand_2"}, o, DurationOr(o, 10.0), [&](double t) {
    Vector3d c, d;
    WandPose(t, &c, &d);
    std::vector<Vector3d> p;
    for (double along : spacing) p.push_back(c + (along - mid) * d);
    return p;
  });
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) s.rigid_distances.push_back({a, b, spacing[b] - spacing[a]});
  return s;
}

Scene Wand1(const SceneOptions& o) {
  Scene s;
  s.trajectories = SampleScene({"wand"}, o, DurationOr(o, 10.0), [&](double t) {
    Vector3d c, d;
    WandPose(t, &c, &d);
    return std::vector<Vector3d>{c};
  });
  return s;
}

Scene LFrame(const SceneOptions& o) {
  Scene s;
  const std::vector<Vector3d>& markers = o.lframe_markers;
  s.trajectories =
      SampleScene({"origin", "x_near", "x_far", "y"}, o, DurationOr(o, 1.0), [&](double) { return markers; });
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) s.rigid_distances.push_back({a, b, (markers[a] - markers[b]).norm()});
  return s;
}

}  // namespace

std::string SceneOptions::Check() const {
  if (!(rate_hz > 0 && rate_hz <= 10000))
    return std::string("SceneOptions.rate_hz: expected 0 to 10000 frames per second, found " + std::to_string(rate_hz));
  if (!(duration >= 0 && duration <= 3600))
    return std::string("SceneOptions.duration: expected 0 (the scene's default) to 3600 s, found " +
                       std::to_string(duration));
  if (!wand_offsets.empty() && (wand_offsets.size() != 3 || wand_offsets[0] != 0.0 ||
                                !(wand_offsets[1] > 0.0 && wand_offsets[2] > wand_offsets[1])))
    return std::string("SceneOptions.wand_offsets: expected three ascending offsets from 0 (metres)");
  if (!lframe_markers.empty() && lframe_markers.size() != 4)
    return std::string("SceneOptions.lframe_markers: expected the centres of 4 markers, found " +
                       std::to_string(lframe_markers.size()));
  return {};
}

std::string MotionOptions::Check() const {
  if (up_axis != "auto" && up_axis != "x" && up_axis != "y" && up_axis != "z")
    return std::string("MotionOptions.up_axis: expected auto, x, y or z, found \"" + up_axis + "\"");
  if (!(start >= 0)) return std::string("MotionOptions.start: expected a time >= 0 s, found " + std::to_string(start));
  if (!(duration >= 0))
    return std::string("MotionOptions.duration: expected a time >= 0 s, found " + std::to_string(duration));
  if (!(floor_clearance >= 0 && floor_clearance < 1))
    return std::string("MotionOptions.floor_clearance: expected 0 to 1 m, found " + std::to_string(floor_clearance));
  return {};
}

std::vector<SceneInfo> ListScenes() { return Catalogue(); }

Scene MakeScene(const std::string& name, const SceneOptions& options) {
  CheckOptions(options);
  Scene s;
  if (name == "circle")
    s = Circle(options);
  else if (name == "groove")
    s = Groove(options);
  else if (name == "car")
    s = Car(options);
  else if (name == "arm")
    s = Arm(options);
  else if (name == "walker")
    s = Walker(options);
  else if (name == "wand") {
    if (options.wand_offsets.empty()) throw Error("scene \"wand\": SceneOptions.wand_offsets is empty (give the wand)");
    s = Wand(options);
  } else if (name == "wand1") {
    s = Wand1(options);
  } else if (name == "lframe") {
    if (options.lframe_markers.empty())
      throw Error("scene \"lframe\": SceneOptions.lframe_markers is empty (give the L-frame)");
    s = LFrame(options);
  } else {
    std::string known;
    for (const SceneInfo& info : Catalogue()) known += (known.empty() ? "" : ", ") + info.name;
    throw Error("unknown scene \"" + name + "\" (the scenes are: " + known + ")");
  }
  s.name = name;
  for (const SceneInfo& info : Catalogue())
    if (info.name == name) s.description = info.description;
  return s;
}

Scene LoadMotionScene(const std::string& path, const MotionOptions& options) {
  CheckOptions(options);
  const Trajectories in = ReadTrajectories(path);
  if (in.NumMarkers() == 0 || in.NumFrames() == 0) throw Error(path + ": no markers or no frames to render");
  if (!(in.Rate() > 0)) throw Error(path + ": the frame rate is unknown; it is needed to render the motion");

  std::vector<int> keep;
  for (int m = 0; m < in.NumMarkers(); ++m)
    if (!options.drop_unlabelled || in.Label(m).empty() || in.Label(m)[0] != '*') keep.push_back(m);
  if (keep.empty()) throw Error(path + ": every marker is unlabelled ('*'); nothing to render");
  const int first = std::min(in.NumFrames() - 1, static_cast<int>(std::lround(options.start * in.Rate())));
  int count = in.NumFrames() - first;
  if (options.duration > 0)
    count = std::min(count, std::max(1, static_cast<int>(std::lround(options.duration * in.Rate()))));

  // Up axis: a person is taller than wide, so the axis with the largest per-frame spread is vertical.
  int up = 2;
  if (options.up_axis == "x")
    up = 0;
  else if (options.up_axis == "y")
    up = 1;
  else if (options.up_axis == "auto") {
    Vector3d spread = Vector3d::Zero();
    for (int f = first; f < first + count; ++f) {
      Vector3d lo = Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
      int valid = 0;
      for (int m : keep)
        if (in.Valid(f, m)) {
          lo = lo.cwiseMin(in.At(f, m).position);
          hi = hi.cwiseMax(in.At(f, m).position);
          ++valid;
        }
      if (valid >= 2) spread += hi - lo;
    }
    spread.maxCoeff(&up);
  }
  Eigen::Matrix3d world_from_file;  // a proper rotation taking the up axis to +z
  if (up == 2)
    world_from_file.setIdentity();
  else if (up == 1)
    world_from_file << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  else
    world_from_file << 0, 1, 0, 0, 0, 1, 1, 0, 0;

  std::vector<std::string> labels;
  for (int m : keep) labels.push_back(in.Label(m));
  Scene s;
  s.name = std::filesystem::path(path).filename().string();
  s.description = "motion from " + path;
  s.trajectories = Trajectories(labels, count, in.Rate());
  Vector3d sum = Vector3d::Zero();
  double lowest = std::numeric_limits<double>::infinity();
  int valid = 0;
  for (int f = 0; f < count; ++f)
    for (size_t k = 0; k < keep.size(); ++k) {
      Sample sample = in.At(first + f, keep[k]);
      if (!sample.Valid()) continue;
      sample.position = world_from_file * sample.position;
      s.trajectories.At(f, static_cast<int>(k)) = sample;
      sum += sample.position;
      lowest = std::min(lowest, sample.position.z());
      ++valid;
    }
  if (valid == 0) throw Error(path + ": no valid marker samples in the selected frames");
  if (options.recentre) {
    const Vector3d shift(-sum.x() / valid, -sum.y() / valid, options.floor_clearance - lowest);
    for (int f = 0; f < count; ++f)
      for (int m = 0; m < s.trajectories.NumMarkers(); ++m)
        if (s.trajectories.Valid(f, m)) s.trajectories.At(f, m).position += shift;
  }
  return s;
}

std::vector<std::optional<Eigen::Vector3d>> InterpolateMarkers(const Trajectories& traj, double t) {
  std::vector<std::optional<Eigen::Vector3d>> out(traj.NumMarkers());
  const int n = traj.NumFrames();
  if (n == 0) return out;
  const double f = std::clamp(t * traj.Rate(), 0.0, static_cast<double>(n - 1));
  int k = static_cast<int>(std::floor(f));
  double a = f - k;
  if (k >= n - 1) {
    k = n - 1;
    a = 0.0;
  }
  for (int m = 0; m < traj.NumMarkers(); ++m) {
    if (!traj.Valid(k, m)) continue;
    if (a == 0.0) {
      out[m] = traj.At(k, m).position;
    } else if (traj.Valid(k + 1, m)) {
      out[m] = (1.0 - a) * traj.At(k, m).position + a * traj.At(k + 1, m).position;
    }
  }
  return out;
}

}  // namespace glint::synthetic
