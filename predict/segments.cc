#include "predict/segments.h"

#include <algorithm>
#include <limits>

namespace glint::predict {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

std::string SegmentationOptions::Check() const {
  if (!(max_range > 0.0)) return "SegmentationOptions.max_range must be > 0 m";
  if (min_frames < 1) return "SegmentationOptions.min_frames must be >= 1";
  return {};
}

Segmentation FindSegments(const ConstraintMatrix& cm, const SegmentationOptions& options) {
  const int n = cm.NumMarkers();
  // linkage[a * n + b]: the largest range between a marker of group a and one of group b.
  std::vector<double> linkage(static_cast<size_t>(n) * n, kInf);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (cm.Count(i, j) >= options.min_frames) linkage[i * n + j] = linkage[j * n + i] = cm.Range(i, j);
  std::vector<int> group(n);  // marker -> its group (the index of the group's first marker)
  for (int i = 0; i < n; ++i) group[i] = i;
  std::vector<uint8_t> alive(n, 1);
  for (;;) {
    int best_a = -1, best_b = -1;
    double best = options.max_range;
    for (int a = 0; a < n; ++a) {
      if (!alive[a]) continue;
      for (int b = a + 1; b < n; ++b)
        if (alive[b] && linkage[a * n + b] <= best) {
          best = linkage[a * n + b];
          best_a = a;
          best_b = b;
        }
    }
    if (best_a < 0) break;
    alive[best_b] = 0;
    for (int k = 0; k < n; ++k) {
      const double l = std::max(linkage[best_a * n + k], linkage[best_b * n + k]);
      linkage[best_a * n + k] = linkage[k * n + best_a] = l;
    }
    for (int i = 0; i < n; ++i)
      if (group[i] == best_b) group[i] = best_a;
  }
  Segmentation s;
  s.min_frames = options.min_frames;
  s.segment_of.assign(n, -1);
  std::vector<int> index(n, -1);  // group -> segment
  for (int i = 0; i < n; ++i) {
    const int g = group[i];
    const bool alone = std::count(group.begin(), group.end(), g) < 2;
    if (alone) continue;
    if (index[g] < 0) {
      index[g] = static_cast<int>(s.segments.size());
      s.segments.emplace_back();
    }
    s.segments[index[g]].push_back(i);
    s.segment_of[i] = index[g];
  }
  return s;
}

double SegmentLink(const ConstraintMatrix& cm, const Segmentation& s, int a, int b) {
  double link = kInf;
  for (int i : s.segments[a])
    for (int j : s.segments[b])
      if (cm.Count(i, j) >= s.min_frames) link = std::min(link, cm.Range(i, j));
  return link;
}

std::vector<int> NeighbourSegments(const ConstraintMatrix& cm, const Segmentation& s, int a, double max_link) {
  std::vector<std::pair<double, int>> ranked;
  for (int b = 0; b < static_cast<int>(s.segments.size()); ++b) {
    if (b == a) continue;
    const double link = SegmentLink(cm, s, a, b);
    if (link <= max_link) ranked.emplace_back(link, b);
  }
  std::sort(ranked.begin(), ranked.end());
  std::vector<int> out;
  for (const auto& r : ranked) out.push_back(r.second);
  return out;
}

}  // namespace glint::predict
