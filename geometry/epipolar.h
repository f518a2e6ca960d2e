#pragma once
// Epipolar geometry of two calibrated cameras (R. Hartley, A. Zisserman, "Multiple View Geometry",
// 2nd ed., sec. 9.6): the fundamental matrix between their ideal (undistorted) pixels.

#include <Eigen/Core>

#include "core/camera.h"

namespace glint::geometry {

// F with x_jᵀ F x_i = 0 for the ideal pixels x_i, x_j (homogeneous) of one world point in cameras i
// and j: F = K_j⁻ᵀ [t]ₓ R K_i⁻¹ with (R, t) = cam_j_from_cam_i (H&Z eq. 9.12 for E = [t]ₓ R).
Eigen::Matrix3d FundamentalMatrix(const Camera& camera_i, const Camera& camera_j);

}  // namespace glint::geometry
