#include "core/c3d.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/c3d_internal.h"
#include "core/error.h"
#include "core/trc.h"
#include "tests/core/written_back.h"
#include "tests/test_data.h"

namespace glint {
namespace {

using testdata::DataDir;
using testdata::Exists;

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Interior gaps (valid data on both sides) and edge gaps (touching the first or last frame), as the
// data README counts them; markers never seen count as neither.
struct GapCount {
  int interior = 0;
  int edge = 0;
  int max_interior = 0;
  int never_seen = 0;
};

GapCount CountGaps(const Trajectories& t) {
  GapCount g;
  for (int m = 0; m < t.NumMarkers(); ++m) {
    int f = 0;
    bool any = false;
    for (int k = 0; k < t.NumFrames(); ++k) any |= t.Valid(k, m);
    if (!any) {
      ++g.never_seen;
      continue;
    }
    while (f < t.NumFrames()) {
      if (t.Valid(f, m)) {
        ++f;
        continue;
      }
      int end = f;
      while (end < t.NumFrames() && !t.Valid(end, m)) ++end;
      if (f == 0 || end == t.NumFrames()) {
        ++g.edge;
      } else {
        ++g.interior;
        g.max_interior = std::max(g.max_interior, end - f);
      }
      f = end;
    }
  }
  return g;
}

struct RealFile {
  const char* path;  // relative to the data folder
  int markers;
  int frames;
  double rate;
  double missing_percent;
  const char* processor;
  bool float_data;
  double missing_tolerance = 0.05;  // percentage points; the README rounds 03_rolling to "23 %"
};

void PrintTo(const RealFile& f, std::ostream* os) { *os << f.path; }

class C3dRealFile : public ::testing::TestWithParam<RealFile> {};

// The figures of shared/data/README.md (marker count, frames, rate, missing fraction).
TEST_P(C3dRealFile, MatchesReadmeFigures) {
  const RealFile& f = GetParam();
  const std::string path = DataDir() + "/" + f.path;
  if (!Exists(path)) GTEST_SKIP() << "no data file " << path;
  C3dInfo info;
  const Trajectories t = ReadC3d(path, &info);
  EXPECT_EQ(t.NumMarkers(), f.markers);
  EXPECT_EQ(t.NumFrames(), f.frames);
  EXPECT_NEAR(t.Rate(), f.rate, 0.01);
  EXPECT_NEAR(100.0 * t.MissingFraction(), f.missing_percent, f.missing_tolerance);
  EXPECT_EQ(info.processor, f.processor);
  EXPECT_EQ(info.float_data, f.float_data);
  for (const std::string& label : t.Labels()) EXPECT_FALSE(label.empty());
  // Every valid sample is a finite position in metres within a capture volume.
  for (int fr = 0; fr < t.NumFrames(); ++fr)
    for (int m = 0; m < t.NumMarkers(); ++m) {
      const Sample& s = t.At(fr, m);
      if (!s.Valid()) continue;
      ASSERT_TRUE(s.position.allFinite());
      ASSERT_LT(s.position.norm(), 20.0) << t.Label(m) << " frame " << fr;
      ASSERT_GE(s.residual, 0.0f);
    }
}

INSTANTIATE_TEST_SUITE_P(
    C3dReadme,
    C3dRealFile,
    ::testing::Values(RealFile{"mocap/c3dorg_sample01_Eb015pi.c3d", 26, 450, 50, 1.93, "intel", false},
                      RealFile{"mocap/c3dorg_sample01_Eb015vr.c3d", 26, 450, 50, 1.93, "dec", true},
                      RealFile{"mocap/c3dorg_sample01_Eb015sr.c3d", 26, 450, 50, 1.93, "mips", true},
                      RealFile{"mocap/c3dorg_sample13_Dance.c3d", 40, 499, 65.05, 0.0, "intel", true},
                      RealFile{"mocap/c3dorg_sample20_phasespace_sample.c3d", 40, 701, 30, 4.57, "intel", true},
                      RealFile{"mocap/btk_optitrack_mocap36.c3d", 36, 1380, 100, 16.6, "intel", true},
                      RealFile{"mocap/ezc3d_Qualisys.c3d", 55, 340, 200, 0.0, "intel", true},
                      RealFile{"mocap/ezc3d_BTS.c3d", 22, 675, 100, 51.6, "intel", true},
                      RealFile{"mocap/ktk_tennis_serve.c3d", 39, 1092, 50, 0.0, "intel", true},
                      RealFile{"mocap/ktk_tennis_serve_nan.c3d", 39, 1092, 50, 0.34, "intel", true},
                      RealFile{"mocap/ktk_racing_propulsion.c3d", 41, 700, 69.99, 22.2, "intel", true},
                      RealFile{"mocap/opensim_walking2.c3d", 44, 1249, 250, 50.2, "intel", true},
                      RealFile{"mocap_120hz/85_02.c3d", 41, 810, 120, 0.0, "intel", true},
                      RealFile{"mocap_120hz/HDM_bd_05-01_01_120.c3d", 44, 5920, 120, 0.0, "intel", true},
                      RealFile{"mocap_120hz/03_rolling.c3d", 68, 2305, 175, 23.0, "intel", true, 0.5}));

TEST(C3dRealFiles, Eb015VariantsDecodeToIdenticalCoordinates) {
  const std::string dir = DataDir() + "/mocap/";
  if (!Exists(dir + "c3dorg_sample01_Eb015pi.c3d")) GTEST_SKIP() << "no data";
  const Trajectories pi = ReadC3d(dir + "c3dorg_sample01_Eb015pi.c3d");
  const Trajectories vr = ReadC3d(dir + "c3dorg_sample01_Eb015vr.c3d");
  const Trajectories sr = ReadC3d(dir + "c3dorg_sample01_Eb015sr.c3d");
  ASSERT_EQ(pi.Labels(), vr.Labels());
  ASSERT_EQ(pi.Labels(), sr.Labels());
  EXPECT_EQ(pi.Label(0), "RFT1");
  double lo = 1e9, hi = -1e9;
  for (int f = 0; f < pi.NumFrames(); ++f)
    for (int m = 0; m < pi.NumMarkers(); ++m) {
      ASSERT_EQ(pi.Valid(f, m), vr.Valid(f, m));
      ASSERT_EQ(pi.Valid(f, m), sr.Valid(f, m));
      if (!pi.Valid(f, m)) continue;
      // int16 × scale against float data: equal to float precision (well under a micrometre).
      EXPECT_LT((pi.At(f, m).position - vr.At(f, m).position).norm(), 1e-6);
      EXPECT_EQ(vr.At(f, m).position, sr.At(f, m).position);
      EXPECT_NEAR(pi.At(f, m).residual, vr.At(f, m).residual, 1e-7);
      lo = std::min(lo, pi.At(f, m).position.minCoeff());
      hi = std::max(hi, pi.At(f, m).position.maxCoeff());
    }
  EXPECT_NEAR(lo, -0.239, 0.001);
  EXPECT_NEAR(hi, 2.484, 0.001);
  const GapCount g = CountGaps(pi);
  EXPECT_EQ(g.interior, 1);
  EXPECT_EQ(g.max_interior, 12);
  EXPECT_EQ(g.edge, 11);
}

TEST(C3dRealFiles, TennisServeNanDiffersOnlyInRshoNanSamples) {
  const std::string dir = DataDir() + "/mocap/";
  if (!Exists(dir + "ktk_tennis_serve.c3d")) GTEST_SKIP() << "no data";
  C3dInfo info;
  const Trajectories full = ReadC3d(dir + "ktk_tennis_serve.c3d", &info);
  const Trajectories gaps = ReadC3d(dir + "ktk_tennis_serve_nan.c3d");
  EXPECT_EQ(info.units, "m");
  ASSERT_EQ(full.Labels(), gaps.Labels());
  const int rsho = full.FindMarker("Derrick:RSHO");
  ASSERT_GE(rsho, 0);
  int differing = 0;
  for (int f = 0; f < full.NumFrames(); ++f)
    for (int m = 0; m < full.NumMarkers(); ++m) {
      ASSERT_TRUE(full.Valid(f, m));
      if (!gaps.Valid(f, m)) {
        EXPECT_EQ(m, rsho);
        ++differing;
        continue;
      }
      EXPECT_EQ(full.At(f, m).position, gaps.At(f, m).position) << full.Label(m) << " frame " << f;
    }
  EXPECT_EQ(differing, 145);
  const GapCount g = CountGaps(gaps);
  EXPECT_EQ(g.interior, 10);
  EXPECT_EQ(g.max_interior, 42);
}

TEST(C3dRealFiles, PhasespaceWithoutPointParametersUsesTheHeader) {
  const std::string path = DataDir() + "/mocap/c3dorg_sample20_phasespace_sample.c3d";
  if (!Exists(path)) GTEST_SKIP() << "no data";
  C3dInfo info;
  const Trajectories t = ReadC3d(path, &info);
  EXPECT_FALSE(info.had_point_group);
  EXPECT_EQ(t.Label(0), "M001");
  EXPECT_EQ(t.Label(39), "M040");
  const GapCount g = CountGaps(t);
  EXPECT_EQ(g.interior, 226);
  EXPECT_EQ(g.max_interior, 11);
  EXPECT_EQ(g.never_seen, 1);
}

TEST(C3dRealFiles, KnownFaultsAreWorkedAround) {
  const std::string dir = DataDir() + "/mocap/";
  if (!Exists(dir + "c3dorg_sample13_Dance.c3d")) GTEST_SKIP() << "no data";
  C3dInfo dance;
  const Trajectories d = ReadC3d(dir + "c3dorg_sample13_Dance.c3d", &dance);  // DATA_START = 0
  EXPECT_EQ(d.Label(0), "Channel101");
  EXPECT_EQ(dance.analog_per_frame, 8);
  const Trajectories opti = ReadC3d(dir + "btk_optitrack_mocap36.c3d");  // malformed LABELS
  EXPECT_EQ(opti.Label(0), "Skeleton_Hip2");
  EXPECT_EQ(opti.Label(35), "Skeleton_RFoot2");
  EXPECT_EQ(CountGaps(opti).interior, 0);
  const Trajectories q = ReadC3d(dir + "ezc3d_Qualisys.c3d");
  EXPECT_EQ(q.FirstFrame(), 705);
  const Trajectories bts = ReadC3d(dir + "ezc3d_BTS.c3d");
  EXPECT_EQ(bts.Label(1), "r should");
  const GapCount g = CountGaps(bts);
  EXPECT_EQ(g.interior, 30);
  EXPECT_EQ(g.edge, 43);
  EXPECT_EQ(g.max_interior, 8);
  const Trajectories racing = ReadC3d(dir + "ktk_racing_propulsion.c3d");  // NaN = missing
  EXPECT_EQ(CountGaps(racing).never_seen, 6);
  EXPECT_EQ(CountGaps(racing).interior, 224);
}

TEST(C3dRealFiles, UnlabelledTrajectoriesCanBeLeftOut) {
  const std::string path = DataDir() + "/mocap_120hz/HDM_bd_05-01_01_120.c3d";
  if (!Exists(path)) GTEST_SKIP() << "no data";
  C3dReadOptions options;
  options.keep_unlabelled = false;
  C3dInfo info;
  const Trajectories t = ReadC3d(options, path, &info);
  EXPECT_EQ(info.unlabelled, 3);
  EXPECT_EQ(t.NumMarkers(), 41);
  EXPECT_EQ(t.Label(0), "Bastian:LFHD");
  EXPECT_EQ(t.MissingFraction(), 0.0);
}

// --- Synthetic files.

// Positions that float mm represent exactly (what a C3D file can hold), residuals on the 0.1 mm grid.
Trajectories MakeTrajectories(int markers, int frames, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> coord(-3000.0f, 3000.0f);
  std::uniform_int_distribution<int> residual_step(0, 255), mask(0, 127), kind(0, 19);
  std::vector<std::string> labels;
  for (int m = 0; m < markers; ++m) labels.push_back("marker" + std::to_string(m));
  Trajectories t(labels, frames, 100.0);
  t.SetFirstFrame(7);
  const double step = std::fabs(static_cast<double>(-0.1f));
  for (int f = 0; f < frames; ++f)
    for (int m = 0; m < markers; ++m) {
      const int k = kind(rng);
      if (k == 0) continue;  // missing
      Sample& s = t.At(f, m);
      s.position = Eigen::Vector3d(coord(rng) / 1000.0, coord(rng) / 1000.0, coord(rng) / 1000.0);
      s.residual = static_cast<float>(residual_step(rng) * step / 1000.0);
      s.camera_mask = static_cast<uint8_t>(mask(rng));
      s.provenance = Provenance::kMeasured;
      if (k == 1) {
        s.provenance = Provenance::kPredicted;
        s.method = 3;
        s.residual = -1.0f;
      } else if (k == 2) {
        s.provenance = Provenance::kFilled;
        s.method = 200;
      } else if (k == 3) {
        s.residual = -1.0f;  // measured, residual unknown
      }
    }
  return t;
}

std::string TempPath(const std::string& name) {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir && *dir ? dir : "/tmp") + "/glint_c3d_test_" + std::to_string(::getpid()) + "_" + name;
}

TEST(C3dRoundTrip, ReadsBackIdenticalWithMissingSamplesAndProvenance) {
  const Trajectories t = MakeTrajectories(9, 120, 1);
  ASSERT_GT(t.Count(Provenance::kMissing), 0);
  ASSERT_GT(t.Count(Provenance::kPredicted), 0);
  ASSERT_GT(t.Count(Provenance::kFilled), 0);
  const std::string path = TempPath("roundtrip.c3d");
  WriteC3d(path, t);
  C3dInfo info;
  const Trajectories back = ReadC3d(path, &info);
  std::remove(path.c_str());
  EXPECT_TRUE(back == t);
  EXPECT_EQ(info.processor, "intel");
  EXPECT_TRUE(info.float_data);
  EXPECT_FLOAT_EQ(info.scale, -0.1f);
  EXPECT_EQ(info.units, "mm");
  EXPECT_EQ(back.At(5, 3).method, t.At(5, 3).method);
}

// Where a sample's covariance is known, the residual word holds its RMS 3D uncertainty sqrt(trace Σ)
// (0.1 mm steps), for a predicted sample too; the camera mask and provenance are kept.
TEST(C3dRoundTrip, ResidualWordCarriesTheUncertainty) {
  Trajectories t({"a", "b"}, 3, 100.0);
  for (int f = 0; f < 3; ++f) {
    t.SetMeasured(f, 0, Eigen::Vector3d(0.1, 0.2, 0.3 + f), 0.0004f);
    t.At(f, 0).camera_mask = 0x15;
    t.SetMeasured(f, 1, Eigen::Vector3d(0.5, 0.2, 0.3 + f), 0.0004f);
  }
  t.At(1, 0).covariance = PositionCovariance::Isotropic(0.001);  // sqrt(3) mm
  t.At(2, 0).covariance = PositionCovariance::Isotropic(0.004);
  t.At(2, 0).provenance = Provenance::kPredicted;
  const Trajectories back = ParseC3d(C3dReadOptions(), SerializeC3d(t), "u");
  EXPECT_NEAR(back.At(0, 0).residual, 0.0004, 1e-6);  // no covariance: the residual
  EXPECT_NEAR(back.At(1, 0).residual, 0.0017, 1e-6);  // sqrt(3) mm in 0.1 mm steps
  EXPECT_NEAR(back.At(2, 0).residual, 0.0069, 1e-6);
  EXPECT_EQ(back.At(2, 0).provenance, Provenance::kPredicted);
  EXPECT_EQ(back.At(1, 0).camera_mask, 0x15);
  EXPECT_NEAR(back.At(1, 1).residual, 0.0004, 1e-6);
}

TEST(C3dRoundTrip, FileFollowsTheStandardLayout) {
  const Trajectories t = MakeTrajectories(3, 10, 2);
  const std::string bytes = SerializeC3d(t);
  ASSERT_EQ(bytes.size() % 512, 0u);
  const auto* b = reinterpret_cast<const uint8_t*>(bytes.data());
  using c3d_internal::LoadF32;
  using c3d_internal::LoadI16;
  using c3d_internal::Processor;
  EXPECT_EQ(b[0], 2);
  EXPECT_EQ(b[1], 0x50);
  EXPECT_EQ(LoadI16(b + 2, Processor::kIntel), 3);  // points
  EXPECT_EQ(LoadI16(b + 4, Processor::kIntel), 0);  // analog
  EXPECT_EQ(LoadI16(b + 6, Processor::kIntel), 7);  // first frame
  EXPECT_EQ(LoadI16(b + 8, Processor::kIntel), 16);
  EXPECT_FLOAT_EQ(LoadF32(b + 12, Processor::kIntel), -0.1f);
  const int data_start = LoadI16(b + 16, Processor::kIntel);
  EXPECT_FLOAT_EQ(LoadF32(b + 20, Processor::kIntel), 100.0f);
  EXPECT_EQ(b[512 + 1], 0x50);
  EXPECT_EQ(b[512 + 3], 84);
  EXPECT_EQ(data_start, 2 + b[512 + 2]);
  EXPECT_EQ(bytes.size(), static_cast<size_t>(data_start - 1) * 512 + ((3 * 10 * 16 + 511) / 512) * 512);
  // A missing sample: coordinates 0 and residual -1; a filled one stays a valid point.
  const size_t data = static_cast<size_t>(data_start - 1) * 512;
  for (int f = 0; f < 10; ++f)
    for (int m = 0; m < 3; ++m) {
      const uint8_t* p = b + data + (f * 3 + m) * 16;
      if (!t.Valid(f, m)) {
        EXPECT_EQ(LoadF32(p, Processor::kIntel), 0.0f);
        EXPECT_EQ(LoadF32(p + 12, Processor::kIntel), -1.0f);
      } else {
        EXPECT_GE(LoadF32(p + 12, Processor::kIntel), 0.0f);
      }
    }
}

TEST(C3dRoundTrip, RealFileRewritesToTheSameData) {
  const std::string path = DataDir() + "/mocap/ezc3d_BTS.c3d";
  if (!Exists(path)) GTEST_SKIP() << "no data";
  const Trajectories original = ReadC3d(path);
  C3dInfo info;
  const Trajectories once = ParseC3d(C3dReadOptions(), SerializeC3d(original), "once", &info);
  const double step = std::fabs(info.scale) / 1000.0;  // residual steps of |POINT:SCALE| mm
  ASSERT_EQ(once.Labels(), original.Labels());
  ASSERT_EQ(once.NumFrames(), original.NumFrames());
  EXPECT_EQ(once.Rate(), original.Rate());
  for (int f = 0; f < original.NumFrames(); ++f)
    for (int m = 0; m < original.NumMarkers(); ++m) {
      ASSERT_EQ(once.Valid(f, m), original.Valid(f, m));
      if (!original.Valid(f, m)) continue;
      EXPECT_EQ(once.At(f, m).position, original.At(f, m).position);
      EXPECT_NEAR(once.At(f, m).residual, std::min<double>(original.At(f, m).residual, 255 * step), step / 2 + 1e-9);
      EXPECT_EQ(once.At(f, m).camera_mask, original.At(f, m).camera_mask);
    }
  // Written by us, it then round-trips exactly.
  EXPECT_TRUE(ParseC3d(C3dReadOptions(), SerializeC3d(once), "twice") == once);
}

TEST(C3dRoundTrip, MoreThan255MarkersUseLabels2) {
  const Trajectories t = MakeTrajectories(300, 3, 3);
  const std::string bytes = SerializeC3d(t);
  EXPECT_NE(bytes.find("LABELS2"), std::string::npos);
  EXPECT_TRUE(ParseC3d(C3dReadOptions(), bytes, "many") == t);
}

TEST(C3dRoundTrip, MoreThan65535Frames) {
  Trajectories t({"a"}, 70000, 1000.0);
  for (int f = 0; f < t.NumFrames(); f += 7) t.SetMeasured(f, 0, Eigen::Vector3d(f / 1000.0, 1.0, 2.0), 0.0f);
  std::string bytes = SerializeC3d(t);
  EXPECT_TRUE(ParseC3d(C3dReadOptions(), bytes, "long") == t);
  // Without the 32-bit counts the header's clamped 16-bit last frame falls back to the file size.
  for (const char* name : {"FRAMES", "ACTUAL_END_FIELD"}) {
    const size_t at = bytes.find(name);
    ASSERT_NE(at, std::string::npos);
    bytes[at] = 'Q';
  }
  C3dInfo info;
  EXPECT_EQ(ParseC3d(C3dReadOptions(), bytes, "long", &info).NumFrames(), 70000);
  EXPECT_FALSE(info.warnings.empty());
}

TEST(C3dRoundTrip, EmptyAndDuplicateLabelsAreMadeUnique) {
  Trajectories t({"A", "A", "", "M003"}, 2, 50.0);
  for (int m = 0; m < 4; ++m) t.SetMeasured(0, m, Eigen::Vector3d(0.001 * (m + 1), 0, 0), 0.0f);
  const Trajectories back = ParseC3d(C3dReadOptions(), SerializeC3d(t), "labels");
  EXPECT_EQ(back.Labels(), (std::vector<std::string>{"A", "A_2", "M003_2", "M003"}));
}

// --- Hand-built files: int16 data, missing POINT parameters, model outputs, locked parameters.

struct TestParam {
  int group;  // 1-based group number
  std::string name;
  int type;
  std::vector<int> dims;
  std::string data;
  bool locked = false;
};

std::string I16(std::vector<int> v) {
  c3d_internal::Writer w;
  for (int x : v) w.I16(static_cast<int16_t>(x));
  return w.Bytes();
}

std::string F32(float f) {
  c3d_internal::Writer w;
  w.F32(f);
  return w.Bytes();
}

// An Intel int16 file with `points` points and 4 frames: point p at frame f is (p+1, f, 10) / scale
// (in units), missing where (p + f) % 3 == 2. `groups` are the group names; `params` their entries.
std::string BuildInt16C3d(int points,
                          float scale,
                          int analog,
                          const std::vector<std::string>& groups,
                          const std::vector<TestParam>& params,
                          int header_data_start = 4) {
  c3d_internal::Writer w;
  w.U8(2);
  w.U8(0x50);
  w.I16(static_cast<int16_t>(points));
  w.I16(static_cast<int16_t>(analog));
  w.I16(1);
  w.I16(4);
  w.I16(0);
  w.F32(scale);
  w.I16(static_cast<int16_t>(header_data_start));
  w.I16(analog ? 1 : 0);
  w.F32(25.0f);
  w.PadTo(512);
  w.U8(1);
  w.U8(0x50);
  w.U8(2);
  w.U8(84);
  for (size_t g = 0; g < groups.size(); ++g) {
    w.I8(static_cast<int8_t>(groups[g].size()));
    w.I8(static_cast<int8_t>(-(g + 1)));
    w.Bytes(groups[g]);
    w.I16(3);
    w.U8(0);
  }
  for (size_t i = 0; i < params.size(); ++i) {
    const TestParam& p = params[i];
    w.I8(static_cast<int8_t>(p.locked ? -static_cast<int>(p.name.size()) : static_cast<int>(p.name.size())));
    w.I8(static_cast<int8_t>(p.group));
    w.Bytes(p.name);
    const bool last = i + 1 == params.size();
    w.I16(last ? 0 : static_cast<int16_t>(2 + 2 + p.dims.size() + p.data.size() + 1));
    w.I8(static_cast<int8_t>(p.type));
    w.U8(static_cast<uint8_t>(p.dims.size()));
    for (int d : p.dims) w.U8(static_cast<uint8_t>(d));
    w.Bytes(p.data);
    w.U8(0);
  }
  w.PadTo(3 * 512);
  for (int f = 0; f < 4; ++f) {
    for (int p = 0; p < points; ++p) {
      if ((p + f) % 3 == 2) {
        w.Bytes(I16({0, 0, 0, -1}));
      } else {
        w.Bytes(I16({p + 1, f, 10, (3 << 8) | 4}));
      }
    }
    for (int a = 0; a < analog; ++a) w.I16(12345);
  }
  w.PadToBlock();
  return w.Bytes();
}

TEST(C3dHandBuilt, FileWithoutPointParametersReadsFromTheHeader) {
  const std::string bytes = BuildInt16C3d(3, 2.0f, 5, {}, {});
  C3dInfo info;
  const Trajectories t = ParseC3d(C3dReadOptions(), bytes, "nopoint", &info);
  EXPECT_FALSE(info.had_point_group);
  EXPECT_FALSE(info.float_data);
  EXPECT_EQ(t.NumMarkers(), 3);
  EXPECT_EQ(t.NumFrames(), 4);
  EXPECT_EQ(t.Rate(), 25.0);
  EXPECT_EQ(t.Labels(), (std::vector<std::string>{"M001", "M002", "M003"}));
  for (int f = 0; f < 4; ++f)
    for (int p = 0; p < 3; ++p) {
      // Frame 0 of point 0 is (1, 0, 10) × 2 mm: valid; x = y = z = 0 never occurs here.
      ASSERT_EQ(t.Valid(f, p), (p + f) % 3 != 2) << f << " " << p;
      if (!t.Valid(f, p)) continue;
      EXPECT_EQ(t.At(f, p).position, Eigen::Vector3d(2.0 * (p + 1), 2.0 * f, 20.0) / 1000.0);
      EXPECT_FLOAT_EQ(t.At(f, p).residual, 4 * 2.0f / 1000.0f);
      EXPECT_EQ(t.At(f, p).camera_mask, 3);
    }
}

TEST(C3dHandBuilt, PointParametersModelOutputsAndLockedEntries) {
  const std::vector<TestParam> params = {
      {1, "USED", 2, {}, I16({4})},
      {1, "SCALE", 4, {}, F32(0.5f), /*locked=*/true},
      {1, "RATE", 4, {}, F32(60.0f)},
      {1, "DATA_START", 2, {}, I16({0})},  // a known fault: the header is right
      {1, "UNITS", -1, {2}, "cm"},
      {1, "LABELS", -1, {5, 4}, "LHip AHEELTOE  LKnee"},
      {1, "ANGLES", -1, {5, 2}, "LHip LKnee"},
      {2, "NAME", -1, {3}, "Bob"},
  };
  // A parameter stored with a negative id (locked-group fault), after its group.
  C3dInfo info;
  const Trajectories t =
      ParseC3d(C3dReadOptions(), BuildInt16C3d(5, 1.0f, 0, {"POINT", "SUBJECT"}, params), "p", &info);
  EXPECT_TRUE(info.had_point_group);
  EXPECT_EQ(info.model_outputs_skipped, 2);
  EXPECT_EQ(info.units, "cm");
  EXPECT_EQ(t.Labels(), (std::vector<std::string>{"AHEEL", "TOE"}));  // USED = 4 of 5, LHip/LKnee left out
  EXPECT_EQ(t.Rate(), 60.0);
  ASSERT_TRUE(t.Valid(0, 0));
  EXPECT_EQ(t.At(0, 0).position, Eigen::Vector3d(0.5 * 2, 0.0, 0.5 * 10) / 100.0);  // point 1 (2, 0, 10)
}

TEST(C3dHandBuilt, ParameterWithNegativeIdIsStillRead) {
  std::vector<TestParam> params = {{1, "USED", 2, {}, I16({2})}, {1, "LABELS", -1, {2, 2}, "P1P2"}};
  std::string bytes = BuildInt16C3d(2, 1.0f, 0, {"POINT"}, params);
  // Flip LABELS' id byte to -1 (the group's id), as some writers do for locked parameters.
  const size_t at = bytes.find("LABELS");
  ASSERT_NE(at, std::string::npos);
  bytes[at - 1] = static_cast<char>(-1);
  const Trajectories t = ParseC3d(C3dReadOptions(), bytes, "negid");
  EXPECT_EQ(t.Labels(), (std::vector<std::string>{"P1", "P2"}));
}

// --- Bad input.

void ExpectErrorOrSuccess(const std::string& bytes, const std::string& what) {
  try {
    ParseC3d(C3dReadOptions(), bytes, what);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": not a glint::Error: " << e.what();
  }
}

TEST(C3dBadInput, NotAC3dFile) {
  EXPECT_THROW(ParseC3d(C3dReadOptions(), "", "empty"), Error);
  EXPECT_THROW(ParseC3d(C3dReadOptions(), std::string(600, 'x'), "text"), Error);
  try {
    ReadC3d("/nonexistent/file.c3d");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/file.c3d"), std::string::npos);
  }
  try {
    ParseC3d(C3dReadOptions(), std::string(600, 'x'), "text.c3d");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("text.c3d: C3D: byte 1"), std::string::npos) << e.what();
  }
}

