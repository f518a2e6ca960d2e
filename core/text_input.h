#pragma once
// Small guards for every text format Glint reads (TRC, CSV, timestamps.csv, blobs.csv, rig and
// rigid-body JSON): a UTF-8 byte-order mark, as Windows editors write it, is skipped; JSON nesting is
// bounded before a parser recurses into it.

#include <string>

namespace glint {

// Deepest JSON nesting Glint reads (a rig file nests 3 deep; extra fields may add a few levels).
inline constexpr int kMaxJsonDepth = 64;

// `text` without a leading UTF-8 byte-order mark (EF BB BF).
std::string WithoutUtf8Bom(const std::string& text);
// Removes a leading UTF-8 byte-order mark in place; true if there was one.
bool StripUtf8Bom(std::string* text);

// Throws glint::Error naming `source` and the byte offset if arrays and objects nest deeper than
// `max_depth` (strings are skipped, so brackets inside them do not count).
void CheckJsonNesting(const std::string& text, const std::string& source, int max_depth = kMaxJsonDepth);

}  // namespace glint
