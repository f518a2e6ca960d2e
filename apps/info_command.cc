// glint info: what a trajectory file (C3D, TRC, CSV) or a rig file holds.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "core/c3d.h"
#include "core/error.h"
#include "core/recording.h"
#include "core/rig.h"
#include "core/trc.h"
#include "geometry/statistics.h"

namespace glint::apps {
namespace {

using nlohmann::json;

struct InfoArgs {
  std::string path;
  bool json = false;
  bool unlabelled = false;  // keep C3D "*N" unlabelled trajectories (Vicon's convention) as markers
};

std::string Extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    const std::string line = text.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (!line.empty()) out.push_back(line);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

struct MarkerStats {
  int missing = 0;
  int gaps = 0;           // runs of missing frames
  int interior_gaps = 0;  // with valid data on both sides
  int longest_gap = 0;
};

MarkerStats Stats(const Trajectories& t, int m) {
  MarkerStats s;
  bool seen = false;
  int f = 0;
  while (f < t.NumFrames()) {
    if (t.Valid(f, m)) {
      seen = true;
      ++f;
      continue;
    }
    int end = f;
    while (end < t.NumFrames() && !t.Valid(end, m)) ++end;
    s.missing += end - f;
    ++s.gaps;
    s.longest_gap = std::max(s.longest_gap, end - f);
    if (seen && end < t.NumFrames()) ++s.interior_gaps;
    f = end;
  }
  return s;
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

void TrajectoryInfo(const InfoArgs& args) {
  const std::string ext = Extension(args.path);
  Trajectories t;
  json j;
  j["file"] = args.path;
  std::string warnings;
  std::string units;
  int unlabelled_left_out = 0;
  if (ext == ".c3d") {
    C3dInfo info;
    C3dReadOptions read_options;
    read_options.keep_unlabelled = args.unlabelled;
    t = ReadC3d(read_options, args.path, &info);
    unlabelled_left_out = args.unlabelled ? 0 : info.unlabelled;
    j["format"] = "c3d";
    j["processor"] = info.processor;
    j["data_type"] = info.float_data ? "float" : "int16";
    j["scale"] = info.scale;
    j["analog_per_frame"] = info.analog_per_frame;
    j["point_group"] = info.had_point_group;
    j["points_in_file"] = info.points_in_file;
    j["model_outputs_skipped"] = info.model_outputs_skipped;
    j["unlabelled_markers"] = info.unlabelled;
    units = info.units;
    warnings = info.warnings;
  } else if (ext == ".trc" || ext == ".csv") {
    TextFileInfo info;
    t = ext == ".trc" ? ReadTrc(args.path, &info) : ReadCsv(args.path, &info);
    j["format"] = ext.substr(1);
    if (ext == ".csv") j["header"] = info.has_header;
    if (info.declared_frames >= 0) j["declared_frames"] = info.declared_frames;
    units = info.units;
    warnings = info.warnings;
  } else {
    throw Error(args.path + ": unknown file type \"" + ext + "\"; expected .c3d, .trc, .csv or a rig .json");
  }
  const int64_t samples = static_cast<int64_t>(t.NumMarkers()) * t.NumFrames();
  const int64_t missing = t.Count(Provenance::kMissing);
  j["markers"] = t.NumMarkers();
  j["frames"] = t.NumFrames();
  j["first_frame"] = t.FirstFrame();
  j["rate"] = t.Rate();
  j["duration"] = t.Rate() > 0 ? json(t.NumFrames() / t.Rate()) : json(nullptr);
  j["units"] = units;
  j["missing_fraction"] = t.MissingFraction();
  j["missing_samples"] = missing;
  j["provenance"] = {{"measured", t.Count(Provenance::kMeasured)},
                     {"predicted", t.Count(Provenance::kPredicted)},
                     {"filled", t.Count(Provenance::kFilled)},
                     {"missing", missing}};
  j["warnings"] = Lines(warnings);
  std::vector<MarkerStats> stats;
  int gaps = 0, interior = 0, never = 0;
  json per_marker = json::array();
  for (int m = 0; m < t.NumMarkers(); ++m) {
    stats.push_back(Stats(t, m));
    const MarkerStats& s = stats.back();
    gaps += s.gaps;
    interior += s.interior_gaps;
    never += (s.missing == t.NumFrames() && t.NumFrames() > 0) ? 1 : 0;
    per_marker.push_back({{"label", t.Label(m)},
                          {"missing", s.missing},
                          {"gaps", s.gaps},
                          {"interior_gaps", s.interior_gaps},
                          {"longest_gap", s.longest_gap}});
  }
  j["gaps"] = gaps;
  j["interior_gaps"] = interior;
  j["markers_never_seen"] = never;
  j["per_marker"] = per_marker;

  if (args.json) {
    std::cout << j.dump(2, ' ', false, json::error_handler_t::replace) << "\n";
    return;
  }
  std::cout << "file:      " << args.path << "\n";
  if (ext == ".c3d") {
    std::cout << "format:    C3D, " << j["processor"].get<std::string>() << " processor, "
              << j["data_type"].get<std::string>() << " data, POINT:SCALE " << j["scale"].get<double>() << "\n";
  } else {
    std::cout << "format:    " << (ext == ".trc" ? "TRC" : "CSV")
              << (ext == ".csv" && !j["header"].get<bool>() ? " (headerless x,y,z triplets)" : "") << "\n";
  }
  std::cout << "markers:   " << t.NumMarkers();
  if (unlabelled_left_out > 0)
    std::cout << " (" << unlabelled_left_out << " unlabelled \"*N\" trajectories left out; --unlabelled keeps them)";
  std::cout << "\n";
  std::cout << "frames:    " << t.NumFrames() << " (first frame " << t.FirstFrame() << ")\n";
  if (t.Rate() > 0) {
    std::cout << "rate:      " << t.Rate() << " Hz\n";
    std::cout << "duration:  " << Fixed(t.NumFrames() / t.Rate(), 3) << " s\n";
  } else {
    std::cout << "rate:      unknown\nduration:  unknown\n";
  }
  std::cout << "units:     " << units << " in the file (read as metres)\n";
  std::cout << "missing:   " << Fixed(100.0 * t.MissingFraction(), 2) << " % (" << missing << " of " << samples
            << " samples), " << gaps << " gaps (" << interior << " interior), " << never << " markers never seen\n";
  if (t.Count(Provenance::kPredicted) || t.Count(Provenance::kFilled))
    std::cout << "filled:    " << t.Count(Provenance::kPredicted) << " predicted, " << t.Count(Provenance::kFilled)
              << " filled samples\n";
  if (ext == ".c3d" && j["analog_per_frame"].get<int>() > 0)
    std::cout << "analog:    " << j["analog_per_frame"].get<int>() << " values per frame (not read)\n";
  for (const std::string& w : Lines(warnings)) std::cout << "note:      " << w << "\n";
  if (t.NumMarkers() == 0) return;
  size_t width = 6;
  for (const std::string& l : t.Labels()) width = std::max(width, l.size());
  width = std::min<size_t>(width, 40);
  std::printf("\n%-*s %8s %6s %9s %8s\n", static_cast<int>(width), "marker", "missing", "gaps", "interior", "longest");
  for (int m = 0; m < t.NumMarkers(); ++m) {
    const MarkerStats& s = stats[m];
    std::printf("%-*s %8d %6d %9d %8d\n",
                static_cast<int>(width),
                t.Label(m).substr(0, width).c_str(),
                s.missing,
                s.gaps,
                s.interior_gaps,
                s.longest_gap);
  }
}

void RigInfo(const InfoArgs& args) {
  const Rig rig = ReadRigForUse(args.path);
  json j;
  j["file"] = args.path;
  j["format"] = "glint-rig";
  j["num_cameras"] = rig.NumCameras();
  json cams = json::array();
  for (const Camera& c : rig.cameras) {
    const Eigen::Vector3d p = c.CentreInWorld();
    cams.push_back({{"name", c.name},
                    {"width", c.intrinsics.width},
                    {"height", c.intrinsics.height},
                    {"fx", c.intrinsics.fx},
                    {"fy", c.intrinsics.fy},
                    {"position", {p.x(), p.y(), p.z()}}});
  }
  j["cameras"] = cams;
  if (args.json) {
    std::cout << j.dump(2, ' ', false, json::error_handler_t::replace) << "\n";
    return;
  }
  std::cout << "file:      " << args.path << "\nformat:    glint rig\ncameras:   " << rig.NumCameras() << "\n\n";
  std::printf("%-12s %11s %10s %10s   %s\n", "camera", "resolution", "fx (px)", "fy (px)", "position (m)");
  for (const Camera& c : rig.cameras) {
    const Eigen::Vector3d p = c.CentreInWorld();
    const std::string res = std::to_string(c.intrinsics.width) + "x" + std::to_string(c.intrinsics.height);
    std::printf("%-12s %11s %10.2f %10.2f   (%.3f, %.3f, %.3f)\n",
                c.name.c_str(),
                res.c_str(),
                c.intrinsics.fx,
                c.intrinsics.fy,
                p.x(),
                p.y(),
                p.z());
  }
}

// A recording folder: cameras, frames per camera, the rate from timestamps.csv, frames missing per
// camera, and for synthetic recordings the markers of the truth.
void RecordingInfo(const InfoArgs& args) {
  const RecordingIndex index = ReadRecordingIndex(args.path);
  json j;
  j["folder"] = args.path;
  j["format"] = "recording";
  j["rig"] = index.has_rig;
  int64_t max_frames = 0, present = 0;
  for (const auto& cam : index.cameras) {
    const int64_t n = cam.frames.empty() ? 0 : cam.frames.back() + 1;
    max_frames = std::max(max_frames, n);
    present += static_cast<int64_t>(cam.frames.size());
  }
  // The rate: the median frame interval over every camera's timestamps.
  double rate = 0.0;
  if (index.has_timestamps) {
    std::map<std::string, std::vector<double>> times;
    for (const auto& ts : index.timestamps) times[ts.camera].push_back(ts.t);
    std::vector<double> dts;
    for (auto& [name, t] : times) {
      std::sort(t.begin(), t.end());
      for (size_t i = 1; i < t.size(); ++i) dts.push_back(t[i] - t[i - 1]);
    }
    if (!dts.empty()) {
      const double dt = geometry::Median(std::move(dts));
      if (dt > 0) rate = 1.0 / dt;
    }
  }
  const int64_t expected = max_frames * static_cast<int64_t>(index.cameras.size());
  json cams = json::array();
  for (const auto& cam : index.cameras) {
    json c = {{"name", cam.name}, {"frames", cam.frames.size()}};
    if (!cam.video.empty())
      c["video"] = cam.video;
    else if (index.blobs_only)
      c["blobs_only"] = true;
    else
      c["extension"] = cam.extension;
    cams.push_back(c);
  }
  j["cameras"] = cams;
  j["frames"] = max_frames;
  j["rate"] = rate;
  j["timestamps"] = index.has_timestamps;
  j["blobs"] = index.has_blobs;
  j["blobs_only"] = index.blobs_only;
  j["missing_fraction"] = expected > 0 ? 1.0 - static_cast<double>(present) / expected : 0.0;
  j["markers"] = nullptr;
  j["truth"] = index.has_truth;
  const std::string truth_c3d = (std::filesystem::path(args.path) / kRecordingTruthFolder / "truth.c3d").string();
  if (index.has_truth && std::filesystem::exists(truth_c3d)) j["markers"] = ReadC3d(truth_c3d).NumMarkers();
  if (args.json) {
    std::cout << j.dump(2, ' ', false, json::error_handler_t::replace) << "\n";
    return;
  }
  std::cout << "folder:    " << args.path << "\n"
            << "format:    recording folder" << (index.has_rig ? ", with rig.json" : ", no rig.json")
            << (index.has_truth ? ", synthetic (truth/)" : "")
            << (index.blobs_only  ? ", blobs only (blobs.csv, no images)"
                : index.has_blobs ? ", blobs.csv"
                                  : "")
            << "\n"
            << "cameras:   " << index.cameras.size() << "\n"
            << "frames:    " << max_frames << "\n"
            << "rate:      ";
  if (rate > 0)
    std::printf("%.6g Hz (median frame interval in timestamps.csv)\n", rate);
  else if (index.has_timestamps)
    std::cout << "unknown (timestamps.csv has no two frames of one camera)\n";
  else
    std::cout << "unknown (no timestamps.csv)\n";
  if (!j["markers"].is_null()) std::cout << "markers:   " << j["markers"].get<int>() << " (truth)\n";
  std::printf("missing:   %.2f %% of camera frames\n\n", 100.0 * j["missing_fraction"].get<double>());
  std::printf("%-12s %8s  %s\n", "camera", "frames", "source");
  for (const auto& cam : index.cameras) {
    const std::string source = !cam.video.empty() ? cam.video
                               : index.blobs_only
                                   ? std::string(index.has_timestamps ? "timestamps.csv, blobs.csv" : "blobs.csv")
                                   : cam.name + "/*" + cam.extension;
    std::printf("%-12s %8zu  %s\n", cam.name.c_str(), cam.frames.size(), source.c_str());
  }
}

void RunInfo(const InfoArgs& args) {
  std::error_code ec;
  if (std::filesystem::is_directory(args.path, ec)) return RecordingInfo(args);
  if (!std::filesystem::exists(args.path, ec)) throw Error(args.path + ": no such file");
  if (Extension(args.path) == ".json") return RigInfo(args);
  TrajectoryInfo(args);
}

}  // namespace

void AddInfoCommand(CLI::App& app) {
  auto args = std::make_shared<InfoArgs>();
  CLI::App* sub = app.add_subcommand(
      "info",
      "Describe a file: for trajectories (.c3d, .trc, .csv) the markers, frames, rate, duration, units,\n"
      "missing samples and gaps per marker (and for C3D the processor and data type); for a rig file\n"
      "(.json) the cameras with resolution, focal length and position; for a recording folder the\n"
      "cameras, frames, rate and missing frames.");
  sub->add_option("file", args->path, "C3D, TRC or CSV trajectory file, a glint rig .json, or a recording folder")
      ->required();
  sub->add_flag("--unlabelled",
                args->unlabelled,
                "Count C3D trajectories labelled \"*N\" (unlabelled fragments, Vicon's convention) as markers");
  sub->add_flag("--json",
                args->json,
                "Print one JSON object (markers, frames, rate, missing_fraction, per_marker, ...) instead of text");
  sub->footer(
      "Examples:\n"
      "  glint info walk.c3d\n"
      "  glint info --json run.trc | jq .missing_fraction\n"
      "  glint info rig.json\n");
  sub->callback([args]() { RunInfo(*args); });
}

}  // namespace glint::apps
