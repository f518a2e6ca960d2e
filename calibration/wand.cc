#include "calibration/wand.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <sstream>

#include "calibration/board_timing.h"
#include "calibration/bundle_covariance.h"
#include "calibration/view_graph.h"
#include "core/error.h"
#include "core/options.h"
#include "geometry/statistics.h"
#include "geometry/triangulation.h"

namespace glint::calibration {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// Mean and (population) standard deviation; zeros for none.
void MeanStd(const std::vector<double>& v, double* mean, double* std_dev) {
  *mean = *std_dev = 0.0;
  if (v.empty()) return;
  for (double e : v) *mean += e;
  *mean /= v.size();
  for (double e : v) *std_dev += (e - *mean) * (e - *mean);
  *std_dev = std::sqrt(*std_dev / v.size());
}

// Per camera: the 2D positions that hold a blob in too many frames (static reflections).
class StaticBlobMask {
 public:
  StaticBlobMask(const WandOptions& o, const WandSequence& seq, int num_cameras)
      : cell_(2.0 * o.static_radius_px), counts_(num_cameras) {
    std::vector<int> frames(num_cameras, 0);
    for (const FrameSet& fs : seq.frames)
      for (size_t k = 0; k < fs.cameras.size(); ++k) {
        const CameraObservation& co = fs.cameras[k];
        const int cam = co.camera >= 0 ? co.camera : static_cast<int>(k);
        if (!co.present || cam >= num_cameras) continue;
        ++frames[cam];
        std::vector<long long> seen;
        for (const Blob2D& b : co.blobs.blobs) seen.push_back(Key(b.x, b.y));
        std::sort(seen.begin(), seen.end());
        seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
        for (long long key : seen) ++counts_[cam][key];
      }
    limit_.resize(num_cameras);
    for (int c = 0; c < num_cameras; ++c) limit_[c] = std::max(5.0, o.static_fraction * frames[c]);
  }

  bool IsStatic(int cam, double x, double y) const {
    const long long cx = static_cast<long long>(std::floor(x / cell_)),
                    cy = static_cast<long long>(std::floor(y / cell_));
    int n = 0;
    for (long long dy = -1; dy <= 1; ++dy)
      for (long long dx = -1; dx <= 1; ++dx) {
        const auto it = counts_[cam].find(Pack(cx + dx, cy + dy));
        if (it != counts_[cam].end()) n += it->second;
      }
    return n > limit_[cam];
  }

 private:
  long long Key(double x, double y) const {
    return Pack(static_cast<long long>(std::floor(x / cell_)), static_cast<long long>(std::floor(y / cell_)));
  }
  static long long Pack(long long cx, long long cy) { return (cx + (1 << 20)) * (1LL << 22) + (cy + (1 << 20)); }

  double cell_;
  std::vector<std::map<long long, int>> counts_;
  std::vector<double> limit_;
};

// The three blobs as wand markers 0, 1, 2, or false when they are not collinear or the ends cannot be
// told apart.
bool LabelThreeMarkers(const WandOptions& o,
                       const WandSpec& wand,
                       const std::vector<Vector2d>& p,
                       std::vector<Vector2d>* markers) {
  int e1 = 0, e2 = 1, m = 2;
  double longest = -1.0;
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3, k = (i + 2) % 3;
    const double d = (p[i] - p[j]).norm();
    if (d > longest) {
      longest = d;
      e1 = i;
      e2 = j;
      m = k;
    }
  }
  if (!(longest > 4.0 * o.collinearity_px)) return false;
  const Vector2d dir = (p[e2] - p[e1]) / longest;
  const Vector2d rel = p[m] - p[e1];
  const double off_line = std::abs(dir.x() * rel.y() - dir.y() * rel.x());
  if (off_line > o.collinearity_px) return false;
  const double r = rel.dot(dir) / longest;
  if (std::abs(r - 0.5) < o.end_ratio_margin) return false;
  const double expected = (wand.offsets[1] - wand.offsets[0]) / wand.Length();
  const bool e1_first = (r < 0.5) == (expected < 0.5);
  *markers = {e1_first ? p[e1] : p[e2], p[m], e1_first ? p[e2] : p[e1]};
  return true;
}

// The index of the bundle-problem observation of a point in a camera, -1 if none.
struct ObservationTable {
  int num_cameras = 0;
  std::vector<int> index;  // point * num_cameras + camera
  int& At(int point, int camera) { return index[static_cast<size_t>(point) * num_cameras + camera]; }
  int At(int point, int camera) const { return index[static_cast<size_t>(point) * num_cameras + camera]; }
};

// Re-triangulates every point seen by at least two registered cameras; marks the observations it keeps
// as inliers, all others as outliers. Returns the number of points triangulated.
int TriangulateAll(double threshold_px,
                   const std::vector<bool>& registered,
                   const ObservationTable& table,
                   std::vector<bool>* valid,
                   BundleProblem* bp) {
  int n = 0;
  const int num_points = static_cast<int>(bp->points.size());
  for (int p = 0; p < num_points; ++p) {
    std::vector<geometry::Observation> rays;
    std::vector<int> obs;
    for (int c = 0; c < table.num_cameras; ++c) {
      const int k = table.At(p, c);
      if (k < 0) continue;
      bp->observations[k].inlier = false;
      if (!registered[c]) continue;
      rays.push_back({c, bp->observations[k].pixel});
      obs.push_back(k);
    }
    (*valid)[p] = false;
    if (rays.size() < 2) continue;
    std::vector<bool> kept;
    const auto X = geometry::TriangulateRobust(bp->cameras, rays, threshold_px, 2, &kept);
    if (!X) continue;
    bp->points[p] = *X;
    (*valid)[p] = true;
    for (size_t i = 0; i < obs.size(); ++i) bp->observations[obs[i]].inlier = kept[i];
    ++n;
  }
  return n;
}

