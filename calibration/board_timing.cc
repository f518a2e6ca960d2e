#include "calibration/board_timing.h"

#include <algorithm>
#include <map>

#include "core/error.h"
#include "geometry/statistics.h"

namespace glint::calibration {
namespace {

int64_t InstantOf(const std::vector<int64_t>& instant_of_frame, int64_t frame) {
  if (instant_of_frame.empty()) return frame;
  GLINT_CHECK(frame >= 0 && frame < static_cast<int64_t>(instant_of_frame.size()));
  return instant_of_frame[frame];
}

// The corner `id` of `det`, or nullptr.
const Eigen::Vector2d* Corner(const BoardDetection& det, int id) {
  for (size_t i = 0; i < det.ids.size(); ++i)
    if (det.ids[i] == id) return &det.image_points[i];
  return nullptr;
}

}  // namespace

CornerVelocities EstimateCornerVelocities(const BoardViews& views, const std::vector<int64_t>& instant_of_frame) {
  std::map<int64_t, int> view_of_frame;
  for (int v = 0; v < static_cast<int>(views.views.size()); ++v) view_of_frame[views.views[v].frame] = v;
  const auto neighbour = [&](int64_t frame) -> const BoardDetection* {
    if (!instant_of_frame.empty() && (frame < 0 || frame >= static_cast<int64_t>(instant_of_frame.size())))
      return nullptr;
    const auto it = view_of_frame.find(frame);
    return it == view_of_frame.end() ? nullptr : &views.views[it->second];
  };
  CornerVelocities out;
  for (const BoardDetection& det : views.views) {
    const int64_t t = InstantOf(instant_of_frame, det.frame);
    const BoardDetection* prev = neighbour(det.frame - 1);
    const BoardDetection* next = neighbour(det.frame + 1);
    const double t_prev = prev ? static_cast<double>(InstantOf(instant_of_frame, prev->frame)) : 0.0;
    const double t_next = next ? static_cast<double>(InstantOf(instant_of_frame, next->frame)) : 0.0;
    std::vector<Eigen::Vector2d> velocity(det.ids.size(), Eigen::Vector2d::Zero());
    std::vector<double> speeds;
    for (size_t i = 0; i < det.ids.size(); ++i) {
      const Eigen::Vector2d* a = prev ? Corner(*prev, det.ids[i]) : nullptr;
      const Eigen::Vector2d* b = next ? Corner(*next, det.ids[i]) : nullptr;
      if (a && b && t_next > t_prev) {
        velocity[i] = (*b - *a) / (t_next - t_prev);
      } else if (a && t > t_prev) {
        velocity[i] = (det.image_points[i] - *a) / (static_cast<double>(t) - t_prev);
      } else if (b && t_next > t) {
        velocity[i] = (*b - det.image_points[i]) / (t_next - static_cast<double>(t));
      } else {
        continue;
      }
      speeds.push_back(velocity[i].norm());
    }
    double speed = -1.0;
    if (!speeds.empty()) speed = geometry::Median(speeds);
    out.velocity.push_back(std::move(velocity));
    out.speed.push_back(speed);
  }
  return out;
}

double TimeShiftFit::Shift(double lambda, double max_shift) const {
  if (!(vv + lambda > 0.0)) return 0.0;
  return std::clamp(rv / (vv + lambda), -max_shift, max_shift);
}

}  // namespace glint::calibration
