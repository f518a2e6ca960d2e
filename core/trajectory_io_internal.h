#pragma once
// Helpers shared by the trajectory file formats (C3D, TRC, CSV); not part of the public API.

#include <string>
#include <vector>

namespace glint::io_internal {

// The whole file as bytes; throws glint::Error naming the path if it cannot be read.
std::string ReadFileBytes(const std::string& path);
// Writes through a temporary file beside `path` and renames it, so a failed write leaves no half
// file; throws glint::Error naming the path.
void WriteFileBytes(const std::string& path, const std::string& bytes);

// Without leading and trailing spaces, tabs, CR/LF and NULs.
std::string Trim(const std::string& s);
std::string Lower(std::string s);

// Length units per metre for a units string ("mm" -> 1000, "cm" -> 100, "m" -> 1; also the long
// spellings), 0 if the string is not a known length unit.
double UnitsPerMetre(const std::string& units);

// Makes every label non-empty ("M012" for the 12th, 1-based) and unique (a repeated label gets
// "_2", "_3", ...), at most `max_length` bytes long (longer labels are cut so that the suffix fits).
// Returns how many labels were changed.
int RepairLabels(std::vector<std::string>* labels, size_t max_length = std::string::npos);
// Throws glint::Error naming `source` and `field` unless the rate is 0 (unknown) or in range.
void CheckRate(double rate_hz, const std::string& source, const std::string& field);

// Splits a text file into lines (LF or CRLF; a lone CR also ends a line).
std::vector<std::string> SplitLines(const std::string& text);
// Splits on `sep`; a space separator splits on runs of spaces and tabs instead (no empty fields).
std::vector<std::string> SplitFields(const std::string& line, char sep);
// Parses a whole field as a number; NaN for "nan"/"NaN" tokens. False if it is not a number.
bool ParseNumber(const std::string& field, double* value);
// The shortest decimal text that reads back as exactly `v` (at most 17 significant digits).
std::string FormatShortest(double v);
// `v` with a scale: the shortest text t such that strtod(t) / divisor == v, when there is one.
std::string FormatScaled(double v, double multiplier);

}  // namespace glint::io_internal
