#include "studio/volume_layer.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/options.h"

namespace glint::studio {

using nlohmann::json;

std::string VolumeLayerOptions::Check() const {
  if (!(spacing > 0.0) || !std::isfinite(spacing)) return "VolumeLayerOptions.spacing must be a positive length (m)";
  if (max_points < 8) return "VolumeLayerOptions.max_points must be at least 8";
  if (max_wand_points < 1) return "VolumeLayerOptions.max_wand_points must be at least 1";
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

std::string WandSamplesJson(const Trajectories& samples, const std::string& file, const VolumeLayerOptions& options) {
  CheckOptions(options);
  std::vector<Eigen::Vector3d> all;
  int frames = 0;
  for (int f = 0; f < samples.NumFrames(); ++f) {
    bool any = false;
    for (int m = 0; m < samples.NumMarkers(); ++m) {
      const Sample& s = samples.At(f, m);
      if (!s.Valid() || !s.position.allFinite()) continue;
      all.push_back(s.position);
      any = true;
    }
    frames += any ? 1 : 0;
  }
  json positions = json::array();
  const size_t sent = std::min(all.size(), static_cast<size_t>(options.max_wand_points));
  for (size_t k = 0; k < sent; ++k) {
    const Eigen::Vector3d& p = all[k * all.size() / sent];  // evenly through the take
    for (int a = 0; a < 3; ++a) positions.push_back(std::round(1e4 * p(a)) / 1e4);
  }
  return json({{"type", "wand_samples"},
               {"file", file},
               {"count", all.size()},
               {"frames", frames},
               {"positions", positions}})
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
