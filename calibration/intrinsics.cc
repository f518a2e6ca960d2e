#include "calibration/intrinsics.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>

#include "core/error.h"
#include "core/options.h"
#include "geometry/statistics.h"

namespace glint::calibration {
namespace {

// The view's corners in the board frame; on the face they were seen on with `faces`, else all on the
// front (z = 0: cv::calibrateCamera's planar initialisation; a view of the back face is a view of a
// plane like the front, only its board pose differs).
std::vector<cv::Point3f> ObjectPoints(const BoardSpec& board, const BoardDetection& view, bool faces) {
  std::vector<cv::Point3f> out;
  for (int id : view.ids) {
    const Eigen::Vector3d p = board.CornerOnFace(id, faces && view.mirrored);
    out.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  }
  return out;
}

std::vector<cv::Point2f> ImagePoints(const BoardDetection& view) {
  std::vector<cv::Point2f> out;
  for (const auto& p : view.image_points) out.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  return out;
}

Pose PoseFromRvecTvec(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  return Pose(QuaternionFromRotationVector(Eigen::Vector3d(rvec[0], rvec[1], rvec[2])),
              Eigen::Vector3d(tvec[0], tvec[1], tvec[2]));
}

}  // namespace

std::string IntrinsicsOptions::Check() const {
  if (reject_factor != 0.0 && !(reject_factor > 1.0))
    return std::string("intrinsics: reject_factor must be 0 (keep all views) or > 1");
  if (!(reject_floor_px >= 0.0)) return std::string("intrinsics: reject_floor_px must be >= 0");
  if (max_rejection_rounds < 0) return std::string("intrinsics: max_rejection_rounds must be >= 0");
  if (min_views < 1) return std::string("intrinsics: min_views must be >= 1");
  if (min_points_per_view < 4) return std::string("intrinsics: min_points_per_view must be >= 4");
  if (max_iterations < 1) return std::string("intrinsics: max_iterations must be >= 1");
  if (!(epsilon >= 0.0)) return std::string("intrinsics: epsilon must be >= 0");
  return {};
}

IntrinsicsResult CalibrateIntrinsics(const IntrinsicsOptions& options,
                                     const BoardSpec& board,
                                     const BoardViews& views) {
  CheckOptions(options);
  CheckOptions(board);
  const std::string who = "camera \"" + views.camera + "\"";
  if (views.width <= 0 || views.height <= 0) throw Error(who + ": image size unknown (no image read)");
  IntrinsicsResult result;
  std::vector<int> usable;
  for (int i = 0; i < static_cast<int>(views.views.size()); ++i) {
    const BoardDetection& v = views.views[i];
    GLINT_CHECK(v.ids.size() == v.image_points.size());
    ViewError e;
    e.source = v.source;
    e.frame = v.frame;
    e.points = static_cast<int>(v.ids.size());
    result.views.push_back(e);
    if (e.points >= options.min_points_per_view) usable.push_back(i);
  }
  result.cam_from_board.assign(views.views.size(), Pose::Identity());

  int flags = 0;
  if (options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  if (options.zero_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
  if (options.fix_principal_point) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
  const cv::Size size(views.width, views.height);

  std::vector<int> used = usable;
  cv::Mat K, D;
  for (int round = 0;; ++round) {
    if (static_cast<int>(used.size()) < options.min_views)
      throw Error(who + ": " + std::to_string(used.size()) + " usable board views (of " +
                  std::to_string(views.views.size()) + " detected, " + std::to_string(views.frames_read) +
                  " read), at least " + std::to_string(options.min_views) +
                  " are needed; film the board from more positions and angles");
    std::vector<std::vector<cv::Point3f>> object;
    std::vector<std::vector<cv::Point2f>> image;
    for (int i : used) {
      object.push_back(ObjectPoints(board, views.views[i], false));
      image.push_back(ImagePoints(views.views[i]));
    }
    // With CALIB_FIX_ASPECT_RATIO, calibrateCamera keeps the fx/fy ratio of the initial matrix. After a
    // rejection round the previous solution is the start (CALIB_USE_INTRINSIC_GUESS).
    int round_flags = flags;
    if (round == 0) {
      K = cv::Mat::eye(3, 3, CV_64F);
      D = cv::Mat::zeros(5, 1, CV_64F);
    } else {
      round_flags |= cv::CALIB_USE_INTRINSIC_GUESS;
    }
    std::vector<cv::Mat> rvecs, tvecs;
    cv::Mat std_intr, std_extr, per_view;
    double rms = 0.0;
    const cv::TermCriteria stop(
        cv::TermCriteria::COUNT + cv::TermCriteria::EPS, options.max_iterations, options.epsilon);
    try {
      rms =
          cv::calibrateCamera(object, image, size, K, D, rvecs, tvecs, std_intr, std_extr, per_view, round_flags, stop);
    } catch (const cv::Exception& e) {
      throw Error(who + ": cv::calibrateCamera failed (" + std::string(e.what()) + ")");
    }
    if (!std::isfinite(rms) || !cv::checkRange(K) || !cv::checkRange(D))
      throw Error(who +
                  ": calibration diverged (non-finite result); the views may be degenerate (all fronto-parallel?)");
    if (round == 0) result.rms_all_views_px = rms;
    result.rms_px = rms;
    for (auto& e : result.views) e.used = false;
    std::vector<double> errors;
    for (size_t k = 0; k < used.size(); ++k) {
      ViewError& e = result.views[used[k]];
      e.used = true;
      e.rms_px = per_view.at<double>(static_cast<int>(k));
      errors.push_back(e.rms_px);
      result.cam_from_board[used[k]] = PoseFromRvecTvec(rvecs[k], tvecs[k]);
    }
    if (options.reject_factor == 0.0 || round >= options.max_rejection_rounds) break;
    const double limit = std::max(options.reject_floor_px, options.reject_factor * geometry::Median(errors));
    std::vector<int> keep;
    for (size_t k = 0; k < used.size(); ++k)
      if (errors[k] <= limit) keep.push_back(used[k]);
    if (keep.size() == used.size() || static_cast<int>(keep.size()) < options.min_views) break;
    used = keep;
  }

  CameraIntrinsics& in = result.intrinsics;
  in.width = views.width;
  in.height = views.height;
  in.fx = K.at<double>(0, 0);
  in.fy = K.at<double>(1, 1);
  in.cx = K.at<double>(0, 2);
  in.cy = K.at<double>(1, 2);
  for (int k = 0; k < 5; ++k) in.dist[k] = D.at<double>(k);
  result.views_used = static_cast<int>(used.size());
  // Views not used in the calibration: their error under the final intrinsics, for the list.
  for (size_t i = 0; i < views.views.size(); ++i) {
    if (result.views[i].used || result.views[i].points < 4) continue;
    Pose pose;
    double rms = 0.0;
    if (EstimateBoardPose(in, board, views.views[i], &pose, &rms)) result.views[i].rms_px = rms;
  }
  return result;
}

bool EstimateBoardPose(const CameraIntrinsics& in,
                       const BoardSpec& board,
                       const BoardDetection& view,
                       Pose* cam_from_board,
                       double* rms_px) {
  if (view.ids.size() < 4) return false;
  const std::vector<cv::Point3f> object = ObjectPoints(board, view, true);
  const std::vector<cv::Point2f> image = ImagePoints(view);
  const cv::Matx33d K(in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
  const std::vector<double> D(in.dist.begin(), in.dist.end());
  cv::Vec3d rvec, tvec;
  bool ok = false;
  try {
    ok = cv::solvePnP(object, image, K, D, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE);
  } catch (const cv::Exception&) {
    return false;
  }
  if (!ok || !cv::checkRange(rvec) || !cv::checkRange(tvec) || tvec[2] <= 0) return false;
  std::vector<cv::Point2f> projected;
  cv::projectPoints(object, rvec, tvec, K, D, projected);
  double sum = 0.0;
  for (size_t k = 0; k < image.size(); ++k) {
    const cv::Point2f d = projected[k] - image[k];
    sum += d.x * d.x + d.y * d.y;
  }
  *cam_from_board = PoseFromRvecTvec(rvec, tvec);
  *rms_px = std::sqrt(sum / image.size());
  return true;
}

}  // namespace glint::calibration
