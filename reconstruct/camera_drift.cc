#include "reconstruct/camera_drift.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/camera.h"
#include "core/error.h"
#include "core/options.h"
#include "geometry/so3.h"
#include "reconstruct/triangulation.h"

namespace glint::reconstruct {

std::string DriftOptions::Check() const {
  if (!(window_s > 0.0) || !std::isfinite(window_s)) return "DriftOptions.window_s must be a positive time (s)";
  if (!(alarm_px > 0.0) || !std::isfinite(alarm_px)) return "DriftOptions.alarm_px must be positive";
  if (!(recovered_px > 0.0) || !(recovered_px <= alarm_px)) return "DriftOptions.recovered_px must be in (0, alarm_px]";
  if (min_other_views < 2) return "DriftOptions.min_other_views must be at least 2";
  if (!(search_radius_px > 0.0) || !std::isfinite(search_radius_px))
    return "DriftOptions.search_radius_px must be positive";
  if (!(ambiguity_ratio >= 1.0) || !std::isfinite(ambiguity_ratio)) return "DriftOptions.ambiguity_ratio must be >= 1";
  if (markers_per_frame < 1) return "DriftOptions.markers_per_frame must be at least 1";
  if (!(min_interval_s >= 0.0) || !std::isfinite(min_interval_s)) return "DriftOptions.min_interval_s must be >= 0";
  if (min_pairs_per_window < 1) return "DriftOptions.min_pairs_per_window must be at least 1";
  if (min_pose_pairs < 6) return "DriftOptions.min_pose_pairs must be at least 6";
  if (max_pairs < min_pose_pairs) return "DriftOptions.max_pairs must be at least min_pose_pairs";
  if (!(huber_px > 0.0) || !std::isfinite(huber_px)) return "DriftOptions.huber_px must be positive";
  if (!(kept_share > 0.0 && kept_share <= 1.0)) return "DriftOptions.kept_share must be in (0, 1]";
  return {};
}

const char* DriftStatusName(DriftStatus status) {
  switch (status) {
    case DriftStatus::kLearning:
      return "learning";
    case DriftStatus::kOk:
      return "ok";
    case DriftStatus::kDrifted:
      return "moved";
    case DriftStatus::kRecovered:
      return "re-estimated";
  }
  return "?";
}

CameraDriftMonitor::CameraDriftMonitor(const DriftOptions& options, const Rig& rig)
    : options_(options), rig_(rig), calibrated_(rig) {
  CheckOptions(options);
  if (rig.NumCameras() < 3) throw Error("camera drift: a rig of 3 or more cameras is needed (the others judge one)");
  state_.resize(rig.cameras.size());
  windows_.resize(rig.cameras.size());
  pairs_.resize(rig.cameras.size());
}

std::vector<std::string> CameraDriftMonitor::TakeMessages() {
  std::vector<std::string> out;
  out.swap(messages_);
  return out;
}

void CameraDriftMonitor::Add(const FrameSet& frame, const std::vector<Marker3D>& markers) {
  if (frame.timestamp - last_used_s_ < options_.min_interval_s * 0.999) return;
  last_used_s_ = frame.timestamp;
  const int c = next_camera_;
  next_camera_ = (next_camera_ + 1) % rig_.NumCameras();
  if (!started_) {
    window_start_s_ = frame.timestamp;
    started_ = true;
  }
  // The judged camera, and every camera that moved (its pairs make its new pose).
  for (int k = 0; k < rig_.NumCameras(); ++k) {
    if ((k == c || state_[k].status == DriftStatus::kDrifted) && k < static_cast<int>(frame.cameras.size()) &&
        frame.cameras[k].present)
      Judge(k, frame, markers);
  }
  if (frame.timestamp - window_start_s_ >= options_.window_s) CloseWindows(frame.timestamp);
}

// Camera c against a subset of the markers as the other cameras see them: a marker it supports is
// re-triangulated without it; one it does not support is already the others' point.
void CameraDriftMonitor::Judge(int c, const FrameSet& frame, const std::vector<Marker3D>& markers) {
  const RefineOptions refine;
  std::vector<Eigen::Vector3d> points;
  const size_t n = markers.size();
  const size_t take = std::min<size_t>(n, static_cast<size_t>(options_.markers_per_frame));
  const size_t start = n == 0 ? 0 : static_cast<size_t>(rotation_ % n);
  rotation_ += take;
  std::vector<Observation> others;
  for (size_t j = 0; j < take; ++j) {
    const Marker3D& m = markers[(start + j) % n];
    others.clear();
    for (const Observation& o : m.observations)
      if (o.camera != c) others.push_back(o);
    if (static_cast<int>(others.size()) < options_.min_other_views) continue;
    if (others.size() == m.observations.size()) {
      points.push_back(m.position);
    } else if (const auto p = RefinePoint(refine, rig_, others, m.position)) {
      points.push_back(p->position);
    }
  }
  Match(c, frame, points);
}

void CameraDriftMonitor::Match(int c, const FrameSet& frame, const std::vector<Eigen::Vector3d>& points) {
  const std::vector<Blob2D>& blobs = frame.cameras[c].blobs.blobs;
  const double radius_sq = options_.search_radius_px * options_.search_radius_px;
  const double ratio_sq = options_.ambiguity_ratio * options_.ambiguity_ratio;
  for (const Eigen::Vector3d& p : points) {
    Eigen::Vector2d uv;
    if (!Project(rig_.cameras[c], p, &uv)) continue;
    const CameraIntrinsics& in = rig_.cameras[c].intrinsics;
    if (!(uv.x() >= 0.0 && uv.y() >= 0.0 && uv.x() < in.width && uv.y() < in.height)) continue;
    ++windows_[c].tried;
    double best = radius_sq, second = std::numeric_limits<double>::infinity();
    int nearest = -1;
    for (size_t b = 0; b < blobs.size(); ++b) {
      const double d = (Eigen::Vector2d(blobs[b].x, blobs[b].y) - uv).squaredNorm();
      if (d < best) {
        second = best;
        best = d;
        nearest = static_cast<int>(b);
      } else if (d < second) {
        second = d;
      }
    }
    if (nearest < 0 || second < ratio_sq * best) continue;
    windows_[c].sq.push_back(best);
    if (state_[c].status == DriftStatus::kDrifted) {
      std::vector<Pair>& kept = pairs_[c];
      if (static_cast<int>(kept.size()) >= options_.max_pairs) kept.erase(kept.begin(), kept.begin() + kept.size() / 4);
      kept.push_back({p, Eigen::Vector2d(blobs[nearest].x, blobs[nearest].y)});
    }
  }
}

namespace {
// The mean of the smallest `share` of the values (at least one), reordering them.
double TrimmedMeanSquare(std::vector<double>* sq, double share) {
  const size_t keep = std::max<size_t>(1, static_cast<size_t>(std::ceil(share * static_cast<double>(sq->size()))));
  if (keep < sq->size()) std::nth_element(sq->begin(), sq->begin() + (keep - 1), sq->end());
  double sum = 0.0;
  for (size_t i = 0; i < keep; ++i) sum += (*sq)[i];
  return sum / static_cast<double>(keep);
}
}  // namespace

// Judges camera c's window; true if it is a candidate for "moved" (over the alarm twice in a row).
bool CameraDriftMonitor::CloseWindow(int c, double now_s) {
  Window w = std::move(windows_[c]);
  windows_[c] = Window{};
  windows_[c].sq.reserve(w.sq.size());
  CameraDriftState& s = state_[c];
  s.window_pairs = static_cast<int>(w.sq.size());
  if (s.window_pairs < options_.min_pairs_per_window) return false;
  const double mean_sq = TrimmedMeanSquare(&w.sq, options_.kept_share);
  if (s.status == DriftStatus::kLearning) {
    s.baseline_px = std::sqrt(mean_sq);
    s.status = DriftStatus::kOk;
    s.since_s = now_s;
    return false;
  }
  s.excess_px = std::sqrt(std::max(0.0, mean_sq - s.baseline_px * s.baseline_px));
  if (s.status != DriftStatus::kDrifted) {
    s.windows_over = s.excess_px >= options_.alarm_px ? s.windows_over + 1 : 0;
    return s.windows_over >= 2;
  }
  // Residuals normal against the re-estimated pose: its matches are clean; collect them until there
  // are enough for the final pose. Otherwise solve from this window's pairs and match anew with that.
  s.confirming = s.reestimated && s.excess_px < options_.recovered_px;
  s.pose_pairs = s.confirming ? static_cast<int>(pairs_[c].size()) : 0;
  if (s.confirming) {
    if (s.pose_pairs < options_.min_pose_pairs) return false;
    Reestimate(c);
  } else {
    Reestimate(c);
    pairs_[c].clear();
    return false;
  }
  s.confirming = false;
  s.status = DriftStatus::kRecovered;
  s.since_s = now_s;
  s.windows_over = 0;
  char line[256];
  std::snprintf(line,
                sizeof line,
                "%s: pose re-estimated from the live markers (moved %.2f mm, turned %.3f deg); residuals back to "
                "normal, used again",
                rig_.cameras[c].name.c_str(),
                s.moved_mm,
                s.turned_deg);
  messages_.push_back(line);
  return false;
}

// The end of a window for every camera. A camera that moved also spoils the markers the others are
// judged against until it is left out: of the candidates, only the worst is declared moved; the others
// stay candidates and are judged again without it.
void CameraDriftMonitor::CloseWindows(double now_s) {
  int worst = -1;
  for (int c = 0; c < rig_.NumCameras(); ++c) {
    if (CloseWindow(c, now_s) && (worst < 0 || state_[c].excess_px > state_[worst].excess_px)) worst = c;
  }
  window_start_s_ = now_s;
  if (worst < 0) return;
  CameraDriftState& s = state_[worst];
  s.status = DriftStatus::kDrifted;
  s.since_s = now_s;
  s.reestimated = false;
  for (CameraDriftState& other : state_) other.windows_over = std::min(other.windows_over, 1);
  char line[256];
  std::snprintf(line,
                sizeof line,
                "%s moved: residuals %.2f px above normal for %.1f s; left out of the reconstruction, "
                "re-estimating its pose from the live markers",
                rig_.cameras[worst].name.c_str(),
                s.excess_px,
                2 * options_.window_s);
  messages_.push_back(line);
}

namespace {
// The residual level of the pairs' blobs against their points' projections by `camera` (px²): as a
// window's (TrimmedMeanSquare of the better `share`), so that it compares with the camera's baseline.
double PairsMeanSquare(const Camera& camera,
                       const std::vector<Eigen::Vector3d>& points,
                       const std::vector<Eigen::Vector2d>& blobs,
                       double share) {
  std::vector<double> sq;
  sq.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d uv;
    if (Project(camera, points[i], &uv)) sq.push_back((blobs[i] - uv).squaredNorm());
  }
  return sq.empty() ? std::numeric_limits<double>::infinity() : TrimmedMeanSquare(&sq, share);
}
}  // namespace

