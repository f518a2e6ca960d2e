#pragma once
// glint studio's calibration wizard: a wand take recorded from the running pipeline while each
// camera's coverage of its image fills in, the wand calibration of `glint calibrate wand` run on it
// off the real-time path with its progress, the floor from an L-frame take, and the result for the
// studio to save into the rig file.
//
//   camera workers --Tap (short lock, a copy of the blobs, only while a take records)--> pending
//   wizard thread (nice 10) --every poll_s: pending -> FrameSets; coverage (ExtractWandObservations +
//       WandCoverage, calibration/wand.h, the same grid `glint calibrate wand` reports) --> state
//       --on request: CalibrateRig (calibration/calibration_session.h) with its progress --> result
//       --L-frame take full: MeasureStaticMarkers + FloorFromLFrame (calibration/floor.h) --> result
//       --on request: CalibrateBoardSession (calibration/board_session.h, what `glint calibrate board`
//         runs) on a board take's images: per camera the frames the board was found in and its
//         coverage while detecting, then the rig --> result (cameras that failed listed with why)
//
// Frames are grouped by camera frame id within one pipeline run (NewRun: a replay that starts
// again numbers its frames again), as the frames of a recording made by the same pipeline are.
// Every change of state is handed to `publish` as a "wizard" message (protocol.h).

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "calibration/board_session.h"
#include "calibration/calibration_session.h"
#include "calibration/wand.h"
#include "capture/camera_source.h"
#include "core/blob.h"
#include "core/frame_set.h"
#include "core/rig.h"
#include "core/trajectories.h"

namespace glint::studio {

struct WizardOptions {
  calibration::RigCalibrationOptions calibration;  // as `glint calibrate wand`: observations, grid, bundle, floor fit
  int enough_samples = 150;       // a camera has enough: at least this many usable wand observations ...
  double enough_coverage = 0.25;  // ... covering at least this fraction of its coverage grid's cells
  int max_frames = 36000;         // a wand take stops by itself after this many frame sets
  int lframe_frames = 30;         // default length of an L-frame take, frame sets
  double poll_s = 0.25;           // s between two coverage updates while a take records
  int nice = 10;                  // nice of the wizard thread (and the solver threads it starts)
  // Board calibrations (as `glint calibrate board`), but a camera that fails is left out and listed.
  calibration::BoardSessionOptions board = [] {
    calibration::BoardSessionOptions o;
    o.skip_failed_cameras = true;
    return o;
  }();

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

class CalibrationWizard {
 public:
  using Publish = std::function<void(const std::string& message)>;

  // `rig`: the cameras run (names, image sizes; its intrinsics are the starting guess unless a focal
  // length is given, its poses are the rig an L-frame take is measured with before any calibration).
  CalibrationWizard(const WizardOptions& options, const Rig& rig, Publish publish);
  ~CalibrationWizard();  // stops the thread (a calibration running is waited for)
  CalibrationWizard(const CalibrationWizard&) = delete;
  CalibrationWizard& operator=(const CalibrationWizard&) = delete;

  // On a camera worker thread, for every frame: nothing unless a take records; then one copy of the
  // blobs under a short lock.
  void Tap(const capture::Frame& frame, const BlobList& blobs);
  void NewRun();  // a pipeline run starts (its frame ids start again)

  // Requests (the page's "wizard" messages). Each returns what was done, or throws glint::Error
  // saying why not (a calibration running, no take, nothing to save).
  std::string RecordWand(const calibration::WandSpec& wand);  // a new wand take (the previous one goes)
  std::string StopWand();
  std::string Calibrate(double focal_px);  // focal_px > 0: nominal intrinsics; 0: the rig's
  std::string RecordLFrame(int frames);    // the floor from the next `frames` frame sets
  // The recording folder a board calibration reads: the last take recorded, or the one replayed.
  void SetBoardTake(const std::string& folder);
  // A board calibration of that take's images with `board` (a ParseBoardSpec text); rig_intrinsics:
  // the rig's intrinsics as known (`glint calibrate board --intrinsics`), else from the board views.
  std::string CalibrateBoard(const std::string& board, bool rig_intrinsics);
  // The calibrated rig to save (the last wand or board calibration, with the floor when set) with
  // each camera's "calibrated" and "wand_rms_px", "scale" (wand) or "board_rms_px" (board); throws
  // when nothing was calibrated, or the board calibration left a camera out.
  Rig Result() const;
  // Where the wand of the last wand calibration was seen (RigCalibration::wand_path, metres) in the
  // frame of Result() (moved onto the floor with it); for a floor set on the rig as given, its own
  // wand samples (SetRigWandPath) moved with it; nullopt when there are none (a board calibration).
  std::optional<Trajectories> WandPath() const;
  // Where the wand of the calibration of the rig given was seen (its RIG.wand.trc), world metres.
  void SetRigWandPath(const Trajectories& path);

