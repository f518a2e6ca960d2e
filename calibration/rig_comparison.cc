#include "calibration/rig_comparison.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "calibration/floor.h"
#include "core/error.h"

namespace glint::calibration {

RigComparison CompareRigs(const Rig& reference, const Rig& estimate, bool with_scale) {
  const int n = reference.NumCameras();
  if (estimate.NumCameras() != n)
    throw Error("rig comparison: the rigs have " + std::to_string(n) + " and " + std::to_string(estimate.NumCameras()) +
                " cameras");
  std::vector<Eigen::Vector3d> from, to;
  for (int c = 0; c < n; ++c) {
    from.push_back(estimate.cameras[c].CentreInWorld());
    to.push_back(reference.cameras[c].CentreInWorld());
  }
  const auto sim = geometry::AlignPoints(from, to, with_scale);
  if (!sim || !(sim->scale > 0.0))
    throw Error("rig comparison: the camera centres are fewer than three or on a line; the alignment is undetermined");
  RigComparison out;
  out.reference_from_estimate = *sim;
  const Rig aligned = TransformRig(estimate, *sim);
  double sum = 0.0;
  for (int c = 0; c < n; ++c) {
    const Camera& a = aligned.cameras[c];
    const Camera& r = reference.cameras[c];
    const double e = (a.CentreInWorld() - r.CentreInWorld()).norm();
    const double angle =
        std::abs(Eigen::AngleAxisd(a.cam_from_world.rotation * r.cam_from_world.rotation.conjugate()).angle());
    out.centre_error_m.push_back(e);
    out.rotation_error_rad.push_back(angle);
    out.focal_error.push_back(a.intrinsics.fx / r.intrinsics.fx - 1.0);
    out.max_centre_error_m = std::max(out.max_centre_error_m, e);
    out.max_rotation_error_rad = std::max(out.max_rotation_error_rad, angle);
    sum += e * e;
  }
  out.rms_centre_error_m = std::sqrt(sum / n);
  return out;
}

RigErrors CompareRigsByName(const Rig& truth, const Rig& estimate, bool align_rigid) {
  std::vector<int> match(truth.NumCameras());
  for (int c = 0; c < truth.NumCameras(); ++c) {
    match[c] = estimate.FindCamera(truth.cameras[c].name);
    if (match[c] < 0) throw Error("rig comparison: the estimate has no camera \"" + truth.cameras[c].name + "\"");
  }
  Rig est = estimate;
  if (align_rigid) {
    std::vector<Eigen::Vector3d> from, to;
    for (int c = 0; c < truth.NumCameras(); ++c) {
      from.push_back(estimate.cameras[match[c]].CentreInWorld());
      to.push_back(truth.cameras[c].CentreInWorld());
    }
    const auto sim = geometry::AlignPoints(from, to, false);
    if (sim) est = TransformRig(estimate, *sim);
  }
  RigErrors out;
  for (int c = 0; c < truth.NumCameras(); ++c) {
    const Camera& t = truth.cameras[c];
    const Camera& e = est.cameras[match[c]];
    CameraError ce;
    ce.name = t.name;
    ce.centre_mm = 1000.0 * (e.CentreInWorld() - t.CentreInWorld()).norm();
    ce.rotation_deg = e.cam_from_world.rotation.angularDistance(t.cam_from_world.rotation) * 180.0 / M_PI;
    ce.focal_percent = 100.0 * (e.intrinsics.fx / t.intrinsics.fx - 1.0);
    out.max_centre_mm = std::max(out.max_centre_mm, ce.centre_mm);
    out.max_rotation_deg = std::max(out.max_rotation_deg, ce.rotation_deg);
    out.cameras.push_back(ce);
  }
  return out;
}

}  // namespace glint::calibration
