#pragma once
// The board calibration of a whole rig from its cameras' footage, as `glint calibrate board` and
// glint studio's board calibration run it: per camera, the board detected in every image or video
// frame (board.h: DetectBoardInImages, DetectBoardInVideo) and each detection frame given its common
// instant, a camera with the board in too few frames named with its count, then CalibrateBoardRig
// (board_rig.h). The progress callback sees every frame looked at (views found so far, the corners'
// coverage of the image) and the lines `glint calibrate board` prints on stderr.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "calibration/board.h"
#include "calibration/board_rig.h"
#include "calibration/wand.h"  // CoverageGrid
#include "core/recording.h"
#include "core/rig.h"

namespace glint::calibration {

struct BoardSessionOptions {
  BoardDetectionOptions detection;   // per camera (image_mirrored comes from each BoardCameraInput)
  BoardRigOptions rig;               // CalibrateBoardRig
  int stride = 1;                    // videos: every stride-th frame is looked at
  int min_views = 3;                 // a camera whose board is found in fewer frames is named (the intrinsics' minimum)
  bool skip_failed_cameras = false;  // such a camera (or one whose detection fails) is left out and listed
                                     // in BoardSessionResult::failed (at least two must remain); else an error
  int grid_cols = 8, grid_rows = 6;  // the coverage grid over each image (as the wand calibration's)

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// One camera's footage: a video file, or image files in time order.
struct BoardCameraInput {
  std::string name;
  std::string source;                          // what messages name: the video, or the folder of the images
  std::string video;                           // a video file, or
  std::vector<std::string> images;             // image files, in time order
  std::vector<int64_t> image_frames;           // per image, its frame index (empty: its position in `images`)
  int64_t offset = 0;                          // frame k is the common instant k + offset
  std::optional<CameraIntrinsics> intrinsics;  // known (BoardRigCamera::intrinsics)
  bool image_mirrored = false;                 // the driver mirrors its images (BoardRigCamera::image_mirrored)
};

// A video file, or a folder's regular files sorted by name (as `glint calibrate board` takes them).
BoardCameraInput BoardCameraFromPath(const std::string& name, const std::string& path);
// Every rig camera's images of a recording folder (core/recording.h), at their frame indices.
// Throws glint::Error naming a rig camera the recording has no images of.
std::vector<BoardCameraInput> BoardCamerasFromRecording(const RecordingIndex& recording, const Rig& rig);

// While one camera's footage is looked at (camera >= 0), and once before the calibration (camera -1).
struct BoardSessionProgress {
  int camera = -1;                         // index into the inputs; -1: calibrating
  int frames_done = 0;                     // images or frames of this camera looked at
  int frames_total = 0;                    // of how many (0: a video that does not say)
  int views = 0;                           // frames the board was found in so far
  int mirrored_views = 0;                  // of those, seen from behind (BoardDetection::mirrored)
  const CoverageGrid* coverage = nullptr;  // the corners found so far over its image (camera >= 0)
  std::string message;                     // a line for the user ("" : none), as glint calibrate board prints it
  enum class Camera { kDetecting, kDone, kFailed };  // with a message: the camera's detection started, ended
  Camera state = Camera::kDetecting;                 // (kDone), or it was left out (kFailed)
  std::string error;                                 // kFailed: why
};
using BoardSessionCallback = std::function<void(const BoardSessionProgress&)>;

struct BoardSessionCamera {
  std::string name;
  int frames_read = 0, views = 0, mirrored_views = 0;
  CoverageGrid coverage;  // of its detected corners
  std::string error;      // why it was left out ("" : calibrated)
};

struct BoardSessionResult {
  BoardRigResult board;                     // the calibrated cameras ("mirrored": "true" where image_mirrored)
  std::vector<BoardSessionCamera> cameras;  // every input, in input order
  std::vector<int> calibrated;              // input index of board.rig's cameras
  int root = 0;                             // board.rig's camera whose frame is the world frame
};

// Throws glint::Error naming the camera when its footage cannot be read, the board is found in fewer
// than min_views of its frames ("camera "cam3": the board was found in 2 of 120 frames; ..."), unless
// skip_failed_cameras; and CalibrateBoardRig's errors.
BoardSessionResult CalibrateBoardSession(const BoardSessionOptions& options,
                                         const BoardSpec& board,
                                         const std::vector<BoardCameraInput>& cameras,
                                         const BoardSessionCallback& progress = nullptr);

}  // namespace glint::calibration
