#pragma once
// Checks of command-line values done before any work starts: numeric flags in a range (NaN and inf
// refused, which CLI::Range lets through), output paths that can be written, and rig files whose
// camera fields the pipeline reads later.

#include <string>

#include <CLI/CLI.hpp>

#include "core/rig.h"

namespace glint::apps {

// A CLI11 validator: a finite number within [lo, hi].
CLI::Validator FiniteRange(double lo, double hi);

// Throws glint::Error naming `flag` unless a file can be created at `path` (its folder exists and is
// writable); nothing is left behind.
void CheckOutputFile(const std::string& flag, const std::string& path);

// Throws glint::Error naming `flag` unless `path` is a writable folder or can be created as one (no
// file in the way; its nearest existing ancestor is a writable folder); nothing is created.
void CheckOutputFolder(const std::string& flag, const std::string& path);

// ReadRig(path), and the camera fields the pipeline reads later checked now, naming the file: each
// camera's "mirrored" (capture/mirrored_cameras.h) and "time_offset_s" (reconstruct/time_alignment.h).
Rig ReadRigForUse(const std::string& path);

}  // namespace glint::apps
