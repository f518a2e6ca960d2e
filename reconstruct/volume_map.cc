#include "reconstruct/volume_map.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/camera.h"
#include "core/error.h"
#include "core/options.h"
#include "geometry/point_covariance.h"

namespace glint::reconstruct {

std::string VolumeMapOptions::Check() const {
  if (!(spacing > 0.0) || !std::isfinite(spacing)) return "VolumeMapOptions.spacing must be a positive length (m)";
  if (!bounds.allFinite()) return "VolumeMapOptions.bounds must be finite";
  if (!(marker_diameter > 0.0) || !std::isfinite(marker_diameter))
    return "VolumeMapOptions.marker_diameter must be a positive length (m)";
  if (!(min_blob_px >= 0.0) || !std::isfinite(min_blob_px)) return "VolumeMapOptions.min_blob_px must be >= 0";
  if (!(image_margin_px >= 0.0) || !std::isfinite(image_margin_px))
    return "VolumeMapOptions.image_margin_px must be >= 0";
  if (!(noise_px >= 0.0) || !std::isfinite(noise_px)) return "VolumeMapOptions.noise_px must be >= 0 (0: from the rig)";
  if (!(default_noise_px > 0.0) || !std::isfinite(default_noise_px))
    return "VolumeMapOptions.default_noise_px must be positive";
  if (max_points < 1) return "VolumeMapOptions.max_points must be at least 1";
  return {};
}

std::vector<double> CameraNoise(const Rig& rig, const VolumeMapOptions& options) {
  if (options.noise_px > 0.0) return std::vector<double>(rig.cameras.size(), options.noise_px);
  return geometry::RigCentroidNoise(rig, options.default_noise_px);
}

std::vector<int> CamerasSeeing(const Rig& rig, const Eigen::Vector3d& point, const VolumeMapOptions& options) {
  std::vector<int> seeing;
  for (int c = 0; c < rig.NumCameras(); ++c) {
    const Camera& camera = rig.cameras[c];
    const double depth = (camera.cam_from_world * point).z();
    Eigen::Vector2d pixel;
    if (!(depth > 0.0) || !Project(camera, point, &pixel)) continue;
    const double m = options.image_margin_px;
    const CameraIntrinsics& in = camera.intrinsics;
    if (pixel.x() < m || pixel.y() < m || pixel.x() > in.width - 1 - m || pixel.y() > in.height - 1 - m) continue;
    if (0.5 * (in.fx + in.fy) * options.marker_diameter / depth < options.min_blob_px) continue;
    seeing.push_back(c);
  }
  return seeing;
}

// The options' box, or the rig's: the camera centres in x and y, z from the floor to the highest one.
Eigen::Matrix<double, 6, 1> VolumeBounds(const Rig& rig, const VolumeMapOptions& options) {
  if (!options.bounds.isZero()) return options.bounds;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const Camera& camera : rig.cameras) {
    lo = lo.cwiseMin(camera.CentreInWorld());
    hi = hi.cwiseMax(camera.CentreInWorld());
  }
  Eigen::Matrix<double, 6, 1> b;
  b << lo.x(), lo.y(), 0.0, hi.x(), hi.y(), std::max(hi.z(), 0.0);
  return b;
}

namespace {

int Steps(double lo, double hi, double spacing) { return static_cast<int>(std::floor((hi - lo) / spacing + 1e-9)) + 1; }

}  // namespace

VolumeMap ComputeVolumeMap(const Rig& rig, const VolumeMapOptions& options) {
  CheckOptions(options);
  if (rig.cameras.empty()) throw Error("rig map: the rig has no cameras");
  const Eigen::Matrix<double, 6, 1> b = VolumeBounds(rig, options);
  if (!(b(3) > b(0)) || !(b(4) > b(1)) || !(b(5) > b(2)))
    throw Error("rig map: the volume is empty (give bounds: min x, y, z, max x, y, z in metres)");
  VolumeMap map;
  map.origin = b.head<3>();
  map.spacing = options.spacing;
  const double points = static_cast<double>(Steps(b(0), b(3), options.spacing)) * Steps(b(1), b(4), options.spacing) *
                        Steps(b(2), b(5), options.spacing);
  if (points > options.max_points)
    throw Error("rig map: " + std::to_string(static_cast<long long>(points)) + " grid points at a spacing of " +
                std::to_string(options.spacing) + " m; at most " + std::to_string(options.max_points) +
                " (choose a larger spacing)");
  map.nx = Steps(b(0), b(3), options.spacing);
  map.ny = Steps(b(1), b(4), options.spacing);
  map.nz = Steps(b(2), b(5), options.spacing);
  map.camera_noise_px = CameraNoise(rig, options);
  map.cameras.assign(static_cast<size_t>(points), 0);
  map.rms_error_m.assign(static_cast<size_t>(points), -1.0f);
  for (int iz = 0; iz < map.nz; ++iz)
    for (int iy = 0; iy < map.ny; ++iy)
      for (int ix = 0; ix < map.nx; ++ix) {
        const Eigen::Vector3d p = map.Point(ix, iy, iz);
        const std::vector<int> seeing = CamerasSeeing(rig, p, options);
        const size_t i = map.Index(ix, iy, iz);
        map.cameras[i] = static_cast<uint8_t>(std::min<size_t>(seeing.size(), 255));
        std::vector<const Camera*> cameras;
        std::vector<double> sigma;
        for (int c : seeing) {
          cameras.push_back(&rig.cameras[c]);
          sigma.push_back(map.camera_noise_px[c]);
        }
        if (const auto cov = geometry::PointCovariance(cameras, sigma, p))
          map.rms_error_m[i] = static_cast<float>(geometry::RmsError(*cov));
      }
  return map;
}

}  // namespace glint::reconstruct
