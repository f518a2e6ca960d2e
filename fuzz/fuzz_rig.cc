// libFuzzer harness: the rig JSON reader (core/rig.cc); a rig that reads writes and reads back.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "core/rig.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  glint::Rig rig;
  try {
    rig = glint::ParseRig(text, "fuzz.json");
  } catch (const glint::Error&) {
    return 0;
  }
  const std::string written = glint::SerializeRig(rig);
  try {
    const glint::Rig back = glint::ParseRig(written, "back.json");
    if (back.NumCameras() != rig.NumCameras() || glint::SerializeRig(back) != written) {
      std::fprintf(stderr, "fuzz finding: the rig did not read back identical\n");
      std::abort();
    }
  } catch (const glint::Error& e) {
    std::fprintf(stderr, "fuzz finding: a written rig does not read: %s\n", e.what());
    std::abort();
  }
  return 0;
}