  std::string StateJson() const;  // the "wizard" message now

 private:
  enum class Phase { kIdle, kWand, kCalibrating, kLFrame, kBoard };
  struct BoardRequest {
    std::string board, folder;
    bool rig_intrinsics = false;
  };
  struct BoardCamera {                           // one camera while its board take is looked at
    std::string name, state = "waiting", error;  // waiting, detecting, done, failed
    int done = 0, total = 0, views = 0, mirrored = 0;
    calibration::CoverageGrid grid;
  };
  struct Pending {
    int64_t run = 0, frame_id = 0;
    int camera = 0;
    double timestamp = 0.0;
    BlobList blobs;
  };

  void Loop();
  void Drain();                                                      // under mutex_: pending_ into frames_
  std::vector<FrameSet> TakeFrames() const;                          // under mutex_: frames_ in order, indices 0..n-1
  void UpdateCoverage(std::unique_lock<std::mutex>& lock);           // lock holds mutex_ (released meanwhile)
  void RunCalibration(double focal_px);                              // on the wizard thread, mutex_ not held
  void RunFloor();                                                   // on the wizard thread, mutex_ not held
  void RunBoardCalibration(const BoardRequest& request);             // on the wizard thread, mutex_ not held
  void OnBoardProgress(const calibration::BoardSessionProgress& p);  // its progress (mutex_ not held)
  bool BusyLocked() const;                                           // under mutex_: a calibration runs or waits
  std::string BoardJsonLocked() const;                               // under mutex_: the board take's state
  void Send() const;                                                 // publishes StateJson()
  std::string StateJsonLocked() const;                               // under mutex_

  const WizardOptions options_;
  const Rig rig_;
  const std::vector<char> mirrored_;  // per camera: "mirrored": true (its blobs are unmirrored for the take)
  const Publish publish_;
  std::atomic<bool> taking_{false};  // a take records: Tap copies
  std::atomic<int64_t> run_{0};

  std::mutex pending_mutex_;
  std::vector<Pending> pending_;  // under pending_mutex_

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  Phase phase_ = Phase::kIdle;
  calibration::WandSpec wand_;
  std::map<std::pair<int64_t, int64_t>, FrameSet> frames_;  // (run, frame id) -> the take's sets
  int lframe_target_ = 0;
  int64_t take_ = 0;                       // takes started (a coverage computed for an earlier one is not shown)
  bool wand_take_ = false;                 // frames_ holds a wand take (not an L-frame take)
  std::optional<double> calibrate_focal_;  // a calibration requested, not started yet
  std::vector<int> samples_;               // per camera: usable wand observations of the take
  std::vector<calibration::CoverageGrid> grids_;
  std::string progress_stage_;
  int progress_done_ = 0, progress_total_ = 0;
  std::string error_;                     // the last failure, shown until the next request
  std::string result_json_, floor_json_;  // the last results ("" : none)
  std::optional<calibration::RigCalibration> calibrated_;
  std::optional<Rig> floored_;                          // the calibrated rig (or rig_) moved onto the floor
  std::optional<Trajectories> rig_path_;                // SetRigWandPath's
  std::optional<Trajectories> floored_path_;            // the wand path moved with floored_ (nullopt: none)
  std::string board_take_;                              // the folder a board calibration reads ("" : none)
  std::optional<BoardRequest> board_request_;           // a board calibration requested, not started yet
  std::string board_spec_;                              // the board of the last board calibration
  std::vector<BoardCamera> board_cameras_;              // its detection, per rig camera
  std::string board_result_json_;                       // its result ("" : none)
  std::optional<Rig> board_rig_;                        // its rig (calibrated cameras only), to save
  std::string board_failed_;                            // cameras it left out, with why ("" : none)
  std::chrono::steady_clock::time_point board_sent_{};  // the last progress published
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace glint::studio
