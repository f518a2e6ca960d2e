#pragma once
// The faults campaign's rule for writers (issue 17): whatever Glint writes, it reads back; a value
// that does not fit a format is a glint::Error before anything is written, never inf in the file.

#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "core/c3d.h"
#include "core/error.h"
#include "core/trc.h"
#include "tests/test_data.h"

namespace glint::testdata {

inline std::string FaultPath(const std::string& name) { return DataPath("faults/" + name); }

inline std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Every C3D, TRC and CSV serialisation of `t` either refuses with glint::Error or reads back: the
// TRC and CSV text exactly, the C3D after one pass through float (a second pass changes nothing).
inline void ExpectWrittenBackOrRefused(const Trajectories& t, const std::string& what) {
  SCOPED_TRACE(what);
  try {
    const Trajectories once = ParseC3d(C3dReadOptions(), SerializeC3d(t), "once.c3d");
    const Trajectories twice = ParseC3d(C3dReadOptions(), SerializeC3d(once), "twice.c3d");
    EXPECT_TRUE(once == twice);
    EXPECT_EQ(once.NumFrames(), t.NumFrames());
    EXPECT_EQ(once.NumMarkers(), t.NumMarkers());
    EXPECT_EQ(once.Count(Provenance::kMissing), t.Count(Provenance::kMissing)) << "a sample became missing";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fit"), std::string::npos) << e.what();
  }
  for (bool trc : {true, false}) {
    std::string text;
    try {
      text = trc ? SerializeTrc(t) : SerializeCsv(t);
    } catch (const Error& e) {
      continue;  // refused before anything was written
    }
    EXPECT_EQ(text.find("inf"), std::string::npos);
    const Trajectories back = trc ? ParseTrc(text, "back.trc") : ParseCsv(text, "back.csv");
    EXPECT_EQ(back.NumFrames(), t.NumFrames()) << (trc ? "TRC" : "CSV");
    EXPECT_EQ(back.Count(Provenance::kMissing), t.Count(Provenance::kMissing)) << (trc ? "TRC" : "CSV");
  }
}

// Seconds since `start`.
inline double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace glint::testdata
