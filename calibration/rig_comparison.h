#pragma once
// How far one calibrated rig is from another (the truth, or another solution of the same data) once
// the arbitrary choice of world frame is removed: the estimate is moved onto the reference by the
// least-squares similarity (or rigid transform) of the camera centres (calibration/align.h, Umeyama
// 1991), then camera centres and orientations are compared camera by camera.

#include <string>
#include <vector>

#include "core/rig.h"
#include "geometry/align.h"

namespace glint::calibration {

struct RigComparison {
  geometry::Similarity3 reference_from_estimate;  // the alignment applied to the estimate
  std::vector<double> centre_error_m;             // per camera: |centre - reference centre| after alignment, metres
  std::vector<double> rotation_error_rad;         // per camera: angle of R_est R_ref^T after alignment, radians
  double max_centre_error_m = 0.0, rms_centre_error_m = 0.0;
  double max_rotation_error_rad = 0.0;
  std::vector<double> focal_error;  // per camera: fx / reference fx - 1
};

// The rigs must list the same cameras in the same order. with_scale: a similarity (for results whose
// scale is arbitrary), else a rigid transform. Throws glint::Error when the camera counts differ or
// the centres are too few or on a line (the alignment is then undetermined).
RigComparison CompareRigs(const Rig& reference, const Rig& estimate, bool with_scale);

struct CameraError {
  std::string name;
  double centre_mm = 0.0;      // distance of the camera centres
  double rotation_deg = 0.0;   // angle of R_estimate R_truthᵀ
  double focal_percent = 0.0;  // 100 (fx_estimate / fx_truth - 1)
};

struct RigErrors {
  std::vector<CameraError> cameras;  // truth order (matched by name)
  double max_centre_mm = 0.0;
  double max_rotation_deg = 0.0;
};

// Compares a rig with the truth camera by camera (matched by name) in their common world frame, in
// mm and degrees (for reports of a calibration against a synthetic truth); with align_rigid, the
// estimate is first moved by the rigid transform that best maps its camera centres onto the truth's.
// Throws glint::Error naming a truth camera the estimate lacks.
RigErrors CompareRigsByName(const Rig& truth, const Rig& estimate, bool align_rigid = false);

}  // namespace glint::calibration