// Observations of points with fewer than two inlier observations become outliers too.
void DropUnderdeterminedPoints(const ObservationTable& table, BundleProblem* bp) {
  for (int p = 0; p < static_cast<int>(bp->points.size()); ++p) {
    int n = 0;
    for (int c = 0; c < table.num_cameras; ++c) {
      const int k = table.At(p, c);
      n += (k >= 0 && bp->observations[k].inlier) ? 1 : 0;
    }
    if (n >= 2) continue;
    for (int c = 0; c < table.num_cameras; ++c) {
      const int k = table.At(p, c);
      if (k >= 0) bp->observations[k].inlier = false;
    }
  }
}

// Points left with fewer than two inlier observations are triangulated anew from all of theirs with
// the current cameras; the observations within threshold_px of a consistent point become inliers.
void RecoverPoints(double threshold_px, const ObservationTable& table, BundleProblem* bp) {
  for (int p = 0; p < static_cast<int>(bp->points.size()); ++p) {
    std::vector<geometry::Observation> rays;
    std::vector<int> obs;
    int inliers = 0;
    for (int c = 0; c < table.num_cameras; ++c) {
      const int k = table.At(p, c);
      if (k < 0) continue;
      rays.push_back({c, bp->observations[k].pixel});
      obs.push_back(k);
      inliers += bp->observations[k].inlier ? 1 : 0;
    }
    if (inliers >= 2 || rays.size() < 2) continue;
    std::vector<bool> kept;
    const auto X = geometry::TriangulateRobust(bp->cameras, rays, threshold_px, 2, &kept);
    if (!X) continue;
    bp->points[p] = *X;
    for (size_t i = 0; i < obs.size(); ++i) bp->observations[obs[i]].inlier = kept[i];
  }
}

// The problem restricted to the selected points (their observations and distances), same cameras.
BundleProblem SubProblem(const BundleProblem& bp, const std::vector<bool>& selected) {
  BundleProblem sub;
  sub.cameras = bp.cameras;
  std::vector<int> index(bp.points.size(), -1);
  for (size_t q = 0; q < bp.points.size(); ++q)
    if (selected[q]) {
      index[q] = static_cast<int>(sub.points.size());
      sub.points.push_back(bp.points[q]);
    }
  for (const auto& o : bp.observations)
    if (o.point >= 0 && index[o.point] >= 0) {
      sub.observations.push_back(o);
      sub.observations.back().point = index[o.point];
    }
  for (const auto& d : bp.distances)
    if (index[d.a] >= 0 && index[d.b] >= 0) sub.distances.push_back({index[d.a], index[d.b], d.metres});
  return sub;
}

// The camera held fixed and the one whose translation holds the scale in the first solve.
struct Gauge {
  int root = 0;
  int scale_camera = 1;
};

// Poses without any prior: pairwise relative poses from each camera's own normalised coordinates, the
// view graph's best-connected tree, poses chained along it (each new edge's scale from the samples
// already triangulated), every point triangulated. Appends the tree's edges to `tree_edges`.
Gauge ChainPoses(const WandOptions& options,
                 const Rig& initial,
                 const ObservationTable& table,
                 BundleProblem* problem,
                 std::vector<std::pair<int, int>>* tree_edges) {
  BundleProblem& bp = *problem;
  const int N = table.num_cameras;
  std::vector<std::vector<std::optional<Vector2d>>> normalised(N);
  for (auto& v : normalised) v.assign(bp.points.size(), std::nullopt);
  for (const auto& o : bp.observations)
    normalised[o.camera][o.point] = UndistortToNormalized(bp.cameras[o.camera].intrinsics, o.pixel);
  std::vector<RelativePose> edges;
  for (int a = 0; a < N; ++a)
    for (int b = a + 1; b < N; ++b) {
      std::vector<int> common;
      for (int p = 0; p < static_cast<int>(bp.points.size()); ++p)
        if (normalised[a][p] && normalised[b][p]) common.push_back(p);
      if (static_cast<int>(common.size()) < options.min_pair_samples) continue;
      std::vector<Vector2d> xa, xb;
      const double step = std::max(1.0, static_cast<double>(common.size()) / options.max_pair_samples);
      for (double i = 0; i < common.size(); i += step) {
        xa.push_back(*normalised[a][common[static_cast<size_t>(i)]]);
        xb.push_back(*normalised[b][common[static_cast<size_t>(i)]]);
      }
      RelativePoseOptions ro;
      const double f = 0.25 * (bp.cameras[a].intrinsics.fx + bp.cameras[a].intrinsics.fy + bp.cameras[b].intrinsics.fx +
                               bp.cameras[b].intrinsics.fy);
      ro.threshold = std::min(0.05, options.ransac_threshold_px / f);
      ro.min_inliers = options.min_pair_samples;
      auto rel = EstimateRelativePose(ro, xa, xb);
      if (!rel) continue;
      // The view graph weighs the pair by its inliers among all common samples, not the subsample.
      rel->inliers = static_cast<int>(std::lround(rel->inliers * static_cast<double>(common.size()) / xa.size()));
      rel->a = a;
      rel->b = b;
      edges.push_back(std::move(*rel));
    }
  const ViewGraphTree tree = BestConnectedTree(N, edges);
  if (static_cast<int>(tree.order.size()) < N) {
    std::string missing;
    for (int c = 0; c < N; ++c)
      if (std::find(tree.order.begin(), tree.order.end(), c) == tree.order.end())
        missing += (missing.empty() ? "\"" : ", \"") + initial.cameras[c].name + "\"";
    throw Error("wand calibration: camera(s) " + missing + " share too few wand samples with the others (at least " +
                std::to_string(options.min_pair_samples) +
                " frames seen together with another camera are needed); "
                "wave the wand where these cameras and their neighbours overlap");
  }

  std::vector<bool> registered(N, false), valid(bp.points.size(), false);
  registered[tree.root] = true;
  for (size_t k = 1; k < tree.order.size(); ++k) {
    const int c = tree.order[k], p = tree.parent[c];
    const RelativePose& e = edges[tree.edge[c]];
    const Pose c_from_p = e.a == p ? e.b_from_a : e.b_from_a.Inverse();
    const Eigen::Matrix3d R = c_from_p.RotationMatrix();
    const Vector3d t = c_from_p.translation.normalized();
    const Pose& p_from_world = bp.cameras[p].cam_from_world;
    double scale = 1.0;
    if (k > 1) {
      std::vector<double> scales;
      for (int q = 0; q < static_cast<int>(bp.points.size()); ++q) {
        if (!valid[q] || !normalised[c][q]) continue;
        const Vector3d u(normalised[c][q]->x(), normalised[c][q]->y(), 1.0);
        const Vector3d a = R * (p_from_world * bp.points[q]);
        const Vector3d tu = t.cross(u);
        if (tu.squaredNorm() < 1e-8) continue;
        scales.push_back(-a.cross(u).dot(tu) / tu.squaredNorm());
      }
      if (scales.size() < 8)
        throw Error("wand calibration: camera \"" + initial.cameras[c].name +
                    "\" shares too few triangulated wand samples with the cameras already placed");
      scale = geometry::Median(scales);
      if (!(scale > 0.0)) scale = std::abs(scale) + 1e-6;
    }
    bp.cameras[c].cam_from_world = Pose(R * p_from_world.RotationMatrix(), R * p_from_world.translation + scale * t);
    registered[c] = true;
    tree_edges->emplace_back(p, c);
    TriangulateAll(options.init_outlier_px, registered, table, &valid, &bp);
  }
  return {tree.root, tree.order[1]};
}

}  // namespace