TEST(C3dBadInput, TruncatedFilesGiveErrorsAtEveryLength) {
  const std::string full = SerializeC3d(MakeTrajectories(4, 30, 4));
  const size_t data_start =
      c3d_internal::LoadU16(reinterpret_cast<const uint8_t*>(full.data()) + 16, c3d_internal::Processor::kIntel);
  const size_t data_end = (data_start - 1) * 512 + 4 * 30 * 16;
  // Every length through the header and parameters, then a stride through the data.
  for (size_t len = 0; len < full.size(); len += (len < 2048 ? 1 : 37)) {
    const std::string cut = full.substr(0, len);
    try {
      ParseC3d(C3dReadOptions(), cut, "cut");
      // Only a cut inside the final padding may succeed.
      EXPECT_GE(len, data_end) << len;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("cut: C3D"), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "length " << len << ": " << e.what();
    }
  }
}

TEST(C3dBadInput, TruncatedRealFile) {
  const std::string path = DataDir() + "/mocap/c3dorg_sample01_Eb015pi.c3d";
  if (!Exists(path)) GTEST_SKIP() << "no data";
  const std::string full = Slurp(path);
  for (size_t len = 0; len < full.size(); len += (len < 4096 ? 7 : 1031))
    ExpectErrorOrSuccess(full.substr(0, len), "Eb015");
  try {
    ParseC3d(C3dReadOptions(), full.substr(0, full.size() / 2), "half.c3d");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
}

TEST(C3dBadInput, RandomByteCorruptionNeverCrashes) {
  std::mt19937 rng(20240613);
  std::vector<std::string> originals = {SerializeC3d(MakeTrajectories(5, 20, 5)),
                                        BuildInt16C3d(3, 1.0f, 2, {"POINT"}, {{1, "USED", 2, {}, I16({3})}})};
  for (const char* name : {"/mocap/c3dorg_sample01_Eb015vr.c3d", "/mocap/c3dorg_sample13_Dance.c3d"}) {
    const std::string path = DataDir() + name;
    if (Exists(path)) originals.push_back(Slurp(path));
  }
  for (const std::string& original : originals) {
    for (int trial = 0; trial < 150; ++trial) {
      std::string bytes = original;
      const int changes = std::uniform_int_distribution<int>(1, 16)(rng);
      // Mostly the header and parameters, where corruption changes the structure.
      const size_t hot = std::min<size_t>(bytes.size(), 4096);
      for (int c = 0; c < changes; ++c) {
        const size_t at = (trial % 4 == 0) ? std::uniform_int_distribution<size_t>(0, bytes.size() - 1)(rng)
                                           : std::uniform_int_distribution<size_t>(0, hot - 1)(rng);
        bytes[at] = static_cast<char>(std::uniform_int_distribution<int>(0, 255)(rng));
      }
      if (trial % 5 == 0) bytes.resize(std::uniform_int_distribution<size_t>(0, bytes.size())(rng));
      ExpectErrorOrSuccess(bytes, "corrupt");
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

Trajectories ReadFault(const std::string& name) { return ReadC3d(FaultPath(name)); }

TEST(C3dFaults, ValuesBeyondFloatRangeAreRefusedByTheWriterNotWrittenAsInf) {
  if (!Exists(FaultPath("README.md"))) GTEST_SKIP() << "no " << FaultPath("");
  for (const char* name : {"c3d_b0_par_SCALE_1e+38.c3d",
                           "c3d_b1_par_SCALE_3.4e+38.c3d",
                           "c3d_hand_int16_scale_3e38.c3d",
                           "c3d_b4_data_big_xyz.c3d"}) {
    const Trajectories t = ReadFault(name);
    EXPECT_THROW(SerializeC3d(t), Error) << name;
    ExpectWrittenBackOrRefused(t, name);
  }
}

TEST(C3dFaults, DuplicateLongestLabelsStayWithinTheFormat) {
  if (!Exists(FaultPath("README.md"))) GTEST_SKIP();
  const Trajectories t = ReadFault("c3d_hand_labels_255x255.c3d");
  ASSERT_GE(t.NumMarkers(), 2);
  for (const std::string& l : t.Labels()) EXPECT_LE(l.size(), 255u);
  EXPECT_NE(t.Label(0), t.Label(1));
  EXPECT_TRUE(ParseC3d(C3dReadOptions(), SerializeC3d(t), "back.c3d") == t);
}

TEST(C3dFaults, ZeroPointsWithHugeFrameCountsReadTheHeaderAndWriteBack) {
  if (!Exists(FaultPath("README.md"))) GTEST_SKIP();
  for (const char* name : {"c3d_hand_zero_pts_trialfields.c3d", "c3d_hand_zero_pts_longframes_2e9.c3d"}) {
    const auto start = std::chrono::steady_clock::now();
    const Trajectories t = ReadFault(name);
    EXPECT_LE(t.NumFrames(), 65535) << name;
    EXPECT_EQ(t.NumMarkers(), 0);
    EXPECT_TRUE(ParseC3d(C3dReadOptions(), SerializeC3d(t), "back.c3d") == t) << name;
    ExpectWrittenBackOrRefused(t, name);
    EXPECT_LT(testdata::SecondsSince(start), 2.0) << name;
  }
}

TEST(C3dFaults, LabelsThatAreNotUtf8AreRead) {
  if (!Exists(FaultPath("README.md"))) GTEST_SKIP();
  const Trajectories t = ReadFault("c3d_b0_par_LABELS_utf8junk.c3d");
  EXPECT_GT(t.NumMarkers(), 0);
  ExpectWrittenBackOrRefused(t, "utf8junk");
}

TEST(C3dWriter, ZeroFramesReadBack) {
  Trajectories t({"a", "b"}, 0, 100.0);
  const Trajectories back = ParseC3d(C3dReadOptions(), SerializeC3d(t), "empty.c3d");
  EXPECT_TRUE(back == t);
}

TEST(C3dWriter, RatesOutsideTheDocumentedRangeAreErrors) {
  for (double rate : {1e308, 1e-308, 5e-324, -1.0, std::nan(""), 1e6}) {
    Trajectories t({"a"}, 1, rate);
    t.SetMeasured(0, 0, Eigen::Vector3d(1, 2, 3));
    EXPECT_THROW(SerializeC3d(t), Error) << rate;
    EXPECT_THROW(SerializeTrc(t), Error) << rate;
    EXPECT_THROW(SerializeCsv(t), Error) << rate;
  }
}

TEST(C3dWriter, CoordinatesBeyondFloatAreErrorsNamingTheMarker) {
  Trajectories t({"knee"}, 2, 100.0);
  t.SetMeasured(1, 0, Eigen::Vector3d(1e36, 0, 0));
  try {
    SerializeC3d(t);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("knee"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace glint
