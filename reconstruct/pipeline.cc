#include "reconstruct/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "core/camera.h"
#include "core/error.h"

namespace glint::reconstruct {

std::string ReconstructionOptions::Check() const {
  std::ostringstream os;
  const std::string c = correspondence.Check();
  if (!c.empty()) os << "correspondence: " << c;
  const std::string t = tracker.Check();
  if (!t.empty()) os << "tracker: " << t;
  const std::string a = time_alignment.Check();
  if (!a.empty()) os << "time_alignment: " << a;
  if (min_track_frames < 1) os << "min_track_frames must be >= 1 (got " << min_track_frames << "); ";
  return os.str();
}

std::string PipelineOptions::Check() const {
  std::ostringstream os;
  const std::string b = blobs.Check();
  if (!b.empty()) os << "blobs: " << b;
  os << ReconstructionOptions::Check();
  if (!(rate_hz >= 0.0)) os << "rate_hz must be >= 0 (got " << rate_hz << "); ";
  const std::string k = camera_check.Check();
  if (!k.empty()) os << "camera_check: " << k;
  const std::string j = track_join.Check();
  if (!j.empty()) os << "track_join: " << j;
  return os.str();
}

namespace {
const PipelineOptions& Checked(const PipelineOptions& options) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("reconstruction options: " + why);
  return options;
}
}  // namespace

SequenceReconstructor::SequenceReconstructor(const PipelineOptions& options, const Rig& rig)
    : options_(Checked(options)),
      aligner_(options.time_alignment, rig),
      reconstructor_(options.correspondence, rig),
      tracker_(options.tracker),
      check_(options.camera_check, reconstructor_.rig()),
      excluded_(rig.NumCameras(), 0) {
  cameras_.resize(rig.NumCameras());
  for (int c = 0; c < rig.NumCameras(); ++c) cameras_[c].name = rig.cameras[c].name;
  // One huge page's worth from the start (about 600 frames of 50 markers), doubling after.
  stored_.reserve(HugePageAllocator<Stored>::kHugePage / sizeof(Stored));
}

void SequenceReconstructor::ExcludeCamera(int camera, const std::string& message) {
  GLINT_CHECK(camera >= 0 && camera < static_cast<int>(excluded_.size()));
  if (excluded_[camera]) return;
  excluded_[camera] = 1;
  exclusions_.push_back(message);
}

std::vector<CameraVerdict> SequenceReconstructor::CameraVerdicts() const {
  return check_decided_ ? verdicts_ : check_.Judge(excluded_);
}

const FrameResult& SequenceReconstructor::Push(const FrameSet& seen) {
  const Rig& rig = reconstructor_.rig();
  const FrameSet& input = aligner_.Align(seen);
  // Excluded cameras: the frame without their blobs.
  FrameSet masked;
  const bool any_excluded = !exclusions_.empty();
  if (any_excluded) {
    masked = input;
    for (size_t c = 0; c < masked.cameras.size() && c < excluded_.size(); ++c)
      if (excluded_[c]) {
        masked.cameras[c].present = false;
        masked.cameras[c].blobs.blobs.clear();
      }
  }
  const FrameSet& frame = any_excluded ? masked : input;
  std::vector<Eigen::Vector3d>& predicted = predicted_;
  predicted.clear();
  if (options_.use_prediction) tracker_.Predict(&predicted);
  reconstructor_.Reconstruct(frame, predicted, &last_.stats, &last_.markers);
  if (options_.camera_check.enabled && !check_decided_) {
    check_.Add(frame, last_.markers, excluded_);
    if (check_.Complete()) {
      check_decided_ = true;
      verdicts_ = check_.Judge(excluded_);
      for (const CameraVerdict& v : verdicts_) {
        if (v.excluded)
          ExcludeCamera(v.camera, v.message);
        else if (v.wrong)
          check_warnings_.push_back(v.message);
      }
    }
  }
  std::vector<Eigen::Vector3d>& positions = positions_;
  positions.clear();
  for (const Marker3D& m : last_.markers) positions.push_back(m.position);
  tracker_.Update(positions, &last_.ids);
  ghosts_ += last_.stats.ghosts_rejected;
  for (size_t k = 0; k < last_.markers.size(); ++k) {
    const Marker3D& m = last_.markers[k];
    Stored s;
    s.id = last_.ids[k];
    s.position = m.position;
    s.covariance = PositionCovariance::From(m.covariance);
    s.residual_m = static_cast<float>(m.residual_m);
    s.residual_px = static_cast<float>(m.residual_px);
    s.camera_mask = static_cast<uint8_t>(m.camera_mask & 0x7f);  // C3D: the first 7 cameras
    s.two_view = m.NumViews() == 2;
    stored_.push_back(s);
    // The refinement's errors at this position when the marker carries them, else projected here.
    const bool have_errors = m.errors_px.size() == m.observations.size();
    for (size_t v = 0; v < m.observations.size(); ++v) {
      const Observation& o = m.observations[v];
      double e = 0.0;
      if (have_errors) {
        e = m.errors_px[v];
      } else {
        Eigen::Vector2d uv;
        if (!Project(rig.cameras[o.camera], m.position, &uv)) continue;
        e = (uv - o.pixel).norm();
      }
      CameraSummary& cs = cameras_[o.camera];
      cs.mean_error_px += (e - cs.mean_error_px) / static_cast<double>(++cs.observations);
    }
  }
  for (size_t c = 0; c < input.cameras.size() && c < cameras_.size(); ++c) {
    if (!input.cameras[c].present) ++cameras_[c].frames_missing;
    cameras_[c].blobs += static_cast<int64_t>(input.cameras[c].blobs.blobs.size());
  }
  frame_end_.push_back(stored_.size());
  return last_;
}

