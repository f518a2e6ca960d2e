// libFuzzer harness: the TRC reader (core/trc.cc), then the writers on what it read.

#include <cstdint>
#include <string>

#include "fuzz/fuzz_trajectories.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  glint::Trajectories t;
  try {
    t = glint::ParseTrc(bytes, "fuzz.trc");
  } catch (const glint::Error&) {
    return 0;
  }
  if (static_cast<int64_t>(t.NumFrames()) * t.NumMarkers() < 100000)
    glint::fuzz::CheckWritesBack(t);  // larger: slow under ASan, not a finding
  return 0;
}
