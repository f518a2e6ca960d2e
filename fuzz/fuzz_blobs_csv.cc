// libFuzzer harness: blobs.csv and timestamps.csv (core/recording.cc), read from a file as Glint does.

#include <cstdint>
#include <cstdio>
#include <string>

#include <unistd.h>

#include "core/error.h"
#include "core/recording.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/glint_fuzz_blobs_" + std::to_string(::getpid()) + ".csv";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    glint::ReadBlobsCsv(path);
  } catch (const glint::Error&) {
  }
  try {
    glint::ReadTimestampsCsv(path);
  } catch (const glint::Error&) {
  }
  return 0;
}
