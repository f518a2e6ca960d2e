#include "reconstruct/track_join.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "reconstruct/tracker.h"

namespace glint::reconstruct {
namespace {

using Eigen::Vector3d;
using Frames = std::vector<std::vector<TrackSample>>;

constexpr int kRigidMarkers = 4;  // markers 0 to 3; marker 4 is the one hidden

// Where marker k (0 to 4) of a rigid segment is at frame f (120 Hz): the segment turns about a tilted
// axis at 1 rad/s and drifts, so the offsets between its markers turn while their lengths hold.
// Marker 5 is marker 4 moved 6 mm on the segment (a second candidate where marker 4 should be).
Vector3d MarkerAt(int k, int f) {
  static const Vector3d offsets[] = {{0.15, 0.0, 0.0},
                                     {0.0, 0.12, 0.05},
                                     {-0.1, -0.05, 0.1},
                                     {0.05, -0.15, -0.08},
                                     {0.08, 0.08, -0.1},
                                     {0.086, 0.08, -0.1}};
  const double t = f / 120.0;
  const Eigen::Matrix3d world_from_segment =
      Eigen::AngleAxisd(1.0 * t, Vector3d(0.2, 0.1, 1.0).normalized()).toRotationMatrix();
  const Vector3d centre(0.3 * std::sin(0.5 * t), 0.1 * t, 1.0 + 0.05 * std::sin(t));
  return centre + world_from_segment * offsets[k];
}

// The rigid markers in every frame of [0, frames), marker 4 outside [hide_begin, hide_end) and
// marker 5 (when `second`) from hide_end on, measured with 0.3 mm noise and tracked by the live tracker
// (default options). Returns the tracks' samples; *first_id / *second_id: marker 4's ID before the
// gap and after it, *other_id: marker 5's (-1 when absent).
Frames Track(int frames, int hide_begin, int hide_end, bool second, int* first_id, int* second_id, int* other_id) {
  std::mt19937 rng(41);
  std::normal_distribution<double> noise(0.0, 0.0003);
  Tracker tracker;
  Frames out(frames);
  *first_id = *second_id = *other_id = -1;
  for (int f = 0; f < frames; ++f) {
    std::vector<Vector3d> meas;
    std::vector<int> marker;
    for (int k = 0; k < kRigidMarkers + 2; ++k) {
      if (k == kRigidMarkers && f >= hide_begin && f < hide_end) continue;
      if (k == kRigidMarkers + 1 && (!second || f < hide_end)) continue;
      meas.push_back(MarkerAt(k, f) + Vector3d(noise(rng), noise(rng), noise(rng)));
      marker.push_back(k);
    }
    const std::vector<int> ids = tracker.Update(meas);
    for (size_t m = 0; m < meas.size(); ++m) {
      out[f].push_back({ids[m], meas[m]});
      if (marker[m] == kRigidMarkers) (f < hide_begin ? *first_id : *second_id) = ids[m];
      if (marker[m] == kRigidMarkers + 1) *other_id = ids[m];
    }
  }
  return out;
}

// Hidden for 150 frames (longer than the tracker's 120 frames of coasting), the marker comes back
// under a new ID; its rigid neighbours put the new piece where the old one was going, so the join
// gives it the first piece's ID, and the neighbours' own tracks are left as they are.
TEST(TrackJoin, AMarkerHiddenLongerThanTheCoastingTimeIsJoinedToItsFirstPiece) {
  const int gap = 150;
  ASSERT_GT(gap, TrackerOptions().max_coast_frames);
  int first = -1, again = -1, other = -1;
  const Frames frames = Track(500, 200, 200 + gap, false, &first, &again, &other);
  ASSERT_GE(first, 0);
  ASSERT_GE(again, 0);
  ASSERT_NE(again, first) << "the tracker kept the ID through the gap: the join is not tested";
  TrackJoinStats stats;
  const std::vector<int> joined = JoinTracks(TrackJoinOptions(), frames, &stats);
  ASSERT_GT(static_cast<int>(joined.size()), again);
  EXPECT_EQ(joined[again], first);
  EXPECT_EQ(joined[first], first);
  EXPECT_EQ(stats.joins, 1);
  for (const TrackSample& s : frames[0]) EXPECT_EQ(joined[s.id], s.id);

  TrackJoinOptions off;
  off.enabled = false;
  EXPECT_EQ(JoinTracks(off, frames)[again], again);
}

// Two markers 6 mm apart appear where the hidden one should be: both keep its neighbours' distances,
// so neither is joined to it (the same take without the second one is).
TEST(TrackJoin, TwoCandidatesThatBothFitAreNotJoined) {
  int first = -1, again = -1, other = -1;
  const Frames frames = Track(500, 200, 350, true, &first, &again, &other);
  ASSERT_GE(first, 0);
  ASSERT_GE(again, 0);
  ASSERT_GE(other, 0);
  ASSERT_NE(again, first);
  TrackJoinStats stats;
  const std::vector<int> joined = JoinTracks(TrackJoinOptions(), frames, &stats);
  EXPECT_EQ(joined[again], again);
  EXPECT_EQ(joined[other], other);
  EXPECT_EQ(joined[first], first);
  EXPECT_EQ(stats.joins, 0);
  EXPECT_GE(stats.ambiguous, 1);

  Frames one = frames;  // marker 5 left out: marker 4 alone is joined
  for (auto& f : one)
    f.erase(std::remove_if(f.begin(), f.end(), [&](const TrackSample& s) { return s.id == other; }), f.end());
  EXPECT_EQ(JoinTracks(TrackJoinOptions(), one)[again], first);
}

// A gap (frames between the two pieces) of 150 frames is joined with max_gap_frames = 150, never with
// 149.
TEST(TrackJoin, AGapLongerThanMaxGapFramesIsNotJoined) {
  int first = -1, again = -1, other = -1;
  const Frames frames = Track(500, 200, 350, false, &first, &again, &other);
  ASSERT_NE(again, first);
  int last = -1, next = -1;
  for (size_t f = 0; f < frames.size(); ++f)
    for (const TrackSample& s : frames[f]) {
      if (s.id == first) last = static_cast<int>(f);
      if (s.id == again && next < 0) next = static_cast<int>(f);
    }
  const int gap = next - last - 1;  // frames without either piece
  ASSERT_GT(gap, 100);
  TrackJoinOptions o;
  o.max_gap_frames = gap;
  EXPECT_EQ(JoinTracks(o, frames)[again], first);
  o.max_gap_frames = gap - 1;
  TrackJoinStats stats;
  EXPECT_EQ(JoinTracks(o, frames, &stats)[again], again);
  EXPECT_EQ(stats.joins, 0);
}

TEST(TrackJoin, CheckNamesBadOptions) {
  EXPECT_EQ(TrackJoinOptions().Check(), "");
  const auto problem = [](auto change) {
    TrackJoinOptions o;
    change(o);
    return o.Check();
  };
  EXPECT_NE(problem([](TrackJoinOptions& o) { o.max_gap_frames = -1; }).find("max_gap_frames"), std::string::npos);
  EXPECT_NE(problem([](TrackJoinOptions& o) { o.gate = std::nan(""); }).find("gate"), std::string::npos);
  EXPECT_NE(problem([](TrackJoinOptions& o) { o.max_speed = -0.1; }).find("max_speed"), std::string::npos);
  EXPECT_NE(problem([](TrackJoinOptions& o) { o.window_frames = 1; }).find("window_frames"), std::string::npos);
  EXPECT_NE(problem([](TrackJoinOptions& o) { o.min_rigid_frames = 2; }).find("min_rigid_frames"), std::string::npos);
  EXPECT_NE(problem([](TrackJoinOptions& o) { o.distance_tolerance = -1.0; }).find("distance_tolerance"),
            std::string::npos);
  EXPECT_NE(problem([](TrackJoinOptions& o) { o.min_neighbours = 0; }).find("min_neighbours"), std::string::npos);
  EXPECT_NE(problem([](TrackJoinOptions& o) { o.edge_frames = 0; }).find("edge_frames"), std::string::npos);
  EXPECT_NE(problem([](TrackJoinOptions& o) { o.max_rounds = 0; }).find("max_rounds"), std::string::npos);

  TrackJoinOptions bad;
  bad.max_rounds = 0;
  EXPECT_THROW(JoinTracks(bad, Frames(3)), Error);
  EXPECT_THROW(JoinTracks(TrackJoinOptions(), Frames{{{-1, Vector3d::Zero()}}}), Error);
  EXPECT_TRUE(JoinTracks(TrackJoinOptions(), Frames()).empty());
}

TEST(TrackerOptions, CheckNamesTheNewOptions) {
  TrackerOptions o;
  EXPECT_EQ(o.Check(), "");
  o.new_track_gate = -0.01;
  o.min_frames_to_coast = 0;
  o.reacquire_max_coast_frames = -1;
  const std::string problem = o.Check();
  EXPECT_NE(problem.find("new_track_gate"), std::string::npos);
  EXPECT_NE(problem.find("min_frames_to_coast"), std::string::npos);
  EXPECT_NE(problem.find("reacquire_max_coast_frames"), std::string::npos);
}

}  // namespace
}  // namespace glint::reconstruct
