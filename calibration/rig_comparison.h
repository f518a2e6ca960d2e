#pragma once
// How far one calibrated rig is from another (the truth, or another solution of the same data) once
// the arbitrary choice of world frame is removed: the estimate is moved onto the reference by the
// least-squares similarity (or rigid transform) of the camera centres (calibration/align.h, Umeyama
// 1991), then camera centres and orientations are compared camera by camera.

#include <vector>

#include "geometry/align.h"
#include "core/rig.h"

namespace glint::calibration {

struct RigComparison {
  geometry::Similarity3 reference_from_estimate;  // the alignment applied to the estimate
  std::vector<double> centre_error_m;   // per camera: |centre - reference centre| after alignment, metres
  std::vector<double> rotation_error_rad;  // per camera: angle of R_est R_ref^T after alignment, radians
  double max_centre_error_m = 0.0, rms_centre_error_m = 0.0;
  double max_rotation_error_rad = 0.0;
  std::vector<double> focal_error;      // per camera: fx / reference fx - 1
};

// The rigs must list the same cameras in the same order. with_scale: a similarity (for results whose
// scale is arbitrary), else a rigid transform. Throws glint::Error when the camera counts differ or
// the centres are too few or on a line (the alignment is then undetermined).
RigComparison CompareRigs(const Rig& reference, const Rig& estimate, bool with_scale);

}  // namespace glint::calibration
