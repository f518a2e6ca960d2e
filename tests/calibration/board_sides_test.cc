// Boards seen from either side (calibration/board.h): rendered ChArUco sessions in which some cameras
// stand behind the board (a thin sheet seen through, a thick board with the mirror print on its back),
// calibrated with CalibrateBoardRig and compared with the truth and with the same session seen from
// the front only.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>

#include <gtest/gtest.h>

#include "calibration/board.h"
#include "calibration/board_rig.h"
#include "calibration/rig_comparison.h"
#include "capture/synthetic/sheet_renderer.h"
#include "core/error.h"

namespace glint::calibration {
namespace {

constexpr int kPixelsPerSquare = 40;

BoardSpec TestBoard(double thickness) {
  BoardSpec b = ParseBoardSpec("charuco:5x7:0.08:0.75:DICT_4X4_50");
  b.thickness = thickness;
  return b;
}

// A camera at `centre` looking at `target`, image y towards world -z.
Camera LookAt(const std::string& name, const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  Camera c;
  c.name = name;
  c.intrinsics.width = 640;
  c.intrinsics.height = 480;
  c.intrinsics.fx = c.intrinsics.fy = 700.0;
  c.intrinsics.cx = 319.5;
  c.intrinsics.cy = 239.5;
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  c.cam_from_world = Pose(R, -R * centre);
  return c;
}

Eigen::Vector3d OnRing(double azimuth_deg, double radius, double height) {
  const double a = azimuth_deg * M_PI / 180.0;
  return Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), height);
}

// Four cameras around a board standing near the origin with its front towards +x: two in front
// (azimuths +-20 deg, 1.2 m high), and two more at 1.6 m, behind it (azimuths 160, 200 deg) or, for
// the front-only case, their mirror images in front (azimuths 20, -20 deg).
Rig SessionRig(bool behind) {
  const Eigen::Vector3d target(0.0, 0.0, 1.1);
  Rig rig;
  rig.cameras.push_back(LookAt("cam0", OnRing(20, 1.9, 1.2), target));
  rig.cameras.push_back(LookAt("cam1", OnRing(-20, 1.9, 1.2), target));
  rig.cameras.push_back(LookAt("cam2", OnRing(behind ? 160 : 20, 1.9, 1.6), target));
  rig.cameras.push_back(LookAt("cam3", OnRing(behind ? 200 : -20, 1.9, 1.6), target));
  // cam3 is mounted turned by 90 degrees about its optical axis (a portrait camera).
  Pose& turned = rig.cameras[3].cam_from_world;
  turned =
      Pose(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ())), Eigen::Vector3d::Zero()) * turned;
  return rig;
}

