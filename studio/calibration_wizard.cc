#include "studio/calibration_wizard.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "calibration/floor.h"
#include "capture/mirrored_cameras.h"
#include "core/error.h"
#include "core/recording.h"
#include "studio/protocol.h"

namespace glint::studio {
namespace {

using nlohmann::json;

constexpr size_t kMaxPending = 200000;  // camera frames waiting for the wizard thread, at most

double Finite(double v) { return std::isfinite(v) ? v : 0.0; }

const char* PhaseName(int phase) {
  static const char* const kNames[] = {"idle", "wand", "calibrating", "lframe", "board"};
  return kNames[phase];
}

json RigCamerasJson(const Rig& rig) {
  json cams = json::array();
  for (int c = 0; c < rig.NumCameras(); ++c) cams.push_back(json::parse(CameraViewJson(rig.cameras[c], c)));
  return cams;
}

// The figures `glint calibrate wand` prints, for the page.
json CalibrationJson(const calibration::RigCalibration& r, size_t frames) {
  json cams = json::array();
  for (int c = 0; c < r.rig.NumCameras(); ++c) {
    const calibration::CameraStats& s = r.wand.cameras[c];
    const Eigen::Vector3d p = r.rig.cameras[c].CentreInWorld();
    cams.push_back({{"name", s.name},
                    {"samples", s.samples},
                    {"rejected", s.rejected},
                    {"coverage", Finite(s.grid.Coverage())},
                    {"rms_px", Finite(s.rms_px)},
                    {"fx", Finite(r.rig.cameras[c].intrinsics.fx)},
                    {"centre", {Finite(p.x()), Finite(p.y()), Finite(p.z())}}});
  }
  return {{"frames", frames},
          {"rms_px", Finite(r.wand.rms_px)},
          {"scale", calibration::ScaleSourceName(r.scale)},
          {"seconds", Finite(r.wand.seconds)},
          {"wand_samples", r.wand.wand_samples},  // three-marker frames triangulated (the saved wand path's)
          {"wand_check_samples", r.wand_check_samples},
          {"wand_check_mean_mm", Finite(r.wand_check_mean_mm)},
          {"wand_check_std_mm", Finite(r.wand_check_std_mm)},
          {"cameras", cams},
          {"rig", RigCamerasJson(r.rig)}};
}

// The figures `glint calibrate board` prints, the cameras left out with why, for the page.
json BoardResultJson(const calibration::BoardSessionResult& r, const std::string& board, double seconds) {
  json cams = json::array(), failed = json::array();
  int frames = 0;
  for (size_t i = 0; i < r.board.cameras.size(); ++i) {
    const calibration::BoardRigCameraStats& s = r.board.cameras[i];
    const calibration::BoardSessionCamera& d = r.cameras[r.calibrated[i]];
    const Eigen::Vector3d p = r.board.rig.cameras[i].CentreInWorld();
    cams.push_back({{"name", s.name},
                    {"frames", d.frames_read},
                    {"found", d.views},
                    {"mirrored", d.mirrored_views},
                    {"coverage", Finite(d.coverage.Coverage())},
                    {"views", s.views},
                    {"corners", s.corners},
                    {"rms_px", Finite(s.rms_px)},
                    {"alone_rms_px", Finite(s.intrinsics_rms_px)},
                    {"fx", Finite(r.board.rig.cameras[i].intrinsics.fx)},
                    {"centre", {Finite(p.x()), Finite(p.y()), Finite(p.z())}}});
  }
  for (const calibration::BoardSessionCamera& d : r.cameras) {
    frames = std::max(frames, d.frames_read);
    if (!d.error.empty()) failed.push_back({{"name", d.name}, {"found", d.views}, {"error", d.error}});
  }
  return {{"board", board},
          {"frames", frames},
          {"board_poses", r.board.board_poses},
          {"rms_px", Finite(r.board.rms_px)},
          {"initial_rms_px", Finite(r.board.initial_rms_px)},
          {"seconds", Finite(seconds)},
          {"world", r.board.rig.cameras.empty() ? "" : r.board.rig.cameras[r.root].name},
          {"cameras", cams},
          {"failed", failed},
          {"rig", RigCamerasJson(r.board.rig)}};
}

}  // namespace

std::string WizardOptions::Check() const {
  if (std::string why = calibration.Check(); !why.empty()) return "wizard: " + why;
  if (enough_samples < calibration.wand.min_samples_per_camera)
    return "wizard.enough_samples: expected at least calibration.wand.min_samples_per_camera";
  if (!(enough_coverage > 0.0 && enough_coverage <= 1.0)) return "wizard.enough_coverage: expected (0, 1]";
  if (max_frames < 10 || max_frames > 1000000) return "wizard.max_frames: expected 10..1000000";
  if (lframe_frames < 1 || lframe_frames > 10000) return "wizard.lframe_frames: expected 1..10000";
  if (!(poll_s >= 0.01 && poll_s <= 10.0)) return "wizard.poll_s: expected 0.01..10 s";
  if (nice < 0 || nice > 19) return "wizard.nice: expected 0..19";
  if (std::string why = board.Check(); !why.empty()) return "wizard.board: " + why;
  return {};
}

CalibrationWizard::CalibrationWizard(const WizardOptions& options, const Rig& rig, Publish publish)
    : options_(options), rig_(rig), mirrored_(capture::MirroredCameras(rig)), publish_(std::move(publish)) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("calibration wizard: " + why);
  wand_ = calibration::GlintWand();
  samples_.assign(rig.NumCameras(), 0);
  grids_ = calibration::WandCoverage(options_.calibration.wand, rig_, {});
  thread_ = std::thread([this] { Loop(); });
}

