#include "calibration/rig_comparison.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "calibration/floor.h"
#include "core/error.h"

namespace glint::calibration {

RigComparison CompareRigs(const Rig& reference, const Rig& estimate, bool with_scale) {
  const int n = reference.NumCameras();
  if (estimate.NumCameras() != n)
    throw Error("rig comparison: the rigs have " + std::to_string(n) + " and " +
                std::to_string(estimate.NumCameras()) + " cameras");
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
    const double angle = std::abs(Eigen::AngleAxisd(a.cam_from_world.rotation * r.cam_from_world.rotation.conjugate()).angle());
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

}  // namespace glint::calibration
