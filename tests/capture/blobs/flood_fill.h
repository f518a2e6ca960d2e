#pragma once
// Test helper: connected components by flood fill, the reference for the blob labeller and moments.

#include <algorithm>
#include <cstdint>
#include <vector>

namespace glint::blobs {

// A reference component: 8-connected flood fill of the pixels >= threshold, numbered by their first
// pixel in raster order, with the weight sums of w = value - threshold + 1.
struct FloodComponent {
  uint64_t w = 0, wx = 0, wy = 0, wxx = 0, wyy = 0, wxy = 0;
  int count = 0, peak = 0;
  int x_min = 1 << 30, x_max = -1, y_min = 1 << 30, y_max = -1;
};

inline std::vector<FloodComponent> FloodFill(const std::vector<uint8_t>& image, int width, int height, int threshold) {
  std::vector<int> label(image.size(), -1);
  std::vector<FloodComponent> out;
  std::vector<int> stack;
  for (int start = 0; start < width * height; ++start) {
    if (image[start] < threshold || label[start] >= 0) continue;
    FloodComponent c;
    const int id = static_cast<int>(out.size());
    label[start] = id;
    stack.assign(1, start);
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      const int x = i % width, y = i / width;
      const uint64_t w = image[i] - threshold + 1, ux = x, uy = y;
      c.w += w;
      c.wx += w * ux;
      c.wy += w * uy;
      c.wxx += w * ux * ux;
      c.wyy += w * uy * uy;
      c.wxy += w * ux * uy;
      ++c.count;
      c.peak = std::max<int>(c.peak, image[i]);
      c.x_min = std::min(c.x_min, x);
      c.x_max = std::max(c.x_max, x);
      c.y_min = std::min(c.y_min, y);
      c.y_max = std::max(c.y_max, y);
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= width || yy >= height) continue;
          const int j = yy * width + xx;
          if (image[j] >= threshold && label[j] < 0) {
            label[j] = id;
            stack.push_back(j);
          }
        }
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace glint::blobs