Trajectories SequenceReconstructor::Finish(double rate_hz, PipelineSummary* summary) const {
  const size_t num_frames = frame_end_.size();
  std::vector<std::vector<TrackSample>> samples(num_frames);
  for (size_t f = 0; f < num_frames; ++f)
    for (size_t k = FrameBegin(f); k < frame_end_[f]; ++k) samples[f].push_back({stored_[k].id, stored_[k].position});
  TrackJoinStats joined;
  const std::vector<int> joined_id = JoinTracks(options_.track_join, samples, &joined);
  samples = {};
  std::map<int, int> count;
  for (const Stored& s : stored_) ++count[joined_id[s.id]];
  std::map<int, int> column;
  std::vector<std::string> labels;
  int dropped = 0;
  for (const auto& [id, n] : count) {
    if (n < options_.min_track_frames) {
      ++dropped;
      continue;
    }
    column[id] = static_cast<int>(labels.size());
    char name[32];
    std::snprintf(name, sizeof(name), "M%03d", static_cast<int>(labels.size()));
    labels.emplace_back(name);
  }
  Trajectories out(labels, static_cast<int>(num_frames), rate_hz);
  out.SetFirstFrame(1);
  int64_t measured = 0, two_view = 0;
  double sum_px = 0.0, sum_m = 0.0;
  for (size_t f = 0; f < num_frames; ++f) {
    for (size_t k = FrameBegin(f); k < frame_end_[f]; ++k) {
      const Stored& s = stored_[k];
      const auto it = column.find(joined_id[s.id]);
      if (it == column.end()) continue;
      Sample& sample = out.At(static_cast<int>(f), it->second);
      sample.position = s.position;
      sample.covariance = s.covariance;
      sample.residual = s.residual_m;
      sample.camera_mask = s.camera_mask;
      sample.provenance = Provenance::kMeasured;
      sample.method = 0;
      ++measured;
      two_view += s.two_view ? 1 : 0;
      sum_px += s.residual_px;
      sum_m += s.residual_m;
    }
  }
  if (summary) {
    summary->frames = static_cast<int>(num_frames);
    summary->cameras = reconstructor_.rig().NumCameras();
    summary->markers = static_cast<int>(labels.size());
    summary->tracks_dropped = dropped;
    summary->tracks_joined = joined.joins;
    summary->measured_samples = measured;
    summary->two_view_samples = two_view;
    summary->mean_residual_px = measured ? sum_px / static_cast<double>(measured) : 0.0;
    summary->mean_residual_m = measured ? sum_m / static_cast<double>(measured) : 0.0;
    summary->ghosts_rejected = ghosts_;
    summary->time_offsets = aligner_.active() ? aligner_.offsets() : std::vector<double>();
    summary->time_alignment = aligner_.stats();
    summary->per_camera = cameras_;
    const std::vector<CameraVerdict> verdicts = CameraVerdicts();
    for (size_t c = 0; c < cameras_.size(); ++c) {
      summary->per_camera[c].check = verdicts[c];
      summary->per_camera[c].check.excluded = excluded_[c] != 0;
    }
    summary->excluded = exclusions_;
    summary->warnings = check_warnings_;
    // A camera whose observations fit far worse than the others' is probably miscalibrated; one that
    // sees blobs but supports almost no marker is either miscalibrated or looking elsewhere.
    std::vector<double> errors;
    for (size_t k = 0; k < cameras_.size(); ++k)
      if (cameras_[k].observations > 0 && !excluded_[k]) errors.push_back(cameras_[k].mean_error_px);
    std::sort(errors.begin(), errors.end());
    const double median = errors.empty() ? 0.0 : errors[errors.size() / 2];
    for (size_t k = 0; k < cameras_.size(); ++k) {
      const CameraSummary& c = cameras_[k];
      if (excluded_[k]) continue;
      if (c.frames_missing > 0)
        summary->warnings.push_back("camera " + c.name + ": " + std::to_string(c.frames_missing) +
                                    " frames missing (reconstructed from the other cameras there)");
      if (c.observations > 0 && c.mean_error_px > std::max(3.0 * median, 0.5)) {
        std::ostringstream os;
        os << "camera " << c.name << ": mean reprojection error " << c.mean_error_px << " px against a median of "
           << median << " px; its calibration looks wrong";
        summary->warnings.push_back(os.str());
      }
      if (c.blobs > 100 && c.observations < c.blobs / 20)
        summary->warnings.push_back("camera " + c.name + ": only " + std::to_string(c.observations) + " of " +
                                    std::to_string(c.blobs) +
                                    " blobs match the other cameras; its calibration may be wrong");
    }
  }
  return out;
}

