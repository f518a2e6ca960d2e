#pragma once
// The calibration workflow: a rig calibrated from wand and L-frame blobs, read from recordings
// (capture/recording_blobs.h) or rendered (capture/synthetic/), with the wand calibration
// (calibration/wand.h) and the floor (calibration/floor.h). `glint calibrate wand`, `glint demo`, the
// end-to-end test and the studio call it; long steps report through a glint::Progress.
//
// World frame of a calibrated rig: the floor frame of calibration/floor.h (z up, origin at the
// L-frame's corner) when an L-frame recording is given, else the wand calibration's root-camera
// frame. Metres, pixels, seconds.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calibration/floor.h"
#include "calibration/report.h"
#include "calibration/wand.h"
#include "capture/blobs/blob_detector.h"
#include "capture/recording_blobs.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/sequence.h"
#include "core/frame_set.h"
#include "core/progress.h"
#include "core/recording.h"
#include "core/rig.h"
#include "core/trajectories.h"

namespace glint::calibration {

// ---------------------------------------------------------------------------------------------
// Starting intrinsics.

// What a user knows before calibrating: every camera of `cameras` (names and image sizes kept) with
// fx = fy = focal_px, the principal point at the image centre ((w - 1) / 2, (h - 1) / 2), no
// distortion, identity poses. Throws glint::Error for focal_px <= 0.
Rig NominalRig(const Rig& cameras, double focal_px);

// The cameras of a recording folder with their image sizes read from each camera's first image
// (intrinsics left at their defaults, to be set by NominalRig). Throws glint::Error naming the file
// for an unreadable image, and for video cameras.
Rig RigFromRecordingImages(const RecordingIndex& recording);

// ---------------------------------------------------------------------------------------------
// Blobs.

// Recordings: RecordingBlobs (capture/recording_blobs.h).

// Renders `trajectories` with `rig` (capture/synthetic/sequence.h, frames on worker threads) and
// detects the blobs of every image in memory: one FrameSet per frame, every camera present.
std::vector<FrameSet> RenderBlobs(const synthetic::SequenceOptions& sequence,
                                  const synthetic::RenderTruthOptions& truth,
                                  const synthetic::RenderNoiseOptions& noise,
                                  const capture::BlobDetectorOptions& detector,
                                  const Rig& rig,
                                  const Trajectories& trajectories,
                                  const Progress& progress = nullptr);

// ---------------------------------------------------------------------------------------------
// Calibration.

// Markers that do not move (an L-frame): in each camera the blobs of the first frame where it has
// any are followed through the frames (nearest blob within match_px), the positions of those seen in
// at least half of the frames are averaged (the centroid noise drops with the number of frames),
// and the averaged blobs are triangulated (TriangulateStaticMarkers in floor.h). World frame of
// `rig`, metres.
std::vector<Eigen::Vector3d> MeasureStaticMarkers(const Rig& rig,
                                                  const std::vector<FrameSet>& frames,
                                                  double match_px = 1.5,
                                                  double threshold_px = 2.0);

// A known distance that fixes the scale of a rig calibrated from a one-marker wand alone: between
// the centres of two cameras (a tape measure between the lenses), by name.
struct ScaleDistance {
  std::string camera_a, camera_b;
  double metres = 0.0;

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// "CAM_A,CAM_B,METRES". Throws glint::Error saying what was expected.
ScaleDistance ParseScaleDistance(const std::string& text);

// Where a calibrated rig's scale came from.
enum class ScaleSource { kWand, kLFrame, kDistance, kArbitrary };
const char* ScaleSourceName(ScaleSource source);  // "three-marker wand", "L-frame", ...

struct RigCalibrationOptions {
  WandOptions wand;                  // wand observations and bundle adjustment
  double static_match_px = 1.5;      // L-frame: blob tracking radius across frames, pixels
  double static_threshold_px = 2.0;  // L-frame: triangulation support threshold, pixels
  double floor_max_rms_m = 0.01;     // L-frame: largest fit residual accepted, metres
  // Without a three-marker wand, the scale comes from the L-frame's known distances (when an L-frame
  // recording is given), else from this distance (when metres > 0), else it is arbitrary if
  // arbitrary_scale, else the calibration refuses. With a three-marker wand a distance given here
  // rescales the rig to it.
  ScaleDistance scale_distance;
  bool arbitrary_scale = false;  // accept an arbitrary scale (the rig's unit is then not a metre)

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

struct RigCalibration {
  WandResult wand;  // as calibrated (root-camera frame)
  bool has_floor = false;
  FloorResult floor;                             // when has_floor
  std::vector<Eigen::Vector3d> lframe_measured;  // the L-frame markers found (wand frame), when has_floor
  Rig rig;                                       // the result: in the floor frame when has_floor
  ScaleSource scale = ScaleSource::kWand;        // where its scale came from
  // kArbitrary: what one unit of `rig` is (e.g. "the distance from cam0 to cam3"); empty otherwise.
  std::string scale_unit;
  double scale_applied = 1.0;  // the factor the wand calibration's lengths were multiplied by
  // The three-marker wand's end-to-end length triangulated anew from each frame's blobs with the
  // calibrated rig, free of the bundle adjustment's wand-length terms (which pull wand.wand_error_*
  // towards zero): how well the rig measures a known length. Millimetres.
  int wand_check_samples = 0;
  double wand_check_mean_mm = 0.0, wand_check_std_mm = 0.0;
  CalibrationReport report;  // of `rig` (sample points moved to its frame; the wand
                             // length error is the re-triangulated wand_check_*)
  // Where the wand was seen (WandResult::wand_path) in the frame of `rig` (metres): what
  // WriteWandPath saves beside the rig file and `glint rig-map --samples`, `glint studio` draw.
  Trajectories wand_path;
};

// Wand calibration (CalibrateWand from `initial`'s names, sizes and intrinsics), the scale (see
// RigCalibrationOptions), then, when `lframe` is not empty, the floor from the static L-frame recording
// whose markers lie at `lframe_known` (floor frame, metres; Glint's L-frame: GlintLFrameMarkers() in
// floor.h). Throws glint::Error as CalibrateWand does, when the scale is unknown and not allowed to be,
// naming a scale camera that is not in the rig, and naming the L-frame when fewer markers than known
// are found or the fit fails. `progress` (may be empty): CalibrateWand's steps.
RigCalibration CalibrateRig(const RigCalibrationOptions& options,
                            const Rig& initial,
                            const std::vector<WandSequence>& wand,
                            const std::vector<FrameSet>& lframe,
                            const std::vector<Eigen::Vector3d>& lframe_known,
                            const Progress& progress = nullptr);

// Every valid sample of a wand path (RigCalibration::wand_path) moved by `to_from_path` (a rig's
// rescaling, its floor_from_rig).
void MoveWandPath(const geometry::Similarity3& to_from_path, Trajectories* path);

// The wand samples' file of a rig file: RIG.wand.trc beside it (DIR/NAME.json -> DIR/NAME.wand.trc), a
// TRC file (core/trc.h, millimetres) that `glint rig-map --samples`, `glint info` and other tools read.
std::string WandPathFile(const std::string& rig_path);

// Writes `path` (a RigCalibration's wand_path) to WandPathFile(rig_path) with core's TRC writer;
// returns the file written. Throws glint::Error naming the file when it cannot be written.
std::string WriteWandPath(const std::string& rig_path, const Trajectories& path);

// ---------------------------------------------------------------------------------------------
// The synthetic session: a rig calibrated from rendered images, with nothing known of the truth but
// the image sizes and a nominal focal length.

struct SyntheticCalibrationOptions {
  double focal_error = 0.03;    // the nominal focal length is the true one times (1 + this)
  double wand_seconds = 20.0;   // the 3-marker wand ("wand" scene), waved this long
  double wand_rate_hz = 30.0;   // ... rendered at this rate
  double lframe_seconds = 0.5;  // the L-frame ("lframe" scene), filmed this long
  double lframe_rate_hz = 60.0;
  int reflections_per_camera = 1;       // static bright spots in every image (synthetic::RandomReflections)
  synthetic::RenderNoiseOptions noise;  // sensor noise (seeded)
  capture::BlobDetectorOptions detector;
  RigCalibrationOptions calibration;
  int threads = 0;  // rendering threads; 0: the hardware's

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// Renders the wand and the L-frame with the true rig, detects their blobs and calibrates
// (CalibrateRig from NominalRig(truth, (1 + focal_error) * truth fx)).
RigCalibration CalibrateSyntheticRig(const SyntheticCalibrationOptions& options,
                                     const Rig& truth,
                                     const Progress& progress = nullptr);

}  // namespace glint::calibration
