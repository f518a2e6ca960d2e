#pragma once
// Offline joining of broken trajectories: with the whole take known, a track that ends is continued by
// one that starts later where the first one's rigid neighbours (and its motion) put it, when that is
// unambiguous. The live tracker (tracker.h) re-acquires a lost marker only within its coasting time and
// re-acquisition gate; a marker hidden for longer, or one that moved farther, comes back under a new
// ID, and an offline filler would then extrapolate each of the two pieces across the other's life.
//
// The evidence for joining piece A (ending at frame a) with piece B (starting at frame b > a):
//  - motion: B's first position is within gate + max_speed * (b - a) of A's last one;
//  - rigid neighbours: the pieces measured with A over the last window_frames of its life whose
//    distance to it stayed within rigid_tolerance (standard deviation; on the same body segment, most
//    likely) keep that distance to B's first position, within distance_tolerance (+ 3 standard
//    deviations, + distance_tolerance_growth per frame of the gap), wherever they are measured at b;
//    and the same from B's side (its neighbours over its first window, against A's last position).
//    One neighbour that breaks its distance rules a sample out; the pair is ruled out unless most of
//    the edge_frames samples at the other piece's edge keep every distance (a track's first sample
//    is sometimes a ghost's or another marker's);
//  - with fewer than min_neighbours checked, only a short gap (max_motion_gap_frames) is joined, and
//    only where A's constant-velocity extrapolation lands within motion_gate (+ motion_gate_growth per
//    gap frame) of B's first position and B's backward extrapolation of A's last.
// Ambiguity: of A's candidates the one that starts first is picked, unless another candidate is alive
// at the same time as it (two different markers both fit: no join); B picks among its candidates the
// one that ends last in the same way. A and B are joined only when each picks the other. The joined
// pieces are judged again (their neighbours now longer-lived) for up to max_rounds rounds.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace glint::reconstruct {

struct TrackJoinOptions {
  bool enabled = true;                         // false: no join (every track keeps its ID)
  int max_gap_frames = 1200;                   // longest gap (frames between the two pieces) joined
  double gate = 0.03;                          // m, motion bound at a gap of 0 frames
  double max_speed = 0.05;                     // m per frame a marker may move in a gap (6 m/s at 120 Hz)
  int window_frames = 600;                     // frames of a piece's end (start) its neighbours are judged on
  int min_rigid_frames = 60;                   // frames measured together for a neighbour to count as rigid
  double min_turn = 0.02;                      // m, RMS change of the offset to a rigid neighbour in the window
  int min_piece_frames = 5;                    // pieces measured in fewer frames are left alone
  int neighbours = 4;                          // most rigid neighbours kept per piece end
  double rigid_tolerance = 0.004;              // m, largest standard deviation of a rigid neighbour's distance
  double distance_tolerance = 0.012;           // m, a neighbour's distance kept within this (+ 3 sd)
  double distance_tolerance_growth = 0.00002;  // m added per gap frame
  int edge_frames = 5;                         // samples at each piece's edge checked (most must keep the distances)
  int min_neighbours = 2;                      // neighbours checked for a join on their evidence
  int max_motion_gap_frames = 12;              // longest gap joined on motion alone
  double motion_gate = 0.02;                   // m, extrapolation error allowed at a gap of 0 frames
  double motion_gate_growth = 0.002;           // m added per gap frame
  int max_rounds = 10;                         // rounds of joining

  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

// One measured sample of a track.
struct TrackSample {
  int id = 0;  // track ID, >= 0, at most one sample per ID and frame
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

struct TrackJoinStats {
  int joins = 0;      // pairs joined
  int ambiguous = 0;  // piece ends (or starts) left alone in the last round because two candidates fit
};

// frames[f]: the samples of frame f. Returns, per track ID (0 to the largest ID), the ID of the first
// piece of the trajectory it belongs to (its own ID when it is not joined). Throws glint::Error if
// options.Check() is not empty.
std::vector<int> JoinTracks(const TrackJoinOptions& options,
                            const std::vector<std::vector<TrackSample>>& frames,
                            TrackJoinStats* stats = nullptr);

}  // namespace glint::reconstruct
