#pragma once
// Body segments found from the constraint matrix (issue 21), not from label names: a segment is a set
// of markers every pair of which kept its distance within `max_range` since the stream began (a clique
// of the graph of rigid pairs of predict/constraint_matrix.h). Found by complete-linkage agglomerative
// clustering cut at max_range (the linkage of two groups is the largest range between their markers,
// so every group formed is such a clique): Sorensen 1948 / Defays 1977, "An efficient algorithm for a
// complete link method", The Computer Journal 20(4) (here the plain O(n^3) form, n = markers).
// Unlike "the markers within max_range of marker i" this never mixes two segments joined through a
// marker rigid to both (a knee marker is within a few centimetres of range of thigh and shank markers;
// those two are not of one another).
// Neighbouring segments (those a joint links) are ranked by their link: the smallest range between a
// marker of one and a marker of the other (a joint keeps every such distance nearly fixed only for
// markers near it).

#include <string>
#include <vector>

#include "predict/constraint_matrix.h"

namespace glint::predict {

struct SegmentationOptions {
  double max_range = 0.02;  // m; every pair of markers of a segment kept its distance within this
  int min_frames = 30;      // frames a pair must have been measured together to count as rigid

  std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

struct Segmentation {
  std::vector<std::vector<int>> segments;  // markers of each segment of >= 2 markers, ascending
  std::vector<int> segment_of;             // per marker: its segment's index, -1 when alone
  int min_frames = 0;                      // the options' min_frames (SegmentLink counts those pairs only)
};

// The segments of the markers of `cm` (every marker, measured now or not).
Segmentation FindSegments(const ConstraintMatrix& cm, const SegmentationOptions& options = {});

// The link between segments a and b of `s`: the smallest range between a marker of a and one of b
// seen together in s.min_frames frames or more (+inf when no pair was).
double SegmentLink(const ConstraintMatrix& cm, const Segmentation& s, int a, int b);

// The segments other than a whose link to a is <= max_link, most tightly linked first.
std::vector<int> NeighbourSegments(const ConstraintMatrix& cm, const Segmentation& s, int a, double max_link);

}  // namespace glint::predict
