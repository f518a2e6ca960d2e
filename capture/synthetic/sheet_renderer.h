#pragma once
// A flat printed sheet (a calibration board) in synthetic camera images: each pixel's ray (the
// camera's distortion undone, core's UndistortToNormalized) is intersected with the face of the sheet
// that faces the camera, and the face's texture is sampled there (bilinear), averaged over
// `samples` x `samples` points per pixel (anti-aliasing), plus Gaussian read noise. The sheet has two
// faces: the front at z = 0, seen from z < 0, and the back at z = thickness, seen from z > thickness.
// Seen from behind, a thin sheet shows its front pattern through (the mirror image); a thick opaque
// board shows whatever its back carries (nothing, or a second print). The sheet's edges are not drawn.
//
// Sheet frame: x along the texture's columns, y along its rows (downwards), z = x cross y, into the
// print as the front's viewer sees it; texel (u, v) covers [u, u + 1) x [v, v + 1) times texel_size.
// Metres.

#include <cstdint>
#include <string>

#include "core/camera.h"
#include "core/image.h"
#include "core/pose.h"

namespace glint::synthetic {

struct Sheet {
  Image8 front;               // the front face's texture
  Image8 back;                // the back face's texture, by the same (x, y) (empty: a blank grey back)
  double texel_size = 0.001;  // m, side of one texel
  double thickness = 0.0;     // m, front face to back face
  Pose world_from_sheet;      // where the sheet is
  uint8_t blank_back = 128;   // DN of a back without texture
};

struct SheetRenderOptions {
  int samples = 3;           // per pixel and axis (samples² rays per pixel)
  double background = 60.0;  // DN where the ray misses the sheet
  double black = 20.0;       // DN of a texel of 0 (ink under the scene's light)
  double white = 230.0;      // DN of a texel of 255 (paper)
  double read_noise = 1.0;   // DN, standard deviation of the per-pixel Gaussian noise
  uint64_t seed = 1;         // the noise's seed (counter-based: HashNormal of renderer.h)

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// Renders camera `camera` (its image size) seeing `sheet`; `frame` and `camera_index` select the noise.
void RenderSheet(const SheetRenderOptions& options,
                 const Camera& camera,
                 int camera_index,
                 int64_t frame,
                 const Sheet& sheet,
                 Image8* image);

}  // namespace glint::synthetic