void CameraDriftMonitor::Reestimate(int c) {
  const std::vector<Pair>& kept = pairs_[c];
  if (kept.size() < 6) return;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> blobs;
  for (const Pair& p : kept) {
    points.push_back(p.point);
    blobs.push_back(p.blob);
  }
  Camera& camera = rig_.cameras[c];
  const Pose before = camera.cam_from_world;
  const Pose& calibrated = calibrated_.cameras[c].cam_from_world;
  // A turn about the calibrated centre, from the current rotation.
  const Pose turn_from(before.rotation, -(before.rotation * calibrated.SourceOriginInTarget()));
  camera.cam_from_world = SolveCameraPose(camera, turn_from, points, blobs, options_.huber_px, nullptr, true);
  const double baseline = state_[c].baseline_px;
  if (!options_.prefer_turn || PairsMeanSquare(camera, points, blobs, options_.kept_share) - baseline * baseline >=
                                   options_.recovered_px * options_.recovered_px)
    camera.cam_from_world = SolveCameraPose(camera, before, points, blobs, options_.huber_px);
  CameraDriftState& s = state_[c];  // how far from the calibrated pose
  s.moved_mm = 1e3 * (camera.CentreInWorld() - calibrated.SourceOriginInTarget()).norm();
  s.turned_deg =
      Eigen::AngleAxisd(camera.cam_from_world.rotation * calibrated.rotation.conjugate()).angle() * 180.0 / M_PI;
  s.reestimated = true;
}

