#pragma once
// A recording folder of a printed sheet (a calibration board) carried through the capture volume,
// rendered by every camera of a rig (sheet_renderer.h): the take a board calibration runs on
// (`glint synth --scene board`, calibration/board_session.h). rig.json (the truth rig),
// cam<i>/NNNNNN.png, timestamps.csv (frame k at k / rate in every camera) and truth/: sheet_poses.csv
// (frame, t_s, then world_from_sheet as qw, qx, qy, qz, x, y, z in metres) and scene.json.
//
// The motion: the sheet upright (its rows downwards), its centre on a Lissajous path around
// `centre` (radius_m horizontally, height_m up and down), turned `turns` times about the vertical
// over the take so that every camera of a ring sees its front and its back face on at some point,
// tilted and rolled by up to tilt_deg. World frame: z up, metres.

#include <Eigen/Core>
#include <string>

#include "capture/synthetic/recording_writer.h"
#include "capture/synthetic/sequence.h"
#include "capture/synthetic/sheet_renderer.h"
#include "core/rig.h"

namespace glint::synthetic {

struct SheetTakeOptions {
  int frames = 120;                                     // per camera
  double rate_hz = 30.0;                                // frames per second
  Eigen::Vector3d centre = Eigen::Vector3d(0, 0, 1.1);  // m, the middle of the sheet's path
  double radius_m = 1.5;                                // m, horizontal extent of the path about centre
  double height_m = 0.4;                                // m, vertical extent of the path about centre
  double turns = 1.0;                                   // turns about the vertical over the take
  double tilt_deg = 30.0;                               // degrees, largest tilt and roll
  std::string label;                                    // what the sheet is (a board spec), in scene.json
  SheetRenderOptions render;                            // samples, levels, noise
  int threads = 0;                                      // render threads (0: all cores)
  bool overwrite = false;                               // replace an earlier recording in the folder

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// Where the sheet (sheet.front's size and texel_size) is at frame k: world_from_sheet.
Pose SheetPoseAt(const SheetTakeOptions& options, const Sheet& sheet, int64_t frame);

// Renders the take into `folder` (sheet.world_from_sheet is ignored: SheetPoseAt moves it). Throws
// glint::Error for bad options or a folder that cannot be written (or is not empty, unless overwrite).
RecordingSummary WriteSheetRecording(const std::string& folder,
                                     const Rig& rig,
                                     const Sheet& sheet,
                                     const SheetTakeOptions& options,
                                     const ProgressCallback& progress = nullptr);

}  // namespace glint::synthetic
