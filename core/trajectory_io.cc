// ReadTrajectories / WriteTrajectories (dispatch on the extension) and the helpers shared by the
// trajectory file formats.

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "core/c3d.h"
#include "core/error.h"
#include "core/trajectories.h"
#include "core/trajectory_io_internal.h"
#include "core/trc.h"

namespace glint {
namespace io_internal {

std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the file for reading");
  std::ostringstream os;
  os << in.rdbuf();
  if (in.bad()) throw Error(path + ": read error");
  return os.str();
}

void WriteFileBytes(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp-glint";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(path + ": cannot open the file for writing");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw Error(path + ": write error");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw Error(path + ": cannot replace the file");
  }
}

std::string Trim(const std::string& s) {
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\0'; };
  size_t b = 0, e = s.size();
  while (b < e && blank(s[b])) ++b;
  while (e > b && blank(s[e - 1])) --e;
  return s.substr(b, e - b);
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

double UnitsPerMetre(const std::string& units) {
  const std::string u = Lower(Trim(units));
  if (u == "mm" || u == "millimeter" || u == "millimeters" || u == "millimetre" || u == "millimetres") return 1000.0;
  if (u == "cm" || u == "centimeter" || u == "centimeters" || u == "centimetre" || u == "centimetres") return 100.0;
  if (u == "dm") return 10.0;
  if (u == "m" || u == "meter" || u == "meters" || u == "metre" || u == "metres") return 1.0;
  return 0.0;
}

void CheckRate(double rate_hz, const std::string& source, const std::string& field) {
  if (RateInRange(rate_hz)) return;
  throw Error(source + ": " + field + " " + FormatShortest(rate_hz) + " Hz: expected a frame rate between " +
              FormatShortest(kMinRateHz) + " and " + FormatShortest(kMaxRateHz) + " Hz");
}

int RepairLabels(std::vector<std::string>* labels, size_t max_length) {
  int changed = 0;
  for (std::string& label : *labels)
    if (label.size() > max_length) {
      label.resize(max_length);
      ++changed;
    }
  std::set<std::string> used;
  // Labels that are fine keep their names; only empty and repeated ones are renamed, so first
  // collect the names that stay.
  std::set<std::string> original;
  for (const std::string& l : *labels) original.insert(l);
  for (size_t i = 0; i < labels->size(); ++i) {
    std::string& label = (*labels)[i];
    if (!label.empty() && used.count(label) == 0) {
      used.insert(label);
      continue;
    }
    std::string candidate;
    if (label.empty()) {
      char buf[32];
      std::snprintf(buf, sizeof(buf), "M%03zu", i + 1);
      candidate = buf;
      for (int k = 2; used.count(candidate) || original.count(candidate); ++k)
        candidate = std::string(buf) + "_" + std::to_string(k);
    } else {
      for (int k = 2;; ++k) {
        const std::string suffix = "_" + std::to_string(k);
        const size_t keep =
            max_length == std::string::npos ? label.size() : std::min(label.size(), max_length - suffix.size());
        candidate = label.substr(0, keep) + suffix;
        if (!used.count(candidate) && !original.count(candidate)) break;
      }
    }
    label = candidate;
    used.insert(label);
    ++changed;
  }
  return changed;
}

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::string cur;
  const size_t bom = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;  // a UTF-8 byte-order mark
  for (size_t i = bom; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n' || c == '\r') {
      lines.push_back(cur);
      cur.clear();
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) lines.push_back(cur);
  return lines;
}

std::vector<std::string> SplitFields(const std::string& line, char sep) {
  std::vector<std::string> fields;
  if (sep == ' ') {
    std::string cur;
    for (char c : line) {
      if (c == ' ' || c == '\t') {
        if (!cur.empty()) fields.push_back(cur);
        cur.clear();
      } else {
        cur += c;
      }
    }
    if (!cur.empty()) fields.push_back(cur);
    return fields;
  }
  size_t start = 0;
  while (true) {
    const size_t pos = line.find(sep, start);
    if (pos == std::string::npos) {
      fields.push_back(line.substr(start));
      break;
    }
    fields.push_back(line.substr(start, pos - start));
    start = pos + 1;
  }
  return fields;
}

bool ParseNumber(const std::string& field, double* value) {
  const std::string t = Trim(field);
  if (t.empty()) return false;
  const std::string l = Lower(t);
  if (l == "nan" || l == "-nan" || l == "+nan" || l == "nan(ind)" || l == "-nan(ind)" || l == "na") {
    *value = std::nan("");
    return true;
  }
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (end == t.c_str() || *end != '\0') return false;
  *value = v;
  return true;
}

namespace {

// The value `text` reads back as (std::from_chars: exact and, unlike strtod on numbers near the
// limits of double, fast); NaN when it does not read.
double ReadBack(const char* text) {
  double v = std::numeric_limits<double>::quiet_NaN();
  std::from_chars(text, text + std::strlen(text), v);
  return v;
}

// The fewest significant digits that read back as v (std::to_chars' shortest scientific form),
// at least 6 and at most 17: where the search of "%.*g" starts.
int ShortestDigits(double v) {
  char sci[40];
  const std::to_chars_result r = std::to_chars(sci, sci + sizeof(sci), v, std::chars_format::scientific);
  if (r.ec != std::errc() || !std::isfinite(v)) return 6;
  int digits = 0;
  for (const char* c = sci; c < r.ptr && *c != 'e'; ++c) digits += std::isdigit(static_cast<unsigned char>(*c)) ? 1 : 0;
  return std::clamp(digits, 6, 17);
}

}  // namespace

// "%.*g" at the smallest precision (>= 6) that reads back exactly. The search starts at the
// shortest round-trip digit count, which almost always is the answer (one format and one read
// instead of up to twelve of each).
std::string FormatShortest(double v) {
  char buf[40];
  for (int precision = ShortestDigits(v); precision <= 17; ++precision) {
    std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
    if (ReadBack(buf) == v) break;
  }
  return buf;
}

std::string FormatScaled(double v, double multiplier) {
  char buf[40];
  const double scaled = v * multiplier;
  // From 6: a shorter decimal than scaled's own shortest may still read back to v through the division.
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof(buf), "%.*g", precision, scaled);
    if (ReadBack(buf) / multiplier == v) return buf;
  }
  // No decimal reads back exactly through the division: the closest is good to 1 ulp.
  std::snprintf(buf, sizeof(buf), "%.17g", scaled);
  return buf;
}

}  // namespace io_internal

namespace {

std::string Extension(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return io_internal::Lower(path.substr(dot + 1));
}

}  // namespace

Trajectories ReadTrajectories(const std::string& path) {
  const std::string ext = Extension(path);
  if (ext == "c3d") return ReadC3d(path);
  if (ext == "trc") return ReadTrc(path);
  if (ext == "csv") return ReadCsv(path);
  throw Error(path + ": unknown trajectory file type \"." + ext + "\"; expected .c3d, .trc or .csv");
}

void WriteTrajectories(const std::string& path, const Trajectories& trajectories) {
  const std::string ext = Extension(path);
  if (ext == "c3d") return WriteC3d(path, trajectories);
  if (ext == "trc") return WriteTrc(path, trajectories);
  if (ext == "csv") return WriteCsv(path, trajectories);
  throw Error(path + ": unknown trajectory file type \"." + ext + "\"; expected .c3d, .trc or .csv");
}

}  // namespace glint
