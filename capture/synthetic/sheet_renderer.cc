#include "capture/synthetic/sheet_renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "capture/synthetic/renderer.h"
#include "core/options.h"

namespace glint::synthetic {
namespace {

// Bilinear sample of `t` at texel coordinates (u, v) (texel centres at + 0.5); nullopt off the texture.
std::optional<double> Sample(const Image8& t, double u, double v) {
  if (!(u >= 0.0 && v >= 0.0 && u < t.width && v < t.height)) return std::nullopt;
  const double x = std::clamp(u - 0.5, 0.0, t.width - 1.0), y = std::clamp(v - 0.5, 0.0, t.height - 1.0);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, t.width - 1), y1 = std::min(y0 + 1, t.height - 1);
  const double fx = x - x0, fy = y - y0;
  return (1 - fy) * ((1 - fx) * t.At(x0, y0) + fx * t.At(x1, y0)) + fy * ((1 - fx) * t.At(x0, y1) + fx * t.At(x1, y1));
}

// The texel value (0..255) the ray from `origin` along `dir` (sheet frame) meets, nullopt for a miss.
std::optional<double> Trace(const Sheet& sheet, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) {
  const bool back = origin.z() > sheet.thickness;
  if (!back && !(origin.z() < 0.0)) return std::nullopt;  // inside the board's thickness
  const double z = back ? sheet.thickness : 0.0;
  if (std::abs(dir.z()) < 1e-12) return std::nullopt;
  const double t = (z - origin.z()) / dir.z();
  if (!(t > 0.0)) return std::nullopt;
  const Eigen::Vector3d p = origin + t * dir;
  const double u = p.x() / sheet.texel_size, v = p.y() / sheet.texel_size;
  if (!back) return Sample(sheet.front, u, v);
  if (sheet.back.width == 0) {
    if (u >= 0.0 && v >= 0.0 && u < sheet.front.width && v < sheet.front.height) return sheet.blank_back;
    return std::nullopt;
  }
  return Sample(sheet.back, u, v);
}

// The pixel rectangle [x0, x1) x [y0, y1) the sheet's faces project into (the whole image when a
// corner is behind the camera), one pixel of margin.
std::array<int, 4> SheetBounds(const Camera& camera, const Sheet& sheet) {
  const CameraIntrinsics& in = camera.intrinsics;
  const double w = sheet.front.width * sheet.texel_size, h = sheet.front.height * sheet.texel_size;
  double x0 = in.width, y0 = in.height, x1 = -1.0, y1 = -1.0;
  for (const double z : {0.0, sheet.thickness})
    for (const double x : {0.0, w})
      for (const double y : {0.0, h}) {
        Eigen::Vector2d p;
        if (!Project(camera, sheet.world_from_sheet * Eigen::Vector3d(x, y, z), &p) || !p.allFinite())
          return {0, 0, in.width, in.height};
        x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y()), x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
      }
  const auto clampi = [](double v, int hi) { return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(hi))); };
  return {clampi(x0 - 2, in.width), clampi(y0 - 2, in.height), clampi(x1 + 3, in.width), clampi(y1 + 3, in.height)};
}

}  // namespace

std::string SheetRenderOptions::Check() const {
  if (samples < 1 || samples > 8) return "sheet render: samples must be in [1, 8]";
  if (!(read_noise >= 0.0)) return "sheet render: read_noise must be >= 0";
  return {};
}

void RenderSheet(const SheetRenderOptions& options,
                 const Camera& camera,
                 int camera_index,
                 int64_t frame,
                 const Sheet& sheet,
                 Image8* image) {
  CheckOptions(options);
  const CameraIntrinsics& in = camera.intrinsics;
  *image = Image8(in.width, in.height);
  const Pose sheet_from_cam = sheet.world_from_sheet.Inverse() * camera.cam_from_world.Inverse();
  const Eigen::Vector3d origin = sheet_from_cam.translation;
  const Eigen::Matrix3d R = sheet_from_cam.rotation.toRotationMatrix();
  const int n = options.samples;
  const uint64_t stream = (static_cast<uint64_t>(camera_index) << 40) ^ static_cast<uint64_t>(frame);
  // Distortion bends the sheet's edges outwards between its corners: the rectangle only where the
  // lens has none, else the whole image.
  const std::array<int, 4> box =
      in.HasDistortion() ? std::array<int, 4>{0, 0, in.width, in.height} : SheetBounds(camera, sheet);
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x) {
      double sum = 0.0;
      const bool inside = x >= box[0] && x < box[2] && y >= box[1] && y < box[3];
      if (!inside) sum = options.background * n * n;
      for (int j = 0; inside && j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector2d pixel(x - 0.5 + (i + 0.5) / n, y - 0.5 + (j + 0.5) / n);
          const std::optional<Eigen::Vector2d> xy = UndistortToNormalized(in, pixel);
          std::optional<double> texel;
          if (xy) texel = Trace(sheet, origin, R * Eigen::Vector3d(xy->x(), xy->y(), 1.0));
          sum += texel ? options.black + (options.white - options.black) * *texel / 255.0 : options.background;
        }
      const double noise =
          options.read_noise * HashNormal(options.seed, stream, static_cast<uint64_t>(y) * in.width + x);
      image->At(x, y) = static_cast<uint8_t>(std::clamp(std::lround(sum / (n * n) + noise), 0L, 255L));
    }
}

}  // namespace glint::synthetic
