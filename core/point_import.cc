#include "core/point_import.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>

#include "core/error.h"
#include "core/text_input.h"

namespace glint {
namespace {

namespace fs = std::filesystem;

constexpr double kMaxPixel = 1e6;  // as blobs.csv

// The lines of a text file split into fields at whitespace and commas; empty lines skipped. Each row
// remembers its line number.
struct TextTable {
  std::string path;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> line;

  [[noreturn]] void Fail(size_t row, const std::string& what) const {
    throw Error(path + ": line " + std::to_string(line[row]) + ": " + what);
  }
  // A number (NaN and inf allowed: MATLAB writes NaN for a missing point).
  double Number(size_t row, size_t col) const {
    const std::string& s = rows[row][col];
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE)
      Fail(row, "field " + std::to_string(col + 1) + ": expected a number, found \"" + s + "\"");
    return v;
  }
  int64_t Integer(size_t row, size_t col, int64_t max) const {
    const double v = Number(row, col);
    if (!(v >= 0 && v <= static_cast<double>(max) && v == std::floor(v)))
      Fail(row,
           "field " + std::to_string(col + 1) + ": expected a whole number from 0 to " + std::to_string(max) +
               ", found \"" + rows[row][col] + "\"");
    return static_cast<int64_t>(v);
  }
};

TextTable ReadTable(const std::string& path, bool split_whitespace) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open");
  TextTable t;
  t.path = path;
  std::string text;
  int line_no = 0;
  while (std::getline(in, text)) {
    ++line_no;
    if (line_no == 1) StripUtf8Bom(&text);
    std::vector<std::string> fields;
    std::string cur;
    bool any = false;
    auto flush = [&](bool keep_empty) {
      if (!cur.empty() || keep_empty) fields.push_back(cur);
      cur.clear();
    };
    for (char c : text) {
      if (c == '\r') continue;
      if (c == ',') {
        flush(true);
        any = true;
      } else if (split_whitespace && (c == ' ' || c == '\t')) {
        flush(false);
      } else {
        cur += c;
        any = true;
      }
    }
    flush(!split_whitespace && any);
    if (fields.empty()) continue;
    t.rows.push_back(std::move(fields));
    t.line.push_back(line_no);
  }
  return t;
}

// Checks that a pixel read from `table` is finite and within range.
void CheckPixel(const TextTable& table, size_t row, double x, double y) {
  if (!(std::fabs(x) <= kMaxPixel && std::fabs(y) <= kMaxPixel))
    table.Fail(row, "expected pixel coordinates within +-1e6");
}

BlobRow Row(const std::string& camera, int64_t frame, double x, double y) {
  BlobRow r;
  r.camera = camera;
  r.frame = frame;
  r.blob.x = x;
  r.blob.y = y;
  return r;
}

// Rows of whole numbers 0/1 or image sizes: a matrix of `rows` x `cols`, else glint::Error.
void CheckShape(const TextTable& t, size_t rows, size_t cols, const std::string& what) {
  if (t.rows.size() != rows)
    throw Error(t.path + ": expected " + std::to_string(rows) + " rows (" + what + "), found " +
                std::to_string(t.rows.size()));
  for (size_t r = 0; r < t.rows.size(); ++r)
    if (t.rows[r].size() != cols)
      t.Fail(r,
             "expected " + std::to_string(cols) + " numbers (" + what + "), found " + std::to_string(t.rows[r].size()));
}

}  // namespace

