#include "reconstruct/time_alignment.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace glint::reconstruct {

std::string TimeAlignmentOptions::Check() const {
  std::ostringstream os;
  if (order != 1 && order != 2) os << "order must be 1 or 2 (got " << order << "); ";
  if (!(gate_px > 0.0)) os << "gate_px must be > 0 (got " << gate_px << "); ";
  if (!(ratio >= 1.0)) os << "ratio must be >= 1 (got " << ratio << "); ";
  return os.str();
}

std::vector<double> RigTimeOffsets(const Rig& rig) {
  std::vector<double> out(rig.cameras.size(), 0.0);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const auto it = rig.cameras[c].extra.find("time_offset_s");
    if (it == rig.cameras[c].extra.end()) continue;
    const char* text = it->second.c_str();
    char* end = nullptr;
    const double v = std::strtod(text, &end);
    while (end && (*end == ' ' || *end == '\n')) ++end;
    if (end == text || !end || *end != '\0' || !std::isfinite(v) || std::abs(v) >= 1.0)
      throw Error("rig camera \"" + rig.cameras[c].name + "\": \"time_offset_s\" is " + it->second +
                  "; expected the camera's exposure offset in seconds, a number below 1 in magnitude "
                  "(as glint calibrate wand --time-offsets writes it)");
    out[c] = v;
  }
  return out;
}

namespace {

const TimeAlignmentOptions& Checked(const TimeAlignmentOptions& options) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("time alignment options: " + why);
  return options;
}

// For each of `from`, the index of its nearest point in `to` when it is within gate and the second
// nearest is ratio times farther (else -1); *nearest_only without those two tests.
std::vector<int> NearestUnambiguous(const std::vector<Eigen::Vector2d>& from,
                                    const std::vector<Eigen::Vector2d>& to,
                                    const TimeAlignmentOptions& options,
                                    std::vector<int>* nearest_only) {
  std::vector<int> out(from.size(), -1);
  if (nearest_only) nearest_only->assign(from.size(), -1);
  for (size_t i = 0; i < from.size(); ++i) {
    double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
    int best = -1;
    for (size_t j = 0; j < to.size(); ++j) {
      const double d = (from[i] - to[j]).norm();
      if (d < d1) {
        d2 = d1;
        d1 = d;
        best = static_cast<int>(j);
      } else if (d < d2) {
        d2 = d;
      }
    }
    if (nearest_only) (*nearest_only)[i] = best;
    if (best >= 0 && d1 <= options.gate_px && d2 >= options.ratio * d1) out[i] = best;
  }
  return out;
}

// Lagrange weights at `target` of the nodes (distinct instants).
std::vector<double> LagrangeWeights(const std::vector<double>& nodes, double target) {
  std::vector<double> w(nodes.size(), 1.0);
  for (size_t i = 0; i < nodes.size(); ++i)
    for (size_t j = 0; j < nodes.size(); ++j)
      if (j != i) w[i] *= (target - nodes[j]) / (nodes[i] - nodes[j]);
  return w;
}

}  // namespace

TimeAligner::TimeAligner(const TimeAlignmentOptions& options, const Rig& rig)
    : options_(Checked(options)), offsets_(RigTimeOffsets(rig)), past_(rig.cameras.size()) {
  for (const double o : offsets_) active_ = active_ || (options_.enabled && o != 0.0);
}

void TimeAligner::AlignCamera(int64_t index, double timestamp, CameraObservation* camera) {
  const double offset = offsets_[camera->camera];
  std::vector<Past>& past = past_[camera->camera];
  Past now;
  now.index = index;
  now.timestamp = timestamp;
  for (const Blob2D& b : camera->blobs.blobs) now.blobs.emplace_back(b.x, b.y);
  now.previous.assign(now.blobs.size(), -1);
  // The frames before, consecutive and earlier in time.
  int usable = 0;
  for (const Past& p : past) {
    const Past& later = usable == 0 ? now : past[usable - 1];
    if (p.index != later.index - 1 || !(p.timestamp < later.timestamp)) break;
    ++usable;
  }
  if (usable > 0) {
    // Where each blob of the frame before should be now: moved on by its own last step where it has
    // one (constant velocity), so that the match is within the noise, not within the motion.
    std::vector<Eigen::Vector2d> predicted = past[0].blobs;
    if (usable >= 2) {
      const double step = (timestamp - past[0].timestamp) / (past[0].timestamp - past[1].timestamp);
      for (size_t p = 0; p < predicted.size(); ++p)
        if (past[0].previous[p] >= 0) predicted[p] += step * (past[0].blobs[p] - past[1].blobs[past[0].previous[p]]);
    }
    std::vector<int> back_nearest;
    const std::vector<int> forward = NearestUnambiguous(now.blobs, predicted, options_, nullptr);
    NearestUnambiguous(predicted, now.blobs, options_, &back_nearest);
    for (size_t b = 0; b < now.blobs.size(); ++b)
      if (forward[b] >= 0 && back_nearest[forward[b]] == static_cast<int>(b)) now.previous[b] = forward[b];
  }
  stats_.blobs += static_cast<int64_t>(now.blobs.size());
  for (size_t b = 0; b < now.blobs.size(); ++b) {
    if (now.previous[b] < 0) {
      ++stats_.unmatched;
      continue;
    }
    // The blob's track back through the camera's frames: this frame, the one before, and (order 2)
    // the one before that when the blob was matched there too.
    std::vector<double> nodes = {0.0, past[0].timestamp - timestamp};
    std::vector<Eigen::Vector2d> points = {now.blobs[b], past[0].blobs[now.previous[b]]};
    const int before = past[0].previous[now.previous[b]];
    if (options_.order >= 2 && usable >= 2 && before >= 0) {
      nodes.push_back(past[1].timestamp - timestamp);
      points.push_back(past[1].blobs[before]);
    }
    const std::vector<double> w = LagrangeWeights(nodes, -offset);
    Eigen::Vector2d at = Eigen::Vector2d::Zero();
    for (size_t i = 0; i < w.size(); ++i) at += w[i] * points[i];
    Blob2D& blob = camera->blobs.blobs[b];
    shift_sum_ += (at - now.blobs[b]).norm();
    ++stats_.moved;
    blob.x = at.x();
    blob.y = at.y();
  }
  stats_.mean_shift_px = stats_.moved > 0 ? shift_sum_ / static_cast<double>(stats_.moved) : 0.0;
  past.insert(past.begin(), std::move(now));
  if (static_cast<int>(past.size()) > options_.order) past.resize(options_.order);
}

const FrameSet& TimeAligner::Align(const FrameSet& set) {
  if (!active_) return set;
  aligned_ = set;
  for (CameraObservation& camera : aligned_.cameras) {
    if (!camera.present || camera.camera < 0 || camera.camera >= static_cast<int>(offsets_.size())) continue;
    if (offsets_[camera.camera] == 0.0) continue;
    AlignCamera(set.index, set.timestamp, &camera);
  }
  return aligned_;
}

}  // namespace glint::reconstruct
