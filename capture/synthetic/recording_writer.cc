#include "capture/synthetic/recording_writer.h"

#include <chrono>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capture/synthetic/png_writer.h"
#include "core/c3d.h"
#include "core/error.h"
#include "core/options.h"
#include "core/recording.h"
#include "core/trc.h"

namespace glint::synthetic {
namespace fs = std::filesystem;
namespace {

// Removes what an earlier recording left: only the files and folders this writer creates.
void ClearEarlierRecording(const fs::path& root, const Rig& rig) {
  std::error_code ec;
  std::vector<std::string> cameras;
  for (const Camera& c : rig.cameras) cameras.push_back(c.name);
  if (fs::exists(root / kRecordingRigFile)) {
    try {
      for (const Camera& c : ReadRig((root / kRecordingRigFile).string()).cameras) cameras.push_back(c.name);
    } catch (const Error&) {
      // An unreadable old rig: its camera folders are left alone.
    }
  }
  for (const std::string& name : cameras) {
    const fs::path dir = root / name;
    if (!fs::is_directory(dir, ec)) continue;
    for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
      const std::string stem = e.path().stem().string();
      if (e.is_regular_file() && e.path().extension() == ".png" && !stem.empty() &&
          stem.find_first_not_of("0123456789") == std::string::npos)
        fs::remove(e.path(), ec);
    }
    fs::remove(dir, ec);  // only if now empty
  }
  fs::remove(root / kRecordingRigFile, ec);
  fs::remove(root / kRecordingTimestampsFile, ec);
  fs::remove_all(root / kRecordingTruthFolder, ec);
}

nlohmann::json SceneJson(const Scene& scene,
                         const Rig& rig,
                         const SequenceOptions& sequence,
                         int frames,
                         const RenderTruthOptions& truth,
                         const RenderNoiseOptions& noise) {
  using nlohmann::json;
  json j;
  j["format"] = "glint-synthetic-scene";
  j["version"] = 1;
  j["scene"] = scene.name;
  j["description"] = scene.description;
  j["markers"] = scene.trajectories.Labels();
  j["cameras"] = rig.NumCameras();
  j["frames"] = frames;
  j["rate_hz"] = sequence.rate_hz;
  json timing = json::array();
  for (int c = 0; c < rig.NumCameras(); ++c) {
    const CameraTiming t = c < static_cast<int>(sequence.timing.size()) ? sequence.timing[c] : CameraTiming();
    timing.push_back(
        {{"camera", rig.cameras[c].name}, {"phase_offset", t.phase_offset}, {"clock_offset", t.clock_offset}});
  }
  j["timing"] = timing;
  j["truth"] = {{"marker_diameter", truth.marker_diameter},
                {"lens_blur", truth.lens_blur},
                {"marker_peak", truth.marker_peak},
                {"reference_depth", truth.reference_depth},
                {"falloff_exponent", truth.falloff_exponent},
                {"background", truth.background},
                {"reflections", truth.reflections.size()},
                {"occluders", truth.occluders.size()},
                {"scripted_occlusions", truth.scripted.size()}};
  j["noise"] = {{"read_noise", noise.read_noise},
                {"shot_noise_gain", noise.shot_noise_gain},
                {"jitter", noise.jitter},
                {"seed", noise.seed}};
  json gaps = json::array();
  for (const ScriptedOcclusion& s : truth.scripted)
    gaps.push_back(
        {{"camera", s.camera}, {"marker", s.marker}, {"first_frame", s.first_frame}, {"last_frame", s.last_frame}});
  j["scripted_occlusions"] = gaps;
  json rigid = json::array();
  for (const Scene::Distance& d : scene.rigid_distances)
    rigid.push_back({{"a", d.a}, {"b", d.b}, {"metres", d.metres}});
  j["rigid_distances"] = rigid;
  return j;
}

}  // namespace

void PrepareRecordingFolder(const std::string& folder, const Rig& rig, bool overwrite) {
  const fs::path root(folder);
  std::error_code ec;
  if (fs::exists(root, ec)) {
    if (!fs::is_directory(root, ec)) throw Error(folder + ": exists and is not a folder");
    if (!fs::is_empty(root, ec)) {
      if (!overwrite)
        throw Error(folder + ": the folder is not empty (choose a new folder, or overwrite the earlier recording)");
      ClearEarlierRecording(root, rig);
    }
  }
  fs::create_directories(root, ec);
  if (ec) throw Error(folder + ": cannot create the folder (" + ec.message() + ")");
  for (const Camera& c : rig.cameras) {
    fs::create_directories(root / c.name, ec);
    if (ec) throw Error((root / c.name).string() + ": cannot create the camera folder (" + ec.message() + ")");
  }
}

