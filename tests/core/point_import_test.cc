#include "core/point_import.h"

#include <filesystem>
#include <fstream>
#include <functional>

#include <gtest/gtest.h>
#include <unistd.h>

#include "core/error.h"

namespace glint {
namespace {

namespace fs = std::filesystem;

// A scratch folder, removed at the end.
class Folder {
 public:
  explicit Folder(const std::string& name)
      : root_(fs::temp_directory_path() / ("glint_point_import_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  ~Folder() { fs::remove_all(root_); }
  std::string Write(const std::string& file, const std::string& text) const {
    std::ofstream(root_ / file, std::ios::binary) << text;
    return (root_ / file).string();
  }
  std::string Path() const { return root_.string(); }

 private:
  fs::path root_;
};

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(PointImport, MultiCamSelfCalPointsDatWithIdMatAndRes) {
  Folder dir("mcsc");
  // Two cameras, three frames; camera 2 misses frame 1 (NaN) and IdMat hides camera 1's frame 2.
  dir.Write("points.dat",
            "101.5 201 301\n"
            "11 21 31\n"
            "1 1 1\n"
            "51 NaN 71\n"
            "61 NaN 81\n"
            "1 NaN 1\n");
  dir.Write("IdMat.dat", "1 1 0\n1 0 1\n");
  dir.Write("Res.dat", "640 480\n1280 1024\n");
  const ImportedPoints p = ReadMultiCamSelfCalPoints(dir.Path());
  ASSERT_EQ(p.cameras, (std::vector<std::string>{"cam1", "cam2"}));
  EXPECT_EQ(p.widths, (std::vector<int>{640, 1280}));
  EXPECT_EQ(p.heights, (std::vector<int>{480, 1024}));
  ASSERT_EQ(p.rows.size(), 4u);
  EXPECT_EQ(p.rows[0].camera, "cam1");
  EXPECT_EQ(p.rows[0].frame, 0);
  EXPECT_DOUBLE_EQ(p.rows[0].blob.x, 100.5);  // MATLAB's 1-based coordinates made 0-based
  EXPECT_DOUBLE_EQ(p.rows[0].blob.y, 10.0);
  EXPECT_EQ(p.rows[1].frame, 1);
  EXPECT_EQ(p.rows[2].camera, "cam2");
  EXPECT_EQ(p.rows[3].frame, 2);
  EXPECT_DOUBLE_EQ(p.rows[3].blob.x, 70.0);

  dir.Write("IdMat.dat", "1 1\n1 0\n");
  EXPECT_NE(ErrorOf([&] { ReadMultiCamSelfCalPoints(dir.Path()); }).find("IdMat.dat: line 1: expected 3 numbers"),
            std::string::npos);
  dir.Write("points.dat", "1 2\n3 4\n");
  EXPECT_NE(ErrorOf([&] { ReadMultiCamSelfCalPoints(dir.Path()); }).find("3 rows (x, y, 1) per camera"),
            std::string::npos);
  fs::remove(fs::path(dir.Path()) / "IdMat.dat");
  fs::remove(fs::path(dir.Path()) / "Res.dat");
  dir.Write("points.dat", "1 2\n3 x\n1 1\n");
  EXPECT_NE(ErrorOf([&] { ReadMultiCamSelfCalPoints(dir.Path()); }).find("line 2: field 2: expected a number"),
            std::string::npos);
}

TEST(PointImport, MultiCamSelfCalPoints4CalJoinsCamerasByTheirCommon3dPoint) {
  Folder dir("p4c");
  dir.Write("cam1.points4cal.dat",
            "0.1 0.2 0.3 1 11 21 1\n"
            "0.4 0.5 0.6 1 31 41 1\n");
  dir.Write("cam3.points4cal.dat",
            "0.4 0.5 0.6 1 12 22 1\n"
            "0.7 0.8 0.9 1 32 42 1\n");
  const ImportedPoints p = ReadMultiCamSelfCalPoints4Cal(dir.Path());
  ASSERT_EQ(p.cameras, (std::vector<std::string>{"cam1", "cam3"}));
  ASSERT_EQ(p.rows.size(), 4u);
  EXPECT_EQ(p.rows[1].frame, 1);  // cam1's second point ...
  EXPECT_EQ(p.rows[2].frame, 1);  // ... is cam3's first
  EXPECT_EQ(p.rows[3].frame, 2);
  EXPECT_DOUBLE_EQ(p.rows[2].blob.x, 11.0);
  dir.Write("cam1.points4cal.dat", "0.1 0.2 0.3 1 11 21\n");
  EXPECT_NE(ErrorOf([&] { ReadMultiCamSelfCalPoints4Cal(dir.Path()); }).find("expected 7 numbers (X Y Z W x y w)"),
            std::string::npos);
  Folder empty("p4c_empty");
  EXPECT_NE(ErrorOf([&] { ReadMultiCamSelfCalPoints4Cal(empty.Path()); }).find("no camK.points4cal.dat"),
            std::string::npos);
}

TEST(PointImport, CaliscopeXyByColumnName) {
  Folder dir("caliscope");
  const std::string path = dir.Write("xy.csv",
                                     ",sync_index,cam_id,point_id,img_loc_x,img_loc_y,frame_time\n"
                                     "0,5,0,3,100.25,200.5,0.1\n"
                                     "1,5,0,4,110,210,0.1\n"
                                     "2,5,2,3,300,400,0.1001\n"
                                     "3,6,2,3,nan,nan,0.2\n");
  const ImportedPoints p = ReadCaliscopeXy(path);
  ASSERT_EQ(p.cameras, (std::vector<std::string>{"cam0", "cam2"}));
  ASSERT_EQ(p.rows.size(), 3u);  // the NaN point is left out
  EXPECT_EQ(p.rows[0].frame, 5);
  EXPECT_DOUBLE_EQ(p.rows[0].blob.x, 100.25);  // OpenCV pixels, as they are
  ASSERT_EQ(p.times.size(), 2u);               // one per camera frame
  EXPECT_DOUBLE_EQ(p.times[1].t, 0.1001);
  // caliscope's board calibration names the point column keypoint_id (../shared/data's session A).
  dir.Write(
      "xy.csv",
      "sync_index,cam_id,frame_index,frame_time,object_id,keypoint_id,img_loc_x,img_loc_y,board_loc_x,board_loc_y\n"
      "35,2,34,25.0009787,0,2,532.4757,633.4533,0.162,0.054\n");
  const ImportedPoints board = ReadCaliscopeXy(path);
  ASSERT_EQ(board.rows.size(), 1u);
  EXPECT_EQ(board.cameras, (std::vector<std::string>{"cam2"}));
  EXPECT_EQ(board.rows[0].frame, 35);
  EXPECT_DOUBLE_EQ(board.rows[0].blob.x, 532.4757);
  dir.Write("xy.csv", "sync_index,port,img_loc_x,img_loc_y\n0,0,1,2\n");
  EXPECT_NE(ErrorOf([&] { ReadCaliscopeXy(path); }).find("\"point_id\" is missing"), std::string::npos);
}

TEST(PointImport, PlainPerCameraCsv) {
  Folder dir("csv");
  const std::string a = dir.Write("left.csv", "frame,x,y\n0,1.5,2.5\n0,3,4\n2,5,6\n");
  const std::string b = dir.Write("right.csv", "1,7,8,0.01\n");
  const ImportedPoints p = ReadPerCameraCsv({a, b});
  ASSERT_EQ(p.cameras, (std::vector<std::string>{"left", "right"}));
  ASSERT_EQ(p.rows.size(), 4u);
  EXPECT_EQ(p.rows[3].camera, "right");
  ASSERT_EQ(p.times.size(), 1u);
  dir.Write("left.csv", "0,1\n");
  EXPECT_NE(ErrorOf([&] { ReadPerCameraCsv({a}); }).find("line 1: expected frame,x,y"), std::string::npos);
  dir.Write("left.csv", "0,1,2\n-3,1,2\n");
  EXPECT_NE(ErrorOf([&] { ReadPerCameraCsv({a}); }).find("line 2: field 1: expected a whole number"),
            std::string::npos);
  dir.Write("left.csv", "0,1,2\n");
  EXPECT_NE(ErrorOf([&] { ReadPerCameraCsv({a, a}); }).find("given twice"), std::string::npos);
}

}  // namespace
}  // namespace glint