CalibrationWizard::~CalibrationWizard() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void CalibrationWizard::Tap(const capture::Frame& frame, const BlobList& blobs) {
  if (!taking_.load(std::memory_order_relaxed)) return;
  if (frame.camera < 0 || frame.camera >= rig_.NumCameras()) return;
  std::lock_guard<std::mutex> lock(pending_mutex_);
  if (pending_.size() >= kMaxPending) return;
  pending_.push_back(
      {run_.load(std::memory_order_relaxed), frame.frame_id, frame.camera, frame.device_timestamp, blobs});
}

void CalibrationWizard::NewRun() { ++run_; }

std::string CalibrationWizard::RecordWand(const calibration::WandSpec& wand) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (BusyLocked()) throw Error("wizard: a calibration is running; wait for it");
  wand_ = wand;
  wand_take_ = true;
  ++take_;
  frames_.clear();
  samples_.assign(rig_.NumCameras(), 0);
  grids_ = calibration::WandCoverage(options_.calibration.wand, rig_, {});
  error_.clear();
  phase_ = Phase::kWand;
  taking_ = true;
  wake_.notify_all();
  return "recording a wand take: wave the wand through every camera's view until each shows enough";
}

std::string CalibrationWizard::StopWand() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (phase_ != Phase::kWand) throw Error("wizard: no wand take is recording");
  taking_ = false;
  phase_ = Phase::kIdle;
  wake_.notify_all();
  return "wand take stopped";
}

std::string CalibrationWizard::Calibrate(double focal_px) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (BusyLocked()) throw Error("wizard: a calibration is running already");
  if (frames_.empty() || !wand_take_) throw Error("wizard: no wand take to calibrate from; record one first");
  taking_ = false;
  phase_ = Phase::kIdle;
  calibrate_focal_ = focal_px;
  wake_.notify_all();
  char text[160];
  std::snprintf(text, sizeof(text), "calibrating from %zu frames of the wand take", frames_.size());
  return std::string(text) + (focal_px > 0.0
                                  ? " (nominal focal length " + std::to_string(std::lround(focal_px)) + " px)"
                                  : " (the rig's intrinsics as the starting guess)");
}