Image8 ReadPng8(const std::string& path) {
  const cv::Mat mat = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (mat.empty()) throw Error(path + ": cannot read image (missing, or not an image)");
  Image8 out(mat.cols, mat.rows);
  for (int y = 0; y < mat.rows; ++y) std::copy(mat.ptr<uint8_t>(y), mat.ptr<uint8_t>(y) + mat.cols, &out.At(0, y));
  return out;
}

RecordingSummary WriteSyntheticRecording(const std::string& folder,
                                         const Scene& scene,
                                         const Rig& rig,
                                         const SequenceOptions& sequence,
                                         const RenderTruthOptions& truth,
                                         const RenderNoiseOptions& noise,
                                         const RecordingWriterOptions& writer,
                                         const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  sequence.Check(rig.NumCameras());
  CheckOptions(truth);
  CheckOptions(noise);
  if (rig.NumCameras() == 0) throw Error("WriteSyntheticRecording: the rig has no cameras");
  PrepareRecordingFolder(folder, rig, writer.overwrite);
  const fs::path root(folder);
  std::error_code ec;
  WriteRig((root / kRecordingRigFile).string(), rig);

  const int frames = SequenceFrameCount(sequence, scene.trajectories);
  const int cams = rig.NumCameras(), markers = scene.trajectories.NumMarkers();
  const size_t jobs = static_cast<size_t>(frames) * cams;
  std::vector<FrameTimestamp> clock(jobs), exposure(jobs);
  std::vector<std::vector<CentroidTruth>> centroids(jobs);
  RenderSequence(
      sequence,
      truth,
      noise,
      rig,
      scene.trajectories,
      [&](const RenderedFrame& f) {
        const std::string& name = rig.cameras[f.camera].name;
        WritePngGray8(FrameImagePath(folder, name, f.frame), *f.image);
        const size_t job = static_cast<size_t>(f.frame) * cams + f.camera;  // frame-major
        clock[job] = {name, f.frame, f.clock_time};
        exposure[job] = {name, f.frame, f.exposure_time};
        std::vector<CentroidTruth>& rows = centroids[job];
        rows.resize(f.truth->size());
        for (size_t m = 0; m < f.truth->size(); ++m) {
          const MarkerTruth2D& t = (*f.truth)[m];
          CentroidTruth& r = rows[m];
          r.camera = name;
          r.frame = f.frame;
          r.marker = static_cast<int>(m);
          const bool projected = t.visibility != Visibility::kMissing && t.visibility != Visibility::kBehindCamera;
          r.x = projected ? t.pixel.x() : std::nan("");
          r.y = projected ? t.pixel.y() : std::nan("");
          r.visible = t.Visible();
          r.sigma = projected ? t.sigma : 0.0;
          r.why = VisibilityName(t.visibility);
        }
      },
      progress);

  // Camera-major order in the files: all of cam0's frames, then cam1's, ...
  std::vector<FrameTimestamp> clock_rows, exposure_rows;
  std::vector<CentroidTruth> centroid_rows;
  int64_t visible = 0;
  for (int c = 0; c < cams; ++c)
    for (int k = 0; k < frames; ++k) {
      const size_t job = static_cast<size_t>(k) * cams + c;
      clock_rows.push_back(clock[job]);
      exposure_rows.push_back(exposure[job]);
      for (const CentroidTruth& r : centroids[job]) {
        centroid_rows.push_back(r);
        visible += r.visible;
      }
    }
  WriteTimestampsCsv((root / kRecordingTimestampsFile).string(), clock_rows);

  if (writer.write_truth) {
    const fs::path truth_dir = root / kRecordingTruthFolder;
    fs::create_directories(truth_dir, ec);
    if (ec) throw Error(truth_dir.string() + ": cannot create the folder (" + ec.message() + ")");
    const Trajectories nominal = ResampleTrajectories(scene.trajectories, sequence.rate_hz, frames);
    WriteC3d((truth_dir / "truth.c3d").string(), nominal);
    WriteCsv((truth_dir / "truth.csv").string(), nominal);
    WriteCentroidsCsv((truth_dir / "centroids_2d.csv").string(), centroid_rows);
    WriteTimestampsCsv((truth_dir / "exposures.csv").string(), exposure_rows);
    std::ofstream out(truth_dir / "scene.json", std::ios::binary);
    out << SceneJson(scene, rig, sequence, frames, truth, noise).dump(2) << "\n";
    if (!out) throw Error((truth_dir / "scene.json").string() + ": write failed");
  }

  RecordingSummary summary;
  summary.folder = folder;
  summary.cameras = cams;
  summary.frames = frames;
  summary.markers = markers;
  summary.images = static_cast<int64_t>(jobs);
  summary.duration = frames / sequence.rate_hz;
  summary.visible_fraction = centroid_rows.empty() ? 0.0 : static_cast<double>(visible) / centroid_rows.size();
  summary.render_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace glint::synthetic
