#pragma once
// A map of the capture volume: for a grid of points, how many cameras see a marker there and the 3D
// precision the rig can reach at that point (geometry/point_covariance.h: the covariance of a point
// triangulated from every camera that sees it, given each camera's centroid noise). What `glint
// rig-map` draws, so that a user sees where in the volume the numbers can be trusted.
//
// A camera sees a grid point when the point is in front of it, projects inside its image (with a
// margin) and the marker's image is at least `min_blob_px` across (f * diameter / depth). Occlusion
// by bodies in the volume is not modelled: this is what the rig can do at best.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/rig.h"

namespace glint::reconstruct {

struct VolumeMapOptions {
  double spacing = 0.1;  // m between grid points
  // The volume, world metres (min x, y, z, max x, y, z); all zero: the box of the camera centres in x
  // and y, from z = 0 (the floor) up to the highest camera.
  Eigen::Matrix<double, 6, 1> bounds = Eigen::Matrix<double, 6, 1>::Zero();
  double marker_diameter = 0.014;  // m
  double min_blob_px = 2.0;        // a marker imaged smaller than this (diameter, px) is not seen
  double image_margin_px = 4.0;    // a point projecting closer to the image border is not seen
  // Centroid noise per axis (px): `noise_px` for every camera when > 0; else from the rig file's
  // wand_noise_px, else its wand_rms_px / sqrt(2) (geometry::RigCentroidNoise); else default_noise_px.
  double noise_px = 0.0;
  double default_noise_px = 0.1;
  int max_points = 4000000;  // refuse grids larger than this (spacing too fine for the volume)

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

struct VolumeMap {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // the grid point (0, 0, 0), world metres
  double spacing = 0.1;                              // m
  int nx = 0, ny = 0, nz = 0;                        // grid points per axis
  std::vector<double> camera_noise_px;               // the noise used, per rig camera
  std::vector<uint8_t> cameras;                      // per grid point: how many cameras see it
  std::vector<float> rms_error_m;                    // per grid point: sqrt(trace Σ), m; < 0 where not triangulable

  size_t Index(int ix, int iy, int iz) const {
    return (static_cast<size_t>(iz) * static_cast<size_t>(ny) + static_cast<size_t>(iy)) * static_cast<size_t>(nx) +
           static_cast<size_t>(ix);
  }
  Eigen::Vector3d Point(int ix, int iy, int iz) const { return origin + spacing * Eigen::Vector3d(ix, iy, iz); }
  size_t size() const { return cameras.size(); }
};

// The per-camera centroid noise the options give for `rig` (px per axis).
std::vector<double> CameraNoise(const Rig& rig, const VolumeMapOptions& options);

// The cameras (rig indices) that see a marker at `point`.
std::vector<int> CamerasSeeing(const Rig& rig, const Eigen::Vector3d& point, const VolumeMapOptions& options);

// The volume the map covers: the options' bounds, or the rig's (see VolumeMapOptions::bounds).
Eigen::Matrix<double, 6, 1> VolumeBounds(const Rig& rig, const VolumeMapOptions& options);

// The map over the options' volume. Throws glint::Error for options that fail Check(), a rig with no
// cameras, or a volume that is empty or has more than max_points grid points.
VolumeMap ComputeVolumeMap(const Rig& rig, const VolumeMapOptions& options);

}  // namespace glint::reconstruct
