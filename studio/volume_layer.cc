#include "studio/volume_layer.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/options.h"

namespace glint::studio {

using nlohmann::json;

std::string VolumeLayerOptions::Check() const {
  if (!(spacing > 0.0) || !std::isfinite(spacing)) return "VolumeLayerOptions.spacing must be a positive length (m)";
  if (max_points < 8) return "VolumeLayerOptions.max_points must be at least 8";
  return {};
}

std::string VolumeJson(const reconstruct::VolumeMap& map) {
  json rms = json::array();
  for (float e : map.rms_error_m) {
    if (e < 0.0f || !std::isfinite(e)) {
      rms.push_back(nullptr);
    } else {
      rms.push_back(std::round(1e5 * e) / 100.0);  // mm, to 0.01 mm
    }
  }
  return json({{"type", "volume"},
               {"origin", {map.origin.x(), map.origin.y(), map.origin.z()}},
               {"spacing", map.spacing},
               {"nx", map.nx},
               {"ny", map.ny},
               {"nz", map.nz},
               {"cameras", map.cameras},
               {"rms_mm", rms},
               {"noise_px", map.camera_noise_px}})
      .dump();
}

std::optional<std::string> VolumeLayerJson(const Rig& rig, const VolumeLayerOptions& options, std::string* why) {
  CheckOptions(options);
  reconstruct::VolumeMapOptions o;
  o.max_points = options.max_points;
  // A volume too large for the spacing: coarser (a larger rig's map is still drawn), with room for
  // the grid's rounding at each end.
  const Eigen::Matrix<double, 6, 1> b = reconstruct::VolumeBounds(rig, o);
  const double volume = std::max(0.0, b(3) - b(0)) * std::max(0.0, b(4) - b(1)) * std::max(0.0, b(5) - b(2));
  o.spacing = std::max(options.spacing, 1.1 * std::cbrt(volume / options.max_points));
  for (int attempt = 0; attempt < 4; ++attempt, o.spacing *= 1.25) {
    try {
      return VolumeJson(reconstruct::ComputeVolumeMap(rig, o));
    } catch (const Error& e) {
      *why = e.what();  // an empty volume, or still too many points (then coarser)
    }
  }
  return std::nullopt;
}

}  // namespace glint::studio
