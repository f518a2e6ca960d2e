#include "reconstruct/camera_check.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <sstream>

#include "core/camera.h"
#include "core/error.h"
#include "geometry/statistics.h"

namespace glint::reconstruct {

std::string CameraCheckOptions::Check() const {
  std::ostringstream os;
  if (frames < 1) os << "frames must be >= 1 (got " << frames << "); ";
  if (min_expected < 1) os << "min_expected must be >= 1 (got " << min_expected << "); ";
  if (!(offset_quantile >= 0.0 && offset_quantile <= 1.0))
    os << "offset_quantile must be in [0, 1] (got " << offset_quantile << "); ";
  if (!(max_offset_ratio >= 1.0)) os << "max_offset_ratio must be >= 1 (got " << max_offset_ratio << "); ";
  if (!(min_offset_px >= 0.0)) os << "min_offset_px must be >= 0 (got " << min_offset_px << "); ";
  if (!(search_px > 0.0)) os << "search_px must be > 0 (got " << search_px << "); ";
  if (min_good_cameras < 2) os << "min_good_cameras must be >= 2 (got " << min_good_cameras << "); ";
  return os.str();
}

using geometry::Quantile;

CameraCheck::CameraCheck(const CameraCheckOptions& options, const Rig& rig)
    : options_(options), rig_(&rig), evidence_(rig.NumCameras()) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("camera check options: " + why);
}

void CameraCheck::Add(const FrameSet& frame, const std::vector<Marker3D>& markers, const std::vector<char>& excluded) {
  if (markers.empty()) return;
  ++frames_;
  const int nc = rig_->NumCameras();
  const double margin = 2.0;
  // Rotations as matrices once per frame (core's Project converts the quaternion for every point).
  const std::vector<ProjectionCamera> projection = ProjectionCameras(*rig_);
  for (const Marker3D& m : markers) {
    for (int c = 0; c < nc && c < static_cast<int>(frame.cameras.size()); ++c) {
      if (!frame.cameras[c].present || (!excluded.empty() && excluded[c])) continue;
      int view = -1;
      for (int v = 0; v < m.NumViews(); ++v)
        if (m.observations[v].camera == c) view = v;
      if (m.NumViews() - (view >= 0 ? 1 : 0) < 2) continue;  // too few other cameras to vouch for it
      const ProjectionCamera& cam = projection[c];
      const Eigen::Vector3d in_cam = cam.ToCamera(m.position);
      Eigen::Vector2d uv;
      if (in_cam.z() < 0.05 || !cam.ProjectCamera(in_cam, &uv)) continue;
      const auto& in = cam.intrinsics;
      if (uv.x() < margin || uv.y() < margin || uv.x() > in.width - 1 - margin || uv.y() > in.height - 1 - margin)
        continue;
      Evidence& e = evidence_[c];
      ++e.expected;
      double nearest = options_.search_px;
      if (view >= 0) {
        ++e.supported;
        nearest = std::min(nearest, (uv - m.observations[view].pixel).norm());
      } else {
        for (const Blob2D& b : frame.cameras[c].blobs.blobs)
          nearest = std::min(nearest, std::hypot(b.x - uv.x(), b.y - uv.y()));
      }
      e.offsets.push_back(static_cast<float>(nearest));
    }
  }
}

std::vector<CameraVerdict> CameraCheck::Judge(const std::vector<char>& excluded) const {
  const int nc = rig_->NumCameras();
  std::vector<CameraVerdict> out(nc);
  std::vector<double> rates, offsets;
  for (int c = 0; c < nc; ++c) {
    CameraVerdict& v = out[c];
    const Evidence& e = evidence_[c];
    v.camera = c;
    v.name = rig_->cameras[c].name;
    v.expected = e.expected;
    v.supported = e.supported;
    v.support_rate = e.expected ? static_cast<double>(e.supported) / static_cast<double>(e.expected) : 0.0;
    v.offset_px = Quantile(std::vector<double>(e.offsets.begin(), e.offsets.end()), options_.offset_quantile);
    v.judged = e.expected >= options_.min_expected && (excluded.empty() || !excluded[c]);
    if (!v.judged) continue;
    rates.push_back(v.support_rate);
    offsets.push_back(v.offset_px);
  }
  if (rates.size() < 3) return out;  // two cameras cannot outvote each other
  const double median_rate = Quantile(rates, 0.5), median_offset = Quantile(offsets, 0.5);
  int wrong = 0, good = 0;
  for (CameraVerdict& v : out) {
    if (!v.judged) continue;
    v.wrong = v.offset_px > std::max(options_.max_offset_ratio * median_offset, options_.min_offset_px);
    (v.wrong ? wrong : good) += 1;
  }
  int present = 0;
  for (int c = 0; c < nc; ++c) present += excluded.empty() || !excluded[c] ? 1 : 0;
  const bool safe = present - wrong >= options_.min_good_cameras && wrong < good;
  for (CameraVerdict& v : out) {
    if (!v.wrong) continue;
    v.excluded = safe;
    char line[400];
    std::snprintf(
        line,
        sizeof(line),
        "camera %s %s: the markers of the other cameras project %.2f px (lower quartile) from its nearest "
        "blobs (median camera: %.2f px) and it supports %.1f %% of those it should see (median camera: %.1f %%); "
        "its calibration looks wrong%s",
        v.name.c_str(),
        safe ? "excluded" : "suspect",
        v.offset_px,
        median_offset,
        100.0 * v.support_rate,
        100.0 * median_rate,
        safe ? "" : " (kept: too few cameras agree to exclude it safely)");
    v.message = line;
  }
  return out;
}

}  // namespace glint::reconstruct
