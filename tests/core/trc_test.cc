#include "core/trc.h"

#include <cmath>
#include <cstdlib>
#include <random>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/error.h"
#include "tests/core/written_back.h"
#include "tests/test_data.h"

namespace glint {
namespace {

using testdata::DataDir;
using testdata::Exists;

int NeverSeen(const Trajectories& t) {
  int n = 0;
  for (int m = 0; m < t.NumMarkers(); ++m) {
    bool any = false;
    for (int f = 0; f < t.NumFrames(); ++f) any |= t.Valid(f, m);
    n += any ? 0 : 1;
  }
  return n;
}

struct RealTrc {
  const char* name;
  int markers;
  int frames;
  double rate;
  double missing_percent;
  int never_seen;
};

TEST(TrcRealFiles, MatchReadmeFigures) {
  const RealTrc files[] = {{"osim_subject01_walk1.trc", 41, 151, 60, 0.0, 0},
                           {"osim_rajagopal_motion_capture_run.trc", 42, 510, 100, 0.0, 0},
                           {"btk_SprintMotion.trc", 59, 788, 250, 0.0, 0},
                           {"btk_Gait.trc", 66, 487, 100, 72.7, 13}};
  for (const RealTrc& f : files) {
    SCOPED_TRACE(f.name);
    const std::string path = DataDir() + "/mocap/" + f.name;
    if (!Exists(path)) GTEST_SKIP() << "no data file " << path;
    TextFileInfo info;
    const Trajectories t = ReadTrc(path, &info);
    EXPECT_EQ(t.NumMarkers(), f.markers);
    EXPECT_EQ(t.NumFrames(), f.frames);
    EXPECT_NEAR(t.Rate(), f.rate, 1e-9);
    EXPECT_NEAR(100.0 * t.MissingFraction(), f.missing_percent, 0.05);
    EXPECT_EQ(NeverSeen(t), f.never_seen);
    EXPECT_EQ(info.units, "mm");
    for (int fr = 0; fr < t.NumFrames(); ++fr)
      for (int m = 0; m < t.NumMarkers(); ++m)
        if (t.Valid(fr, m)) {
          ASSERT_LT(t.At(fr, m).position.norm(), 20.0);  // metres
        }
  }
}

TEST(TrcRealFiles, LabelsAndFirstFrame) {
  const std::string dir = DataDir() + "/mocap/";
  if (!Exists(dir + "osim_subject01_walk1.trc")) GTEST_SKIP() << "no data";
  const Trajectories walk = ReadTrc(dir + "osim_subject01_walk1.trc");
  EXPECT_EQ(walk.Label(0), "R.ASIS");
  EXPECT_EQ(walk.FirstFrame(), 1);
  EXPECT_NEAR(walk.At(0, 0).position.x(), 0.61724762, 1e-9);
  const Trajectories run = ReadTrc(dir + "osim_rajagopal_motion_capture_run.trc");
  EXPECT_EQ(run.Label(0), "LPSI");
  EXPECT_EQ(run.FirstFrame(), 23);
  // BTK's Gait.trc names 33 markers in its label row but declares (and holds data for) 66.
  const Trajectories gait = ReadTrc(dir + "btk_Gait.trc");
  EXPECT_EQ(gait.Label(0), "R.Shoulder");
  EXPECT_EQ(gait.Label(65), "M066");
}

std::string TempPath(const std::string& name) {
  return "/tmp/glint_trc_test_" + std::to_string(::getpid()) + "_" + name;
}

Trajectories MakeMeasured(int markers, int frames, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> coord(-2500.0f, 2500.0f);
  std::uniform_int_distribution<int> miss(0, 9);
  std::vector<std::string> labels;
  for (int m = 0; m < markers; ++m) labels.push_back("L." + std::to_string(m));
  Trajectories t(labels, frames, 120.0);
  t.SetFirstFrame(3);
  for (int f = 0; f < frames; ++f)
    for (int m = 0; m < markers; ++m) {
      if (miss(rng) == 0) continue;
      t.SetMeasured(f, m, Eigen::Vector3d(coord(rng), coord(rng), coord(rng)) / 1000.0, -1.0f);
    }
  return t;
}

TEST(TrcRoundTrip, ReadsBackIdenticalWithMissingSamples) {
  const Trajectories t = MakeMeasured(7, 50, 11);
  ASSERT_GT(t.Count(Provenance::kMissing), 0);
  const std::string path = TempPath("rt.trc");
  WriteTrc(path, t);
  const Trajectories back = ReadTrc(path);
  std::remove(path.c_str());
  EXPECT_TRUE(back == t);
  // Also with positions that are not float values (the shortest exact decimal is written).
  Trajectories d({"a"}, 2, 100.0);
  d.SetMeasured(0, 0, Eigen::Vector3d(0.1, 0.2, 0.3), -1.0f);
  d.SetMeasured(1, 0, Eigen::Vector3d(1.0 / 3.0, -2.0 / 7.0, 1e-7), -1.0f);
  EXPECT_TRUE(ParseTrc(SerializeTrc(d), "d") == d);
}

TEST(TrcParsing, ToleratesPaddingCrlfTrailingTabsShortRowsAndWrongNumFrames) {
  const std::string text =
      "PathFileType\t4\t(X/Y/Z)\tx.trc\r\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\r\n"
      "  50.00\t50.00\t   9\t2\tm\t50.00\t1\t9\r\n"
      "Frame#\tTime\tA\t\t\tB\t\t\t\r\n"
      "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\r\n"
      "\r\n"
      "1\t 0.00\t 1.0\t 2.0\t 3.0\t 4\t5\t6\t\t\r\n"
      "2\t0.02\t\t\t\t4\t5\t6\r\n"     // A missing
      "3\t0.04\t1\t2\t3\r\n"           // short row: B missing
      "4   0.06   0 0 0   1 1 1\r\n";  // space separated; A at the origin = missing
  TextFileInfo info;
  const Trajectories t = ParseTrc(text, "x.trc", &info);
  EXPECT_EQ(t.NumMarkers(), 2);
  EXPECT_EQ(t.NumFrames(), 4);  // the rows, not NumFrames
  EXPECT_EQ(info.declared_frames, 9);
  EXPECT_FALSE(info.warnings.empty());
  EXPECT_EQ(t.Rate(), 50.0);
  EXPECT_EQ(t.Labels(), (std::vector<std::string>{"A", "B"}));
  EXPECT_EQ(t.At(0, 0).position, Eigen::Vector3d(1, 2, 3));  // units m
  EXPECT_FALSE(t.Valid(1, 0));
  EXPECT_TRUE(t.Valid(1, 1));
  EXPECT_TRUE(t.Valid(2, 0));
  EXPECT_FALSE(t.Valid(2, 1));
  EXPECT_FALSE(t.Valid(3, 0));
  EXPECT_EQ(t.At(3, 1).position, Eigen::Vector3d(1, 1, 1));
}

TEST(TrcParsing, CentimetresAndNaN) {
  const std::string text =
      "PathFileType\t4\t(X/Y/Z)\tx.trc\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "10\t10\t2\t1\tcm\n"
      "Frame#\tTime\tP\t\t\n"
      "\t\tX1\tY1\tZ1\n"
      "1\t0\t100\t0\t0\n"
      "2\t0.1\tNaN\tNaN\tNaN\n";
  const Trajectories t = ParseTrc(text, "cm.trc");
  EXPECT_EQ(t.At(0, 0).position, Eigen::Vector3d(1, 0, 0));
  EXPECT_FALSE(t.Valid(1, 0));
}

TEST(TrcBadInput, ClearErrors) {
  EXPECT_THROW(ParseTrc("", "e.trc"), Error);
  try {
    ParseTrc("hello\nworld\n", "h.trc");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("h.trc: TRC line 1"), std::string::npos) << e.what();
  }
  const std::string bad =
      "PathFileType\t4\t(X/Y/Z)\tx.trc\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "10\t10\t1\t1\tmm\n"
      "Frame#\tTime\tP\t\t\n"
      "\t\tX1\tY1\tZ1\n"
      "1\t0\t1\tabc\t0\n";
  try {
    ParseTrc(bad, "b.trc");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("b.trc: TRC line 6: field 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadTrc("/nonexistent.trc"), Error);
}

TEST(TrcBadInput, TruncationAndCorruptionNeverCrash) {
  const std::string full = SerializeTrc(MakeMeasured(3, 12, 5));
  std::mt19937 rng(7);
  for (size_t len = 0; len <= full.size(); len += 3) {
    std::string text = full.substr(0, len);
    if (len % 2 && !text.empty()) text[std::uniform_int_distribution<size_t>(0, text.size() - 1)(rng)] = '\t';
    try {
      ParseTrc(text, "cut.trc");
    } catch (const Error&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << len << ": " << e.what();
    }
  }
}

}  // namespace
}  // namespace glint

// --- The faults campaign's files (../shared/data/faults/README.md, issue 17).

namespace glint {
namespace {

using testdata::ExpectWrittenBackOrRefused;
using testdata::FaultPath;

bool HaveFaults() { return Exists(FaultPath("README.md")); }

std::string ErrorOf(const std::string& path) {
  try {
    ReadTrc(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(TrcFaults, ByteOrderMarkIsSkipped) {
  if (!HaveFaults()) GTEST_SKIP();
  const std::string bytes = testdata::ReadBytes(FaultPath("trc_t0_bom.trc"));
  ASSERT_EQ(bytes.compare(0, 3, "\xEF\xBB\xBF"), 0);
  const Trajectories with = ReadTrc(FaultPath("trc_t0_bom.trc"));
  const Trajectories without = ParseTrc(bytes.substr(3), "no-bom.trc");
  EXPECT_GT(with.NumMarkers(), 0);
  EXPECT_TRUE(with == without);
}

TEST(TrcFaults, MissingValuesRowIsAnErrorNamingIt) {
  if (!HaveFaults()) GTEST_SKIP();
  const std::string e = ErrorOf(FaultPath("trc_t0_no_values_row.trc"));
  EXPECT_NE(e.find("values row"), std::string::npos) << e;
  EXPECT_NE(e.find("trc_t0_no_values_row.trc"), std::string::npos) << e;
}

TEST(TrcFaults, AbsurdRatesAreErrorsNamingTheField) {
  if (!HaveFaults()) GTEST_SKIP();
  for (const char* name : {"trc_t0_hdr_DataRate_1e308.trc",
                           "trc_t0_hdr_DataRate_1e-308.trc",
                           "trc_g_tiny_rate_5e-324.trc",
                           "trc_rate_1e6.trc",
                           "trc_rate_1e9.trc"}) {
    const std::string e = ErrorOf(FaultPath(name));
    EXPECT_NE(e.find("Rate"), std::string::npos) << name << ": " << e;
    EXPECT_NE(e.find(name), std::string::npos) << e;
  }
}

TEST(TrcFaults, MarkerCountIsBoundedByWhatTheFileHolds) {
  if (!HaveFaults()) GTEST_SKIP();
  for (const char* name : {"trc_tiny_nm_10000.trc", "trc_g_tiny_nm_999999.trc"}) {
    const auto start = std::chrono::steady_clock::now();
    TextFileInfo info;
    Trajectories t;
    try {
      t = ReadTrc(FaultPath(name), &info);
    } catch (const Error&) {
      continue;  // a clear error is fine too
    }
    EXPECT_LT(t.NumMarkers(), 100) << name;
    ExpectWrittenBackOrRefused(t, name);
    EXPECT_LT(testdata::SecondsSince(start), 2.0) << name;
  }
}

TEST(TrcFaults, ZeroRowsWriteAC3dThatReadsBack) {
  if (!HaveFaults()) GTEST_SKIP();
  const Trajectories t = ReadTrc(FaultPath("trc_t0_zero_rows.trc"));
  EXPECT_EQ(t.NumFrames(), 0);
  EXPECT_GT(t.NumMarkers(), 0);
  EXPECT_TRUE(ParseC3d(C3dReadOptions(), SerializeC3d(t), "back.c3d") == t);
  ExpectWrittenBackOrRefused(t, "zero rows");
}

TEST(TrcFaults, ValuesBeyondFloatRangeAreRefusedByTheC3dWriter) {
  if (!HaveFaults()) GTEST_SKIP();
  const Trajectories t = ReadTrc(FaultPath("trc_t0_allval_3.5e38.trc"));
  EXPECT_THROW(SerializeC3d(t), Error);
  ExpectWrittenBackOrRefused(t, "3.5e38");
}

TEST(TrcFaults, LabelsThatAreNotUtf8AreRead) {
  if (!HaveFaults()) GTEST_SKIP();
  const Trajectories t = ReadTrc(FaultPath("trc_t2_labels_badutf8.trc"));
  EXPECT_GT(t.NumMarkers(), 0);
}

TEST(TrcFaults, EveryFaultFileGivesAResultOrAnErrorQuickly) {
  if (!HaveFaults()) GTEST_SKIP();
  for (const char* name : {"trc_g_tiny_nm_999999.trc",
                           "trc_g_tiny_rate_5e-324.trc",
                           "trc_rate_1e6.trc",
                           "trc_rate_1e9.trc",
                           "trc_t0_allval_3.5e38.trc",
                           "trc_t0_bom.trc",
                           "trc_t0_hdr_DataRate_1e-308.trc",
                           "trc_t0_hdr_DataRate_1e308.trc",
                           "trc_t0_no_values_row.trc",
                           "trc_t0_zero_rows.trc",
                           "trc_t2_labels_badutf8.trc",
                           "trc_tiny_nm_10000.trc"}) {
    const auto start = std::chrono::steady_clock::now();
    try {
      ExpectWrittenBackOrRefused(ReadTrc(FaultPath(name)), name);
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
    EXPECT_LT(testdata::SecondsSince(start), 2.0) << name;
  }
}

}  // namespace
}  // namespace glint
