#include "capture/blobs/components.h"

#include <algorithm>
#include <utility>

namespace glint::blobs {
namespace {

constexpr RowRun kSentinel{INT_MAX, INT_MAX, -1};

struct Rows {  // the two kept rows; each holds a row's runs and ends with a sentinel
  RowRun* prev;
  int prev_count;
  RowRun* cur;
  int cur_count;
};

// Folds the later of components a and b into the earlier one and returns the survivor. Out of line:
// merges are rare (none in a frame of round markers), and inlined it made Label keep its state on
// the stack.
[[gnu::noinline]] int Merge(int a, int b, Component* comps, int* next, const Rows& rows) {
  if (b < a) std::swap(a, b);
  Component& keep = comps[a];
  Component& gone = comps[b];
  keep.masked = keep.masked || gone.masked;
  keep.count += gone.count;
  keep.x_min = std::min(keep.x_min, gone.x_min);
  keep.x_max = std::max(keep.x_max, gone.x_max);
  keep.y_min = std::min(keep.y_min, gone.y_min);
  keep.y_max = std::max(keep.y_max, gone.y_max);
  next[keep.last_run] = gone.first_run;
  keep.last_run = gone.last_run;
  gone.alive = false;
  // Only the two kept rows can still name b: rename it there.
  for (int i = 0; i < rows.prev_count; ++i)
    if (rows.prev[i].comp == b) rows.prev[i].comp = a;
  for (int i = 0; i < rows.cur_count; ++i)
    if (rows.cur[i].comp == b) rows.cur[i].comp = a;
  return a;
}

}  // namespace

void ComponentBuilder::Begin(int row_width) {
  // A row holds at most one run per pixel (pieces cut at tile edges included), plus the sentinel.
  for (auto& row : kept_)
    if (row.size() < static_cast<size_t>(row_width) + 2) row.resize(static_cast<size_t>(row_width) + 2);
  prev_ = kept_[0].data();
  cur_ = kept_[1].data();
  prev_[0] = kSentinel;
  prev_count_ = cur_count_ = 0;
  row_y_ = INT_MIN;
  p_ = 0;
  num_comps_ = 0;
}

void ComponentBuilder::Label(const Run* runs, int first, int end, const uint8_t* masked) {
  if (masked != nullptr) {
    LabelRuns<true>(runs, first, end, masked);
  } else {
    LabelRuns<false>(runs, first, end, nullptr);
  }
}

template <bool kMasked>
void ComponentBuilder::LabelRuns(const Run* runs, int first, int end, const uint8_t* masked) {
  if (next_.size() < static_cast<size_t>(end)) next_.resize(std::max<size_t>(end, 2 * next_.size()));
  Rows rows{prev_, prev_count_, cur_, cur_count_};
  int* const next = next_.data();
  Component* comps = comps_.data();
  int num_comps = num_comps_, capacity = static_cast<int>(comps_.size());
  int row_y = row_y_;
  int p = p_;  // first run of the row above that may touch the current run
  for (int r = first; r < end; ++r) {
    const int y = runs[r].y, x0 = runs[r].x0, x1 = runs[r].x1;
    if (y != row_y) {
      if (y == row_y + 1) {
        std::swap(rows.prev, rows.cur);
        rows.prev_count = rows.cur_count;
      } else {
        rows.prev_count = 0;
      }
      rows.prev[rows.prev_count] = kSentinel;
      rows.cur_count = 0;
      p = 0;
      row_y = y;
    }
    const int k = rows.cur_count;
    int label = k > 0 && rows.cur[k - 1].x1 == x0 ? rows.cur[k - 1].comp : -1;
    // Runs of the row above touch [x0, x1) 8-connectedly when they end at or after x0 (their last
    // pixel is at x0 - 1 or later) and start at or before x1. The sentinel ends both loops.
    while (rows.prev[p].x1 < x0) ++p;
    for (int q = p; rows.prev[q].x0 <= x1; ++q) {
      const int c = rows.prev[q].comp;
      if (label < 0)
        label = c;
      else if (c != label)
        label = Merge(label, c, comps, next, rows);
    }
    next[r] = -1;
    const bool m = kMasked && masked[r] != 0;
    if (label < 0) {
      if (num_comps == capacity) {
        comps_.resize(std::max(64, 2 * capacity));
        comps = comps_.data();
        capacity = static_cast<int>(comps_.size());
      }
      label = num_comps++;
      comps[label] = {x1 - x0, x0, x1 - 1, y, y, r, r, m, true};
    } else {
      Component& c = comps[label];
      next[c.last_run] = r;
      c.last_run = r;
      c.count += x1 - x0;
      c.x_min = std::min(c.x_min, x0);
      c.x_max = std::max(c.x_max, x1 - 1);
      c.y_max = y;  // rows come in order
      if constexpr (kMasked) c.masked = c.masked || m;
    }
    rows.cur[k] = {x0, x1, label};
    rows.cur_count = k + 1;
  }
  num_comps_ = num_comps;
  prev_ = rows.prev;
  prev_count_ = rows.prev_count;
  cur_ = rows.cur;
  cur_count_ = rows.cur_count;
  row_y_ = row_y;
  p_ = p;
}

}  // namespace glint::blobs
