#include "capture/blobs/components.h"

#include <algorithm>
#include <utility>

namespace glint::blobs {
void ComponentBuilder::Reset(int max_runs, int row_width) {
  comps_.clear();
  finished_.clear();
  max_runs_ = max_runs;
  num_runs_ = 0;
  run_capacity_ = static_cast<int>(std::min<size_t>(runs_.size(), max_runs));
  // A row holds at most one run per pixel (pieces cut at tile edges included), plus the sentinel.
  const size_t row_runs = static_cast<size_t>(row_width) + 2;
  for (auto& row : rows_)
    if (row.size() < row_runs) row.resize(row_runs);
  prev_ = rows_[0].data();
  cur_ = rows_[1].data();
  prev_[0] = {INT_MAX, INT_MAX, -1};
  prev_count_ = cur_count_ = 0;
  row_y_ = INT_MIN;
  p_ = 0;
}

bool ComponentBuilder::GrowRuns() {
  if (num_runs_ >= max_runs_) return false;
  const size_t grown = std::max<size_t>(1024, runs_.size() * 2);
  runs_.resize(std::min<size_t>(grown, max_runs_));
  run_capacity_ = static_cast<int>(runs_.size());
  return true;
}

int ComponentBuilder::Merge(int a, int b) {
  if (b < a) std::swap(a, b);
  Chain& keep = comps_[a];
  Chain& gone = comps_[b];
  keep.masked = keep.masked || gone.masked;
  runs_[keep.last_run].next = gone.first_run;
  keep.last_run = gone.last_run;
  gone.alive = false;
  // Only the two kept rows can still name b: rename it there.
  for (int i = 0; i < prev_count_; ++i)
    if (prev_[i].comp == b) prev_[i].comp = a;
  for (int i = 0; i < cur_count_; ++i)
    if (cur_[i].comp == b) cur_[i].comp = a;
  return a;
}

void ComponentBuilder::Finish() {
  finished_.resize(comps_.size());
  for (size_t i = 0; i < comps_.size(); ++i) {
    const Chain& chain = comps_[i];
    Component& c = finished_[i];
    c = Component{};
    c.first_run = chain.first_run;
    c.last_run = chain.last_run;
    c.masked = chain.masked;
    c.alive = chain.alive;
    if (!chain.alive) continue;
    uint64_t w = 0, wx = 0, wy = 0, wxx = 0, wyy = 0, wxy = 0;
    int count = 0, peak = 0, x_min = INT_MAX, x_max = INT_MIN, y_min = INT_MAX, y_max = INT_MIN;
    for (int r = chain.first_run; r >= 0; r = runs_[r].next) {
      const ChainedRun& run = runs_[r];
      const RunSums& s = run.sums;
      const uint64_t ox = static_cast<uint64_t>(run.x0), oy = static_cast<uint64_t>(run.y);
      const uint64_t run_wx = s.wdx + ox * s.w;  // Σ w x
      w += s.w;
      wx += run_wx;
      wy += oy * s.w;
      wxx += s.wdx2 + ox * (2 * s.wdx + ox * s.w);  // Σ w x²
      wyy += oy * oy * s.w;
      wxy += oy * run_wx;
      count += run.x1 - run.x0;
      peak = std::max(peak, s.peak);
      x_min = std::min(x_min, run.x0);
      x_max = std::max(x_max, run.x1 - 1);
      y_min = std::min(y_min, run.y);
      y_max = std::max(y_max, run.y);
    }
    c.w = w;
    c.wx = wx;
    c.wy = wy;
    c.wxx = wxx;
    c.wyy = wyy;
    c.wxy = wxy;
    c.count = count;
    c.peak = peak;
    c.x_min = x_min;
    c.x_max = x_max;
    c.y_min = y_min;
    c.y_max = y_max;
  }
}

}  // namespace glint::blobs
