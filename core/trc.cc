// TRC marker files (Motion Analysis / OpenSim): reader and writer.

#include "core/trc.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.h"
#include "core/trajectory_io_internal.h"

namespace glint {
namespace {

using io_internal::Lower;
using io_internal::ParseNumber;
using io_internal::SplitFields;
using io_internal::Trim;

[[noreturn]] void Fail(const std::string& source, size_t line, const std::string& what) {
  throw Error(source + ": TRC line " + std::to_string(line) + ": " + what);
}

// Fields of a TRC line: tab separated when there is a tab (each field trimmed of padding),
// otherwise whitespace separated.
std::vector<std::string> Fields(const std::string& line) {
  if (line.find('\t') == std::string::npos) return SplitFields(line, ' ');
  std::vector<std::string> f = SplitFields(line, '\t');
  for (std::string& s : f) s = Trim(s);
  return f;
}

bool Blank(const std::string& line) { return Trim(line).empty(); }

}  // namespace

Trajectories ParseTrc(const std::string& text, const std::string& source, TextFileInfo* info) {
  const std::vector<std::string> lines = io_internal::SplitLines(text);
  std::string warnings;
  size_t i = 0;
  while (i < lines.size() && Blank(lines[i])) ++i;
  if (i >= lines.size()) Fail(source, 1, "empty file; expected a PathFileType line");
  if (Lower(Trim(lines[i])).rfind("pathfiletype", 0) != 0)
    Fail(source,
         i + 1,
         "expected the \"PathFileType\" line of a TRC file, found \"" + Trim(lines[i]).substr(0, 40) + "\"");
  ++i;

  // Names row and values row.
  while (i < lines.size() && Blank(lines[i])) ++i;
  if (i + 1 >= lines.size())
    Fail(source, i + 1, "expected the DataRate/CameraRate/NumFrames/... names and values rows");
  const std::vector<std::string> names = Fields(lines[i]);
  const std::vector<std::string> values = Fields(lines[i + 1]);
  if (names.empty() || Lower(names[0]) != "datarate")
    Fail(source,
         i + 1,
         "expected the header names row starting with \"DataRate\", found \"" + Trim(lines[i]).substr(0, 40) + "\"");
  {
    double first_value;
    if (values.empty() || !ParseNumber(values[0], &first_value))
      Fail(source,
           i + 2,
           "expected the values row of the header (DataRate, CameraRate, ... as numbers), found \"" +
               Trim(lines[i + 1]).substr(0, 40) + "\"");
  }
  std::map<std::string, std::string> header;
  for (size_t k = 0; k < names.size() && k < values.size(); ++k) header[Lower(names[k])] = values[k];
  const size_t values_line = i + 2;
  i += 2;
  auto number = [&](const char* key, double* v) {
    auto it = header.find(key);
    return it != header.end() && ParseNumber(it->second, v) && std::isfinite(*v);
  };
  double rate = 0.0;
  const char* rate_field = "DataRate";
  if (!number("datarate", &rate) || rate <= 0.0) {
    rate_field = "CameraRate";
    if (!number("camerarate", &rate) || rate <= 0.0) rate = 0.0;
  }
  {
    const auto given = header.find(rate_field == std::string("DataRate") ? "datarate" : "camerarate");
    double v;
    if (given != header.end() && ParseNumber(given->second, &v) && std::isinf(v)) rate = v;  // 1e400: out of range
  }
  io_internal::CheckRate(rate, source + ": TRC line " + std::to_string(values_line), rate_field);
  double declared_frames = -1, declared_markers = -1, orig_start = 1;
  if (!number("numframes", &declared_frames) || declared_frames < 0 || declared_frames > 1e9) declared_frames = -1;
  if (!number("nummarkers", &declared_markers) || declared_markers < 0 || declared_markers > 1e6) declared_markers = -1;
  if (!number("origdatastartframe", &orig_start) || std::fabs(orig_start) > 1e9) orig_start = 1;
  std::string units = header.count("units") ? header["units"] : "";
  if (units.empty()) units = "mm";
  double units_per_m = io_internal::UnitsPerMetre(units);
  if (units_per_m == 0.0) {
    warnings +=
        "Units \"" + units + "\" (line " + std::to_string(values_line) + ") is not a length unit; assuming mm\n";
    units_per_m = 1000.0;
  }

  // Labels row, then the X1 Y1 Z1 row.
  while (i < lines.size() && Blank(lines[i])) ++i;
  if (i >= lines.size()) Fail(source, i + 1, "expected the labels row (Frame#, Time, labels)");
  const std::vector<std::string> label_fields = Fields(lines[i]);
  const size_t labels_line = i + 1;
  ++i;
  while (i < lines.size() && Blank(lines[i])) ++i;
  int xyz_markers = 0;
  if (i < lines.size()) {
    const std::vector<std::string> coord = Fields(lines[i]);
    bool is_coord_row = true;
    for (const std::string& f : coord) {
      if (f.empty()) continue;
      const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(f[0])));
      if (c == 'X') ++xyz_markers;
      double v;
      if (ParseNumber(f, &v)) is_coord_row = false;
    }
    if (is_coord_row) {
      ++i;
    } else {
      xyz_markers = 0;
      warnings += "no X1 Y1 Z1 row after the labels (line " + std::to_string(i + 1) + ")\n";
    }
  }
  // Labels: each label is followed by two empty fields when tab separated; fall back to the
  // sequence of non-empty names if that layout does not hold.
  std::vector<std::string> positional, sequential;
  for (size_t k = 2; k < label_fields.size(); ++k) {
    if (!label_fields[k].empty()) sequential.push_back(label_fields[k]);
    if ((k - 2) % 3 == 0) positional.push_back(label_fields[k]);
  }
  const auto non_empty =
      std::count_if(positional.begin(), positional.end(), [](const std::string& s) { return !s.empty(); });
  std::vector<std::string> labels = static_cast<size_t>(non_empty) < sequential.size() ? sequential : positional;
  while (!labels.empty() && labels.back().empty()) labels.pop_back();
  // NumMarkers decides (exporters write short label rows, e.g. BTK's Gait.trc); without it, the
  // X1 Y1 Z1 row, then the labels.
  int num_markers = 0;
  if (declared_markers > 0 && declared_markers < 1e6) {
    num_markers = static_cast<int>(declared_markers);
    if (xyz_markers != 0 && xyz_markers != num_markers)
      warnings += "NumMarkers = " + std::to_string(num_markers) + " but the X1 Y1 Z1 row names " +
                  std::to_string(xyz_markers) + " markers; reading " + std::to_string(num_markers) + "\n";
  } else {
    num_markers = std::max(xyz_markers, static_cast<int>(labels.size()));
  }
  // Data rows.
  struct Row {
    size_t line;
    std::vector<std::string> fields;
  };
  std::vector<Row> rows;
  for (; i < lines.size(); ++i) {
    if (Blank(lines[i])) continue;
    rows.push_back({i + 1, Fields(lines[i])});
  }
  // What the file can hold: a header claiming more markers than any row, label or X1 Y1 Z1 entry
  // names is not believed (a 241-byte file claiming 10,000 markers).
  {
    size_t widest = 0;
    for (const Row& row : rows) widest = std::max(widest, row.fields.size());
    const int evidence = std::max(
        {xyz_markers, static_cast<int>(labels.size()), static_cast<int>(widest > 2 ? (widest - 2 + 2) / 3 : 0)});
    if (num_markers > evidence) {
      warnings += "NumMarkers = " + std::to_string(num_markers) + " but the file names and holds at most " +
                  std::to_string(evidence) + " markers; reading " + std::to_string(evidence) + "\n";
      num_markers = evidence;
    }
  }
  if (static_cast<int>(labels.size()) != num_markers && !labels.empty())
    warnings += "line " + std::to_string(labels_line) + " has " + std::to_string(labels.size()) + " labels for " +
                std::to_string(num_markers) + " markers\n";
  labels.resize(static_cast<size_t>(num_markers));
  const int repaired = io_internal::RepairLabels(&labels);

  if (declared_frames >= 0 && static_cast<size_t>(declared_frames) != rows.size())
    warnings += "NumFrames = " + std::to_string(static_cast<int64_t>(declared_frames)) + " but the file has " +
                std::to_string(rows.size()) + " data rows; reading the rows\n";
  Trajectories out(labels, static_cast<int>(rows.size()), rate);
  int first_frame = static_cast<int>(orig_start);
  for (size_t r = 0; r < rows.size(); ++r) {
    const Row& row = rows[r];
    double v;
    if (row.fields.empty() || !ParseNumber(row.fields[0], &v) || !std::isfinite(v))
      Fail(source,
           row.line,
           "field 1 (Frame#): expected a frame number, found \"" +
               (row.fields.empty() ? std::string() : row.fields[0].substr(0, 20)) + "\"");
    if (r == 0 && std::fabs(v) < 2e9) first_frame = static_cast<int>(std::lround(v));
    for (int m = 0; m < num_markers; ++m) {
      double xyz[3];
      bool valid = true;
      for (int a = 0; a < 3; ++a) {
        const size_t col = 2 + 3 * static_cast<size_t>(m) + a;
        if (col >= row.fields.size() || row.fields[col].empty()) {
          valid = false;
          continue;
        }
        if (!ParseNumber(row.fields[col], &xyz[a]))
          Fail(source,
               row.line,
               "field " + std::to_string(col + 1) + " (" + labels[m] + " " + "XYZ"[a] +
                   "): expected a number or a blank, found \"" + row.fields[col].substr(0, 20) + "\"");
        if (!std::isfinite(xyz[a])) valid = false;
      }
      if (!valid || (xyz[0] == 0.0 && xyz[1] == 0.0 && xyz[2] == 0.0)) continue;
      out.SetMeasured(static_cast<int>(r),
                      m,
                      Eigen::Vector3d(xyz[0] / units_per_m, xyz[1] / units_per_m, xyz[2] / units_per_m),
                      -1.0f);
    }
  }
  out.SetFirstFrame(first_frame);
  if (info) {
    info->units = units;
    info->declared_frames = static_cast<int>(declared_frames);
    info->declared_markers = static_cast<int>(declared_markers);
    info->has_header = true;
    info->labels_repaired = repaired;
    info->warnings = warnings;
  }
  return out;
}