ImportedPoints ReadMultiCamSelfCalPoints(const std::string& folder) {
  const fs::path root(folder);
  const TextTable w = ReadTable((root / "points.dat").string(), true);
  if (w.rows.empty() || w.rows.size() % 3 != 0)
    throw Error(w.path + ": expected 3 rows (x, y, 1) per camera, found " + std::to_string(w.rows.size()) + " rows");
  const size_t M = w.rows.size() / 3, N = w.rows[0].size();
  CheckShape(w, 3 * M, N, "one column per frame");
  std::vector<std::vector<bool>> seen(M, std::vector<bool>(N, true));
  std::error_code ec;
  if (fs::exists(root / "IdMat.dat", ec)) {
    const TextTable id = ReadTable((root / "IdMat.dat").string(), true);
    CheckShape(id, M, N, "a 0 or 1 per camera and frame, as points.dat");
    for (size_t i = 0; i < M; ++i)
      for (size_t j = 0; j < N; ++j) seen[i][j] = id.Number(i, j) != 0.0;
  }
  ImportedPoints out;
  out.widths.assign(M, 0);
  out.heights.assign(M, 0);
  if (fs::exists(root / "Res.dat", ec)) {
    const TextTable res = ReadTable((root / "Res.dat").string(), true);
    CheckShape(res, M, 2, "width and height per camera");
    for (size_t i = 0; i < M; ++i) {
      out.widths[i] = static_cast<int>(res.Integer(i, 0, 1 << 20));
      out.heights[i] = static_cast<int>(res.Integer(i, 1, 1 << 20));
    }
  }
  for (size_t i = 0; i < M; ++i) out.cameras.push_back("cam" + std::to_string(i + 1));
  for (size_t i = 0; i < M; ++i)
    for (size_t j = 0; j < N; ++j) {
      const double x = w.Number(3 * i, j), y = w.Number(3 * i + 1, j), h = w.Number(3 * i + 2, j);
      if (!seen[i][j] || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(h) || h == 0.0) continue;
      CheckPixel(w, 3 * i, x / h, y / h);
      // MATLAB image coordinates: the top-left pixel's centre is (1, 1).
      out.rows.push_back(Row(out.cameras[i], static_cast<int64_t>(j), x / h - 1.0, y / h - 1.0));
    }
  return out;
}

ImportedPoints ReadMultiCamSelfCalPoints4Cal(const std::string& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw Error(folder + ": not a folder (expected camK.points4cal.dat files)");
  const std::regex name("cam([0-9]{1,6})\\.points4cal\\.dat");
  std::map<int, fs::path> files;
  for (const fs::directory_entry& e : fs::directory_iterator(folder)) {
    std::smatch m;
    const std::string file = e.path().filename().string();
    if (e.is_regular_file() && std::regex_match(file, m, name)) files[std::stoi(m[1].str())] = e.path();
  }
  if (files.empty()) throw Error(folder + ": no camK.points4cal.dat files (MultiCamSelfCal's gocal.m writes them)");
  ImportedPoints out;
  std::map<std::string, int64_t> frame_of;  // the 3D point's text -> frame
  for (const auto& [k, path] : files) {
    const std::string camera = "cam" + std::to_string(k);
    out.cameras.push_back(camera);
    out.widths.push_back(0);
    out.heights.push_back(0);
    const TextTable t = ReadTable(path.string(), true);
    for (size_t r = 0; r < t.rows.size(); ++r) {
      if (t.rows[r].size() != 7)
        t.Fail(r, "expected 7 numbers (X Y Z W x y w), found " + std::to_string(t.rows[r].size()));
      std::string key;
      for (int c = 0; c < 4; ++c) key += t.rows[r][c] + " ";
      const double x = t.Number(r, 4), y = t.Number(r, 5), h = t.Number(r, 6);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(h) || h == 0.0)
        t.Fail(r, "expected a finite image point (x y w, w not 0)");
      CheckPixel(t, r, x / h, y / h);
      const int64_t frame = frame_of.emplace(key, static_cast<int64_t>(frame_of.size())).first->second;
      out.rows.push_back(Row(camera, frame, x / h - 1.0, y / h - 1.0));
    }
  }
  return out;
}