std::string WandSpec::Check() const {
  if (offsets.size() == 1) return {};
  if (offsets.size() != 3)
    return std::string("wand: expected a one-marker or a three-marker wand, got " + std::to_string(offsets.size()) +
                       " markers");
  if (!(offsets[0] < offsets[1] && offsets[1] < offsets[2]))
    return std::string("wand: marker offsets must be strictly ascending");
  const double r = (offsets[1] - offsets[0]) / Length();
  if (std::abs(r - 0.5) < 0.08)
    return std::string(
        "wand: the middle marker must be off-centre (below 42 % or above 58 % of the length) "
        "so that the ends can be told apart");
  return {};
}

WandSpec GlintWand() {
  WandSpec spec;
  spec.offsets = {0.0, 0.20, 0.50};
  return spec;
}

WandSpec ParseWandSpec(const std::string& text) {
  WandSpec w;
  if (text == "1") return w;
  const std::string expected = "expected \"1\" (one marker) or \"3:A,B\" (markers at 0, A and B metres)";
  if (text.size() < 3 || text.compare(0, 2, "3:") != 0) throw Error("wand \"" + text + "\": " + expected);
  const std::string rest = text.substr(2);
  const size_t comma = rest.find(',');
  if (comma == std::string::npos) throw Error("wand \"" + text + "\": " + expected);
  try {
    w.offsets = {0.0, std::stod(rest.substr(0, comma)), std::stod(rest.substr(comma + 1))};
  } catch (const std::exception&) {
    throw Error("wand \"" + text + "\": cannot read the offsets; " + expected);
  }
  CheckOptions(w);
  return w;
}

CoverageGrid::CoverageGrid(int c, int r, int w, int h)
    : cols(c), rows(r), width(w), height(h), counts(static_cast<size_t>(c) * r, 0) {}

void CoverageGrid::Add(double x, double y) {
  if (counts.empty() || width <= 0 || height <= 0) return;
  const int gx = static_cast<int>(std::floor((x + 0.5) / width * cols));
  const int gy = static_cast<int>(std::floor((y + 0.5) / height * rows));
  if (gx < 0 || gy < 0 || gx >= cols || gy >= rows) return;
  ++counts[static_cast<size_t>(gy) * cols + gx];
}

double CoverageGrid::Coverage() const {
  if (counts.empty()) return 0.0;
  int filled = 0;
  for (int n : counts) filled += n > 0 ? 1 : 0;
  return static_cast<double>(filled) / counts.size();
}

std::vector<CoverageGrid> WandCoverage(const WandOptions& options,
                                       const Rig& rig,
                                       const std::vector<WandObservation>& observations) {
  std::vector<CoverageGrid> grids;
  for (const Camera& cam : rig.cameras)
    grids.emplace_back(options.grid_cols, options.grid_rows, cam.intrinsics.width, cam.intrinsics.height);
  for (const WandObservation& o : observations)
    if (o.camera >= 0 && o.camera < rig.NumCameras())
      for (const Vector2d& px : o.markers) grids[o.camera].Add(px.x(), px.y());
  return grids;
}

BundleOptions WandBundleOptions() {
  BundleOptions o;
  o.refine_focal = true;
  o.refine_distortion = true;
  return o;
}

