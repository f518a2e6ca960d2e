#pragma once
// Connected components of bright runs in one raster-order pass, without a label image and without a
// union-find over runs: each run is matched against the runs of the row above by a merge walk (both
// rows are sorted by x) and joins the component of the first run it touches (8-connected). Only two
// rows of runs are kept for matching. When a run touches two components they are merged on the
// spot: the one created later is folded into the earlier one and the few labels of the two kept
// rows that name it are rewritten, so every label in those rows is always a live component. This is
// the classic two-row run-length labelling (Rosenfeld & Pfaltz, "Sequential operations in digital
// picture processing", J. ACM 13(4), 1966, applied to runs).
//
// Adding a run only labels it and chains it to its component; the moments of each component (Hu,
// "Visual pattern recognition by moment invariants", IRE Trans. Inf. Theory 8(2), 1962) are summed
// once at the end, along its chain of runs, in registers (Finish). Summing them into the component
// at every run cost about as much as the labelling itself.
//
// Components are numbered by their first run (top to bottom, left to right); merging keeps the
// smaller number, so the order of the output does not depend on the shape. The weight sums are exact
// integers, so they do not depend on the order in which runs were added or merged either.

#include <climits>
#include <cstdint>
#include <vector>

#include "capture/blobs/run_scan.h"

namespace glint::blobs {

// The weight sums of one component, in pixel coordinates, valid after Finish(). Integers, added
// modulo 2^64 (every term is non-negative): exact while the true sums stay below 2^64, which
// MomentsMayOverflow() tells (at 2^63, with room to spare).
struct Component {
  uint64_t w = 0, wx = 0, wy = 0, wxx = 0, wyy = 0, wxy = 0;
  int count = 0;  // pixels
  int peak = 0;   // brightest pixel value
  int x_min = 0, x_max = 0, y_min = 0, y_max = 0;  // bounding box, inclusive
  int first_run = -1, last_run = -1;               // its runs, chained through ChainedRun::next
  bool masked = false;                             // one of its runs overlaps the reflection mask
  bool alive = true;                               // false once merged into an earlier component
};

// True if the weight sums of `c` could have reached 2^63 (weights at most max_weight; the largest is
// Σw·x², at most count · max_weight · extent²): then they must be recomputed in floating point from
// its runs. Never for the frames of today's cameras: 8-bit sums of a 2048x1536 frame that is white
// everywhere stay below 2^60.
inline bool MomentsMayOverflow(const Component& c, int max_weight) {
  const double extent = static_cast<double>(c.x_max > c.y_max ? c.x_max : c.y_max) + 1.0;
  return static_cast<double>(c.count) * max_weight * extent * extent >= 0x1p63;
}

// Pixels [x0, x1) of row y with their sums; `next` is the next run of the same component (-1 at
// the end).
struct ChainedRun {
  int y = 0, x0 = 0, x1 = 0, next = -1;
  RunSums sums;
};

class ComponentBuilder {
 public:
  // Forgets the previous frame (keeping the memory) for a frame whose rows hold at most `row_width`
  // pixels, and allows at most `max_runs` runs.
  void Reset(int max_runs, int row_width);

  // Adds the run [x0, x1) of row y with its sums. Runs come in raster order: rows increasing, x
  // increasing within a row; a run may start where the previous one of its row ended (the pieces of
  // one run cut at a tile edge). Returns false, adding nothing, if max_runs runs are already held.
  bool Add(int y, int x0, int x1, const RunSums& s, bool masked) {
    if (num_runs_ == run_capacity_ && !GrowRuns()) return false;
    if (y != row_y_) StartRow(y);
    // Locals: stores into the runs and chains below cannot then make the compiler reload the state.
    const RowRun* prev = prev_;
    RowRun* cur = cur_;
    int n = cur_count_;
    int label = n > 0 && cur[n - 1].x1 == x0 ? cur[n - 1].comp : -1;
    // Runs of the row above touch [x0, x1) 8-connectedly when they end at or after x0 (their last
    // pixel is at x0 - 1 or later) and start at or before x1. The sentinel ends both loops.
    int p = p_;
    while (prev[p].x1 < x0) ++p;
    p_ = p;
    for (int q = p; prev[q].x0 <= x1; ++q) {
      const int c = prev[q].comp;
      if (label < 0) label = c;
      else if (c != label) label = Merge(label, c);
    }
    const int r = num_runs_++;
    ChainedRun& run = runs_[r];
    run.y = y;
    run.x0 = x0;
    run.x1 = x1;
    run.next = -1;
    run.sums = s;
    if (label < 0) {
      label = static_cast<int>(comps_.size());
      comps_.push_back({r, r, masked, true});
    } else {
      Chain& chain = comps_[label];
      runs_[chain.last_run].next = r;
      chain.last_run = r;
      chain.masked = chain.masked || masked;
    }
    cur[n] = {x0, x1, label};
    cur_count_ = n + 1;
    return true;
  }

  // Sums the moments, pixel count, peak and bounding box of every live component along its chain.
  // Call once after the last Add; components() is valid after it.
  void Finish();

  // The components in the order of their first run; merged ones have alive == false.
  const std::vector<Component>& components() const { return finished_; }
  // The runs; only the first num_runs() entries are valid.
  const std::vector<ChainedRun>& runs() const { return runs_; }
  int num_runs() const { return num_runs_; }

 private:
  struct RowRun {
    int x0, x1, comp;
  };

  void StartRow(int y) {
    if (y == row_y_ + 1) {
      RowRun* const above = cur_;
      cur_ = prev_;
      prev_ = above;
      prev_count_ = cur_count_;
    } else {
      prev_count_ = 0;
    }
    prev_[prev_count_] = {INT_MAX, INT_MAX, -1};  // the sentinel
    cur_count_ = 0;
    p_ = 0;
    row_y_ = y;
  }
  bool GrowRuns();
  // Folds the later of components a and b into the earlier one; returns the survivor.
  int Merge(int a, int b);

  struct Chain {  // a component while runs are added
    int first_run, last_run;
    bool masked, alive;
  };

  std::vector<Chain> comps_;
  std::vector<Component> finished_;
  std::vector<ChainedRun> runs_;  // capacity run_capacity_, num_runs_ used
  std::vector<RowRun> rows_[2];   // the two kept rows; each holds a row's runs and a sentinel
  RowRun* prev_ = nullptr;        // runs of the row above, ended by a sentinel
  RowRun* cur_ = nullptr;         // runs of this row
  int prev_count_ = 0, cur_count_ = 0;
  int num_runs_ = 0, run_capacity_ = 0, max_runs_ = 0;
  int row_y_ = 0;
  int p_ = 0;  // first run of prev_ that may touch the current run
};

}  // namespace glint::blobs