std::string CalibrationWizard::RecordLFrame(int frames) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (BusyLocked()) throw Error("wizard: a calibration is running; wait for it");
  ++take_;
  wand_take_ = false;
  frames_.clear();
  lframe_target_ = frames > 0 ? frames : options_.lframe_frames;
  error_.clear();
  phase_ = Phase::kLFrame;
  taking_ = true;
  wake_.notify_all();
  return "recording the L-frame for " + std::to_string(lframe_target_) +
         " frames (keep it still, the wand out of view)";
}

Rig CalibrationWizard::Result() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!board_failed_.empty())
    throw Error("wizard: the board calibration left out " + board_failed_ +
                "; nothing saved (record a board take that every camera sees well, and calibrate again)");
  if (!calibrated_ && !floored_ && !board_rig_)
    throw Error("wizard: nothing calibrated yet (calibrate from a wand take or a board take first)");
  Rig rig = floored_ ? *floored_ : calibrated_ ? calibrated_->rig : *board_rig_;
  for (int c = 0; c < rig.NumCameras(); ++c) {
    auto& extra = rig.cameras[c].extra;
    extra["calibrated"] = "true";
    if (!calibrated_) continue;
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.6f", Finite(calibrated_->wand.cameras[c].rms_px));
    extra["wand_rms_px"] = buf;
    extra["scale"] = json(calibration::ScaleSourceName(calibrated_->scale)).dump();
    if (calibrated_->scale == calibration::ScaleSource::kArbitrary)
      extra["scale_unit"] = json(calibrated_->scale_unit).dump();
  }
  return rig;
}

std::optional<Trajectories> CalibrationWizard::WandPath() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (floored_) return floored_path_;
  if (calibrated_) return calibrated_->wand_path;
  return std::nullopt;
}

void CalibrationWizard::SetRigWandPath(const Trajectories& path) {
  std::lock_guard<std::mutex> lock(mutex_);
  rig_path_ = path;
}

void CalibrationWizard::Drain() {
  std::vector<Pending> batch;
  {
    std::lock_guard<std::mutex> lock(pending_mutex_);
    batch.swap(pending_);
  }
  if (phase_ != Phase::kWand && phase_ != Phase::kLFrame) return;
  for (Pending& p : batch) {
    const auto key = std::make_pair(p.run, p.frame_id);
    auto it = frames_.find(key);
    if (it == frames_.end()) {
      if (static_cast<int64_t>(frames_.size()) >= options_.max_frames) continue;
      FrameSet fs;
      fs.cameras.resize(rig_.NumCameras());
      for (int c = 0; c < rig_.NumCameras(); ++c) fs.cameras[c].camera = c;
      it = frames_.emplace(key, std::move(fs)).first;
    }
    CameraObservation& o = it->second.cameras[p.camera];
    o.present = true;
    o.frame_id = p.frame_id;
    o.timestamp = p.timestamp;
    // The tap hands over blobs as the camera delivered them; the take's agree with the rig (as the
    // live pipeline's and a recording's do: capture/mirrored_cameras.h).
    if (mirrored_[p.camera]) capture::UnmirrorBlobs(rig_.cameras[p.camera].intrinsics.width, &p.blobs);
    o.blobs = std::move(p.blobs);
  }
}

std::vector<FrameSet> CalibrationWizard::TakeFrames() const {
  std::vector<FrameSet> out;
  out.reserve(frames_.size());
  for (const auto& [key, fs] : frames_) {
    out.push_back(fs);
    out.back().index = static_cast<int64_t>(out.size()) - 1;
    for (const CameraObservation& o : fs.cameras)
      if (o.present) {
        out.back().timestamp = o.timestamp;
        break;
      }
  }
  return out;
}

void CalibrationWizard::UpdateCoverage(std::unique_lock<std::mutex>& lock) {
  calibration::WandSequence seq;
  seq.wand = wand_;
  seq.frames = TakeFrames();
  const int64_t take = take_;
  lock.unlock();  // requests are answered while the coverage is computed
  const auto obs = calibration::ExtractWandObservations(options_.calibration.wand, seq, rig_.NumCameras());
  std::vector<calibration::CoverageGrid> grids = calibration::WandCoverage(options_.calibration.wand, rig_, obs);
  std::vector<int> samples(rig_.NumCameras(), 0);
  for (const auto& o : obs) ++samples[o.camera];
  lock.lock();
  if (phase_ != Phase::kWand || take_ != take) return;  // stopped or started again meanwhile
  grids_ = std::move(grids);
  samples_ = std::move(samples);
}

