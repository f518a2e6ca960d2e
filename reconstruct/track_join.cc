#include "reconstruct/track_join.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include "core/error.h"
#include "core/options.h"

namespace glint::reconstruct {

std::string TrackJoinOptions::Check() const {
  std::ostringstream os;
  if (max_gap_frames < 0) os << "max_gap_frames must be >= 0 (got " << max_gap_frames << "); ";
  if (!(gate >= 0.0)) os << "gate must be >= 0 m (got " << gate << "); ";
  if (!(max_speed >= 0.0)) os << "max_speed must be >= 0 m per frame (got " << max_speed << "); ";
  if (window_frames < 2) os << "window_frames must be >= 2 (got " << window_frames << "); ";
  if (!(min_turn >= 0.0)) os << "min_turn must be >= 0 m (got " << min_turn << "); ";
  if (min_piece_frames < 1) os << "min_piece_frames must be >= 1 (got " << min_piece_frames << "); ";
  if (min_rigid_frames < 3) os << "min_rigid_frames must be >= 3 (got " << min_rigid_frames << "); ";
  if (neighbours < 0) os << "neighbours must be >= 0 (got " << neighbours << "); ";
  if (!(rigid_tolerance >= 0.0)) os << "rigid_tolerance must be >= 0 m (got " << rigid_tolerance << "); ";
  if (!(distance_tolerance >= 0.0)) os << "distance_tolerance must be >= 0 m (got " << distance_tolerance << "); ";
  if (!(distance_tolerance_growth >= 0.0))
    os << "distance_tolerance_growth must be >= 0 m (got " << distance_tolerance_growth << "); ";
  if (min_neighbours < 1) os << "min_neighbours must be >= 1 (got " << min_neighbours << "); ";
  if (max_motion_gap_frames < 0) os << "max_motion_gap_frames must be >= 0 (got " << max_motion_gap_frames << "); ";
  if (!(motion_gate >= 0.0)) os << "motion_gate must be >= 0 m (got " << motion_gate << "); ";
  if (!(motion_gate_growth >= 0.0)) os << "motion_gate_growth must be >= 0 m (got " << motion_gate_growth << "); ";
  if (edge_frames < 1) os << "edge_frames must be >= 1 (got " << edge_frames << "); ";
  if (max_rounds < 1) os << "max_rounds must be >= 1 (got " << max_rounds << "); ";
  return os.str();
}

namespace {

int Find(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

// A trajectory as currently joined: its measured positions from its first to its last frame (NaN
// where it is not measured).
struct Piece {
  int root = -1;  // the union-find root of its IDs
  int first = -1, last = -1;
  std::vector<Eigen::Vector3d> positions;
  const Eigen::Vector3d* At(int f) const {
    if (f < first || f > last || !positions[f - first].allFinite()) return nullptr;
    return &positions[f - first];
  }
};

struct Neighbour {
  int piece;
  double distance, sd;  // mean distance over the window and its standard deviation, m
};

// A piece's end (or start): where it is, how it moves (m per frame, forward in time) and its rigid
// neighbours there.
struct Side {
  int frame = -1;
  Eigen::Vector3d position = Eigen::Vector3d::Zero(), velocity = Eigen::Vector3d::Zero();
  std::vector<Neighbour> neighbours;
  std::vector<std::pair<int, Eigen::Vector3d>> edge;  // its measured samples nearest `frame` (frame, position)
};

// The pieces of the current joining; piece_of_root[r]: the piece of union-find root r.
void BuildPieces(const std::vector<std::vector<TrackSample>>& frames,
                 std::vector<int>& parent,
                 std::vector<Piece>* pieces,
                 std::vector<int>* piece_of_root) {
  pieces->clear();
  piece_of_root->assign(parent.size(), -1);
  for (size_t f = 0; f < frames.size(); ++f)
    for (const TrackSample& s : frames[f]) {
      const int r = Find(parent, s.id);
      int& p = (*piece_of_root)[r];
      if (p < 0) {
        p = static_cast<int>(pieces->size());
        Piece& q = pieces->emplace_back();
        q.root = r;
        q.first = static_cast<int>(f);
      }
      (*pieces)[p].last = static_cast<int>(f);
    }
  const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  for (Piece& p : *pieces) p.positions.assign(p.last - p.first + 1, nan);
  for (size_t f = 0; f < frames.size(); ++f)
    for (const TrackSample& s : frames[f]) {
      Piece& p = (*pieces)[(*piece_of_root)[Find(parent, s.id)]];
      p.positions[f - p.first] = s.position;
    }
}

// Piece `k`'s last frame (at_end) or first frame, with its velocity and rigid neighbours over the
// window_frames of its life next to it.
Side Describe(const TrackJoinOptions& o,
              const std::vector<std::vector<TrackSample>>& frames,
              std::vector<int>& parent,
              const std::vector<Piece>& pieces,
              const std::vector<int>& piece_of_root,
              int k,
              bool at_end) {
  const Piece& me = pieces[k];
  Side side;
  side.frame = at_end ? me.last : me.first;
  side.position = *me.At(side.frame);
  const int step = at_end ? -1 : 1;
  for (int i = 0; i < 2 * o.edge_frames && static_cast<int>(side.edge.size()) < o.edge_frames; ++i)
    if (const Eigen::Vector3d* q = me.At(side.frame + step * i)) side.edge.emplace_back(side.frame + step * i, *q);
  for (int i = 1; i <= 4; ++i) {
    const Eigen::Vector3d* q = me.At(side.frame + step * i);
    if (!q) continue;
    side.velocity = (side.position - *q) / static_cast<double>(-step * i);
    break;
  }
  for (const TrackSample& s : frames[side.frame]) {
    const int n = piece_of_root[Find(parent, s.id)];
    if (n == k) continue;
    double sum = 0.0, sum2 = 0.0;
    Eigen::Vector3d vsum = Eigen::Vector3d::Zero();
    double vsum2 = 0.0;
    int count = 0, own = 0;
    for (int i = 0; i < o.window_frames; ++i) {
      const int f = side.frame + step * i;
      const Eigen::Vector3d* p = me.At(f);
      if (!p) continue;
      ++own;
      const Eigen::Vector3d* q = pieces[n].At(f);
      if (!q) continue;
      const double d = (*p - *q).norm();
      vsum += *q - *p;
      vsum2 += (*q - *p).squaredNorm();
      sum += d;
      sum2 += d * d;
      ++count;
    }
    if (count < o.min_rigid_frames || 2 * count < own) continue;
    const double mean = sum / count, sd = std::sqrt(std::max(0.0, sum2 / count - mean * mean));
    // The offset between the two must have turned while its length held (when neither moves, or both
    // only translate, every pair looks rigid).
    const double turned = std::sqrt(std::max(0.0, vsum2 / count - (vsum / count).squaredNorm()));
    if (sd <= o.rigid_tolerance && turned >= o.min_turn) side.neighbours.push_back({n, mean, sd});
  }
  const size_t keep = std::min(side.neighbours.size(), static_cast<size_t>(o.neighbours));
  std::partial_sort(side.neighbours.begin(),
                    side.neighbours.begin() + keep,
                    side.neighbours.end(),
                    [](const Neighbour& x, const Neighbour& y) { return x.sd < y.sd; });
  side.neighbours.resize(keep);
  return side;
}

// The neighbours of `side` measured at frame f that keep their distance to `z` (*checked: how many
// were measured there); false as soon as one does not.
bool KeepDistances(const TrackJoinOptions& o,
                   const std::vector<Piece>& pieces,
                   const Side& side,
                   int f,
                   const Eigen::Vector3d& z,
                   int gap,
                   int* checked) {
  for (const Neighbour& n : side.neighbours) {
    const Eigen::Vector3d* q = pieces[n.piece].At(f);
    if (!q) continue;
    ++*checked;
    const double tolerance = o.distance_tolerance + 3.0 * n.sd + o.distance_tolerance_growth * gap;
    if (std::abs((*q - z).norm() - n.distance) > tolerance) return false;
  }
  return true;
}

// Whether the samples at the edge of `other` keep the distances to the neighbours of `side`, in most
// of those frames (a piece's first or last sample may be another marker's or a ghost: the tracker
// starts a track on it and moves on to the marker next frame). *checked: the neighbours checked in
// the frames that keep them (the largest count).
bool KeepsMost(const TrackJoinOptions& o,
               const std::vector<Piece>& pieces,
               const Side& side,
               const Side& other,
               int gap,
               int* checked) {
  int kept = 0, broken = 0, most = 0;
  for (const auto& [f, z] : other.edge) {
    int n = 0;
    if (KeepDistances(o, pieces, side, f, z, gap, &n)) {
      ++kept;
      most = std::max(most, n);
    } else {
      ++broken;
    }
  }
  *checked += most;
  return broken <= kept / 2 || broken == 0;
}

// Whether the piece ending at `end` may continue as the one starting at `start` (which begins after
// it, at most max_gap_frames later: JoinRound's candidates).
bool Fits(const TrackJoinOptions& o, const std::vector<Piece>& pieces, const Side& end, const Side& start) {
  const int frames = start.frame - end.frame, gap = frames - 1;
  if ((start.position - end.position).norm() > o.gate + o.max_speed * frames) return false;
  int checked = 0;
  if (!KeepsMost(o, pieces, end, start, gap, &checked) || !KeepsMost(o, pieces, start, end, gap, &checked))
    return false;
  if (checked >= o.min_neighbours) return true;
  if (gap > o.max_motion_gap_frames) return false;
  const double allowed = o.motion_gate + o.motion_gate_growth * gap;
  return (end.position + end.velocity * frames - start.position).norm() <= allowed &&
         (start.position - start.velocity * frames - end.position).norm() <= allowed;
}

// Of `candidates` (piece indices), the one that begins first (by_start) or ends last; -1 if none, or
// if another candidate is alive at the same time as that one (ambiguous, *ambiguous incremented).
int Pick(const std::vector<Piece>& pieces, const std::vector<int>& candidates, bool by_start, int* ambiguous) {
  if (candidates.empty()) return -1;
  int best = candidates[0];
  for (int c : candidates)
    if (by_start ? pieces[c].first < pieces[best].first : pieces[c].last > pieces[best].last) best = c;
  for (int c : candidates) {
    if (c == best) continue;
    if (pieces[c].first <= pieces[best].last && pieces[best].first <= pieces[c].last) {
      ++*ambiguous;
      return -1;
    }
  }
  return best;
}

// One round: the pairs each of whose pieces picks the other, joined in `parent`. Returns how many.
int JoinRound(const TrackJoinOptions& o,
              const std::vector<std::vector<TrackSample>>& frames,
              std::vector<int>& parent,
              int* ambiguous) {
  std::vector<Piece> pieces;
  std::vector<int> piece_of_root;
  BuildPieces(frames, parent, &pieces, &piece_of_root);
  const int n = static_cast<int>(pieces.size());
  const int last_frame = static_cast<int>(frames.size()) - 1;
  std::vector<Side> ends(n), starts(n);
  for (int k = 0; k < n; ++k) {
    int measured = 0;
    for (const Eigen::Vector3d& p : pieces[k].positions) measured += p.allFinite() ? 1 : 0;
    if (measured < o.min_piece_frames) continue;  // neither joined nor a neighbour's evidence
    if (pieces[k].last < last_frame) ends[k] = Describe(o, frames, parent, pieces, piece_of_root, k, true);
    if (pieces[k].first > 0) starts[k] = Describe(o, frames, parent, pieces, piece_of_root, k, false);
  }
  std::vector<int> by_start(n);
  std::iota(by_start.begin(), by_start.end(), 0);
  std::sort(by_start.begin(), by_start.end(), [&](int x, int y) { return pieces[x].first < pieces[y].first; });
  std::vector<std::vector<int>> next(n), prev(n);
  for (int a = 0; a < n; ++a) {
    if (ends[a].frame < 0) continue;
    auto it = std::upper_bound(
        by_start.begin(), by_start.end(), ends[a].frame, [&](int f, int k) { return f < pieces[k].first; });
    for (; it != by_start.end() && pieces[*it].first - ends[a].frame - 1 <= o.max_gap_frames; ++it) {
      if (starts[*it].frame < 0 || !Fits(o, pieces, ends[a], starts[*it])) continue;
      next[a].push_back(*it);
      prev[*it].push_back(a);
    }
  }
  int joins = 0;
  *ambiguous = 0;
  std::vector<int> pick_prev(n, -2);
  for (int b = 0; b < n; ++b)
    if (!prev[b].empty()) pick_prev[b] = Pick(pieces, prev[b], false, ambiguous);
  for (int a = 0; a < n; ++a) {
    const int b = next[a].empty() ? -1 : Pick(pieces, next[a], true, ambiguous);
    if (b < 0 || pick_prev[b] != a) continue;
    parent[pieces[b].root] = Find(parent, pieces[a].root);
    ++joins;
  }
  return joins;
}

}  // namespace

std::vector<int> JoinTracks(const TrackJoinOptions& options,
                            const std::vector<std::vector<TrackSample>>& frames,
                            TrackJoinStats* stats) {
  CheckOptions(options, "track join options");
  int max_id = -1;
  for (const auto& f : frames)
    for (const TrackSample& s : f) {
      if (s.id < 0) throw Error("track join: negative track ID " + std::to_string(s.id));
      max_id = std::max(max_id, s.id);
    }
  std::vector<int> parent(max_id + 1);
  std::iota(parent.begin(), parent.end(), 0);
  TrackJoinStats local;
  for (int round = 0; options.enabled && round < options.max_rounds; ++round) {
    const int joins = JoinRound(options, frames, parent, &local.ambiguous);
    local.joins += joins;
    if (joins == 0) break;
  }
  std::vector<int> out(parent.size());
  for (size_t id = 0; id < parent.size(); ++id) out[id] = Find(parent, static_cast<int>(id));
  if (stats) *stats = local;
  return out;
}

}  // namespace glint::reconstruct
