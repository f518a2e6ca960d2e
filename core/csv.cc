// Plain CSV trajectories: "frame,time,<label>_x,<label>_y,<label>_z,..." in metres, or headerless
// x,y,z triplets. A marker's three columns may be followed by the six of its position covariance,
// "<label>_cxx,_cxy,_cxz,_cyy,_cyz,_czz" (m², the upper triangle; blank where unknown): Glint writes
// them when any sample of the file has one.

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/trajectory_io_internal.h"
#include "core/trc.h"

namespace glint {
namespace {

using io_internal::Lower;
using io_internal::ParseNumber;
using io_internal::Trim;

[[noreturn]] void Fail(const std::string& source, size_t line, const std::string& what) {
  throw Error(source + ": CSV line " + std::to_string(line) + ": " + what);
}

char DetectSeparator(const std::string& line) {
  if (line.find(',') != std::string::npos) return ',';
  if (line.find('\t') != std::string::npos) return '\t';
  if (line.find(';') != std::string::npos) return ';';
  return ' ';
}

std::vector<std::string> Fields(const std::string& line, char sep) {
  std::vector<std::string> f = io_internal::SplitFields(line, sep);
  for (std::string& s : f) s = Trim(s);
  // A trailing separator leaves one empty field: drop it.
  if (f.size() > 1 && f.back().empty() && sep != ' ') f.pop_back();
  return f;
}

// "hip_x" -> ("hip", 0); also "hip.X", "hip X", "hip:x". Axis -1 if the name has no axis suffix.
std::pair<std::string, int> SplitAxis(const std::string& name) {
  if (name.size() >= 2) {
    const char a = static_cast<char>(std::tolower(static_cast<unsigned char>(name.back())));
    const char sep = name[name.size() - 2];
    if ((a == 'x' || a == 'y' || a == 'z') && (sep == '_' || sep == '.' || sep == ' ' || sep == ':'))
      return {name.substr(0, name.size() - 2), a - 'x'};
  }
  return {name, -1};
}

constexpr const char* kCovarianceSuffix[6] = {"_cxx", "_cxy", "_cxz", "_cyy", "_cyz", "_czz"};

// "hip_cyz" -> ("hip", 4): the covariance element of kCovarianceSuffix; -1 for another name.
int CovarianceColumn(const std::string& name, std::string* label) {
  if (name.size() < 5) return -1;
  const std::string suffix = Lower(name.substr(name.size() - 4));
  for (int k = 0; k < 6; ++k)
    if (suffix == kCovarianceSuffix[k]) {
      *label = name.substr(0, name.size() - 4);
      return k;
    }
  return -1;
}

// The covariance of marker m from its six columns of `fields` (cov_col[6 m + k], -1: no column);
// unknown where a field is missing, blank or not a finite number.
PositionCovariance ReadCovariance(const std::vector<std::string>& fields, const std::vector<int>& cov_col, int m) {
  PositionCovariance c;
  if (cov_col.empty() || cov_col[6 * m] < 0) return c;
  for (int k = 0; k < 6; ++k) {
    const size_t col = static_cast<size_t>(cov_col[6 * m + k]);
    double v;
    if (col >= fields.size() || !ParseNumber(fields[col], &v) || !std::isfinite(v)) return PositionCovariance();
    c.upper[k] = static_cast<float>(v);
  }
  return c;
}

// A rate from frame spacing: 6 significant digits when that is within 1e-9 (relative).
double RateFromTimes(const std::vector<double>& times) {
  std::vector<double> dt;
  for (size_t i = 1; i < times.size(); ++i)
    if (std::isfinite(times[i]) && std::isfinite(times[i - 1]) && times[i] > times[i - 1])
      dt.push_back(times[i] - times[i - 1]);
  if (dt.empty()) return 0.0;
  // The span over all frames is more precise than one difference.
  const double span = times.back() - times.front();
  double rate = (std::isfinite(span) && span > 0) ? (times.size() - 1) / span : 0.0;
  if (!(rate > 0)) {
    std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
    rate = 1.0 / dt[dt.size() / 2];
  }
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", rate);
  const double rounded = std::strtod(buf, nullptr);
  if (std::fabs(rounded - rate) <= 1e-9 * rate) return rounded;
  return rate;
}

}  // namespace

Trajectories ParseCsv(const std::string& text, const std::string& source, TextFileInfo* info) {
  const std::vector<std::string> lines = io_internal::SplitLines(text);
  size_t i = 0;
  while (i < lines.size() && Trim(lines[i]).empty()) ++i;
  if (i >= lines.size()) Fail(source, 1, "empty file; expected a header or rows of x,y,z values");
  const char sep = DetectSeparator(lines[i]);
  std::vector<std::string> first = Fields(lines[i], sep);
  bool numeric = true;
  for (const std::string& f : first) {
    double v;
    if (!f.empty() && !ParseNumber(f, &v)) numeric = false;
  }

  std::vector<std::string> labels;
  int frame_col = -1, time_col = -1;
  std::vector<int> coord_col;  // column of marker m axis a at [3 m + a]
  std::vector<int> cov_col;    // column of marker m covariance element k at [6 m + k], -1 where none
  std::string warnings;
  if (numeric) {
    if (first.size() % 3 != 0)
      Fail(source, i + 1, "a headerless CSV needs x,y,z triplets; found " + std::to_string(first.size()) + " columns");
    for (size_t m = 0; m < first.size() / 3; ++m) labels.push_back("");
    for (size_t c = 0; c < first.size(); ++c) coord_col.push_back(static_cast<int>(c));
  } else {
    for (size_t c = 0; c < first.size(); ++c) {
      const std::string l = Lower(first[c]);
      if (c == 0 && (l == "frame" || l == "frame#" || l == "frames")) {
        frame_col = static_cast<int>(c);
        continue;
      }
      if (c <= 1 && (l == "time" || l == "time (s)" || l == "t" || l == "time_s")) {
        time_col = static_cast<int>(c);
        continue;
      }
      std::string cov_label;
      const int element = CovarianceColumn(first[c], &cov_label);
      if (element >= 0) {
        const size_t at = 6 * labels.size() - 6 + element;
        if (labels.empty() || cov_label != labels.back() || coord_col.size() % 3 != 0 || cov_col.size() != at)
          Fail(source,
               i + 1,
               "column " + std::to_string(c + 1) + " \"" + first[c] +
                   "\": a covariance column follows its marker's _z column, in the order cxx, cxy, cxz, cyy, cyz, czz");
        cov_col.push_back(static_cast<int>(c));
        continue;
      }
      const auto [label, axis] = SplitAxis(first[c]);
      if (axis == 0 && cov_col.size() % 6 != 0)
        Fail(source, i + 1, "column " + std::to_string(c + 1) + ": " + labels.back() + " lacks covariance columns");
      if (axis == 0) cov_col.resize(6 * labels.size(), -1);
      const size_t expected = coord_col.size() % 3;
      if (axis < 0 || static_cast<size_t>(axis) != expected || (axis > 0 && label != labels.back()))
        Fail(source,
             i + 1,
             "column " + std::to_string(c + 1) + " \"" + first[c] + "\": expected " +
                 (expected == 0 ? std::string("<label>_x") : labels.back() + "_" + "xyz"[expected]));
      if (axis == 0) labels.push_back(label);
      coord_col.push_back(static_cast<int>(c));
    }
    if (coord_col.size() % 3 != 0) Fail(source, i + 1, "the last marker lacks its _y or _z column");
    if (cov_col.size() % 6 != 0) Fail(source, i + 1, "the last marker lacks covariance columns");
    cov_col.resize(6 * labels.size(), -1);
    ++i;
  }
  const int repaired = io_internal::RepairLabels(&labels);

  struct Row {
    size_t line;
    std::vector<std::string> fields;
  };
  std::vector<Row> rows;
  for (; i < lines.size(); ++i) {
    if (Trim(lines[i]).empty()) continue;
    rows.push_back({i + 1, Fields(lines[i], sep)});
  }
  Trajectories out(labels, static_cast<int>(rows.size()), 0.0);
  std::vector<double> times;
  const int num_markers = static_cast<int>(labels.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    const Row& row = rows[r];
    double v;
    if (frame_col >= 0 && r == 0) {
      if (static_cast<size_t>(frame_col) < row.fields.size() && ParseNumber(row.fields[frame_col], &v) &&
          std::fabs(v) < 2e9)
        out.SetFirstFrame(static_cast<int>(std::lround(v)));
    }
    if (time_col >= 0) {
      if (static_cast<size_t>(time_col) < row.fields.size() && ParseNumber(row.fields[time_col], &v))
        times.push_back(v);
      else
        times.push_back(std::nan(""));
    }
    for (int m = 0; m < num_markers; ++m) {
      double xyz[3];
      bool valid = true;
      for (int a = 0; a < 3; ++a) {
        const size_t col = static_cast<size_t>(coord_col[3 * m + a]);
        if (col >= row.fields.size() || row.fields[col].empty()) {
          valid = false;
          continue;
        }
        if (!ParseNumber(row.fields[col], &xyz[a]))
          Fail(source,
               row.line,
               "field " + std::to_string(col + 1) + ": expected a number, NaN or a blank, found \"" +
                   row.fields[col].substr(0, 20) + "\"");
        if (!std::isfinite(xyz[a])) valid = false;
      }
      if (!valid || (xyz[0] == 0.0 && xyz[1] == 0.0 && xyz[2] == 0.0)) continue;
      out.SetMeasured(static_cast<int>(r), m, Eigen::Vector3d(xyz[0], xyz[1], xyz[2]), -1.0f);
      out.At(static_cast<int>(r), m).covariance = ReadCovariance(row.fields, cov_col, m);
    }
  }
  if (time_col >= 0) {
    const double rate = RateFromTimes(times);
    io_internal::CheckRate(rate,
                           source + ": CSV column " + std::to_string(time_col + 1),
                           "the spacing of the time column gives a rate of");
    out.SetRate(rate);
  }
  std::string units = "m";
  if (numeric) {
    // Headerless files say nothing about units; coordinates beyond 50 m mean millimetres.
    double max_abs = 0.0;
    for (int f = 0; f < out.NumFrames(); ++f)
      for (int m = 0; m < num_markers; ++m)
        if (out.Valid(f, m)) max_abs = std::max(max_abs, out.At(f, m).position.cwiseAbs().maxCoeff());
    if (max_abs > 50.0) {
      units = "mm";
      warnings += "no header: coordinates up to " + io_internal::FormatShortest(std::round(max_abs)) +
                  " taken as millimetres\n";
      for (int f = 0; f < out.NumFrames(); ++f)
        for (int m = 0; m < num_markers; ++m)
          if (out.Valid(f, m)) out.At(f, m).position /= 1000.0;
    }
  }
  if (info) {
    info->units = units;
    info->declared_frames = -1;
    info->declared_markers = -1;
    info->has_header = !numeric;
    info->labels_repaired = repaired;
    info->warnings = warnings;
  }
  return out;
}

Trajectories ReadCsv(const std::string& path, TextFileInfo* info) {
  return ParseCsv(io_internal::ReadFileBytes(path), path, info);
}

Trajectories ReadCsv(const std::string& path) { return ReadCsv(path, nullptr); }

std::string SerializeCsv(const Trajectories& t) {
  io_internal::CheckRate(t.Rate(), "CSV", "the frame rate");
  bool covariance = false;
  for (int f = 0; f < t.NumFrames() && !covariance; ++f)
    for (int m = 0; m < t.NumMarkers() && !covariance; ++m)
      covariance = t.At(f, m).Valid() && t.At(f, m).covariance.Known();
  std::string s = "frame,time";
  for (const std::string& l : t.Labels()) {
    s += "," + l + "_x," + l + "_y," + l + "_z";
    if (covariance)
      for (const char* suffix : kCovarianceSuffix) s += "," + l + suffix;
  }
  s += "\n";
  for (int f = 0; f < t.NumFrames(); ++f) {
    s += std::to_string(t.FirstFrame() + f) + "," + io_internal::FormatShortest(t.Rate() > 0 ? f / t.Rate() : 0.0);
    for (int m = 0; m < t.NumMarkers(); ++m) {
      const Sample& smp = t.At(f, m);
      if (!smp.Valid() || !smp.position.allFinite()) {
        s += covariance ? ",,,,,,,,," : ",,,";
        continue;
      }
      for (int a = 0; a < 3; ++a) s += "," + io_internal::FormatShortest(smp.position[a]);
      if (!covariance) continue;
      const bool known = smp.covariance.Known() && std::all_of(smp.covariance.upper.begin(),
                                                               smp.covariance.upper.end(),
                                                               [](float v) { return std::isfinite(v); });
      for (float v : smp.covariance.upper) s += known ? "," + io_internal::FormatShortest(v) : ",";
    }
    s += "\n";
  }
  return s;
}

void WriteCsv(const std::string& path, const Trajectories& trajectories) {
  std::string bytes;
  try {
    bytes = SerializeCsv(trajectories);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  io_internal::WriteFileBytes(path, bytes);
}

}  // namespace glint
