#include "calibration/board_session.h"

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "core/options.h"

namespace glint::calibration {
namespace {

namespace fs = std::filesystem;

// Detects the board in one camera's footage, reporting every frame; the detections get the camera's
// name, the instants their frame indices plus the offset.
BoardRigCamera DetectCamera(const BoardSessionOptions& options,
                            const BoardSpec& board,
                            const BoardCameraInput& in,
                            int index,
                            const BoardSessionCallback& progress,
                            BoardSessionCamera* summary) {
  BoardRigCamera cam;
  cam.name = in.name;
  cam.intrinsics = in.intrinsics;
  cam.image_mirrored = in.image_mirrored;
  BoardDetectionOptions detect = options.detection;
  detect.image_mirrored = in.image_mirrored;
  size_t counted = 0;  // views already in the coverage grid
  const BoardFrameCallback each = [&](const BoardViews& so_far, int total) {
    if (summary->coverage.counts.empty())
      summary->coverage = CoverageGrid(options.grid_cols, options.grid_rows, so_far.width, so_far.height);
    for (; counted < so_far.views.size(); ++counted)
      for (const Eigen::Vector2d& p : so_far.views[counted].image_points) summary->coverage.Add(p.x(), p.y());
    if (!progress) return;
    BoardSessionProgress p;
    p.camera = index;
    p.frames_done = so_far.frames_read;
    p.frames_total = total;
    p.views = static_cast<int>(so_far.views.size());
    p.mirrored_views = so_far.mirrored_views;
    p.coverage = &summary->coverage;
    progress(p);
  };
  if (in.video.empty() && in.images.empty()) throw Error("camera \"" + in.name + "\": no images or video given");
  if (!in.image_frames.empty() && in.image_frames.size() != in.images.size())
    throw Error("camera \"" + in.name + "\": image_frames must give one frame index per image");
  try {
    cam.views = in.video.empty() ? DetectBoardInImages(detect, board, in.images, each)
                                 : DetectBoardInVideo(detect, board, in.video, options.stride, each);
  } catch (const Error& e) {
    throw Error("camera \"" + in.name + "\": " + e.what());
  }
  cam.views.camera = in.name;
  summary->frames_read = cam.views.frames_read;
  summary->views = static_cast<int>(cam.views.views.size());
  summary->mirrored_views = cam.views.mirrored_views;
  int64_t last_frame = 0;
  for (const auto& v : cam.views.views) last_frame = std::max(last_frame, v.frame);
  cam.instant_of_frame.resize(static_cast<size_t>(last_frame) + 1);
  for (int64_t k = 0; k <= last_frame; ++k)
    cam.instant_of_frame[k] = (in.image_frames.empty() || !in.video.empty() ? k : in.image_frames[k]) + in.offset;
  if (summary->views < options.min_views)
    throw Error("camera \"" + in.name + "\": the board was found in " + std::to_string(summary->views) + " of " +
                std::to_string(cam.views.frames_read) + " frames; at least " + std::to_string(options.min_views) +
                " are needed (move the board through its view, closer, facing it)");
  return cam;
}

void Say(const BoardSessionCallback& progress,
         int camera,
         const std::string& line,
         BoardSessionProgress::Camera state = BoardSessionProgress::Camera::kDetecting,
         const std::string& error = {}) {
  if (!progress) return;
  BoardSessionProgress p;
  p.camera = camera;
  p.message = line;
  p.state = state;
  p.error = error;
  progress(p);
}

}  // namespace

std::string BoardSessionOptions::Check() const {
  if (std::string problem = detection.Check(); !problem.empty()) return problem;
  if (std::string problem = rig.Check(); !problem.empty()) return problem;
  if (stride < 1) return "board session: stride must be >= 1";
  if (min_views < 1) return "board session: min_views must be >= 1";
  if (grid_cols < 1 || grid_rows < 1 || grid_cols > 64 || grid_rows > 64)
    return "board session: grid_cols and grid_rows must be 1..64";
  return {};
}

BoardCameraInput BoardCameraFromPath(const std::string& name, const std::string& path) {
  BoardCameraInput in;
  in.name = name;
  in.source = path;
  if (fs::is_directory(path)) {
    for (const auto& e : fs::directory_iterator(path))
      if (e.is_regular_file()) in.images.push_back(e.path().string());
    std::sort(in.images.begin(), in.images.end());
  } else {
    in.video = path;
  }
  return in;
}

std::vector<BoardCameraInput> BoardCamerasFromRecording(const RecordingIndex& recording, const Rig& rig) {
  std::vector<BoardCameraInput> out;
  for (const Camera& cam : rig.cameras) {
    const int k = recording.FindCamera(cam.name);
    if (k < 0 || (recording.cameras[k].frames.empty() && recording.cameras[k].video.empty()))
      throw Error(recording.folder + ": no images of camera \"" + cam.name + "\" (a board calibration needs images)");
    const RecordingIndex::CameraFiles& files = recording.cameras[k];
    BoardCameraInput in;
    in.name = cam.name;
    if (!files.video.empty()) {
      in.source = in.video = files.video;
    } else {
      in.source = (fs::path(recording.folder) / cam.name).string();
      for (int64_t f : files.frames)
        in.images.push_back(FrameImagePath(recording.folder, cam.name, f, files.extension));
      in.image_frames = files.frames;
    }
    out.push_back(std::move(in));
  }
  return out;
}

BoardSessionResult CalibrateBoardSession(const BoardSessionOptions& options,
                                         const BoardSpec& board,
                                         const std::vector<BoardCameraInput>& cameras,
                                         const BoardSessionCallback& progress) {
  CheckOptions(options);
  CheckOptions(board);
  if (cameras.size() < 2) throw Error("calibrate board: need one video or image folder per camera, at least two");
  BoardSessionResult result;
  std::vector<BoardRigCamera> detected;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const int index = static_cast<int>(i);
    BoardSessionCamera summary;
    summary.name = cameras[i].name;
    Say(progress, index, "detecting the board in " + cameras[i].source + " (" + cameras[i].name + ")");
    try {
      BoardRigCamera cam = DetectCamera(options, board, cameras[i], index, progress, &summary);
      Say(progress,
          index,
          "  " + std::to_string(cam.views.views.size()) + " views of the board in " +
              std::to_string(cam.views.frames_read) + " frames" +
              (cam.views.mirrored_views
                   ? " (" + std::to_string(cam.views.mirrored_views) + " of its back, found mirrored)"
                   : std::string()),
          BoardSessionProgress::Camera::kDone);
      detected.push_back(std::move(cam));
      result.calibrated.push_back(index);
    } catch (const Error& e) {
      if (!options.skip_failed_cameras) throw;
      summary.error = e.what();
      Say(progress, index, std::string("  left out: ") + e.what(), BoardSessionProgress::Camera::kFailed, e.what());
    }
    result.cameras.push_back(std::move(summary));
  }
  if (detected.size() < 2)
    throw Error("calibrate board: " + std::to_string(detected.size()) + " of " + std::to_string(cameras.size()) +
                " cameras found the board often enough; at least two are needed");
  Say(progress, -1, "calibrating " + std::to_string(detected.size()) + " cameras");
  result.board = CalibrateBoardRig(options.rig, board, detected);
  // The root camera: the one the view graph's tree (parent, child) does not reach from another.
  for (size_t i = 0; i < detected.size(); ++i)
    if (std::none_of(result.board.tree.begin(), result.board.tree.end(), [&](const std::pair<int, int>& e) {
          return e.second == static_cast<int>(i);
        }))
      result.root = static_cast<int>(i);
  for (size_t i = 0; i < detected.size(); ++i)
    if (detected[i].image_mirrored)
      result.board.rig.cameras[i].extra["mirrored"] = "true";  // its intrinsics are the unmirrored image's
  return result;
}

}  // namespace glint::calibration
