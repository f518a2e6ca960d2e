#include "capture/blobs/blob_split.h"

#include <algorithm>
#include <cmath>

namespace glint::blobs {

Blob2D BlobFromMoments(double w, double wx, double wy, double wxx, double wyy, double wxy) {
  Blob2D b;
  if (!(w > 0)) return b;
  b.x = wx / w;
  b.y = wy / w;
  b.sum = w;
  const double sxx = std::max(0.0, wxx / w - b.x * b.x) + 1.0 / 12.0;
  const double syy = std::max(0.0, wyy / w - b.y * b.y) + 1.0 / 12.0;
  const double sxy = wxy / w - b.x * b.y;
  const double mean = 0.5 * (sxx + syy);
  const double d = std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
  const double major = mean + d, minor = std::max(mean - d, 0.0);
  b.roundness = major > 0 ? std::sqrt(minor / major) : 1.0;
  return b;
}

namespace {

struct Peak {
  int x, y;
  float v;
};

}  // namespace

bool SplitTwo(const SplitInput& in, double dip, Blob2D out[2]) {
  const int W = in.width, H = in.height;
  auto at = [&](int x, int y) -> float {
    if (x < 0 || y < 0 || x >= W || y >= H) return 0.0f;
    return in.weights[static_cast<size_t>(y) * W + x];
  };
  // Local maxima; ties broken in raster order so a plateau yields one maximum.
  std::vector<Peak> peaks;
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const float v = at(x, y);
      if (v <= 0) continue;
      bool is_max = true;
      for (int dy = -1; dy <= 1 && is_max; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (!dx && !dy) continue;
          const float n = at(x + dx, y + dy);
          const bool before = dy < 0 || (dy == 0 && dx < 0);
          if (n > v || (before && n == v)) {
            is_max = false;
            break;
          }
        }
      if (is_max) peaks.push_back({x, y, v});
    }
  }
  if (peaks.size() < 2) return false;
  std::stable_sort(peaks.begin(), peaks.end(), [](const Peak& a, const Peak& b) { return a.v > b.v; });
  const Peak a = peaks[0];
  const Peak* b = nullptr;
  for (size_t i = 1; i < peaks.size() && !b; ++i) {
    const double dx = peaks[i].x - a.x, dy = peaks[i].y - a.y;
    if (dx * dx + dy * dy < 4.0) continue;
    // The saddle: the lowest weight on the segment between the two maxima.
    const int steps = static_cast<int>(std::ceil(2.0 * std::sqrt(dx * dx + dy * dy)));
    float saddle = std::min(a.v, peaks[i].v);
    for (int s = 1; s < steps; ++s) {
      const double t = static_cast<double>(s) / steps;
      saddle = std::min(saddle,
                        at(static_cast<int>(std::lround(a.x + t * dx)), static_cast<int>(std::lround(a.y + t * dy))));
    }
    if (saddle < dip * std::min(a.v, peaks[i].v)) b = &peaks[i];
  }
  if (!b) return false;

  double cx[2] = {static_cast<double>(a.x), static_cast<double>(b->x)};
  double cy[2] = {static_cast<double>(a.y), static_cast<double>(b->y)};
  double m[2][6];
  int count[2];
  for (int iter = 0; iter < 6; ++iter) {
    for (int k = 0; k < 2; ++k) {
      std::fill(m[k], m[k] + 6, 0.0);
      count[k] = 0;
    }
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const double w = at(x, y);
        if (w <= 0) continue;
        const double d0 = (x - cx[0]) * (x - cx[0]) + (y - cy[0]) * (y - cy[0]);
        const double d1 = (x - cx[1]) * (x - cx[1]) + (y - cy[1]) * (y - cy[1]);
        const int k = d1 < d0 ? 1 : 0;
        const double X = x + in.x0, Y = y + in.y0;
        m[k][0] += w;
        m[k][1] += w * X;
        m[k][2] += w * Y;
        m[k][3] += w * X * X;
        m[k][4] += w * Y * Y;
        m[k][5] += w * X * Y;
        ++count[k];
      }
    if (m[0][0] <= 0 || m[1][0] <= 0) return false;
    for (int k = 0; k < 2; ++k) {
      cx[k] = m[k][1] / m[k][0] - in.x0;
      cy[k] = m[k][2] / m[k][0] - in.y0;
    }
  }
  for (int k = 0; k < 2; ++k) {
    out[k] = BlobFromMoments(m[k][0], m[k][1], m[k][2], m[k][3], m[k][4], m[k][5]);
    out[k].area = count[k];
    out[k].peak = 0;
  }
  out[0].peak = a.v + in.value_offset;
  out[1].peak = b->v + in.value_offset;
  return true;
}

}  // namespace glint::blobs