Trajectories ReconstructRecording(const PipelineOptions& options,
                                  const Rig& rig,
                                  const std::string& folder,
                                  PipelineSummary* summary,
                                  const Progress& progress) {
  Checked(options);
  if (rig.NumCameras() < 2) throw Error("reconstruction needs a rig of at least 2 cameras");
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<FrameSet> frames = capture::RecordingBlobs(options.blobs, rig, folder, nullptr, progress);
  const int num_frames = static_cast<int>(frames.size());
  double rate = options.rate_hz;
  if (rate <= 0.0) {
    const RecordingIndex rec = ReadRecordingIndex(folder);
    if (rec.has_timestamps) rate = capture::RecordingRateHz(rec, rig.cameras[0].name);
  }
  if (!(rate > 0.0)) rate = 120.0;
  const int64_t first = frames.empty() ? 0 : frames.front().cameras.front().frame_id;
  for (FrameSet& fs : frames) {
    fs.timestamp = fs.index / rate;
    for (CameraObservation& o : fs.cameras) o.timestamp = fs.timestamp;
  }
  const auto t1 = std::chrono::steady_clock::now();

  // First pass over the check window: which cameras are miscalibrated.
  std::vector<CameraVerdict> verdicts;
  if (options.camera_check.enabled) {
    SequenceReconstructor probe(options, rig);
    for (int f = 0; f < num_frames && !probe.CameraCheckComplete(); ++f) probe.Push(frames[f]);
    verdicts = probe.CameraVerdicts();
  }
  SequenceReconstructor seq(options, rig);
  for (const CameraVerdict& v : verdicts)
    if (v.excluded) seq.ExcludeCamera(v.camera, v.message);
  for (int f = 0; f < num_frames; ++f) {
    seq.Push(frames[f]);
    frames[f] = FrameSet();
    if (progress && (f % 50 == 49 || f + 1 == num_frames)) progress("reconstruct", f + 1, num_frames);
  }
  const auto t2 = std::chrono::steady_clock::now();
  PipelineSummary local;
  Trajectories out = seq.Finish(rate, &local);
  out.SetFirstFrame(static_cast<int>(first) + 1);
  for (const CameraVerdict& v : verdicts)
    if (v.excluded) local.per_camera[v.camera].check = v;  // the figures that excluded it
  local.detect_seconds = std::chrono::duration<double>(t1 - t0).count();
  local.reconstruct_seconds = std::chrono::duration<double>(t2 - t1).count();
  if (summary) *summary = std::move(local);
  return out;
}

}  // namespace glint::reconstruct
