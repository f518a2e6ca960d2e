#include <cmath>
#include <cstdlib>
#include <random>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/c3d.h"
#include "core/error.h"
#include "core/trc.h"
#include "tests/test_data.h"

namespace glint {
namespace {

using testdata::DataDir;
using testdata::Exists;

TEST(CsvRealFiles, MogapfillHeaderlessTriplets) {
  const std::string path = DataDir() + "/mocap/mogapfill_gait-raw.csv";
  if (!Exists(path)) GTEST_SKIP() << "no data file " << path;
  TextFileInfo info;
  const Trajectories t = ReadCsv(path, &info);
  EXPECT_FALSE(info.has_header);
  EXPECT_EQ(info.units, "mm");  // guessed from the magnitudes (c3d.org gait data in mm)
  EXPECT_EQ(t.NumMarkers(), 13);
  EXPECT_EQ(t.NumFrames(), 142);
  EXPECT_EQ(t.Rate(), 0.0);
  EXPECT_EQ(t.Count(Provenance::kMissing), 101);
  EXPECT_NEAR(100.0 * t.MissingFraction(), 5.5, 0.05);
  EXPECT_EQ(t.Label(0), "M001");
  int with_gaps = 0;
  for (int m = 0; m < t.NumMarkers(); ++m) {
    bool gap = false;
    for (int f = 0; f < t.NumFrames(); ++f) gap |= !t.Valid(f, m);
    with_gaps += gap ? 1 : 0;
  }
  EXPECT_EQ(with_gaps, 6);
  for (int f = 0; f < t.NumFrames(); ++f)
    for (int m = 0; m < t.NumMarkers(); ++m)
      if (t.Valid(f, m)) {
        EXPECT_LT(t.At(f, m).position.norm(), 5.0);
      }
  EXPECT_TRUE(ReadTrajectories(path) == t);
}

Trajectories MakeMeasured(int markers, int frames, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> coord(-2.5, 2.5);
  std::uniform_int_distribution<int> miss(0, 7);
  std::vector<std::string> labels;
  for (int m = 0; m < markers; ++m) labels.push_back("Subject:M" + std::to_string(m));
  Trajectories t(labels, frames, 250.0);
  t.SetFirstFrame(10);
  for (int f = 0; f < frames; ++f)
    for (int m = 0; m < markers; ++m)
      if (miss(rng) != 0) t.SetMeasured(f, m, Eigen::Vector3d(coord(rng), coord(rng), coord(rng)), -1.0f);
  return t;
}

TEST(CsvRoundTrip, ReadsBackIdenticalWithMissingSamples) {
  const Trajectories t = MakeMeasured(5, 40, 3);
  ASSERT_GT(t.Count(Provenance::kMissing), 0);
  const std::string path = "/tmp/glint_csv_test_" + std::to_string(::getpid()) + ".csv";
  WriteTrajectories(path, t);
  TextFileInfo info;
  const Trajectories back = ReadCsv(path, &info);
  std::remove(path.c_str());
  EXPECT_TRUE(info.has_header);
  EXPECT_TRUE(back == t);
  for (double rate : {30.0, 65.05, 120.0, 175.0, 1000.0}) {
    Trajectories r = MakeMeasured(1, 30, 4);
    r.SetRate(rate);
    EXPECT_EQ(ParseCsv(SerializeCsv(r), "r").Rate(), rate);
  }
}

// Covariance columns: written when a sample has a covariance, read back to float precision (blank
// where unknown); a misplaced covariance column is an error naming it.
TEST(CsvRoundTrip, CarriesThePositionCovariance) {
  Trajectories t = MakeMeasured(2, 6, 3);
  EXPECT_EQ(SerializeCsv(t).find("_cxx"), std::string::npos);  // none known: the plain layout
  for (int f = 0; f < t.NumFrames(); ++f)
    if (t.Valid(f, 1) && f % 2 == 0) t.At(f, 1).covariance.upper = {1e-8f, 2e-9f, -3e-9f, 4e-8f, 5e-10f, 6e-8f * f};
  const std::string text = SerializeCsv(t);
  EXPECT_NE(text.find(t.Label(1) + "_x," + t.Label(1) + "_y," + t.Label(1) + "_z," + t.Label(1) + "_cxx,"),
            std::string::npos);
  const Trajectories back = ParseCsv(text, "cov.csv");
  EXPECT_TRUE(back == t);
  for (int f = 0; f < t.NumFrames(); ++f)
    for (int m = 0; m < 2; ++m)
      if (t.Valid(f, m)) {
        EXPECT_EQ(back.At(f, m).covariance.Known(), t.At(f, m).covariance.Known()) << f << " " << m;
        if (t.At(f, m).covariance.Known()) EXPECT_EQ(back.At(f, m).covariance.upper, t.At(f, m).covariance.upper);
      }
  try {
    ParseCsv("frame,time,a_x,a_cxx,a_y,a_z\n1,0,1,2,3,4\n", "bad.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("\"a_cxx\""), std::string::npos) << e.what();
  }
}

TEST(CsvParsing, HeaderVariants) {
  const Trajectories t = ParseCsv(
      "Frame;Time;a.X;a.Y;a.Z;b.X;b.Y;b.Z\n"
      "1;0;1;2;3;;;\n"
      "2;0.01;NaN;2;3;4;5;6\n",
      "semi.csv");
  EXPECT_EQ(t.Labels(), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(t.Rate(), 100.0);
  EXPECT_TRUE(t.Valid(0, 0));
  EXPECT_FALSE(t.Valid(0, 1));
  EXPECT_FALSE(t.Valid(1, 0));
  EXPECT_EQ(t.At(1, 1).position, Eigen::Vector3d(4, 5, 6));
}

TEST(CsvBadInput, ClearErrors) {
  EXPECT_THROW(ParseCsv("", "e.csv"), Error);
  try {
    ParseCsv("1,2\n3,4\n", "pairs.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pairs.csv: CSV line 1"), std::string::npos) << e.what();
  }
  try {
    ParseCsv("frame,time,a_x,a_z,a_y\n", "order.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("column 4"), std::string::npos) << e.what();
  }
  try {
    ParseCsv("frame,time,a_x,a_y,a_z\n1,0,1,x,3\n", "cell.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cell.csv: CSV line 2: field 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadTrajectories("/tmp/file.unknown"), Error);
}

TEST(CsvBadInput, TruncationNeverCrashes) {
  const std::string full = SerializeCsv(MakeMeasured(2, 10, 9));
  for (size_t len = 0; len <= full.size(); ++len) {
    try {
      ParseCsv(full.substr(0, len), "cut.csv");
    } catch (const Error&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << len << ": " << e.what();
    }
  }
}

TEST(CsvFormats, ConvertBetweenFormats) {
  // The same measured data through C3D, TRC and CSV (positions on the float-mm grid).
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> mm(-2000.0f, 2000.0f);
  Trajectories t({"x", "y"}, 6, 100.0);
  for (int f = 0; f < 6; ++f)
    for (int m = 0; m < 2; ++m)
      if ((f + m) % 4) t.SetMeasured(f, m, Eigen::Vector3d(mm(rng), mm(rng), mm(rng)) / 1000.0, -1.0f);
  EXPECT_TRUE(ParseTrc(SerializeTrc(t), "t") == t);
  EXPECT_TRUE(ParseCsv(SerializeCsv(t), "c") == t);
  EXPECT_TRUE(ParseC3d(C3dReadOptions(), SerializeC3d(t), "3") == t);
}

}  // namespace
}  // namespace glint

namespace glint {
namespace {

TEST(CsvFaults, ByteOrderMarkIsSkipped) {
  const std::string text = "frame,time,a_x,a_y,a_z\n1,0,1,2,3\n2,0.01,1,2,3\n";
  const Trajectories with = ParseCsv("\xEF\xBB\xBF" + text, "bom.csv");
  EXPECT_TRUE(with == ParseCsv(text, "plain.csv"));
  EXPECT_EQ(with.Label(0), "a");
}

TEST(CsvFaults, AbsurdRateFromTheTimeColumnIsAnError) {
  EXPECT_THROW(ParseCsv("frame,time,a_x,a_y,a_z\n1,0,1,2,3\n2,1e-300,1,2,3\n", "fast.csv"), Error);
  EXPECT_THROW(ParseCsv("frame,time,a_x,a_y,a_z\n1,0,1,2,3\n2,1e300,1,2,3\n", "slow.csv"), Error);
}

}  // namespace
}  // namespace glint

namespace glint {
namespace {

// Found by fuzz_csv: a coordinate beyond int64 in the "taken as millimetres" warning.
TEST(CsvFaults, HugeHeaderlessCoordinatesAreReadWithoutOverflow) {
  const Trajectories t = ParseCsv("55 5 5\n99999999999999999999 5 5\n", "huge.csv");
  EXPECT_EQ(t.NumFrames(), 2);
}

}  // namespace
}  // namespace glint