// The sheet of instant k: the board's print, upright with its front towards +x, turned about the
// vertical and tilted by a few tens of degrees and moved a little, deterministic in k.
synthetic::Sheet BoardSheet(const BoardSpec& board, const Image8& print, int k) {
  synthetic::Sheet s;
  s.front = print;
  s.back = print;  // a thin sheet seen through, or the mirror print on a thick board's back
  s.texel_size = board.square / kPixelsPerSquare;
  s.thickness = board.thickness;
  // Sheet axes at rest: x (columns) = world +y, y (rows) = world -z, z (into the print) = world -x.
  Eigen::Matrix3d rest;
  rest.col(0) = Eigen::Vector3d::UnitY();
  rest.col(1) = -Eigen::Vector3d::UnitZ();
  rest.col(2) = -Eigen::Vector3d::UnitX();
  const double yaw = 0.45 * std::sin(0.7 * k), pitch = 0.3 * std::sin(1.3 * k + 0.5), roll = 0.4 * std::cos(0.9 * k);
  const Eigen::Matrix3d turn =
      (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  const Eigen::Matrix3d R = turn * rest;
  const Eigen::Vector3d centre = Eigen::Vector3d(0.0, 0.15 * std::sin(0.5 * k), 1.1 + 0.1 * std::cos(0.8 * k));
  const Eigen::Vector3d half(0.5 * print.width * s.texel_size, 0.5 * print.height * s.texel_size, 0.0);
  s.world_from_sheet = Pose(R, centre - R * half);
  return s;
}

struct Session {
  Rig truth;
  std::vector<BoardRigCamera> cameras;
};

// Renders and detects `instants` instants in every camera (two threads, one camera each at a time).
// Camera `mirrored_camera` has a driver that mirrors its images; `declared`: its rig entry says so
// (its images are mirrored back before detection).
Session RenderSession(
    const BoardSpec& board, bool behind, int instants, int mirrored_camera = -1, bool declared = false) {
  Session s;
  s.truth = SessionRig(behind);
  const Image8 print = DrawBoard(board, kPixelsPerSquare);
  const int N = static_cast<int>(s.truth.cameras.size());
  s.cameras.resize(N);
  const auto work = [&](int c) {
    BoardRigCamera& cam = s.cameras[c];
    cam.name = s.truth.cameras[c].name;
    cam.intrinsics = s.truth.cameras[c].intrinsics;
    cam.views.camera = cam.name;
    cam.views.width = cam.intrinsics->width;
    cam.views.height = cam.intrinsics->height;
    bool mirrored_first = false;
    synthetic::SheetRenderOptions render;
    render.samples = 2;
    BoardDetectionOptions detect;
    detect.image_mirrored = cam.image_mirrored = c == mirrored_camera && declared;
    Image8 image;
    for (int k = 0; k < instants; ++k) {
      synthetic::RenderSheet(render, s.truth.cameras[c], c, k, BoardSheet(board, print, k), &image);
      if (c == mirrored_camera)
        for (int y = 0; y < image.height; ++y)
          std::reverse(image.pixels.begin() + y * image.width, image.pixels.begin() + (y + 1) * image.width);
      ++cam.views.frames_read;
      auto det = DetectBoard(detect, board, image.View(), &mirrored_first);
      if (!det) continue;
      det->frame = k;
      cam.views.mirrored_views += det->mirrored;
      cam.views.views.push_back(std::move(*det));
    }
  };
  for (int c = 0; c < N; c += 2) {
    std::thread other(work, c);
    if (c + 1 < N) work(c + 1);
    other.join();
  }
  return s;
}

BoardRigOptions GivenIntrinsics() {
  BoardRigOptions o;
  o.refine_intrinsics = false;
  return o;
}

// Boards in the print at the texels DrawBoard says (board x + square = (u + 0.5) s in the
// pixel-centre convention), within 0.1 px: OpenCV 4.6's ChArUco corners sit 0.5 px right of and below
// the saddle, and DetectBoard takes that off (calibration/board.cc, CharucoCornerOffset).
TEST(DrawBoard, ItsOwnImageIsDetectedWhereTheTextureMappingSays) {
  const BoardSpec board = TestBoard(0.0);
  const Image8 print = DrawBoard(board, kPixelsPerSquare);
  const auto det = DetectBoard(BoardDetectionOptions(), board, print.View());
  ASSERT_TRUE(det);
  EXPECT_FALSE(det->mirrored);
  EXPECT_EQ(static_cast<int>(det->ids.size()), board.NumCorners());
  const double s = board.square / kPixelsPerSquare;
  for (size_t i = 0; i < det->ids.size(); ++i) {
    const Eigen::Vector3d p = board.CornerInBoard(det->ids[i]);
    const Eigen::Vector2d expected((p.x() + board.square) / s - 0.5, (p.y() + board.square) / s - 0.5);
    EXPECT_LT((det->image_points[i] - expected).norm(), 0.1) << "corner " << det->ids[i];
  }
}

// The print mirrored (as seen through a thin sheet from behind) is found only on the mirrored side,
// with the corners in the real image; the side that worked is remembered.
TEST(DetectBoard, MirroredPrintIsFoundOnTheMirroredSide) {
  const BoardSpec board = TestBoard(0.0);
  const Image8 print = DrawBoard(board, kPixelsPerSquare);
  Image8 mirrored(print.width, print.height);
  for (int y = 0; y < print.height; ++y)
    for (int x = 0; x < print.width; ++x) mirrored.At(x, y) = print.At(print.width - 1 - x, y);
  BoardDetectionOptions direct_only;
  direct_only.search_mirrored = false;
  EXPECT_FALSE(DetectBoard(direct_only, board, mirrored.View()));
  bool mirrored_first = false;
  const auto front = DetectBoard(BoardDetectionOptions(), board, print.View(), &mirrored_first);
  const auto back = DetectBoard(BoardDetectionOptions(), board, mirrored.View(), &mirrored_first);
  ASSERT_TRUE(front && back);
  EXPECT_TRUE(back->mirrored);
  EXPECT_TRUE(mirrored_first);
  ASSERT_EQ(front->ids, back->ids);
  for (size_t i = 0; i < front->ids.size(); ++i)
    EXPECT_LT(std::abs(back->image_points[i].x() - (print.width - 1 - front->image_points[i].x())), 0.05);
  // A driver-mirrored camera ("mirrored": true): its image is mirrored back first, found directly.
  BoardDetectionOptions unmirror;
  unmirror.image_mirrored = true;
  const auto unmirrored = DetectBoard(unmirror, board, mirrored.View());
  ASSERT_TRUE(unmirrored);
  EXPECT_FALSE(unmirrored->mirrored);
}

TEST(BoardSpec, ThicknessIsReadAfterTheOtherFields) {
  EXPECT_EQ(ParseBoardSpec("charuco:5x7:0.08:thickness=0.005").thickness, 0.005);
  const BoardSpec b = ParseBoardSpec("charuco:5x7:0.08:0.7:DICT_5X5_100:inverted:thickness=0.01");
  EXPECT_EQ(b.thickness, 0.01);
  EXPECT_TRUE(b.inverted);
  EXPECT_EQ(b.dictionary, "DICT_5X5_100");
  EXPECT_EQ(b.CornerOnFace(0, true).z(), 0.01);
  EXPECT_EQ(b.CornerOnFace(0, false).z(), 0.0);
  for (const char* bad :
       {"charuco:5x7:0.08:thickness=", "charuco:5x7:0.08:thickness=5mm", "charuco:5x7:0.08:thickness=-1"}) {
    try {
      ParseBoardSpec(bad);
      ADD_FAILURE() << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("thickness"), std::string::npos) << e.what();
    }
  }
}

