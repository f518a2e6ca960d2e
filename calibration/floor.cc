#include "calibration/floor.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "calibration/bundle_covariance.h"
#include "core/error.h"
#include "geometry/triangulation.h"

namespace glint::calibration {

using Eigen::Vector2d;
using Eigen::Vector3d;

std::vector<Vector3d> GlintLFrameMarkers(double marker_diameter) {
  const double z = 0.5 * marker_diameter;
  return {{0.0, 0.0, z}, {0.15, 0.0, z}, {0.40, 0.0, z}, {0.0, 0.30, z}};
}

Rig TransformRig(const Rig& rig, const geometry::Similarity3& new_from_old) {
  GLINT_CHECK(new_from_old.scale > 0.0);
  Rig out = rig;
  for (Camera& cam : out.cameras) {
    // x_cam' = s x_cam = s (R_c x_old + t_c),  x_old = R^T (x_new - t) / s.
    const Eigen::Matrix3d Rc = cam.cam_from_world.RotationMatrix();
    const Eigen::Matrix3d R = Rc * new_from_old.R.transpose();
    const Vector3d t = new_from_old.scale * cam.cam_from_world.translation - R * new_from_old.t;
    cam.cam_from_world = Pose(R, t);
  }
  // The calibration's covariance (bundle_covariance.h) follows the poses into the new frame.
  MoveCalibrationCovariances(new_from_old.t, new_from_old.scale, &out);
  return out;
}

std::vector<Vector3d> TriangulateStaticMarkers(const Rig& rig,
                                               const std::vector<std::vector<Vector2d>>& blobs,
                                               double threshold_px,
                                               int min_cameras) {
  GLINT_CHECK(static_cast<int>(blobs.size()) == rig.NumCameras());
  const int N = rig.NumCameras();
  struct Candidate {
    Vector3d X;
    std::vector<int> blob;  // per camera: the supporting blob, -1 if none
    int support = 0;
    double error = 0.0;
  };
  auto support_of = [&](const Vector3d& X, Candidate* c) {
    c->blob.assign(N, -1);
    c->support = 0;
    c->error = 0.0;
    for (int cam = 0; cam < N; ++cam) {
      Vector2d px;
      if (!Project(rig.cameras[cam], X, &px)) continue;
      double best = threshold_px;
      for (int b = 0; b < static_cast<int>(blobs[cam].size()); ++b) {
        const double e = (blobs[cam][b] - px).norm();
        if (e <= best) {
          best = e;
          c->blob[cam] = b;
        }
      }
      if (c->blob[cam] >= 0) {
        ++c->support;
        c->error += best;
      }
    }
  };
  std::vector<Candidate> candidates;
  for (int a = 0; a < N; ++a)
    for (int b = a + 1; b < N; ++b)
      for (const Vector2d& pa : blobs[a])
        for (const Vector2d& pb : blobs[b]) {
          const auto X = geometry::TriangulateDlt(rig.cameras, {{a, pa}, {b, pb}});
          if (!X) continue;
          Candidate c;
          support_of(*X, &c);
          if (c.support < std::max(2, min_cameras)) continue;
          // Refine from every supporting blob.
          std::vector<geometry::Observation> rays;
          for (int cam = 0; cam < N; ++cam)
            if (c.blob[cam] >= 0) rays.push_back({cam, blobs[cam][c.blob[cam]]});
          const auto Y = geometry::TriangulateDlt(rig.cameras, rays);
          if (!Y) continue;
          support_of(*Y, &c);
          if (c.support < std::max(2, min_cameras)) continue;
          c.X = *Y;
          candidates.push_back(std::move(c));
        }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& l, const Candidate& r) {
    return l.support != r.support ? l.support > r.support : l.error < r.error;
  });
  std::vector<std::vector<bool>> used(N);
  for (int cam = 0; cam < N; ++cam) used[cam].assign(blobs[cam].size(), false);
  std::vector<Vector3d> out;
  for (const Candidate& c : candidates) {
    bool free = true;
    for (int cam = 0; cam < N; ++cam)
      if (c.blob[cam] >= 0 && used[cam][c.blob[cam]]) free = false;
    if (!free) continue;
    for (int cam = 0; cam < N; ++cam)
      if (c.blob[cam] >= 0) used[cam][c.blob[cam]] = true;
    out.push_back(c.X);
  }
  return out;
}