ImportedPoints ReadCaliscopeXy(const std::string& path) {
  const TextTable t = ReadTable(path, false);
  if (t.rows.empty()) throw Error(path + ": empty file; expected caliscope's xy.csv header");
  std::map<std::string, size_t> column;
  for (size_t c = 0; c < t.rows[0].size(); ++c) column[t.rows[0][c]] = c;
  auto need = [&](std::initializer_list<const char*> names) {
    for (const char* n : names)
      if (column.count(n)) return column[n];
    throw Error(path +
                ": line 1: expected caliscope's columns sync_index, cam_id (or port), point_id (or keypoint_id), "
                "img_loc_x, img_loc_y; \"" +
                std::string(*names.begin()) + "\" is missing");
  };
  const size_t sync = need({"sync_index"}), cam = need({"cam_id", "port"}), point = need({"point_id", "keypoint_id"}),
               x_col = need({"img_loc_x"}), y_col = need({"img_loc_y"});
  const bool has_time = column.count("frame_time") > 0;
  const size_t time_col = has_time ? column["frame_time"] : 0;
  ImportedPoints out;
  std::set<std::pair<std::string, int64_t>> timed;
  for (size_t r = 1; r < t.rows.size(); ++r) {
    const size_t needed = std::max({sync, cam, point, x_col, y_col, time_col}) + 1;
    if (t.rows[r].size() < needed)
      t.Fail(
          r,
          "expected " + std::to_string(needed) + " comma-separated fields, found " + std::to_string(t.rows[r].size()));
    const int64_t frame = t.Integer(r, sync, kMaxFrameIndex);
    const std::string camera = "cam" + std::to_string(t.Integer(r, cam, 1 << 20));
    t.Integer(r, point, kMaxFrameIndex);
    const double x = t.Number(r, x_col), y = t.Number(r, y_col);
    if (!std::isfinite(x) || !std::isfinite(y)) continue;  // caliscope leaves points it lost as NaN
    CheckPixel(t, r, x, y);
    if (std::find(out.cameras.begin(), out.cameras.end(), camera) == out.cameras.end()) {
      out.cameras.push_back(camera);
      out.widths.push_back(0);
      out.heights.push_back(0);
    }
    out.rows.push_back(Row(camera, frame, x, y));
    if (has_time && timed.insert({camera, frame}).second) {
      const double time = t.Number(r, time_col);
      if (!std::isfinite(time)) t.Fail(r, "column frame_time: expected a finite time in seconds");
      out.times.push_back({camera, frame, time});
    }
  }
  return out;
}

ImportedPoints ReadPerCameraCsv(const std::vector<std::string>& paths) {
  if (paths.empty()) throw Error("per-camera CSV: no files given");
  ImportedPoints out;
  for (const std::string& path : paths) {
    const std::string camera = fs::path(path).stem().string();
    if (camera.empty()) throw Error(path + ": the file name gives no camera name");
    if (std::find(out.cameras.begin(), out.cameras.end(), camera) != out.cameras.end())
      throw Error(path + ": camera \"" + camera + "\" is given twice");
    out.cameras.push_back(camera);
    out.widths.push_back(0);
    out.heights.push_back(0);
    const TextTable t = ReadTable(path, false);
    std::set<int64_t> timed;
    for (size_t r = 0; r < t.rows.size(); ++r) {
      char* end = nullptr;
      const std::string& first = t.rows[r][0];
      std::strtod(first.c_str(), &end);
      if (r == 0 && (first.empty() || end != first.c_str() + first.size())) continue;  // a header
      if (t.rows[r].size() < 3)
        t.Fail(r, "expected frame,x,y[,t], found " + std::to_string(t.rows[r].size()) + " fields");
      const int64_t frame = t.Integer(r, 0, kMaxFrameIndex);
      const double x = t.Number(r, 1), y = t.Number(r, 2);
      if (!std::isfinite(x) || !std::isfinite(y)) continue;  // no point in this frame
      CheckPixel(t, r, x, y);
      out.rows.push_back(Row(camera, frame, x, y));
      if (t.rows[r].size() > 3 && !t.rows[r][3].empty() && timed.insert(frame).second) {
        const double time = t.Number(r, 3);
        if (!std::isfinite(time)) t.Fail(r, "column t: expected a finite time in seconds");
        out.times.push_back({camera, frame, time});
      }
    }
  }
  return out;
}

}  // namespace glint