std::string WandOptions::Check() const {
  auto positive = [](double v, const char* name) {
    return v > 0.0 ? std::string() : std::string("wand calibration: ") + name + " must be > 0";
  };
  if (std::string problem = positive(ransac_threshold_px, "ransac_threshold_px"); !problem.empty()) return problem;
  if (std::string problem = positive(init_outlier_px, "init_outlier_px"); !problem.empty()) return problem;
  if (std::string problem = positive(outlier_px, "outlier_px"); !problem.empty()) return problem;
  if (std::string problem = bundle.Check(); !problem.empty()) return "wand calibration: " + problem;
  if (std::string problem = positive(collinearity_px, "collinearity_px"); !problem.empty()) return problem;
  if (std::string problem = positive(static_radius_px, "static_radius_px"); !problem.empty()) return problem;
  if (!(end_ratio_margin >= 0.0 && end_ratio_margin < 0.5))
    return std::string("wand calibration: end_ratio_margin must be in [0, 0.5)");
  if (!(static_fraction > 0.0 && static_fraction <= 1.0))
    return std::string("wand calibration: static_fraction must be in (0, 1]");
  if (min_samples_per_camera < 8) return std::string("wand calibration: min_samples_per_camera must be >= 8");
  if (min_pair_samples < 8) return std::string("wand calibration: min_pair_samples must be >= 8");
  if (max_pair_samples < min_pair_samples)
    return std::string("wand calibration: max_pair_samples must be >= min_pair_samples");
  if (grid_cols < 1 || grid_rows < 1) return std::string("wand calibration: the coverage grid needs at least one cell");
  if (coarse_frames < 0) return std::string("wand calibration: coarse_frames must be >= 0 (0: all frames)");
  if (max_rounds < 1) return std::string("wand calibration: max_rounds must be >= 1");
  if (time_offset_rounds < 1) return std::string("wand calibration: time_offset_rounds must be >= 1");
  if (!(time_offset_tolerance >= 0.0)) return std::string("wand calibration: time_offset_tolerance must be >= 0");
  if (!(max_time_offset > 0.0)) return std::string("wand calibration: max_time_offset must be > 0 (frames)");
  if (std::string problem = positive(weak_focal_fraction, "weak_focal_fraction"); !problem.empty()) return problem;
  return {};
}

std::vector<WandObservation> ExtractWandObservations(const WandOptions& options,
                                                     const WandSequence& seq,
                                                     int num_cameras) {
  CheckOptions(options);
  CheckOptions(seq.wand);
  const StaticBlobMask mask(options, seq, num_cameras);
  std::vector<WandObservation> out;
  for (const FrameSet& fs : seq.frames) {
    for (size_t k = 0; k < fs.cameras.size(); ++k) {
      const CameraObservation& co = fs.cameras[k];
      const int cam = co.camera >= 0 ? co.camera : static_cast<int>(k);
      if (!co.present || cam >= num_cameras) continue;
      std::vector<Vector2d> blobs;
      for (const Blob2D& b : co.blobs.blobs)
        if (!mask.IsStatic(cam, b.x, b.y)) blobs.emplace_back(b.x, b.y);
      if (co.blobs.cap_hit || static_cast<int>(blobs.size()) != seq.wand.NumMarkers()) continue;
      WandObservation obs;
      obs.frame = fs.index;
      obs.camera = cam;
      if (blobs.size() == 1) {
        obs.markers = blobs;
      } else if (!LabelThreeMarkers(options, seq.wand, blobs, &obs.markers)) {
        continue;
      }
      out.push_back(std::move(obs));
    }
  }
  return out;
}

namespace {

// The bundle problem of every sequence: one free point per wand marker per frame, an observation per
// camera that saw it, and what the later stages need to find them again.
struct WandProblem {
  BundleProblem bp;
  ObservationTable table;                 // (point, camera) -> observation
  std::vector<std::array<int, 3>> wands;  // point triples of three-marker frames
  std::vector<int> frame_of_point;        // a running index of the wand frame each point belongs to
  int num_frames = 0;
  std::vector<int> samples;                      // usable camera-frames per camera
  std::vector<std::vector<Vector2d>> pixels_of;  // every observed marker per camera
  std::vector<std::array<int, 2>> neighbours;    // per point: the same marker's point one frame before, after (-1)
  std::vector<int64_t> row_of_point;             // per point: its row of WandResult::wand_path
  std::vector<int> marker_of_point;              // per point: its wand marker (WandSpec order)
  int path_rows = 0, path_markers = 0;           // WandResult::wand_path's size
  int64_t path_first_frame = 0;                  // the first sequence's first FrameSet::index

