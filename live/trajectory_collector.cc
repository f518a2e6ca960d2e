#include "live/trajectory_collector.h"

#include <cstdio>
#include <string>

namespace glint::live {

TrajectoryCollector::TrajectoryCollector(int min_track_frames, predict::FillMethod method)
    : min_track_frames_(min_track_frames), method_(method) {}

void TrajectoryCollector::Add(const LiveFrame& frame) {
  if (first_index_ >= 0 && frame.frame_index <= last_index_) return;
  if (first_index_ < 0) first_index_ = frame.frame_index;
  last_index_ = frame.frame_index;
  ++frames_added_;
  row_of_frame_.push_back(frame.frame_index - first_index_);
  begin_.push_back(records_.size());
  for (const LiveMarker& m : frame.markers) {
    Record r;
    r.id = m.id;
    r.residual_m = m.residual_m;
    r.position = m.position;
    r.covariance = m.covariance;
    r.camera_mask = static_cast<uint8_t>(m.camera_mask & 0x7f);  // C3D: the first 7 cameras
    r.predicted = m.predicted;
    records_.push_back(r);
    if (!m.predicted) ++measured_count_[m.id];
  }
}

Trajectories TrajectoryCollector::Finish(double rate_hz) const {
  std::map<int, int> column;
  std::vector<std::string> labels;
  for (const auto& [id, n] : measured_count_) {
    if (n < min_track_frames_) continue;
    column[id] = static_cast<int>(labels.size());
    char name[32];
    std::snprintf(name, sizeof(name), "M%03d", static_cast<int>(labels.size()));
    labels.emplace_back(name);
  }
  const int num_frames = first_index_ < 0 ? 0 : static_cast<int>(last_index_ - first_index_ + 1);
  Trajectories out(labels, num_frames, rate_hz);
  out.SetFirstFrame(first_index_ < 0 ? 1 : static_cast<int>(first_index_) + 1);
  for (size_t k = 0; k < begin_.size(); ++k) {
    const size_t end = k + 1 < begin_.size() ? begin_[k + 1] : records_.size();
    const int row = static_cast<int>(row_of_frame_[k]);
    for (size_t i = begin_[k]; i < end; ++i) {
      const Record& r = records_[i];
      const auto it = column.find(r.id);
      if (it == column.end()) continue;
      Sample& s = out.At(row, it->second);
      s.position = r.position;
      s.covariance = r.covariance;
      if (r.predicted) {
        s.residual = 0.0f;
        s.camera_mask = 0;
        s.provenance = Provenance::kPredicted;
        s.method = static_cast<uint8_t>(method_);
      } else {
        s.residual = r.residual_m;
        s.camera_mask = r.camera_mask;
        s.provenance = Provenance::kMeasured;
        s.method = 0;
      }
    }
  }
  return out;
}

}  // namespace glint::live
