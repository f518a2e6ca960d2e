// libFuzzer harness: the recording folder index (core/recording.cc). Each input line is a file to
// create below a fresh folder ("cam0/000001.png", "rig.json", ...; at most 16, empty files except
// rig.json and timestamps.csv, which get the rest of the input after a line "--").

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "core/error.h"
#include "core/recording.h"

namespace fs = std::filesystem;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fs::path root = fs::temp_directory_path() / ("glint_fuzz_recording_" + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(root, ec);
  fs::create_directories(root, ec);
  const std::string input(reinterpret_cast<const char*>(data), size);
  const size_t split = input.find("\n--\n");
  const std::string names = input.substr(0, split);
  const std::string body = split == std::string::npos ? "" : input.substr(split + 4);
  size_t start = 0;
  for (int n = 0; n < 16 && start < names.size(); ++n) {
    size_t end = names.find('\n', start);
    if (end == std::string::npos) end = names.size();
    const std::string name = names.substr(start, end - start);
    start = end + 1;
    if (name.empty() || name.find("..") != std::string::npos || name[0] == '/' || name.find('\0') != std::string::npos)
      continue;
    const fs::path p = root / name;
    fs::create_directories(p.parent_path(), ec);
    std::ofstream(p, std::ios::binary) << ((name == "rig.json" || name == "timestamps.csv") ? body : "");
  }
  try {
    glint::ReadRecordingIndex(root.string());
  } catch (const glint::Error&) {
  }
  return 0;
}