  // At least two inlier observations.
  bool PointOk(int q) const {
    int n = 0;
    for (int c = 0; c < table.num_cameras; ++c)
      n += (table.At(q, c) >= 0 && bp.observations[table.At(q, c)].inlier) ? 1 : 0;
    return n >= 2;
  }
};

// Stage 1: the usable observations of every sequence as one bundle problem (points at the origin).
WandProblem BuildWandProblem(const WandOptions& options,
                             const Rig& initial,
                             const std::vector<WandSequence>& sequences) {
  const int N = initial.NumCameras();
  WandProblem wp;
  wp.bp.cameras = initial.cameras;
  wp.samples.assign(N, 0);
  wp.pixels_of.resize(N);
  BundleProblem& bp = wp.bp;
  for (size_t s = 0; s < sequences.size(); ++s) {
    const WandSequence& seq = sequences[s];
    const std::vector<WandObservation> obs = ExtractWandObservations(options, seq, N);
    int64_t first = 0, last = -1;  // the sequence's rows of wand_path: FrameSet indices first..last
    for (size_t f = 0; f < seq.frames.size(); ++f) {
      first = f == 0 ? seq.frames[f].index : std::min(first, seq.frames[f].index);
      last = f == 0 ? seq.frames[f].index : std::max(last, seq.frames[f].index);
    }
    if (s == 0) wp.path_first_frame = first;
    wp.path_markers = std::max(wp.path_markers, seq.wand.NumMarkers());
    std::map<std::pair<int64_t, int>, int> point_of;  // (frame, marker) -> point
    std::map<int64_t, int> frame_index;
    for (const WandObservation& o : obs) {
      const int frame =
          frame_index.try_emplace(o.frame, wp.num_frames + static_cast<int>(frame_index.size())).first->second;
      for (int m = 0; m < static_cast<int>(o.markers.size()); ++m) {
        auto [it, added] = point_of.try_emplace({o.frame, m}, static_cast<int>(bp.points.size()));
        if (added) {
          bp.points.push_back(Vector3d::Zero());
          wp.frame_of_point.push_back(frame);
          wp.row_of_point.push_back(wp.path_rows + (o.frame - first));
          wp.marker_of_point.push_back(m);
        }
        BundleProblem::Observation bo;
        bo.camera = o.camera;
        bo.point = it->second;
        bo.pixel = o.markers[m];
        bp.observations.push_back(bo);
        wp.pixels_of[o.camera].push_back(o.markers[m]);
      }
      ++wp.samples[o.camera];
    }
    wp.neighbours.resize(bp.points.size(), {-1, -1});
    for (const auto& [key, q] : point_of) {
      const auto before = point_of.find({key.first - 1, key.second}),
                 after = point_of.find({key.first + 1, key.second});
      wp.neighbours[q] = {before != point_of.end() ? before->second : -1, after != point_of.end() ? after->second : -1};
    }
    if (seq.wand.NumMarkers() == 3) {
      for (const auto& [key, p0] : point_of) {
        if (key.second != 0) continue;
        const auto p1 = point_of.find({key.first, 1}), p2 = point_of.find({key.first, 2});
        if (p1 != point_of.end() && p2 != point_of.end()) wp.wands.push_back({p0, p1->second, p2->second});
      }
    }
    wp.num_frames += static_cast<int>(frame_index.size());
    wp.path_rows += static_cast<int>(last - first + 1);
  }
  wp.table.num_cameras = N;
  wp.table.index.assign(bp.points.size() * N, -1);
  for (int k = 0; k < static_cast<int>(bp.observations.size()); ++k) {
    const auto& o = bp.observations[k];
    wp.table.At(o.point, o.camera) = k;
  }
  return wp;
}

// Throws glint::Error for a camera with too few samples, or whose samples lie in one spot or on a line.
void CheckSamples(const WandOptions& options, const Rig& initial, const WandProblem& wp) {
  for (int c = 0; c < initial.NumCameras(); ++c) {
    const std::string who = "wand calibration: camera \"" + initial.cameras[c].name + "\"";
    if (wp.samples[c] < options.min_samples_per_camera)
      throw Error(
          who + " has " + std::to_string(wp.samples[c]) +
          " usable wand samples (frames showing exactly the wand's "
          "markers), at least " +
          std::to_string(options.min_samples_per_camera) +
          " are needed; check that it sees the volume, its exposure and threshold, and wave the wand in its view "
          "(blobs that stay in place are taken for reflections)");
    // All samples on one image line: the wand moved along a line (or the camera sees it edge-on).
    const auto& pixels = wp.pixels_of[c];
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : pixels) mean += p;
    mean /= pixels.size();
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto& p : pixels) cov += (p - mean) * (p - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    const double spread_px = std::sqrt(std::max(0.0, eig.eigenvalues()[1]) / pixels.size());
    if (!(spread_px > 0.01 * initial.cameras[c].intrinsics.width))
      throw Error(who + ": its wand samples all lie in one small spot of the image (spread " +
                  std::to_string(spread_px) + " px); the wand was held still: wave it through the whole volume");
    if (!(eig.eigenvalues()[0] > 1e-4 * eig.eigenvalues()[1]))
      throw Error(who +
                  ": its wand samples lie on a line in the image; wave the wand through the whole volume, "
                  "not along one path");
  }
}

// Stage 2: starting poses (the initial rig's, or chained along the view graph) and every point
// triangulated.
Gauge InitialisePoses(const WandOptions& options, const Rig& initial, WandProblem* wp, WandResult* result) {
  BundleProblem& bp = wp->bp;
  Gauge gauge;
  if (options.use_initial_poses) {
    const int N = initial.NumCameras();
    std::vector<bool> registered(N, true), valid(bp.points.size(), false);
    for (int c = 0; c < N; ++c) bp.cameras[c].cam_from_world = initial.cameras[c].cam_from_world;
    TriangulateAll(options.init_outlier_px, registered, wp->table, &valid, &bp);
  } else {
    for (auto& cam : bp.cameras) cam.cam_from_world = Pose::Identity();  // the root camera's frame
    gauge = ChainPoses(options, initial, wp->table, &bp, &result->tree);
  }
  DropUnderdeterminedPoints(wp->table, &bp);
  return gauge;
}

// The points of the coarse solves: every k-th wand frame, at most options.coarse_frames of them; a
// camera with few samples keeps all of its frames (at least kCoarseSamples of them).
std::vector<bool> CoarsePoints(const WandOptions& options, const WandProblem& wp) {
  constexpr int kCoarseSamples = 100;
  const int num_frames = wp.num_frames;
  const int stride =
      std::max(1, options.coarse_frames > 0 ? (num_frames + options.coarse_frames - 1) / options.coarse_frames : 1);
  std::vector<bool> coarse_frame(num_frames);
  for (int f = 0; f < num_frames; f += stride) coarse_frame[f] = true;
  for (const auto& o : wp.bp.observations)
    if (wp.samples[o.camera] < kCoarseSamples * stride) coarse_frame[wp.frame_of_point[o.point]] = true;
  std::vector<bool> coarse(wp.bp.points.size());
  for (size_t q = 0; q < coarse.size(); ++q) coarse[q] = coarse_frame[wp.frame_of_point[q]];
  return coarse;
}

// A coarse solve on the selected points, then every point triangulated anew with the refined cameras.
// The coarse solves only bring the whole problem near its minimum.
void SolveCoarse(BundleOptions bo, const std::vector<bool>& coarse, double retriangulate_px, WandProblem* wp) {
  constexpr double kCoarseFunctionTolerance = 1e-6;
  BundleProblem sub = SubProblem(wp->bp, coarse);
  bo.function_tolerance = kCoarseFunctionTolerance;
  const BundleSummary s = SolveBundle(bo, &sub);
  if (!s.usable) throw Error("wand calibration: bundle adjustment failed (" + s.message + ")");
  wp->bp.cameras = sub.cameras;
  const std::vector<bool> all_registered(wp->table.num_cameras, true);
  std::vector<bool> valid(wp->bp.points.size(), false);
  TriangulateAll(std::max(retriangulate_px, 4.0 * s.rms_px), all_registered, wp->table, &valid, &wp->bp);
  DropUnderdeterminedPoints(wp->table, &wp->bp);
}

