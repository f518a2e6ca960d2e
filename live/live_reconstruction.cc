#include "live/live_reconstruction.h"

#include <cstdio>

#include "capture/camera_source.h"
#include "core/error.h"

namespace glint::live {
namespace {
const LiveReconstructionOptions& Checked(const LiveReconstructionOptions& options) {
  std::string why = options.reconstruction.Check();
  const std::string rb = options.rigid_body_options.Check();
  if (!rb.empty()) why += "rigid bodies: " + rb;
  if (!why.empty()) throw Error("live reconstruction options: " + why);
  return options;
}
}  // namespace

LiveReconstruction::LiveReconstruction(const LiveReconstructionOptions& options, const Rig& rig)
    : options_(Checked(options)),
      rig_(rig),
      aligner_(options.reconstruction.time_alignment, rig),
      reconstructor_(options.reconstruction.correspondence, rig),
      tracker_(options.reconstruction.tracker),
      filler_(options.fill),
      previous_pose_(options.rigid_bodies.size()),
      last_pose_(options.rigid_bodies.size()) {
  if (options.watch_cameras && rig.NumCameras() >= 3) {
    drift_.emplace(options.drift, rig);
    drift_status_.assign(rig.cameras.size(), reconstruct::DriftStatus::kLearning);
  }
}

std::vector<std::string> LiveReconstruction::TakeMessages() {
  return drift_ ? drift_->TakeMessages() : std::vector<std::string>();
}

const std::vector<reconstruct::CameraDriftState>& LiveReconstruction::watched() const {
  static const std::vector<reconstruct::CameraDriftState> kNone;
  return drift_ ? drift_->cameras() : kNone;
}

Rig LiveReconstruction::RefinedRig(std::vector<std::string>* refined) const {
  Rig out = rig_;
  if (refined) refined->clear();
  if (!drift_) return out;
  for (int c = 0; c < out.NumCameras(); ++c) {
    const reconstruct::CameraDriftState& s = drift_->cameras()[c];
    if (s.status != reconstruct::DriftStatus::kRecovered) continue;
    out.cameras[c].cam_from_world = drift_->rig().cameras[c].cam_from_world;
    if (!refined) continue;
    char line[160];
    std::snprintf(line,
                  sizeof line,
                  "%s (moved %.2f mm, turned %.3f deg)",
                  out.cameras[c].name.c_str(),
                  s.moved_mm,
                  s.turned_deg);
    refined->push_back(line);
  }
  return out;
}

// The set to reconstruct: without the cameras the monitor says moved.
const FrameSet& LiveReconstruction::WithoutMovedCameras(const FrameSet& set) {
  if (!drift_) return set;
  bool any = false;
  for (int c = 0; c < static_cast<int>(set.cameras.size()); ++c)
    any = any || (set.cameras[c].present && drift_->Excluded(c));
  if (!any) return set;
  without_moved_ = set;
  for (int c = 0; c < static_cast<int>(set.cameras.size()); ++c)
    if (drift_->Excluded(c)) without_moved_.cameras[c].present = false;
  return without_moved_;
}

// The monitor's turn; a camera whose pose was just re-estimated makes the reconstructor anew with it.
void LiveReconstruction::Watch(const FrameSet& set, const std::vector<reconstruct::Marker3D>& markers) {
  if (!drift_) return;
  drift_->Add(set, markers);
  bool reestimated = false;
  for (size_t c = 0; c < drift_status_.size(); ++c) {
    const reconstruct::DriftStatus now = drift_->cameras()[c].status;
    reestimated = reestimated || (now == reconstruct::DriftStatus::kRecovered && drift_status_[c] != now);
    drift_status_[c] = now;
  }
  if (reestimated) reconstructor_ = reconstruct::Reconstructor(options_.reconstruction.correspondence, drift_->rig());
}

LiveFrame LiveReconstruction::Process(const FrameSet& seen, LiveReconstructionTiming* timing) {
  const double t0 = capture::MonotonicNow();
  const FrameSet& set = aligner_.Align(seen);  // each camera's blobs at the set's instant
  std::vector<Eigen::Vector3d> seeds;
  if (options_.reconstruction.use_prediction) seeds = tracker_.Predict();
  const std::vector<reconstruct::Marker3D> markers = reconstructor_.Reconstruct(WithoutMovedCameras(set), seeds);
  Watch(set, markers);
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(markers.size());
  for (const reconstruct::Marker3D& m : markers) positions.push_back(m.position);
  const std::vector<int> ids = tracker_.Update(positions);
  const double t1 = capture::MonotonicNow();

  LiveFrame out;
  out.frame_index = set.index;
  out.timestamp = set.timestamp;
  out.cameras = set.NumPresent();
  out.markers.reserve(markers.size());
  for (size_t k = 0; k < markers.size(); ++k) {
    LiveMarker m;
    m.id = ids[k];
    m.position = markers[k].position;
    m.residual_m = static_cast<float>(markers[k].residual_m);
    m.cameras = markers[k].NumViews();
    m.camera_mask = markers[k].camera_mask;
    m.covariance = PositionCovariance::From(markers[k].covariance);
    out.markers.push_back(m);
  }
  held_.clear();
  for (const reconstruct::Track& t : tracker_.tracks()) held_.push_back(t.id);
  std::vector<LiveMarker> predicted;
  filler_.Push(out.markers, held_, &predicted);
  out.markers.insert(out.markers.end(), predicted.begin(), predicted.end());

  if (!options_.rigid_bodies.empty()) {
    std::vector<Eigen::Vector3d> points;
    points.reserve(out.markers.size());
    for (const LiveMarker& m : out.markers) points.push_back(m.position);
    for (size_t b = 0; b < options_.rigid_bodies.size(); ++b) {
      const auto& body = options_.rigid_bodies[b];
      LiveRigidBody rb;
      rb.id = static_cast<int>(b);
      rb.name = body.name;
      const auto pose = reconstruct::TrackRigidBody(options_.rigid_body_options, body, points, previous_pose_[b]);
      if (pose) {
        rb.tracked = true;
        rb.world_from_body = pose->world_from_body;
        rb.rms_m = static_cast<float>(pose->rms);
        rb.markers = pose->num_matched;
        previous_pose_[b] = pose->world_from_body;
        last_pose_[b] = pose->world_from_body;
      } else {
        rb.world_from_body = last_pose_[b];
        previous_pose_[b].reset();
      }
      out.bodies.push_back(rb);
    }
  }
  if (timing) {
    timing->reconstruction = t1 - t0;
    timing->fill = capture::MonotonicNow() - t1;
  }
  return out;
}

}  // namespace glint::live
