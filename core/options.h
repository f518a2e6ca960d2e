#pragma once
// The options convention of the code base: every options struct has
//
//   std::string Check() const;  // empty if the options are usable, else what is wrong, naming the field
//
// (e.g. "PiazzaOptions.backlog_frames must be at least 4"); an options struct that embeds another
// returns the embedded one's problem. CheckOptions turns a problem into a glint::Error: options come
// from a user (a flag, a configuration file), so bad options are the user's error, not a bug in Glint.

#include <string>

#include "core/error.h"

namespace glint {

// Throws glint::Error("<context>: <problem>") (only the problem when `context` is empty) when
// options.Check() reports one.
template <class Options>
void CheckOptions(const Options& options, const std::string& context = {}) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw Error(context.empty() ? problem : context + ": " + problem);
}

}  // namespace glint