// The three-marker wand of the sequences (every one must use the same), nullptr for none.
const WandSpec* ThreeMarkerWand(const std::vector<WandSequence>& sequences) {
  const WandSpec* spec = nullptr;
  for (const auto& seq : sequences)
    if (seq.wand.NumMarkers() == 3) {
      if (spec && spec->offsets != seq.wand.offsets)
        throw Error("wand calibration: the three-marker recordings use different wands; calibrate with one wand");
      spec = &seq.wand;
    }
  return spec;
}

// Stage 3b: the scale from the wand's end-to-end length, and a length term per marker pair and frame.
void ScaleFromWand(const WandSpec& spec, WandProblem* wp) {
  BundleProblem& bp = wp->bp;
  const double length = spec.Length();
  std::vector<double> ratios;
  for (const auto& w : wp->wands)
    if (wp->PointOk(w[0]) && wp->PointOk(w[2])) ratios.push_back((bp.points[w[0]] - bp.points[w[2]]).norm() / length);
  if (ratios.size() < 5)
    throw Error("wand calibration: the three-marker wand was triangulated in " + std::to_string(ratios.size()) +
                " frames, too few to fix the scale; wave it where at least two cameras see it");
  const double s = 1.0 / geometry::Median(ratios);
  for (auto& cam : bp.cameras) cam.cam_from_world.translation *= s;
  for (auto& X : bp.points) X *= s;
  for (const auto& w : wp->wands)
    for (int i = 0; i < 3; ++i)
      for (int j = i + 1; j < 3; ++j) bp.distances.push_back({w[i], w[j], spec.offsets[j] - spec.offsets[i]});
}

// Stage 4: the whole problem solved, outliers rejected and points recovered between solves until the
// inlier set stays the same (at most options.max_rounds solves). Returns the last solve's summary.
BundleSummary SolveWithOutlierRounds(const WandOptions& options, const BundleOptions& ba, WandProblem* wp) {
  BundleProblem& bp = wp->bp;
  BundleSummary summary;
  for (int round = 0;; ++round) {
    summary = SolveBundle(ba, &bp);
    if (!summary.usable) throw Error("wand calibration: bundle adjustment failed (" + summary.message + ")");
    if (round + 1 >= options.max_rounds) break;  // the last solve keeps its inlier set
    std::vector<bool> before;
    for (const auto& o : bp.observations) before.push_back(o.inlier);
    const double threshold = std::max(options.outlier_px, 4.0 * InlierRms(bp));
    ClassifyObservations(threshold, &bp);
    RecoverPoints(threshold, wp->table, &bp);
    DropUnderdeterminedPoints(wp->table, &bp);
    bool same = true;
    for (size_t k = 0; k < before.size() && same; ++k) same = before[k] == bp.observations[k].inlier;
    if (same) break;
  }
  return summary;
}

// Each camera's focal-length sigma from the covariance and whether any is weakly determined
// (WandOptions::weak_focal_fraction).
void FocalResults(const WandOptions& options, WandResult* result) {
  for (int c = 0; c < static_cast<int>(result->cameras.size()); ++c) {
    const std::optional<double> sigma = result->covariance.IntrinsicSigma(c, 0);
    if (!sigma) continue;
    result->cameras[c].focal_sigma_px = *sigma;
    if (*sigma > options.weak_focal_fraction * result->rig.cameras[c].intrinsics.fx) result->focal_weak = true;
  }
}

// The calibrated rig and the figures per camera: samples, rejections, RMS, coverage. Throws for a
// non-finite solution.
void CameraResults(const WandOptions& options, const Rig& initial, const WandProblem& wp, WandResult* result) {
  const BundleProblem& bp = wp.bp;
  const int N = initial.NumCameras();
  result->rig = initial;
  for (int c = 0; c < N; ++c) {
    result->rig.cameras[c].intrinsics = bp.cameras[c].intrinsics;
    result->rig.cameras[c].cam_from_world = bp.cameras[c].cam_from_world;
    const Eigen::Matrix<double, 9, 1> in = bp.cameras[c].intrinsics.Params();
    if (!in.allFinite() || !bp.cameras[c].cam_from_world.translation.allFinite() ||
        !bp.cameras[c].cam_from_world.rotation.coeffs().allFinite())
      throw Error("wand calibration: camera \"" + initial.cameras[c].name + "\" has a non-finite solution");
    CameraStats st;
    st.name = initial.cameras[c].name;
    st.grid = CoverageGrid(
        options.grid_cols, options.grid_rows, bp.cameras[c].intrinsics.width, bp.cameras[c].intrinsics.height);
    result->cameras.push_back(st);
  }
  const std::vector<double> errors = ReprojectionErrors(bp);
  std::vector<double> sum(N, 0.0);
  for (size_t k = 0; k < errors.size(); ++k) {
    const auto& o = bp.observations[k];
    CameraStats& st = result->cameras[o.camera];
    if (!o.inlier) {
      ++st.rejected;
      continue;
    }
    ++st.samples;
    sum[o.camera] += errors[k] * errors[k];
    st.grid.Add(o.pixel.x(), o.pixel.y());
  }
  for (int c = 0; c < N; ++c)
    result->cameras[c].rms_px = result->cameras[c].samples ? std::sqrt(sum[c] / result->cameras[c].samples) : 0.0;
  result->rms_px = InlierRms(bp);
}

