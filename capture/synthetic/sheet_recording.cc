#include "capture/synthetic/sheet_recording.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "capture/synthetic/png_writer.h"
#include "core/error.h"
#include "core/options.h"
#include "core/recording.h"

namespace glint::synthetic {
namespace {

namespace fs = std::filesystem;

void WriteTruth(const fs::path& root, const Rig& rig, const Sheet& sheet, const SheetTakeOptions& o) {
  const fs::path dir = root / kRecordingTruthFolder;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(dir.string() + ": cannot create the folder (" + ec.message() + ")");
  std::ofstream poses(dir / "sheet_poses.csv");
  poses << "frame,t_s,qw,qx,qy,qz,x_m,y_m,z_m\n";
  char line[256];
  for (int k = 0; k < o.frames; ++k) {
    const Pose p = SheetPoseAt(o, sheet, k);
    const Eigen::Quaterniond& q = p.rotation;
    const Eigen::Vector3d& t = p.translation;
    std::snprintf(line,
                  sizeof line,
                  "%d,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f\n",
                  k,
                  k / o.rate_hz,
                  q.w(),
                  q.x(),
                  q.y(),
                  q.z(),
                  t.x(),
                  t.y(),
                  t.z());
    poses << line;
  }
  if (!poses) throw Error((dir / "sheet_poses.csv").string() + ": write failed");
  const nlohmann::json scene = {{"format", "glint-synthetic-sheet"},
                                {"version", 1},
                                {"sheet", o.label},
                                {"cameras", rig.NumCameras()},
                                {"frames", o.frames},
                                {"rate_hz", o.rate_hz},
                                {"texel_size_m", sheet.texel_size},
                                {"texture", {sheet.front.width, sheet.front.height}},
                                {"thickness_m", sheet.thickness},
                                {"read_noise", o.render.read_noise},
                                {"samples", o.render.samples},
                                {"seed", o.render.seed}};
  std::ofstream out(dir / "scene.json");
  out << scene.dump(2) << "\n";
  if (!out) throw Error((dir / "scene.json").string() + ": write failed");
}

}  // namespace

std::string SheetTakeOptions::Check() const {
  if (std::string why = render.Check(); !why.empty()) return why;
  if (frames < 1 || frames > 1000000) return "sheet take: frames must be 1..1000000";
  if (!(rate_hz >= 0.001 && rate_hz <= 100000.0)) return "sheet take: rate_hz must be 0.001..100000";
  if (!centre.allFinite()) return "sheet take: centre must be finite";
  if (!(radius_m >= 0.0 && radius_m <= 100.0)) return "sheet take: radius_m must be 0..100 m";
  if (!(height_m >= 0.0 && height_m <= 100.0)) return "sheet take: height_m must be 0..100 m";
  if (!(std::abs(turns) <= 100.0)) return "sheet take: turns must be -100..100";
  if (!(tilt_deg >= 0.0 && tilt_deg <= 80.0)) return "sheet take: tilt_deg must be 0..80";
  if (threads < 0) return "sheet take: threads must be >= 0";
  return {};
}

Pose SheetPoseAt(const SheetTakeOptions& o, const Sheet& sheet, int64_t frame) {
  const double s = static_cast<double>(frame) / std::max(1, o.frames);  // 0..1 over the take
  const double tilt = o.tilt_deg * M_PI / 180.0;
  // At rest the front faces +x: sheet x (columns) = world +y, y (rows) = world -z, z = world -x.
  Eigen::Matrix3d rest;
  rest.col(0) = Eigen::Vector3d::UnitY();
  rest.col(1) = -Eigen::Vector3d::UnitZ();
  rest.col(2) = -Eigen::Vector3d::UnitX();
  const double yaw = 2.0 * M_PI * o.turns * s;
  const double pitch = tilt * std::sin(2.0 * M_PI * 3.0 * s + 0.5), roll = tilt * std::sin(2.0 * M_PI * 2.0 * s);
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
          .toRotationMatrix() *
      rest;
  const Eigen::Vector3d mid = o.centre + Eigen::Vector3d(o.radius_m * std::sin(2.0 * M_PI * 2.0 * s),
                                                         o.radius_m * std::sin(2.0 * M_PI * 3.0 * s),
                                                         o.height_m * std::sin(2.0 * M_PI * 5.0 * s));
  const Eigen::Vector3d half(
      0.5 * sheet.front.width * sheet.texel_size, 0.5 * sheet.front.height * sheet.texel_size, 0);
  return Pose(R, mid - R * half);
}

RecordingSummary WriteSheetRecording(const std::string& folder,
                                     const Rig& rig,
                                     const Sheet& sheet,
                                     const SheetTakeOptions& options,
                                     const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  CheckOptions(options);
  if (rig.NumCameras() == 0) throw Error("WriteSheetRecording: the rig has no cameras");
  if (sheet.front.width <= 0 || sheet.front.height <= 0) throw Error("WriteSheetRecording: the sheet has no texture");
  PrepareRecordingFolder(folder, rig, options.overwrite);
  const fs::path root(folder);
  WriteRig((root / kRecordingRigFile).string(), rig);
  const int cams = rig.NumCameras();
  const int64_t jobs = static_cast<int64_t>(options.frames) * cams;
  std::atomic<int64_t> next{0};
  std::atomic<int> frames_done{0};
  std::mutex report;
  std::string error;  // under report
  const auto work = [&] {
    Image8 image;
    Sheet posed = sheet;
    for (int64_t job = next++; job < jobs; job = next++) {
      const int k = static_cast<int>(job / cams), c = static_cast<int>(job % cams);
      try {
        posed.world_from_sheet = SheetPoseAt(options, sheet, k);
        RenderSheet(options.render, rig.cameras[c], c, k, posed, &image);
        WritePngGray8(FrameImagePath(folder, rig.cameras[c].name, k), image);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(report);
        if (error.empty()) error = e.what();
        next = jobs;
        return;
      }
      if (c == cams - 1) {
        const int done = ++frames_done;
        std::lock_guard<std::mutex> lock(report);
        if (progress) progress(done, options.frames);
      }
    }
  };
  const int threads = options.threads > 0 ? options.threads : std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (!error.empty()) throw Error(folder + ": " + error);

  std::vector<FrameTimestamp> clock;
  for (const Camera& cam : rig.cameras)
    for (int k = 0; k < options.frames; ++k) clock.push_back({cam.name, k, k / options.rate_hz});
  WriteTimestampsCsv((root / kRecordingTimestampsFile).string(), clock);
  WriteTruth(root, rig, sheet, options);

  RecordingSummary summary;
  summary.folder = folder;
  summary.cameras = cams;
  summary.frames = options.frames;
  summary.images = jobs;
  summary.duration = options.frames / options.rate_hz;
  summary.render_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace glint::synthetic
