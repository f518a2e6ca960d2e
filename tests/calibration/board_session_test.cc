// The board calibration of a whole rig from its footage (calibration/board_session.h): a rendered
// board take (capture/synthetic/sheet_recording.h) of a 4-camera ring read back as a recording
// folder, calibrated, compared with the truth; a camera with the board in too few frames is named
// with its count, or left out and listed.

#include "calibration/board_session.h"

#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "calibration/rig_comparison.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/sheet_recording.h"
#include "core/error.h"

namespace glint::calibration {
namespace {

namespace fs = std::filesystem;

constexpr char kBoard[] = "charuco:4x5:0.2:0.75:DICT_4X4_50";

// A 640 x 512 ring of 4 cameras (focal length 550 px) and a rendered board take of it, once per
// test binary (a few seconds).
struct Take {
  std::string folder;
  Rig truth;
};

struct RemovedAtExit {
  std::string folder;
  ~RemovedAtExit() {
    std::error_code ec;
    fs::remove_all(folder, ec);
  }
};

const Take& RenderedTake() {
  static const Take take = [] {
    Take t;
    t.folder = (fs::temp_directory_path() / ("glint_board_session_" + std::to_string(::getpid()))).string();
    synthetic::RingLayoutOptions ring;
    ring.width = 640;
    ring.height = 512;
    ring.focal_length = 550;
    t.truth = synthetic::MakeRingRig(ring);
    const BoardSpec board = ParseBoardSpec(kBoard);
    synthetic::Sheet sheet;
    sheet.front = sheet.back = DrawBoard(board, 40);
    sheet.texel_size = board.square / 40;
    synthetic::SheetTakeOptions o;
    o.frames = 30;
    o.render.samples = 2;
    o.overwrite = true;
    synthetic::WriteSheetRecording(t.folder, t.truth, sheet, o);
    return t;
  }();
  static const RemovedAtExit cleanup{take.folder};
  return take;
}

TEST(BoardSession, RenderedTakeCalibratesTheRingWithProgress) {
  const Take& take = RenderedTake();
  const RecordingIndex index = ReadRecordingIndex(take.folder);
  std::vector<BoardCameraInput> inputs = BoardCamerasFromRecording(index, take.truth);
  ASSERT_EQ(inputs.size(), 4u);
  // Known intrinsics, held (a board carried through a 4 m ring sees too little of each image to pin
  // down the principal point and distortion: calibrated from its views, or refined, the centres are
  // off by ~30 mm and the rotations by ~2.5 degrees, as `glint calibrate board` gives on this take).
  for (int c = 0; c < 4; ++c) inputs[c].intrinsics = take.truth.cameras[c].intrinsics;
  BoardSessionOptions options;
  options.rig.refine_intrinsics = false;
  EXPECT_EQ(inputs[1].images.size(), 30u);
  EXPECT_EQ(inputs[1].image_frames.back(), 29);
  std::vector<int> last_done(4, 0), last_views(4, 0);
  std::vector<std::string> lines;
  double last_coverage = 0.0;
  const BoardSessionResult r =
      CalibrateBoardSession(options, ParseBoardSpec(kBoard), inputs, [&](const BoardSessionProgress& p) {
        if (!p.message.empty()) {
          lines.push_back(p.message);
          return;
        }
        ASSERT_GE(p.camera, 0);
        EXPECT_EQ(p.frames_done, last_done[p.camera] + 1);  // every frame, in order
        EXPECT_EQ(p.frames_total, 30);
        EXPECT_GE(p.views, last_views[p.camera]);
        last_done[p.camera] = p.frames_done;
        last_views[p.camera] = p.views;
        ASSERT_NE(p.coverage, nullptr);
        last_coverage = p.coverage->Coverage();
      });
  ASSERT_EQ(r.cameras.size(), 4u);
  ASSERT_EQ(r.calibrated.size(), 4u);
  for (int c = 0; c < 4; ++c) {
    EXPECT_EQ(last_done[c], 30);
    EXPECT_EQ(r.cameras[c].views, last_views[c]);
    EXPECT_GE(r.cameras[c].views, 10) << r.cameras[c].name;
    EXPECT_GT(r.cameras[c].coverage.Coverage(), 0.1) << r.cameras[c].name;
    EXPECT_TRUE(r.cameras[c].error.empty());
    EXPECT_LT(r.board.cameras[c].rms_px, 0.5) << r.board.cameras[c].name;
  }
  EXPECT_DOUBLE_EQ(last_coverage, r.cameras[3].coverage.Coverage());
  // The lines glint calibrate board prints.
  ASSERT_EQ(lines.size(), 9u);
  EXPECT_EQ(lines[0], "detecting the board in " + take.folder + "/cam0 (cam0)");
  EXPECT_EQ(lines[8], "calibrating 4 cameras");
  const RigComparison cmp = CompareRigs(take.truth, r.board.rig, false);
  std::printf("camera centres against the truth: RMS %.2f mm, max %.2f mm; global RMS %.3f px\n",
              1000 * cmp.rms_centre_error_m,
              1000 * cmp.max_centre_error_m,
              r.board.rms_px);
  EXPECT_LT(cmp.max_centre_error_m, 0.01);
  EXPECT_LT(cmp.max_rotation_error_rad, 0.003);
}

TEST(BoardSession, CameraWithTooFewBoardFramesIsNamedWithItsCount) {
  const Take& take = RenderedTake();
  std::vector<BoardCameraInput> inputs = BoardCamerasFromRecording(ReadRecordingIndex(take.folder), take.truth);
  // cam2 keeps only two of its images.
  inputs[2].images.resize(2);
  inputs[2].image_frames.resize(2);
  const BoardSpec board = ParseBoardSpec(kBoard);
  try {
    CalibrateBoardSession(BoardSessionOptions(), board, inputs);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera \"cam2\": the board was found in "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(" of 2 frames; at least 3 are needed"), std::string::npos) << e.what();
  }
  // Left out and listed instead: the other three are calibrated.
  BoardSessionOptions skip;
  skip.skip_failed_cameras = true;
  std::vector<int> failed, done;
  const BoardSessionResult r = CalibrateBoardSession(skip, board, inputs, [&](const BoardSessionProgress& p) {
    if (p.message.empty()) return;
    if (p.state == BoardSessionProgress::Camera::kFailed) {
      failed.push_back(p.camera);
      EXPECT_NE(p.error.find("camera \"cam2\": the board was found in "), std::string::npos) << p.error;
    }
    if (p.state == BoardSessionProgress::Camera::kDone) done.push_back(p.camera);
  });
  EXPECT_EQ(failed, (std::vector<int>{2}));
  EXPECT_EQ(done, (std::vector<int>{0, 1, 3}));
  EXPECT_EQ(r.calibrated, (std::vector<int>{0, 1, 3}));
  ASSERT_EQ(r.board.rig.NumCameras(), 3);
  EXPECT_EQ(r.board.rig.cameras[2].name, "cam3");
  EXPECT_NE(r.cameras[2].error.find("cam2"), std::string::npos);
  EXPECT_EQ(r.cameras[2].frames_read, 2);
  // Too few cameras left, a camera without footage, bad options.
  inputs[1].images.clear();
  inputs[1].image_frames.clear();
  inputs[3].images.resize(1);
  inputs[3].image_frames.resize(1);
  try {
    CalibrateBoardSession(skip, board, inputs);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "calibrate board: 1 of 4 cameras found the board often enough; at least two are needed");
  }
  skip.min_views = 0;
  EXPECT_THROW(CalibrateBoardSession(skip, board, inputs), Error);
  EXPECT_EQ(skip.Check(), "board session: min_views must be >= 1");
}

TEST(BoardSession, RecordingWithoutACamerasImagesIsNamed) {
  RecordingIndex index;  // what ReadRecordingIndex gives for a folder with cam0/ and cam1/ images
  index.folder = "/data/take3";
  index.cameras = {{"cam0", {0, 2, 5}, ".pgm", ""}, {"cam1", {0, 1}, ".pgm", ""}};
  Rig rig;
  rig.cameras.resize(3);
  rig.cameras[0].name = "cam0";
  rig.cameras[1].name = "cam1";
  rig.cameras[2].name = "side";
  try {
    BoardCamerasFromRecording(index, rig);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "/data/take3: no images of camera \"side\" (a board calibration needs images)");
  }
  rig.cameras.resize(2);
  const std::vector<BoardCameraInput> inputs = BoardCamerasFromRecording(index, rig);
  ASSERT_EQ(inputs.size(), 2u);
  EXPECT_EQ(inputs[0].images.back(), "/data/take3/cam0/000005.pgm");
  EXPECT_EQ(inputs[0].image_frames, (std::vector<int64_t>{0, 2, 5}));  // instants from the names
  EXPECT_EQ(inputs[1].source, "/data/take3/cam1");
}

}  // namespace
}  // namespace glint::calibration
