#pragma once
// The map of the volume for the studio's 3D view (reconstruct/volume_map.h, what `glint rig-map`
// draws): for a grid over the volume, how many cameras see a marker there and the 3D precision the
// rig reaches, sent to the browser once on connecting as
//   {"type": "volume", "origin": [x, y, z], "spacing": m, "nx", "ny", "nz",
//    "cameras": [per grid point, x fastest], "rms_mm": [per grid point; null where not triangulable],
//    "noise_px": [per rig camera]}.

#include <optional>
#include <string>

#include "core/rig.h"
#include "reconstruct/volume_map.h"

namespace glint::studio {

struct VolumeLayerOptions {
  double spacing = 0.2;    // m between grid points (grown until the grid has at most max_points)
  int max_points = 20000;  // keeps the message small (about 6 bytes a point)

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// The layer's message for `rig`; nullopt with *why when the rig has no volume to map (uncalibrated
// cameras that share one centre, a rig being set up).
std::optional<std::string> VolumeLayerJson(const Rig& rig, const VolumeLayerOptions& options, std::string* why);

// The message of an already computed map.
std::string VolumeJson(const reconstruct::VolumeMap& map);

}  // namespace glint::studio
