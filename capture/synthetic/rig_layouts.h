#pragma once
// Built-in camera layouts for the synthetic renderer: a ring of N cameras around a square capture
// volume, all looking at its centre. World frame: z up, origin at the volume's centre on the floor,
// metres. The cameras are named cam0, cam1, ... (as the recording folder expects).

#include <string>

#include "core/rig.h"

namespace glint::synthetic {

struct RingLayoutOptions {
  int num_cameras = 4;           // cameras evenly spaced around the ring (>= 1)
  double volume_size = 4.0;      // m, side of the square floor area the ring surrounds
  double ring_radius = 4.0;      // m, horizontal distance of every camera from the volume's centre
  double camera_height = 2.5;    // m, height of every camera centre above the floor
  double target_height = 1.0;    // m, the cameras look at (0, 0, target_height)
  double first_azimuth_deg = 0;  // degrees, azimuth of cam0 from +x towards +y
  int width = 1280;              // pixels
  int height = 1024;             // pixels
  double focal_length = 1100.0;  // pixels (fx = fy)
  double k1 = 0.0;               // radial distortion of every camera (e.g. -0.05 for a slight barrel)
  double k2 = 0.0;               // second radial distortion coefficient

  // Throws glint::Error naming the first field that is out of range and what was expected.
  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// The ring rig. Camera i sits at azimuth first_azimuth_deg + 360 i / N, its optical axis through the
// target point, image +y pointing down (world -z).
Rig MakeRingRig(const RingLayoutOptions& options);

// A named layout: "ring4", "ring6", "ring8" (ring of 4/6/8 with the default options). Returns false for
// an unknown name.
bool MakeNamedRig(const std::string& name, Rig* rig);

}  // namespace glint::synthetic
