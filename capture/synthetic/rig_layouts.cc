#include "capture/synthetic/rig_layouts.h"

#include <cmath>

#include "core/error.h"
#include "core/options.h"

namespace glint::synthetic {
namespace {

std::string Problem(const std::string& field, const std::string& expected, double value) {
  return ("RingLayoutOptions." + field + ": expected " + expected + ", found " + std::to_string(value));
}

}  // namespace

std::string RingLayoutOptions::Check() const {
  if (num_cameras < 1 || num_cameras > 64) return Problem("num_cameras", "1 to 64", num_cameras);
  if (!(volume_size > 0)) return Problem("volume_size", "a positive size in metres", volume_size);
  if (!(ring_radius > 0)) return Problem("ring_radius", "a positive radius in metres", ring_radius);
  if (!std::isfinite(camera_height)) return Problem("camera_height", "a finite height in metres", camera_height);
  if (!std::isfinite(target_height)) return Problem("target_height", "a finite height in metres", target_height);
  if (!std::isfinite(first_azimuth_deg)) return Problem("first_azimuth_deg", "a finite angle", first_azimuth_deg);
  if (width < 16 || width > 100000) return Problem("width", "16 to 100000 pixels", width);
  if (height < 16 || height > 100000) return Problem("height", "16 to 100000 pixels", height);
  if (!(focal_length > 0)) return Problem("focal_length", "a positive focal length in pixels", focal_length);
  if (!std::isfinite(k1) || std::abs(k1) > 1.0) return Problem("k1", "a coefficient in [-1, 1]", k1);
  if (!std::isfinite(k2) || std::abs(k2) > 1.0) return Problem("k2", "a coefficient in [-1, 1]", k2);
  return {};
}

Rig MakeRingRig(const RingLayoutOptions& options) {
  CheckOptions(options);
  Rig rig;
  const Eigen::Vector3d target(0.0, 0.0, options.target_height);
  for (int i = 0; i < options.num_cameras; ++i) {
    const double azimuth = (options.first_azimuth_deg + 360.0 * i / options.num_cameras) * M_PI / 180.0;
    const Eigen::Vector3d centre(
        options.ring_radius * std::cos(azimuth), options.ring_radius * std::sin(azimuth), options.camera_height);
    Camera cam;
    cam.name = "cam" + std::to_string(i);
    CameraIntrinsics& in = cam.intrinsics;
    in.width = options.width;
    in.height = options.height;
    in.fx = in.fy = options.focal_length;
    in.cx = 0.5 * (options.width - 1);
    in.cy = 0.5 * (options.height - 1);
    in.dist = {options.k1, options.k2, 0.0, 0.0, 0.0};
    cam.cam_from_world = LookAt(centre, target, Eigen::Vector3d::UnitZ());
    rig.cameras.push_back(std::move(cam));
  }
  return rig;
}

bool MakeNamedRig(const std::string& name, Rig* rig) {
  RingLayoutOptions options;
  if (name == "ring4")
    options.num_cameras = 4;
  else if (name == "ring6")
    options.num_cameras = 6;
  else if (name == "ring8")
    options.num_cameras = 8;
  else
    return false;
  *rig = MakeRingRig(options);
  return true;
}

}  // namespace glint::synthetic
