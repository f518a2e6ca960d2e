#pragma once
// Multi-view triangulation of one point from pixels in calibrated cameras (world frame, metres): the
// linear (DLT) estimate on undistorted normalised image points (R. Hartley, A. Zisserman, "Multiple
// View Geometry", 2nd ed., sec. 12.2), and a robust version that finds the views that agree. The one
// DLT of the code base: calibration (wand, floor) and reconstruction use it. reconstruct/triangulation.h
// adds rays, the N-view midpoint and Gauss-Newton refinement with covariance.

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "core/camera.h"

namespace glint::geometry {

// One 2D observation of a point: a blob centroid (distorted pixels, OpenCV convention) in a camera.
struct Observation {
  int camera = -1;                                  // index into the camera list
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // observed, pixels
};

// DLT from at least two observations (pixels are undistorted with each camera's own model; an
// observation that cannot be undistorted is left out). Degeneracy: the null vector of A (two rows per
// view, x P3 - P1 and y P3 - P2) is the eigenvector of AᵀA with the smallest eigenvalue; nullopt when
// fewer than two observations remain, when the second smallest eigenvalue is below 1e-14 of the
// largest (a second null direction: (nearly) parallel rays), or when the point is at infinity.
std::optional<Eigen::Vector3d> TriangulateDlt(const std::vector<Camera>& cameras,
                                              const std::vector<Observation>& observations);

// Triangulates all observations; when some of them are off by more than `threshold_px`, every pair of
// observations gives a hypothesis, the one most observations agree with (ties: the smallest squared
// error) is refitted to them (an exhaustive RANSAC over minimal sets: M. Fischler, R. Bolles, Comm.
// ACM 24(6), 1981). `kept` (optional) receives a flag per observation. nullopt when no point is
// consistent with at least max(2, `min_views`) observations.
std::optional<Eigen::Vector3d> TriangulateRobust(const std::vector<Camera>& cameras,
                                                 const std::vector<Observation>& observations,
                                                 double threshold_px,
                                                 int min_views,
                                                 std::vector<bool>* kept = nullptr);

}  // namespace glint::geometry