// The wand's end-to-end length error in the bundle and with each end triangulated anew.
void WandLengthResults(double length, const WandProblem& wp, WandResult* result) {
  const BundleProblem& bp = wp.bp;
  std::vector<double> wand_errors, check_errors;
  auto retriangulated = [&](int q) {
    std::vector<geometry::Observation> rays;
    for (int c = 0; c < wp.table.num_cameras; ++c)
      if (wp.table.At(q, c) >= 0 && bp.observations[wp.table.At(q, c)].inlier)
        rays.push_back({c, bp.observations[wp.table.At(q, c)].pixel});
    return geometry::TriangulateDlt(bp.cameras, rays);
  };
  for (const auto& w : wp.wands) {
    if (!wp.PointOk(w[0]) || !wp.PointOk(w[1]) || !wp.PointOk(w[2])) continue;
    wand_errors.push_back(((bp.points[w[0]] - bp.points[w[2]]).norm() - length) * 1000.0);
    const auto a = retriangulated(w[0]), b = retriangulated(w[2]);
    if (a && b) check_errors.push_back(((*a - *b).norm() - length) * 1000.0);
  }
  result->wand_samples = static_cast<int>(wand_errors.size());
  MeanStd(wand_errors, &result->wand_error_mean_mm, &result->wand_error_std_mm);
  result->wand_check_samples = static_cast<int>(check_errors.size());
  MeanStd(check_errors, &result->wand_check_mean_mm, &result->wand_check_std_mm);
}

// The size of the last solve (for the expected residual of a least-squares fit) and the points.
void ProblemSize(const BundleOptions& ba, bool scale_known, const WandProblem& wp, WandResult* result) {
  const int N = wp.table.num_cameras;
  const int refined_intrinsics =
      (ba.refine_focal ? 2 : 0) + (ba.refine_principal_point ? 2 : 0) + (ba.refine_distortion ? 2 : 0);
  result->free_parameters = 6 * (N - 1) + refined_intrinsics * N + (scale_known ? 0 : -1);
  for (int q = 0; q < static_cast<int>(wp.bp.points.size()); ++q) result->free_parameters += wp.PointOk(q) ? 3 : 0;
  result->inlier_observations = result->bundle.inliers;
  for (const auto& d : wp.bp.distances) result->distance_terms += wp.PointOk(d.a) && wp.PointOk(d.b) ? 1 : 0;
  for (int q = 0; q < static_cast<int>(wp.bp.points.size()); ++q)
    if (wp.PointOk(q)) result->points.push_back(wp.bp.points[q]);
}

// The triangulated points as trajectories (WandResult::wand_path).
void WandPathResult(const WandProblem& wp, WandResult* result) {
  std::vector<std::string> labels;
  for (int m = 0; m < wp.path_markers; ++m) labels.push_back("wand" + std::to_string(m));
  const double period = result->frame_period_s;
  double rate = period > 0.0 && RateInRange(1.0 / period) ? 1.0 / period : 0.0;
  char digits[32];  // 9 significant digits: 120, not the 120.00000000000043 of timestamps' rounding
  std::snprintf(digits, sizeof digits, "%.9g", rate);
  rate = std::strtod(digits, nullptr);
  Trajectories path(labels, wp.path_rows, rate);
  path.SetFirstFrame(static_cast<int>(wp.path_first_frame));
  for (int q = 0; q < static_cast<int>(wp.bp.points.size()); ++q)
    if (wp.PointOk(q) && wp.bp.points[q].allFinite())
      path.SetMeasured(static_cast<int>(wp.row_of_point[q]), wp.marker_of_point[q], wp.bp.points[q], -1.0f);
  result->wand_path = std::move(path);
}

// The recordings' frame period: the median of timestamp steps per index step (0 without timestamps).
double FramePeriod(const std::vector<WandSequence>& sequences) {
  std::vector<double> steps;
  for (const WandSequence& seq : sequences)
    for (size_t k = 1; k < seq.frames.size(); ++k) {
      const int64_t di = seq.frames[k].index - seq.frames[k - 1].index;
      const double dt = seq.frames[k].timestamp - seq.frames[k - 1].timestamp;
      if (di > 0 && dt > 0.0) steps.push_back(dt / static_cast<double>(di));
    }
  return steps.empty() ? 0.0 : geometry::Median(std::move(steps));
}

// Per observation: the blob's image velocity (pixels per frame) from the same camera's view of the
// same marker in the neighbouring frames (central difference, else one-sided; zero without either).
std::vector<Vector2d> BlobVelocities(const WandProblem& wp) {
  const BundleProblem& bp = wp.bp;
  std::vector<Vector2d> v(bp.observations.size(), Vector2d::Zero());
  for (size_t k = 0; k < bp.observations.size(); ++k) {
    const auto& o = bp.observations[k];
    const auto at = [&](int q) { return q >= 0 ? wp.table.At(q, o.camera) : -1; };
    const int before = at(wp.neighbours[o.point][0]), after = at(wp.neighbours[o.point][1]);
    if (before >= 0 && after >= 0)
      v[k] = 0.5 * (bp.observations[after].pixel - bp.observations[before].pixel);
    else if (after >= 0)
      v[k] = bp.observations[after].pixel - o.pixel;
    else if (before >= 0)
      v[k] = o.pixel - bp.observations[before].pixel;
  }
  return v;
}

