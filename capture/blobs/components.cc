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
    Component c;  // a local: its sums stay in registers along the chain
    c.first_run = chain.first_run;
    c.last_run = chain.last_run;
    c.masked = chain.masked;
    c.alive = chain.alive;
    if (chain.alive) {
      c.x_min = c.y_min = INT_MAX;
      c.x_max = c.y_max = INT_MIN;
    }
    for (int r = chain.alive ? chain.first_run : -1; r >= 0; r = runs_[r].next) {
      const ChainedRun& run = runs_[r];
      const RunSums& s = run.sums;
      const uint64_t ox = static_cast<uint64_t>(run.x0), oy = static_cast<uint64_t>(run.y);
      const uint64_t run_wx = s.wdx + ox * s.w;  // Σ w x
      c.w += s.w;
      c.wx += run_wx;
      c.wy += oy * s.w;
      c.wxx += s.wdx2 + ox * (2 * s.wdx + ox * s.w);  // Σ w x²
      c.wyy += oy * oy * s.w;
      c.wxy += oy * run_wx;
      c.count += run.x1 - run.x0;
      c.peak = std::max(c.peak, s.peak);
      c.x_min = std::min(c.x_min, run.x0);
      c.x_max = std::max(c.x_max, run.x1 - 1);
      c.y_min = std::min(c.y_min, run.y);
      c.y_max = std::max(c.y_max, run.y);
    }
    finished_[i] = c;
  }
}

}  // namespace glint::blobs