Pose SolveCameraPose(const Camera& camera,
                     const Pose& initial,
                     const std::vector<Eigen::Vector3d>& points,
                     const std::vector<Eigen::Vector2d>& blobs,
                     double huber_px,
                     int* inliers,
                     bool keep_centre) {
  Camera current = camera;
  current.cam_from_world = initial;
  const Eigen::Vector3d centre = initial.SourceOriginInTarget();
  for (int iteration = 0; iteration < 15; ++iteration) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    // A turn w about the centre moves t = -R C by w × t (first order): its Jacobian is J_w - J_t [t]×.
    const Eigen::Matrix3d turn_t = -geometry::Skew(current.cam_from_world.translation);
    int count = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d uv;
      Eigen::Matrix<double, 2, 6> J;
      if (!Project(current, points[i], &uv, nullptr, &J)) continue;
      if (keep_centre) {
        J.leftCols<3>() += J.rightCols<3>() * turn_t;
        J.rightCols<3>().setZero();
      }
      const Eigen::Vector2d r = blobs[i] - uv;
      const double norm = r.norm();
      const double w = norm <= huber_px ? 1.0 : huber_px / norm;  // Huber's weight
      H += w * J.transpose() * J;
      g += w * J.transpose() * r;
      count += norm <= 3 * huber_px;
    }
    if (inliers) *inliers = count;
    if (keep_centre) H.bottomRightCorner<3, 3>().setIdentity();  // the centre's parameters held (g is 0 there)
    const Eigen::Matrix<double, 6, 1> step = H.ldlt().solve(g);
    if (!step.allFinite()) break;
    const Eigen::Quaterniond turn = QuaternionFromRotationVector(step.head<3>());
    const Eigen::Quaterniond rotation = turn * current.cam_from_world.rotation;
    current.cam_from_world = keep_centre ? Pose(rotation, -(rotation * centre))
                                         : Pose(rotation, current.cam_from_world.translation + step.tail<3>());
    if (step.norm() < 1e-12) break;
  }
  return current.cam_from_world;
}

}  // namespace glint::reconstruct