// Stage 5 (WandOptions::estimate_time_offsets): each camera's time offset (frames, camera 0's held at
// 0) fitted to the residuals of the detected blobs against the solved points, the blobs corrected to
// detected - offset velocity, and the problem solved again, until no offset changes. A shift common
// to every camera moves the points only, so every camera is fitted and camera 0's fit subtracted.
// Returns the offsets in frames.
std::vector<double> EstimateTimeOffsets(const WandOptions& options,
                                        const BundleOptions& ba,
                                        WandProblem* wp,
                                        WandResult* result) {
  BundleProblem& bp = wp->bp;
  const int N = wp->table.num_cameras;
  std::vector<double> offset(N, 0.0);
  if (!options.estimate_time_offsets) return offset;
  const std::vector<Vector2d> velocity = BlobVelocities(*wp);
  std::vector<Vector2d> detected;
  for (const auto& o : bp.observations) detected.push_back(o.pixel);
  constexpr double kRidge = 4.0;  // (0.5 px noise / 0.25 frame prior)^2: an offset stays 0 without motion
  for (int round = 0; round < options.time_offset_rounds; ++round) {
    result->time_offset_rounds = round + 1;
    std::vector<TimeShiftFit> fits(N);
    for (size_t k = 0; k < bp.observations.size(); ++k) {
      const auto& o = bp.observations[k];
      Vector2d projected;
      if (o.inlier && Project(bp.cameras[o.camera], bp.points[o.point], &projected))
        fits[o.camera].Add(o.pixel - projected, velocity[k]);
    }
    const double reference = fits[0].Shift(kRidge, options.max_time_offset);
    double change = 0.0;
    for (int c = 0; c < N; ++c) {
      const double step = fits[c].Shift(kRidge, options.max_time_offset) - reference;
      const double next = std::clamp(offset[c] + step, -options.max_time_offset, options.max_time_offset);
      change = std::max(change, std::abs(next - offset[c]));
      offset[c] = next;
    }
    for (size_t k = 0; k < bp.observations.size(); ++k)
      bp.observations[k].pixel = detected[k] - offset[bp.observations[k].camera] * velocity[k];
    result->bundle = SolveWithOutlierRounds(options, ba, wp);
    if (change <= options.time_offset_tolerance) break;
  }
  return offset;
}

// The offsets in seconds into the camera figures and the rig (each camera's "time_offset_s").
void TimeOffsetResults(const std::vector<double>& offset_frames, double period, WandResult* result) {
  for (size_t c = 0; c < offset_frames.size(); ++c) {
    result->cameras[c].time_offset_s = offset_frames[c] * period;
    std::ostringstream text;
    text.precision(9);
    text << result->cameras[c].time_offset_s;
    result->rig.cameras[c].extra["time_offset_s"] = text.str();
  }
}

}  // namespace

WandResult CalibrateWand(const WandOptions& options,
                         const Rig& initial,
                         const std::vector<WandSequence>& sequences,
                         const Progress& progress) {
  CheckOptions(options);
  auto step = [&progress](int done) {
    if (progress) progress("calibrate wand", done, 5);
  };
  const auto start = std::chrono::steady_clock::now();
  const int N = initial.NumCameras();
  if (N < 2) throw Error("wand calibration: the rig needs at least two cameras, it has " + std::to_string(N));
  for (const auto& s : sequences) CheckOptions(s.wand);
  const WandSpec* spec = ThreeMarkerWand(sequences);
  if (!spec && !options.allow_unknown_scale)
    throw Error(
        "wand calibration: no three-marker wand recording, so the scale is unknown; add a recording of "
        "the three-marker wand (or allow an arbitrary scale)");

  step(0);
  WandProblem wp = BuildWandProblem(options, initial, sequences);
  CheckSamples(options, initial, wp);
  step(1);
  WandResult result;
  const Gauge gauge = InitialisePoses(options, initial, &wp, &result);
  result.world_camera = options.use_initial_poses ? -1 : gauge.root;
  step(2);
  const auto init_end = std::chrono::steady_clock::now();
  result.init_seconds = std::chrono::duration<double>(init_end - start).count();

  // Coarse to fine: poses and points first (scale held by the second camera), the scale from the
  // wand's length, then wand lengths and the chosen intrinsics on the coarse points, then everything.
  const std::vector<bool> coarse = CoarsePoints(options, wp);
  BundleOptions ba = options.bundle;
  ba.loss_scale_px = 2.0 * options.bundle.loss_scale_px;
  ba.refine_focal = ba.refine_principal_point = ba.refine_distortion = false;
  ba.fixed_poses = {gauge.root};
  ba.scale_camera = gauge.scale_camera;
  ba.initial_trust_region_radius = 1e8;
  SolveCoarse(ba, coarse, options.init_outlier_px / 2.0, &wp);
  if (spec) {
    ScaleFromWand(*spec, &wp);
    result.scale_known = true;
  }
  ba.loss_scale_px = options.bundle.loss_scale_px;
  ba.refine_focal = options.bundle.refine_focal;
  ba.refine_principal_point = options.bundle.refine_principal_point;
  ba.refine_distortion = options.bundle.refine_distortion;
  ba.scale_camera = spec ? -1 : gauge.scale_camera;
  SolveCoarse(ba, coarse, options.outlier_px, &wp);
  step(3);
  result.bundle = SolveWithOutlierRounds(options, ba, &wp);
  result.frame_period_s = FramePeriod(sequences);
  if (options.estimate_time_offsets && !(result.frame_period_s > 0.0))
    throw Error("wand calibration: time offsets need the frames' timestamps (timestamps.csv), which are missing");
  const std::vector<double> time_offsets = EstimateTimeOffsets(options, ba, &wp, &result);
  step(4);
  result.bundle_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - init_end).count();

  CameraResults(options, initial, wp, &result);
  if (options.covariance) {  // the calibration's own uncertainty into the rig (bundle_covariance.h)
    result.covariance = ComputeBundleCovariance(ba, wp.bp);
    AttachCalibrationCovariance(result.covariance, &result.rig);
    AttachWandNoise(result.covariance, &result.rig);
    FocalResults(options, &result);
  }
  if (options.estimate_time_offsets) TimeOffsetResults(time_offsets, result.frame_period_s, &result);
  WandLengthResults(spec ? spec->Length() : 0.0, wp, &result);
  ProblemSize(ba, result.scale_known, wp, &result);
  WandPathResult(wp, &result);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  step(5);
  return result;
}

}  // namespace glint::calibration
