#include "apps/flag_checks.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <unistd.h>

#include "capture/mirrored_cameras.h"
#include "core/error.h"
#include "reconstruct/time_alignment.h"

namespace glint::apps {

CLI::Validator FiniteRange(double lo, double hi) {
  const std::string range = "[" + CLI::detail::to_string(lo) + ", " + CLI::detail::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || *end != '\0' || !std::isfinite(v) || v < lo || v > hi)
          return "expected a finite number in " + range + ", found \"" + text + "\"";
        return "";
      },
      "NUMBER in " + range);
}

void CheckOutputFile(const std::string& flag, const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error(flag + " " + path + ": is a folder; expected a file name");
  const fs::path parent = fs::path(path).has_parent_path() ? fs::path(path).parent_path() : fs::path(".");
  if (!fs::is_directory(parent, ec))
    throw Error(flag + " " + path + ": the folder " + parent.string() + " does not exist");
  if (::access(parent.c_str(), W_OK) != 0)
    throw Error(flag + " " + path + ": the folder " + parent.string() + " is not writable");
}

void CheckOutputFolder(const std::string& flag, const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path folder = fs::absolute(fs::path(path), ec).lexically_normal();
  fs::path existing = folder;
  while (!fs::exists(existing, ec) && existing.has_relative_path()) existing = existing.parent_path();
  if (existing == folder && !fs::is_directory(existing, ec))
    throw Error(flag + " " + path + ": is a file; expected a folder");
  if (!fs::is_directory(existing, ec))
    throw Error(flag + " " + path + ": " + existing.string() + " is a file, so the folder cannot be made");
  if (::access(existing.c_str(), W_OK) != 0)
    throw Error(flag + " " + path + ": the folder " + existing.string() + " is not writable");
}

Rig ReadRigForUse(const std::string& path) {
  Rig rig = ReadRig(path);
  try {
    capture::MirroredCameras(rig);
    reconstruct::RigTimeOffsets(rig);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  return rig;
}

}  // namespace glint::apps