FloorResult FloorFromLFrame(const Rig& rig,
                            const std::vector<Vector3d>& measured,
                            const std::vector<Vector3d>& known,
                            double max_rms_m,
                            bool with_scale) {
  if (known.size() < 3) throw Error("floor: the L-frame needs at least three known markers");
  if (measured.size() < known.size())
    throw Error("floor: " + std::to_string(measured.size()) + " markers were found, the L-frame has " +
                std::to_string(known.size()) + "; check that every camera sees the whole L-frame");
  if (measured.size() > 10) throw Error("floor: more than 10 candidate markers; remove other reflective objects");
  FloorResult best;
  double best_rms = std::numeric_limits<double>::infinity();
  std::vector<int> assign(known.size(), -1);
  std::vector<bool> taken(measured.size(), false);
  std::function<void(size_t)> search = [&](size_t k) {
    if (k == known.size()) {
      std::vector<Vector3d> from;
      for (int i : assign) from.push_back(measured[i]);
      const auto sim = geometry::AlignPoints(from, known, with_scale);
      if (!sim) return;
      double sum = 0.0;
      for (size_t i = 0; i < known.size(); ++i) sum += ((*sim) * from[i] - known[i]).squaredNorm();
      const double rms = std::sqrt(sum / known.size());
      if (rms < best_rms) {
        best_rms = rms;
        best.floor_from_rig = *sim;
        best.assignment = assign;
      }
      return;
    }
    for (size_t i = 0; i < measured.size(); ++i) {
      if (taken[i]) continue;
      taken[i] = true;
      assign[k] = static_cast<int>(i);
      search(k + 1);
      taken[i] = false;
    }
  };
  search(0);
  if (!(best_rms <= max_rms_m))
    throw Error("floor: the best match of the measured markers to the L-frame leaves " +
                std::to_string(best_rms * 1000.0) + " mm RMS (at most " + std::to_string(max_rms_m * 1000.0) +
                " mm expected); is the L-frame geometry right" +
                std::string(with_scale ? " (--lframe-points)?" : " and the rig's scale calibrated?"));
  best.rms_m = best_rms;
  best.rig = TransformRig(rig, best.floor_from_rig);
  return best;
}

FloorResult FloorFromPoints(const Rig& rig, const std::vector<Vector3d>& measured, double marker_height) {
  if (measured.size() < 3)
    throw Error("floor: at least three floor markers are needed, got " + std::to_string(measured.size()));
  Vector3d mean = Vector3d::Zero();
  for (const auto& p : measured) mean += p;
  mean /= static_cast<double>(measured.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : measured) cov += (p - mean) * (p - mean).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU);
  const Vector3d s = svd.singularValues();
  if (!(s[1] > 1e-6 * s[0]) || !(s[0] > 0)) throw Error("floor: the floor markers lie on a line; spread them out");
  Vector3d up = svd.matrixU().col(2);
  // z up: towards the cameras (on average).
  Vector3d cams = Vector3d::Zero();
  for (const auto& cam : rig.cameras) cams += cam.CentreInWorld();
  if (!rig.cameras.empty()) cams /= rig.NumCameras();
  if ((cams - mean).dot(up) < 0) up = -up;
  const Vector3d origin = measured[0] - up * (up.dot(measured[0] - mean) + marker_height);
  Vector3d x = measured[1] - measured[0];
  x -= up * up.dot(x);
  if (!(x.norm() > 1e-9)) throw Error("floor: the first two floor markers coincide");
  x.normalize();
  const Vector3d y = up.cross(x);
  FloorResult r;
  r.floor_from_rig.R.row(0) = x.transpose();
  r.floor_from_rig.R.row(1) = y.transpose();
  r.floor_from_rig.R.row(2) = up.transpose();
  r.floor_from_rig.t = -r.floor_from_rig.R * origin;
  double sum = 0.0;
  for (const auto& p : measured) {
    const double h = (r.floor_from_rig * p).z() - marker_height;
    sum += h * h;
  }
  r.rms_m = std::sqrt(sum / measured.size());
  for (size_t i = 0; i < measured.size(); ++i) r.assignment.push_back(static_cast<int>(i));
  r.rig = TransformRig(rig, r.floor_from_rig);
  return r;
}

}  // namespace glint::calibration