// A camera that never finds the board: the message says what was searched (both sides) and what to
// check, not "inverted?".
TEST(DetectBoard, NotFoundSaysWhatWasSearched) {
  const std::string path = ::testing::TempDir() + "board_sides_blank.pgm";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_TRUE(f);
    std::fprintf(f, "P5\n64 48\n255\n");
    const std::vector<unsigned char> grey(64 * 48, 128);
    std::fwrite(grey.data(), 1, grey.size(), f);
    std::fclose(f);
  }
  try {
    DetectBoardInImages(BoardDetectionOptions(), TestBoard(0.0), {path});
    ADD_FAILURE() << "no refusal";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("also mirrored"), std::string::npos) << what;
    EXPECT_NE(what.find("5x7 ChArUco board of DICT_4X4_50"), std::string::npos) << what;
    EXPECT_NE(what.find("counts squares"), std::string::npos) << what;
  }
  std::remove(path.c_str());
}

struct Accuracy {
  double max_centre_mm = 0.0, max_rotation_deg = 0.0, rms_px = 0.0;
};

Accuracy Calibrate(const BoardSpec& board, const Session& s, const char* label) {
  const BoardRigResult r = CalibrateBoardRig(GivenIntrinsics(), board, s.cameras);
  const RigComparison cmp = CompareRigs(s.truth, r.rig, false);
  Accuracy a{1000.0 * cmp.max_centre_error_m, cmp.max_rotation_error_rad * 180.0 / M_PI, r.rms_px};
  std::printf("%s: RMS %.3f px, centres %.2f mm, rotations %.3f deg max;",
              label,
              a.rms_px,
              a.max_centre_mm,
              a.max_rotation_deg);
  for (size_t c = 0; c < s.cameras.size(); ++c)
    std::printf(" %s %d views (%d mirrored) %.2f mm",
                s.cameras[c].name.c_str(),
                r.cameras[c].views,
                s.cameras[c].views.mirrored_views,
                1000.0 * cmp.centre_error_m[c]);
  std::printf("\n");
  for (const auto& c : r.cameras) EXPECT_GT(c.views, 10) << label << ": " << c.name;
  return a;
}