void CalibrationWizard::Loop() {
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), options_.nice);
  const auto poll = std::chrono::duration<double>(options_.poll_s);
  for (;;) {
    std::unique_lock<std::mutex> lock(mutex_);
    wake_.wait_for(lock, poll, [this] { return stop_ || calibrate_focal_.has_value() || board_request_.has_value(); });
    if (stop_) return;
    const Phase before = phase_;
    Drain();
    if (phase_ == Phase::kWand) {
      UpdateCoverage(lock);
      if (static_cast<int64_t>(frames_.size()) >= options_.max_frames) {
        taking_ = false;
        phase_ = Phase::kIdle;
      }
    }
    if (phase_ == Phase::kLFrame && static_cast<int>(frames_.size()) >= lframe_target_) {
      taking_ = false;
      lock.unlock();
      RunFloor();
      continue;
    }
    if (calibrate_focal_) {
      const double focal = *calibrate_focal_;
      lock.unlock();
      RunCalibration(focal);
      continue;
    }
    if (board_request_) {
      const BoardRequest request = *board_request_;
      lock.unlock();
      RunBoardCalibration(request);
      continue;
    }
    const bool changed = before != Phase::kIdle || phase_ != Phase::kIdle;
    lock.unlock();
    if (changed) Send();
  }
}

void CalibrationWizard::RunCalibration(double focal_px) {
  calibration::WandSequence seq;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    seq.wand = wand_;
    seq.frames = TakeFrames();
    phase_ = Phase::kCalibrating;
    progress_stage_ = "calibrate wand";
    progress_done_ = 0;
    progress_total_ = 5;
    error_.clear();
  }
  Send();
  std::string error;
  std::optional<calibration::RigCalibration> r;
  try {
    Rig initial = rig_;
    if (focal_px > 0.0) initial = calibration::NominalRig(rig_, focal_px);
    for (Camera& cam : initial.cameras) cam.cam_from_world = Pose::Identity();
    const Progress progress = [this](const char* stage, int done, int total) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        progress_stage_ = stage;
        progress_done_ = done;
        progress_total_ = total;
      }
      Send();
    };
    r = calibration::CalibrateRig(options_.calibration, initial, {seq}, {}, {}, progress);
  } catch (const std::exception& e) {
    error = std::string("calibration failed: ") + e.what();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    phase_ = Phase::kIdle;
    calibrate_focal_.reset();
    error_ = error;
    if (r) {
      result_json_ = CalibrationJson(*r, seq.frames.size()).dump();
      calibrated_ = std::move(r);
      floored_.reset();
      floor_json_.clear();
      board_rig_.reset();  // the wand calibration is the one to save now
      board_result_json_.clear();
      board_failed_.clear();
    }
  }
  Send();
}

void CalibrationWizard::RunFloor() {
  std::vector<FrameSet> frames;
  Rig base;
  std::optional<Trajectories> path;  // the wand path of `base` (none for a board calibration's)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    frames = TakeFrames();
    base = calibrated_ ? calibrated_->rig : board_rig_ ? *board_rig_ : rig_;
    if (calibrated_) path = calibrated_->wand_path;
    if (!calibrated_ && !board_rig_) path = rig_path_;
  }
  std::string error;
  std::optional<calibration::FloorResult> floor;
  size_t found = 0;
  try {
    const calibration::RigCalibrationOptions& o = options_.calibration;
    const std::vector<Eigen::Vector3d> known = calibration::GlintLFrameMarkers();
    const auto measured = calibration::MeasureStaticMarkers(base, frames, o.static_match_px, o.static_threshold_px);
    found = measured.size();
    if (measured.size() < known.size())
      throw Error("found " + std::to_string(measured.size()) + " static markers seen by two cameras, the L-frame has " +
                  std::to_string(known.size()) +
                  "; is it in view of at least two cameras, still, and the rig calibrated?");
    floor = calibration::FloorFromLFrame(base, measured, known, o.floor_max_rms_m);
  } catch (const std::exception& e) {
    error = std::string("floor from the L-frame failed: ") + e.what();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    phase_ = Phase::kIdle;
    error_ = error;
    if (floor) {
      floor_json_ = json({{"frames", frames.size()},
                          {"markers_found", found},
                          {"rms_mm", Finite(1000.0 * floor->rms_m)},
                          {"rig", RigCamerasJson(floor->rig)}})
                        .dump();
      floored_ = floor->rig;
      if (path) calibration::MoveWandPath(floor->floor_from_rig, &*path);
      floored_path_ = std::move(path);
    }
  }
  Send();
}

