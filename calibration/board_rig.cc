#include "calibration/board_rig.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <thread>

#include "calibration/board_timing.h"
#include "calibration/view_graph.h"
#include "core/error.h"
#include "core/options.h"
#include "geometry/statistics.h"

namespace glint::calibration {
namespace {

// A distance between poses: rotation angle (radians) plus translation difference over a typical
// board distance (1 m), used to pick the most central candidate.
double PoseDistance(const Pose& a, const Pose& b) {
  return a.rotation.angularDistance(b.rotation) + (a.translation - b.translation).norm();
}

Pose CentralPose(const std::vector<Pose>& candidates) {
  GLINT_CHECK(!candidates.empty());
  int best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < candidates.size(); ++i) {
    std::vector<double> d;
    for (const Pose& other : candidates) d.push_back(PoseDistance(candidates[i], other));
    const double cost = geometry::Median(std::move(d));
    if (cost < best_cost) {
      best_cost = cost;
      best = static_cast<int>(i);
    }
  }
  return candidates[best];
}

// Every camera's intrinsics: the given ones, or calibrated from its views (cv::calibrateCamera, whose
// dense solves take seconds for 50 views), on up to options.num_threads threads. The first camera's
// error (in camera order) is rethrown.
std::vector<IntrinsicsResult> CameraIntrinsicsOf(const BoardRigOptions& options,
                                                 const BoardSpec& board,
                                                 const std::vector<BoardRigCamera>& cameras) {
  const int N = static_cast<int>(cameras.size());
  std::vector<IntrinsicsResult> out(N);
  std::vector<std::exception_ptr> errors(N);
  std::atomic<int> next{0};
  const auto work = [&] {
    for (int c = next++; c < N; c = next++) {
      BoardViews views = cameras[c].views;
      views.camera = cameras[c].name;
      if (cameras[c].intrinsics) {
        out[c].intrinsics = *cameras[c].intrinsics;
        if (out[c].intrinsics.width <= 0 || out[c].intrinsics.height <= 0) {
          out[c].intrinsics.width = views.width;
          out[c].intrinsics.height = views.height;
        }
        continue;
      }
      try {
        out[c] = CalibrateIntrinsics(options.intrinsics, board, views);
      } catch (...) {
        errors[c] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> helpers;
  for (int t = 1; t < std::min(options.num_threads, N); ++t) helpers.emplace_back(work);
  work();
  for (std::thread& t : helpers) t.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

}  // namespace

std::string BoardRigOptions::Check() const {
  if (std::string problem = intrinsics.Check(); !problem.empty()) return problem;
  if (min_corners < 4) return std::string("board rig: min_corners must be >= 4");
  if (!(max_view_rms_px > 0.0)) return std::string("board rig: max_view_rms_px must be > 0");
  if (!(loss_scale_px > 0.0)) return std::string("board rig: loss_scale_px must be > 0");
  if (!(outlier_px > 0.0)) return std::string("board rig: outlier_px must be > 0");
  if (min_pair_instants < 1) return std::string("board rig: min_pair_instants must be >= 1");
  if (num_threads < 1) return std::string("board rig: num_threads must be >= 1");
  if (!(time_shift_sigma > 0.0)) return std::string("board rig: time_shift_sigma must be > 0");
  if (!(time_shift_noise_px > 0.0)) return std::string("board rig: time_shift_noise_px must be > 0");
  if (!(max_time_shift >= 0.0)) return std::string("board rig: max_time_shift must be >= 0");
  if (time_shift_rounds < 0) return std::string("board rig: time_shift_rounds must be >= 0");
  if (!(time_shift_tolerance >= 0.0)) return std::string("board rig: time_shift_tolerance must be >= 0");
  if (!(max_board_speed_px >= 0.0)) return std::string("board rig: max_board_speed_px must be >= 0 (0: no limit)");
  return {};
}

namespace {

// A board pose seen by one camera: cam_from_board, the view it came from and its PnP error.
struct ViewPose {
  Pose cam_from_board;
  int view = 0;
  double rms = 0.0;
};
using ViewPoses = std::vector<std::map<int64_t, ViewPose>>;  // per camera: instant -> pose

// Stage 2: the board pose of every usable view of one camera, by instant; counts into `st`.
std::map<int64_t, ViewPose> BoardPosesOf(const BoardRigOptions& options,
                                         const BoardSpec& board,
                                         const BoardRigCamera& camera,
                                         const CameraIntrinsics& intrinsics,
                                         const CornerVelocities& velocities,
                                         BoardRigCameraStats* st) {
  std::map<int64_t, ViewPose> poses;
  const BoardViews& views = camera.views;
  for (int v = 0; v < static_cast<int>(views.views.size()); ++v) {
    const BoardDetection& det = views.views[v];
    if (static_cast<int>(det.ids.size()) < options.min_corners) continue;
    if (options.max_board_speed_px > 0.0 && velocities.speed[v] > options.max_board_speed_px) {
      ++st->fast_views;
      continue;
    }
    ViewPose vp;
    vp.view = v;
    if (!EstimateBoardPose(intrinsics, board, det, &vp.cam_from_board, &vp.rms) || vp.rms > options.max_view_rms_px)
      continue;
    int64_t instant = det.frame;
    const auto& map = camera.instant_of_frame;
    if (!map.empty()) {
      if (det.frame < 0 || det.frame >= static_cast<int64_t>(map.size()))
        throw Error("board rig: camera \"" + camera.name + "\": frame " + std::to_string(det.frame) +
                    " has no entry in its frame-to-instant table (" + std::to_string(map.size()) + " entries)");
      instant = map[det.frame];
    }
    poses[instant] = vp;
    ++st->views;
  }
  return poses;
}

// How much the relative pose of two cameras varies over their common instants (the median distance
// of the candidates to the most central one); infinity with fewer than 3 common instants.
double RelativePoseSpread(const std::map<int64_t, ViewPose>& a, const std::map<int64_t, ViewPose>& b) {
  std::vector<Pose> candidates;
  for (const auto& [instant, va] : a)
    if (const auto vb = b.find(instant); vb != b.end())
      candidates.push_back(vb->second.cam_from_board * va.cam_from_board.Inverse());
  if (candidates.size() < 3) return std::numeric_limits<double>::infinity();
  const Pose central = CentralPose(candidates);
  std::vector<double> d;
  for (const Pose& p : candidates) d.push_back(PoseDistance(central, p));
  return geometry::Median(std::move(d));
}

// A camera that sees every board mirrored is either behind the board or mirrored by its driver. Its
// views, taken as back views, place it consistently relative to the other cameras only in the first
// case; as front views of a mirrored image (x -> width - 1 - x, the intrinsics mirrored: cx, p2) only
// in the second. Likewise a camera that sees every board directly is in front of it, or behind it with
// its picture mirrored (by its driver, or a video flipped by hand to "unmirror" the board): taken as
// back views of a mirrored picture its views agree with the others only in the second case. Throws
// naming a camera whose picture is mirrored.
void CheckMirroredCameras(const BoardRigOptions& options,
                          const BoardSpec& board,
                          const std::vector<BoardRigCamera>& cameras,
                          const std::vector<IntrinsicsResult>& intrinsics,
                          const ViewPoses& poses) {
  const int N = static_cast<int>(cameras.size());
  for (int c = 0; c < N; ++c) {
    const BoardViews& views = cameras[c].views;
    const int n = static_cast<int>(views.views.size());
    const bool all_mirrored = views.mirrored_views == n;
    // (A chessboard is found directly from either side: its direct views say nothing of the side.)
    if (cameras[c].image_mirrored || n < 3 || (!all_mirrored && views.mirrored_views > 0) ||
        (!all_mirrored && board.type != BoardSpec::Type::kCharuco))
      continue;
    CameraIntrinsics flipped = intrinsics[c].intrinsics;
    flipped.cx = flipped.width - 1 - flipped.cx;
    flipped.dist[3] = -flipped.dist[3];
    std::map<int64_t, ViewPose> unmirrored;
    for (const auto& [instant, vp] : poses[c]) {
      BoardDetection det = views.views[vp.view];
      for (Eigen::Vector2d& p : det.image_points) p.x() = views.width - 1 - p.x();
      det.mirrored = !det.mirrored;
      ViewPose u = vp;
      if (EstimateBoardPose(flipped, board, det, &u.cam_from_board, &u.rms) && u.rms <= options.max_view_rms_px)
        unmirrored[instant] = u;
    }
    // Each other camera votes for the reading it agrees with (4x more consistently); a camera whose
    // picture is mirrored agrees with another mirrored one only as seen, so the majority decides.
    int for_mirror = 0, for_seen = 0, a = -1;
    for (int b = 0; b < N; ++b) {
      if (b == c) continue;
      const double as_seen = RelativePoseSpread(poses[b], poses[c]),
                   as_mirror = RelativePoseSpread(poses[b], unmirrored);
      if (std::isfinite(as_mirror) && as_mirror < 0.25 * as_seen) {
        ++for_mirror;
        if (a < 0) a = b;
      } else if (std::isfinite(as_seen) && as_seen < 0.25 * as_mirror) {
        ++for_seen;
      }
    }
    if (for_mirror > for_seen) {
      if (all_mirrored)
        throw Error("board rig: camera \"" + cameras[c].name + "\" sees the board mirrored in all its " +
                    std::to_string(n) + " views and agrees with camera \"" + cameras[a].name +
                    "\" only as a mirrored picture: its driver flips the image; turn that off (V4L2: v4l2-ctl -d "
                    "/dev/videoN -c horizontal_flip=0) and record again, or add \"mirrored\": true to its entry in "
                    "the --intrinsics rig");
      throw Error("board rig: camera \"" + cameras[c].name + "\" sees the board directly in all its " +
                  std::to_string(n) + " views but agrees with camera \"" + cameras[a].name +
                  "\" only as a mirrored picture seen from behind the board: its images are mirrored (flipped by "
                  "its driver, or its video flipped by hand); give the original video (a camera behind the board "
                  "is found in the mirrored image by itself), turn the driver's flip off (V4L2: v4l2-ctl -d "
                  "/dev/videoN -c horizontal_flip=0), or add \"mirrored\": true to its entry in the --intrinsics "
                  "rig");
    }
  }
}

// Stage 3: pairwise relative poses from common instants, chained along the view graph's tree.
// Throws naming a camera the tree does not reach.
void ChainCameraPoses(const BoardRigOptions& options,
                      const std::vector<BoardRigCamera>& cameras,
                      const ViewPoses& poses,
                      BundleProblem* bp,
                      BoardRigResult* result,
                      int* root) {
  const int N = static_cast<int>(cameras.size());
  std::vector<RelativePose> edges;
  for (int a = 0; a < N; ++a)
    for (int b = a + 1; b < N; ++b) {
      std::vector<Pose> candidates;
      for (const auto& [instant, va] : poses[a]) {
        const auto vb = poses[b].find(instant);
        if (vb == poses[b].end()) continue;
        candidates.push_back(vb->second.cam_from_board * va.cam_from_board.Inverse());
      }
      if (static_cast<int>(candidates.size()) < options.min_pair_instants) continue;
      RelativePose e;
      e.a = a;
      e.b = b;
      e.b_from_a = CentralPose(candidates);
      e.inliers = static_cast<int>(candidates.size());
      edges.push_back(e);
    }
  const ViewGraphTree tree = BestConnectedTree(N, edges);
  for (int c = 0; c < N; ++c)
    if (std::find(tree.order.begin(), tree.order.end(), c) == tree.order.end())
      throw Error("board rig: camera \"" + cameras[c].name +
                  "\" never sees the board at the same instant as the other "
                  "cameras (at least " +
                  std::to_string(options.min_pair_instants) +
                  " shared views are needed); check the frame synchronisation");
  bp->cameras[tree.root].cam_from_world = Pose::Identity();
  for (size_t k = 1; k < tree.order.size(); ++k) {
    const int c = tree.order[k], p = tree.parent[c];
    const RelativePose& e = edges[tree.edge[c]];
    const Pose c_from_p = e.a == p ? e.b_from_a : e.b_from_a.Inverse();
    bp->cameras[c].cam_from_world = c_from_p * bp->cameras[p].cam_from_world;
    result->tree.emplace_back(p, c);
  }
  *root = tree.root;
}

// Per observation: the detected pixel, the corner's image velocity and its time-shift group (-1: the
// root camera's, held at 0).
struct CornerTiming {
  std::vector<Eigen::Vector2d> detected, velocity;
  std::vector<int> group;
  int num_groups = 0;  // the last group's index
};

// Stage 4: a board object per instant (its pose from the camera with the smallest PnP error) and an
// observation per corner. Returns the object of every instant.
std::map<int64_t, int> AddBoardObservations(const BoardRigOptions& options,
                                            const BoardSpec& board,
                                            const std::vector<BoardRigCamera>& cameras,
                                            const ViewPoses& poses,
                                            const std::vector<CornerVelocities>& velocities,
                                            int root,
                                            BundleProblem* bp,
                                            CornerTiming* timing) {
  const int N = static_cast<int>(cameras.size());
  std::map<int64_t, int> object_of;
  for (int c = 0; c < N; ++c)
    for (const auto& [instant, vp] : poses[c]) {
      if (object_of.count(instant)) continue;
      object_of[instant] = static_cast<int>(bp->objects.size());
      bp->objects.push_back(bp->cameras[c].cam_from_world.Inverse() * vp.cam_from_board);
    }
  std::vector<double> best_rms(bp->objects.size(), std::numeric_limits<double>::infinity());
  for (int c = 0; c < N; ++c)
    for (const auto& [instant, vp] : poses[c]) {
      const int o = object_of[instant];
      if (vp.rms < best_rms[o]) {
        best_rms[o] = vp.rms;
        bp->objects[o] = bp->cameras[c].cam_from_world.Inverse() * vp.cam_from_board;
      }
    }
  for (int c = 0; c < N; ++c) {
    if (options.time_shift == BoardRigOptions::TimeShift::kPerCamera) timing->num_groups = c;
    for (const auto& [instant, vp] : poses[c]) {
      const BoardDetection& det = cameras[c].views.views[vp.view];
      if (options.time_shift == BoardRigOptions::TimeShift::kPerView) ++timing->num_groups;
      for (size_t i = 0; i < det.ids.size(); ++i) {
        BundleProblem::Observation o;
        o.camera = c;
        o.object = object_of[instant];
        o.local = board.CornerOnFace(det.ids[i], det.mirrored);
        o.pixel = det.image_points[i];
        bp->observations.push_back(o);
        timing->detected.push_back(o.pixel);
        timing->velocity.push_back(velocities[c].velocity[vp.view][i]);
        timing->group.push_back(c == root ? -1 : timing->num_groups);
      }
    }
  }
  return object_of;
}

// Stage 5 (optional): time shifts estimated from the residuals and the corners' image velocity, the
// corners corrected and the problem solved again, until no shift changes. Returns each observation's
// shift (instants).
std::vector<double> EstimateTimeShifts(const BoardRigOptions& options,
                                       const BundleOptions& ba,
                                       const CornerTiming& timing,
                                       BundleProblem* bp,
                                       BoardRigResult* result) {
  std::vector<double> shift_of_observation(bp->observations.size(), 0.0);
  const int rounds = options.time_shift == BoardRigOptions::TimeShift::kNone ? 0 : options.time_shift_rounds;
  const double lambda = std::pow(options.time_shift_noise_px / options.time_shift_sigma, 2);
  for (int round = 0; round < rounds; ++round) {
    result->time_shift_rounds = round + 1;
    // Residuals of the detected (uncorrected) corners: detected - projected = dt v.
    std::vector<TimeShiftFit> fits(timing.num_groups + 1);
    for (size_t k = 0; k < bp->observations.size(); ++k) {
      const auto& o = bp->observations[k];
      if (!o.inlier || timing.group[k] < 0) continue;
      Eigen::Vector2d projected;
      if (!Project(bp->cameras[o.camera], bp->objects[o.object] * o.local, &projected)) continue;
      fits[timing.group[k]].Add(timing.detected[k] - projected, timing.velocity[k]);
    }
    double change = 0.0;
    for (size_t k = 0; k < bp->observations.size(); ++k) {
      const double shift = timing.group[k] < 0 ? 0.0 : fits[timing.group[k]].Shift(lambda, options.max_time_shift);
      change = std::max(change, std::abs(shift - shift_of_observation[k]));
      shift_of_observation[k] = shift;
      bp->observations[k].pixel = timing.detected[k] - shift * timing.velocity[k];
    }
    if (change <= options.time_shift_tolerance) break;
    ClassifyObservations(std::max(options.outlier_px, 4.0 * InlierRms(*bp)), bp);
    result->bundle = SolveBundle(ba, bp);
    if (!result->bundle.usable) throw Error("board rig: bundle adjustment failed (" + result->bundle.message + ")");
  }
  return shift_of_observation;
}

// The rig and the figures per camera: corners, RMS, time shifts. Throws for a non-finite solution.
void BoardRigResults(const std::vector<BoardRigCamera>& cameras,
                     const BundleProblem& bp,
                     const std::map<int64_t, int>& object_of,
                     const std::vector<double>& shift_of_observation,
                     bool with_shifts,
                     BoardRigResult* result) {
  const int N = static_cast<int>(cameras.size());
  for (int c = 0; c < N; ++c) {
    const auto& pose = bp.cameras[c].cam_from_world;
    if (!bp.cameras[c].intrinsics.Params().allFinite() || !pose.translation.allFinite() ||
        !pose.rotation.coeffs().allFinite())
      throw Error("board rig: camera \"" + cameras[c].name + "\" has a non-finite solution");
  }
  result->rig.cameras = bp.cameras;
  const std::vector<double> errors = ReprojectionErrors(bp);
  if (with_shifts) {
    // Per camera and view (one shift per view: its first observation's).
    std::map<std::pair<int, int>, double> shift_of_view;
    for (size_t k = 0; k < bp.observations.size(); ++k)
      shift_of_view.emplace(std::make_pair(bp.observations[k].camera, bp.observations[k].object),
                            shift_of_observation[k]);
    std::vector<int64_t> instant_of_object(bp.objects.size());
    for (const auto& [instant, o] : object_of) instant_of_object[o] = instant;
    for (const auto& [key, shift] : shift_of_view)
      result->cameras[key.first].time_shifts.emplace_back(instant_of_object[key.second], shift);
  }
  std::vector<double> sum(N, 0.0), sum_shift(N, 0.0);
  for (size_t k = 0; k < errors.size(); ++k) {
    const auto& o = bp.observations[k];
    if (!o.inlier) continue;
    ++result->cameras[o.camera].corners;
    sum[o.camera] += errors[k] * errors[k];
    sum_shift[o.camera] += shift_of_observation[k] * shift_of_observation[k];
  }
  for (int c = 0; c < N; ++c)
    if (result->cameras[c].corners) {
      result->cameras[c].rms_px = std::sqrt(sum[c] / result->cameras[c].corners);
      result->cameras[c].rms_time_shift = std::sqrt(sum_shift[c] / result->cameras[c].corners);
    }
  result->rms_px = InlierRms(bp);
}

}  // namespace

BoardRigResult CalibrateBoardRig(const BoardRigOptions& options,
                                 const BoardSpec& board,
                                 const std::vector<BoardRigCamera>& cameras) {
  CheckOptions(options);
  CheckOptions(board);
  const int N = static_cast<int>(cameras.size());
  if (N < 2) throw Error("board rig: at least two cameras are needed, got " + std::to_string(N));
  BoardRigResult result;
  BundleProblem bp;
  ViewPoses poses(N);
  std::vector<CornerVelocities> velocities(N);
  result.intrinsics = CameraIntrinsicsOf(options, board, cameras);
  for (int c = 0; c < N; ++c) {
    Camera cam;
    cam.name = cameras[c].name;
    cam.intrinsics = result.intrinsics[c].intrinsics;
    bp.cameras.push_back(cam);
    BoardRigCameraStats st;
    st.name = cam.name;
    st.intrinsics_rms_px = result.intrinsics[c].rms_px;
    velocities[c] = EstimateCornerVelocities(cameras[c].views, cameras[c].instant_of_frame);
    poses[c] = BoardPosesOf(options, board, cameras[c], cam.intrinsics, velocities[c], &st);
    result.cameras.push_back(st);
  }
  CheckMirroredCameras(options, board, cameras, result.intrinsics, poses);
  int root = 0;
  ChainCameraPoses(options, cameras, poses, &bp, &result, &root);
  CornerTiming timing;
  const std::map<int64_t, int> object_of =
      AddBoardObservations(options, board, cameras, poses, velocities, root, &bp, &timing);
  result.board_poses = static_cast<int>(bp.objects.size());
  result.initial_rms_px = InlierRms(bp);

  BundleOptions ba;
  ba.loss_scale_px = options.loss_scale_px;
  ba.fixed_poses = {root};
  ba.scale_camera = -1;
  ba.refine_focal = ba.refine_distortion = options.refine_intrinsics;
  ba.refine_principal_point = options.refine_intrinsics && options.refine_principal_point;
  ba.num_threads = options.num_threads;
  SolveBundle(ba, &bp);
  ClassifyObservations(std::max(options.outlier_px, 4.0 * InlierRms(bp)), &bp);
  result.bundle = SolveBundle(ba, &bp);
  if (!result.bundle.usable) throw Error("board rig: bundle adjustment failed (" + result.bundle.message + ")");
  const std::vector<double> shifts = EstimateTimeShifts(options, ba, timing, &bp, &result);
  BoardRigResults(cameras,
                  bp,
                  object_of,
                  shifts,
                  options.time_shift != BoardRigOptions::TimeShift::kNone && options.time_shift_rounds > 0,
                  &result);
  if (options.covariance) {  // the calibration's own uncertainty into the rig (bundle_covariance.h)
    result.covariance = ComputeBundleCovariance(ba, bp);
    AttachCalibrationCovariance(result.covariance, &result.rig);
  }
  return result;
}

}  // namespace glint::calibration