// Two of four cameras behind the board (thin sheet, and a 20 mm board with the mirror print on its
// back): every camera is calibrated, as accurately as when all four see the front.
TEST(BoardSides, CamerasBehindTheBoardAreCalibratedAsWellAsFromTheFront) {
  constexpr int kInstants = 16;
  const BoardSpec thin = TestBoard(0.0), thick = TestBoard(0.02);
  const Accuracy front = Calibrate(thin, RenderSession(thin, false, kInstants), "front only");
  const Session thin_session = RenderSession(thin, true, kInstants);
  EXPECT_GT(thin_session.cameras[2].views.mirrored_views, 10);
  EXPECT_EQ(thin_session.cameras[0].views.mirrored_views, 0);
  const Accuracy behind_thin = Calibrate(thin, thin_session, "thin sheet, 2 behind");
  const Session thick_session = RenderSession(thick, true, kInstants);
  const Accuracy behind_thick = Calibrate(thick, thick_session, "20 mm board, 2 behind");
  const Accuracy thickness_ignored = Calibrate(thin, thick_session, "20 mm board taken as thin");
  for (const Accuracy& a : {behind_thin, behind_thick}) {
    EXPECT_LT(a.max_centre_mm, std::max(2.0 * front.max_centre_mm, 1.0));
    EXPECT_LT(a.max_rotation_deg, std::max(2.0 * front.max_rotation_deg, 0.05));
    EXPECT_LT(a.rms_px, std::max(1.5 * front.rms_px, 0.1));
  }
  EXPECT_GT(thickness_ignored.max_centre_mm, 5.0);  // the back face's 20 mm matter
}

// A camera whose driver mirrors its picture (in front of the board) sees every board mirrored like
// the cameras behind it, but only as a mirrored picture does it agree with the others: the calibration
// names it and how to turn the flip off; declared mirrored, it is calibrated like the others.
TEST(BoardSides, DriverMirroredCameraIsNamedOrAcceptedWhenDeclared) {
  constexpr int kInstants = 12;
  const BoardSpec thin = TestBoard(0.0);
  try {
    CalibrateBoardRig(GivenIntrinsics(), thin, RenderSession(thin, true, kInstants, 1).cameras);
    ADD_FAILURE() << "the mirrored camera was not detected";
  } catch (const Error& e) {
    const std::string what = e.what();
    std::printf("%s\n", what.c_str());
    EXPECT_NE(what.find("camera \"cam1\""), std::string::npos);
    EXPECT_NE(what.find("horizontal_flip=0"), std::string::npos);
    EXPECT_NE(what.find("\"mirrored\": true"), std::string::npos);
    EXPECT_EQ(what.find("cam2\" sees"), std::string::npos);  // the cameras behind the board are not named
  }
  // The workaround: the video of a camera behind the board flipped by hand (cam2), so that it
  // finds the board directly. Refused naming it, not placed kilometres away.
  try {
    CalibrateBoardRig(GivenIntrinsics(), thin, RenderSession(thin, true, kInstants, 2).cameras);
    ADD_FAILURE() << "the flipped video was not detected";
  } catch (const Error& e) {
    const std::string what = e.what();
    std::printf("%s\n", what.c_str());
    EXPECT_NE(what.find("camera \"cam2\" sees the board directly"), std::string::npos) << what;
    EXPECT_NE(what.find("give the original video"), std::string::npos) << what;
  }
  const Session declared = RenderSession(thin, true, kInstants, 1, true);
  EXPECT_EQ(declared.cameras[1].views.mirrored_views, 0);
  const Accuracy a = Calibrate(thin, declared, "cam1 mirrored by its driver, declared");
  EXPECT_LT(a.max_centre_mm, 3.0);
  EXPECT_LT(a.rms_px, 0.15);
}

}  // namespace
}  // namespace glint::calibration
