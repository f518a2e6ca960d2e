#pragma once
// Where the real third-party recordings live (DESIGN.md, "Real data"): $GLINT_DATA when set, else the
// folder CMake was configured with (GLINT_DATA, by default ../shared/data beside the checkout).

#include <cstdlib>
#include <string>

#include <sys/stat.h>

namespace glint::testdata {

inline std::string DataDir() {
  if (const char* env = std::getenv("GLINT_DATA"); env != nullptr && *env) return env;
  return GLINT_DATA_DIR;
}

// DataDir() + "/" + relative.
inline std::string DataPath(const std::string& relative) { return DataDir() + "/" + relative; }

inline bool Exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

}  // namespace glint::testdata
