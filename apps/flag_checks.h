#pragma once
// Checks of command-line values done before any work starts: numeric flags in a range (NaN and inf
// refused, which CLI::Range lets through), and output paths that can be written.

#include <string>

#include <CLI/CLI.hpp>

namespace glint::apps {

// A CLI11 validator: a finite number within [lo, hi].
CLI::Validator FiniteRange(double lo, double hi);

// Throws glint::Error naming `flag` unless a file can be created at `path` (its folder exists and is
// writable); nothing is left behind.
void CheckOutputFile(const std::string& flag, const std::string& path);

}  // namespace glint::apps