bool CalibrationWizard::BusyLocked() const {
  return phase_ == Phase::kCalibrating || phase_ == Phase::kBoard || calibrate_focal_ || board_request_;
}

void CalibrationWizard::SetBoardTake(const std::string& folder) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    board_take_ = folder;
  }
  Send();
}

std::string CalibrationWizard::CalibrateBoard(const std::string& board, bool rig_intrinsics) {
  calibration::ParseBoardSpec(board);  // throws saying what is wrong
  std::lock_guard<std::mutex> lock(mutex_);
  if (BusyLocked()) throw Error("wizard: a calibration is running already");
  if (board_take_.empty())
    throw Error(
        "wizard: no board take to calibrate from; record one (glint studio --record-to DIR) or replay one "
        "(--recording DIR)");
  if (phase_ != Phase::kIdle) {  // a wand or L-frame take that records stops
    taking_ = false;
    phase_ = Phase::kIdle;
  }
  board_request_ = BoardRequest{board, board_take_, rig_intrinsics};
  wake_.notify_all();
  return "calibrating from the board take " + board_take_ + " (board " + board +
         (rig_intrinsics ? ", the rig's intrinsics as known)" : ")");
}

void CalibrationWizard::OnBoardProgress(const calibration::BoardSessionProgress& p) {
  const auto now = std::chrono::steady_clock::now();
  bool send = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (p.camera >= 0 && p.camera < static_cast<int>(board_cameras_.size())) {
      BoardCamera& c = board_cameras_[p.camera];
      if (p.message.empty()) {
        c.state = "detecting";
        c.done = p.frames_done;
        c.total = p.frames_total;
        c.views = p.views;
        c.mirrored = p.mirrored_views;
        if (p.coverage) c.grid = *p.coverage;
        progress_stage_ = "detect " + c.name;
        progress_done_ = p.frames_done;
        progress_total_ = std::max(p.frames_total, p.frames_done);
      } else if (p.state == calibration::BoardSessionProgress::Camera::kFailed) {
        c.state = "failed";
        c.error = p.error;
      } else if (p.state == calibration::BoardSessionProgress::Camera::kDone) {
        c.state = "done";
      }
    } else if (p.camera < 0) {
      progress_stage_ = "calibrate board";
      progress_done_ = 0;
      progress_total_ = 1;
    }
    send = !p.message.empty() || p.frames_done == p.frames_total || now - board_sent_ > std::chrono::milliseconds(100);
    if (send) board_sent_ = now;
  }
  if (send) Send();
}

