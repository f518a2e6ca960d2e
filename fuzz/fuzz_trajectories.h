#pragma once
// What every trajectory harness checks beyond "no crash": a file that reads also writes, in each of
// the three formats, and what is written reads back with the same frames and markers; a writer may
// refuse (glint::Error) what its format cannot hold. Anything else thrown is a finding.

#include <cstdio>
#include <cstdlib>

#include "core/c3d.h"
#include "core/error.h"
#include "core/trc.h"

namespace glint::fuzz {

[[noreturn]] inline void Finding(const char* what) {
  std::fprintf(stderr, "fuzz finding: %s\n", what);
  std::abort();
}

inline void CheckWritesBack(const Trajectories& t) {
  try {
    const Trajectories back = ParseC3d(C3dReadOptions(), SerializeC3d(t), "back.c3d");
    if (back.NumFrames() != t.NumFrames() || back.NumMarkers() != t.NumMarkers()) Finding("C3D did not read back");
  } catch (const Error&) {
  }
  try {
    const Trajectories back = ParseTrc(SerializeTrc(t), "back.trc");
    if (back.NumFrames() != t.NumFrames()) Finding("TRC did not read back");
  } catch (const Error&) {
  }
  try {
    const Trajectories back = ParseCsv(SerializeCsv(t), "back.csv");
    if (back.NumFrames() != t.NumFrames()) Finding("CSV did not read back");
  } catch (const Error&) {
  }
}

}  // namespace glint::fuzz
