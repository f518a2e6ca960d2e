#pragma once
// The map of the volume for the studio's 3D view (reconstruct/volume_map.h, what `glint rig-map`
// draws): for a grid over the volume, how many cameras see a marker there and the 3D precision the
// rig reaches, sent to the browser once on connecting as
//   {"type": "volume", "origin": [x, y, z], "spacing": m, "nx", "ny", "nz",
//    "cameras": [per grid point, x fastest], "rms_mm": [per grid point; null where not triangulable],
//    "noise_px": [per rig camera]}.
// And where the wand of the rig's calibration was seen (calibration_session.h WandPathFile: RIG.wand.trc
// beside the rig file, written by `glint calibrate wand` and the wizard), sent once on connecting as
//   {"type": "wand_samples", "file": path, "count": valid samples in the file, "frames": frames with
//    one or more, "positions": [x, y, z, ...] (metres, 0.1 mm; every sample, or an even subsample of
//    max_wand_points when there are more)}.

#include <optional>
#include <string>

#include "core/rig.h"
#include "core/trajectories.h"
#include "reconstruct/volume_map.h"

namespace glint::studio {

struct VolumeLayerOptions {
  double spacing = 0.2;         // m between grid points (grown until the grid has at most max_points)
  int max_points = 20000;       // keeps the message small (about 6 bytes a point)
  int max_wand_points = 30000;  // wand samples sent at most (about 25 bytes each), evenly subsampled beyond

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// The layer's message for `rig`; nullopt with *why when the rig has no volume to map (uncalibrated
// cameras that share one centre, a rig being set up).
std::optional<std::string> VolumeLayerJson(const Rig& rig, const VolumeLayerOptions& options, std::string* why);

// The message of an already computed map.
std::string VolumeJson(const reconstruct::VolumeMap& map);

// The "wand_samples" message of the trajectories in `file` (world metres, the rig's frame): every
// valid finite sample of every marker.
std::string WandSamplesJson(const Trajectories& samples, const std::string& file, const VolumeLayerOptions& options);

}  // namespace glint::studio