Trajectories ReadTrc(const std::string& path, TextFileInfo* info) {
  return ParseTrc(io_internal::ReadFileBytes(path), path, info);
}

Trajectories ReadTrc(const std::string& path) { return ReadTrc(path, nullptr); }

std::string SerializeTrc(const Trajectories& t, const std::string& file_name) {
  using io_internal::FormatShortest;
  io_internal::CheckRate(t.Rate(), "TRC", "the frame rate");
  const std::string rate = FormatShortest(t.Rate());
  const std::string frames = std::to_string(t.NumFrames());
  std::string s;
  s += "PathFileType\t4\t(X/Y/Z)\t" + file_name + "\n";
  s += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  s += rate + "\t" + rate + "\t" + frames + "\t" + std::to_string(t.NumMarkers()) + "\tmm\t" + rate + "\t" +
       std::to_string(t.FirstFrame()) + "\t" + frames + "\n";
  s += "Frame#\tTime";
  for (const std::string& l : t.Labels()) s += "\t" + l + "\t\t";
  s += "\n\t";
  for (int m = 1; m <= t.NumMarkers(); ++m) {
    const std::string n = std::to_string(m);
    s += "\tX" + n + "\tY" + n + "\tZ" + n;
  }
  s += "\n\n";
  for (int f = 0; f < t.NumFrames(); ++f) {
    s += std::to_string(t.FirstFrame() + f) + "\t" + FormatShortest(t.Rate() > 0 ? f / t.Rate() : 0.0);
    for (int m = 0; m < t.NumMarkers(); ++m) {
      const Sample& smp = t.At(f, m);
      if (!smp.Valid() || !smp.position.allFinite()) {
        s += "\t\t\t";
        continue;
      }
      for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(smp.position[a] * 1000.0))
          throw Error("TRC: marker \"" + t.Label(m) + "\" frame " + std::to_string(f) + ": a coordinate of " +
                      FormatShortest(smp.position[a]) + " m overflows in millimetres");
        s += "\t" + io_internal::FormatScaled(smp.position[a], 1000.0);
      }
    }
    s += "\n";
  }
  return s;
}

void WriteTrc(const std::string& path, const Trajectories& trajectories) {
  const size_t slash = path.find_last_of('/');
  const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  std::string bytes;
  try {
    bytes = SerializeTrc(trajectories, name);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  io_internal::WriteFileBytes(path, bytes);
}

}  // namespace glint