void CalibrationWizard::RunBoardCalibration(const BoardRequest& request) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    board_request_.reset();
    phase_ = Phase::kBoard;
    board_spec_ = request.board;
    board_cameras_.clear();
    for (const Camera& cam : rig_.cameras) {
      BoardCamera c;
      c.name = cam.name;
      board_cameras_.push_back(std::move(c));
    }
    board_result_json_.clear();
    board_failed_.clear();
    board_rig_.reset();  // a new board calibration replaces the last one, also when it fails
    progress_stage_ = "read the board take";
    progress_done_ = progress_total_ = 0;
    error_.clear();
  }
  Send();
  const auto start = std::chrono::steady_clock::now();
  std::string error;
  std::optional<calibration::BoardSessionResult> r;
  try {
    std::vector<calibration::BoardCameraInput> inputs =
        calibration::BoardCamerasFromRecording(ReadRecordingIndex(request.folder), rig_);
    for (size_t c = 0; c < inputs.size() && request.rig_intrinsics; ++c) {
      inputs[c].intrinsics = rig_.cameras[c].intrinsics;
      const auto it = rig_.cameras[c].extra.find("mirrored");
      inputs[c].image_mirrored = it != rig_.cameras[c].extra.end() && it->second == "true";
    }
    r = calibration::CalibrateBoardSession(options_.board,
                                           calibration::ParseBoardSpec(request.board),
                                           inputs,
                                           [this](const calibration::BoardSessionProgress& p) { OnBoardProgress(p); });
  } catch (const std::exception& e) {
    error = std::string("board calibration failed: ") + e.what();
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    phase_ = Phase::kIdle;
    error_ = error;
    progress_done_ = progress_total_;
    if (r) {
      board_result_json_ = BoardResultJson(*r, request.board, seconds).dump();
      for (const calibration::BoardSessionCamera& d : r->cameras)
        if (!d.error.empty()) board_failed_ += (board_failed_.empty() ? "" : ", ") + d.name + " (" + d.error + ")";
      for (size_t i = 0; i < r->board.cameras.size(); ++i) {
        char buf[32];
        std::snprintf(buf, sizeof(buf), "%.6f", Finite(r->board.cameras[i].rms_px));
        r->board.rig.cameras[i].extra["board_rms_px"] = buf;
      }
      board_rig_ = std::move(r->board.rig);
      calibrated_.reset();  // the board calibration is the one to save now
      result_json_.clear();
      floored_.reset();
      floor_json_.clear();
    }
  }
  Send();
}

std::string CalibrationWizard::BoardJsonLocked() const {
  json cams = json::array();
  for (const BoardCamera& c : board_cameras_)
    cams.push_back({{"name", c.name},
                    {"state", c.state},
                    {"frames_done", c.done},
                    {"frames_total", c.total},
                    {"found", c.views},
                    {"mirrored", c.mirrored},
                    {"coverage", Finite(c.grid.Coverage())},
                    {"counts", c.grid.counts},
                    {"error", c.error}});
  return json({{"spec", board_spec_},
               {"grid", {{"cols", options_.board.grid_cols}, {"rows", options_.board.grid_rows}}},
               {"cameras", cams}})
      .dump();
}

void CalibrationWizard::Send() const { publish_(StateJson()); }

std::string CalibrationWizard::StateJson() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return StateJsonLocked();
}

std::string CalibrationWizard::StateJsonLocked() const {
  json cams = json::array();
  for (int c = 0; c < rig_.NumCameras(); ++c) {
    const double coverage = grids_[c].Coverage();
    cams.push_back({{"name", rig_.cameras[c].name},
                    {"samples", samples_[c]},
                    {"coverage", Finite(coverage)},
                    {"enough", samples_[c] >= options_.enough_samples && coverage >= options_.enough_coverage},
                    {"counts", grids_[c].counts}});
  }
  return json({{"type", "wizard"},
               {"phase", PhaseName(static_cast<int>(phase_))},
               {"frames", frames_.size()},
               {"lframe_frames", lframe_target_},
               {"wand_markers", wand_.NumMarkers()},
               {"enough_samples", options_.enough_samples},
               {"enough_coverage", options_.enough_coverage},
               {"grid", {{"cols", options_.calibration.wand.grid_cols}, {"rows", options_.calibration.wand.grid_rows}}},
               {"cameras", cams},
               {"progress", {{"stage", progress_stage_}, {"done", progress_done_}, {"total", progress_total_}}},
               {"error", error_},
               {"result", result_json_.empty() ? json() : json::parse(result_json_)},
               {"floor", floor_json_.empty() ? json() : json::parse(floor_json_)},
               {"board_take", board_take_},
               {"board", json::parse(BoardJsonLocked())},
               {"board_result", board_result_json_.empty() ? json() : json::parse(board_result_json_)}})
      .dump();
}

}  // namespace glint::studio
