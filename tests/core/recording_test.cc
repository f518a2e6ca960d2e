#include "core/recording.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <unistd.h>

#include "core/error.h"
#include "tests/core/written_back.h"

namespace glint {
namespace {

namespace fs = std::filesystem;

// A recording folder of empty image files (the index reads names only), removed at the end.
class RecordingFolder {
 public:
  RecordingFolder() : root_(fs::temp_directory_path() / ("glint_recording_test_" + std::to_string(::getpid()))) {
    fs::remove_all(root_);
    fs::create_directories(root_ / "cam0");
    fs::create_directories(root_ / "cam1");
    for (int f = 0; f < 60; ++f) {
      Touch("cam0/" + FrameImageName(f));
      Touch("cam1/" + FrameImageName(f));
    }
  }
  ~RecordingFolder() { fs::remove_all(root_); }
  void Touch(const std::string& relative, const std::string& text = "") const {
    std::ofstream(root_ / relative, std::ios::binary) << text;
  }
  std::string Path() const { return root_.string(); }
  std::string ErrorOfIndex() const {
    try {
      ReadRecordingIndex(Path());
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }

 private:
  fs::path root_;
};

TEST(RecordingIndex, FrameIndexBeyondTheLimitIsAnErrorNamingTheFile) {
  for (const char* name : {"4294967296.png", "99999999999999999999.png"}) {
    RecordingFolder rec;
    rec.Touch(std::string("cam0/") + name);
    const auto start = std::chrono::steady_clock::now();
    const std::string e = rec.ErrorOfIndex();
    EXPECT_NE(e.find(name), std::string::npos) << e;
    EXPECT_LT(testdata::SecondsSince(start), 1.0);
  }
}

TEST(RecordingIndex, AHugeGapIsAnErrorNotAWalkOverEveryIndex) {
  RecordingFolder rec;
  rec.Touch("cam0/100000000.png");
  const std::string e = rec.ErrorOfIndex();
  EXPECT_NE(e.find("100000000"), std::string::npos) << e;
  EXPECT_NE(e.find("missing"), std::string::npos) << e;
}

TEST(RecordingIndex, SmallGapsAreKept) {
  RecordingFolder rec;
  rec.Touch("cam0/" + FrameImageName(1000));
  const RecordingIndex index = ReadRecordingIndex(rec.Path());
  ASSERT_EQ(index.cameras.size(), 2u);
  EXPECT_EQ(index.cameras[0].frames.size(), 61u);
  EXPECT_EQ(index.cameras[0].frames.back(), 1000);
}

TEST(RecordingIndex, TimestampsAndBlobsWithAByteOrderMarkAreRead) {
  RecordingFolder rec;
  rec.Touch("timestamps.csv",
            "\xEF\xBB\xBF"
            "camera,frame,t\ncam0,0,0.5\ncam0,1,0.51\n");
  rec.Touch("blobs.csv",
            "\xEF\xBB\xBF"
            "camera,frame,x,y,area,peak,roundness,flags\ncam0,0,1.5,2.5,9,200,0.9,0\n");
  const RecordingIndex index = ReadRecordingIndex(rec.Path());
  ASSERT_EQ(index.timestamps.size(), 2u);
  EXPECT_DOUBLE_EQ(index.timestamps[1].t, 0.51);
  const std::vector<BlobRow> blobs = ReadBlobsCsv(rec.Path() + "/blobs.csv");
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_DOUBLE_EQ(blobs[0].blob.y, 2.5);
}

TEST(RecordingIndex, CsvFrameIndicesAndCoordinatesAreBounded) {
  RecordingFolder rec;
  rec.Touch("blobs.csv", "camera,frame,x,y,area,peak\ncam0,4294967296,1,2,3,4\n");
  EXPECT_THROW(ReadBlobsCsv(rec.Path() + "/blobs.csv"), Error);
  rec.Touch("blobs.csv", "camera,frame,x,y,area,peak\ncam0,0,1e300,2,3,4\n");
  EXPECT_THROW(ReadBlobsCsv(rec.Path() + "/blobs.csv"), Error);
  rec.Touch("timestamps.csv", "camera,frame,t\ncam0,99999999999999999999,0\n");
  EXPECT_THROW(ReadRecordingIndex(rec.Path()), Error);
}

}  // namespace
}  // namespace glint
