#include "capture/synthetic/sequence.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

#include "core/error.h"
#include "core/options.h"

namespace glint::synthetic {
namespace {

constexpr uint64_t kJitterStream = 0x4A495454ull;  // "JITT"

CameraTiming TimingOf(const SequenceOptions& options, int camera) {
  return camera < static_cast<int>(options.timing.size()) ? options.timing[camera] : CameraTiming();
}

}  // namespace

void SequenceOptions::Check(int num_cameras) const {
  if (!(rate_hz > 0 && rate_hz <= 10000))
    throw Error("SequenceOptions.rate_hz: expected 0 to 10000 frames per second, found " + std::to_string(rate_hz));
  if (num_frames < 0)
    throw Error("SequenceOptions.num_frames: expected >= 0 (0: the whole scene), found " + std::to_string(num_frames));
  if (!timing.empty() && static_cast<int>(timing.size()) != num_cameras)
    throw Error("SequenceOptions.timing: expected one entry per camera (" + std::to_string(num_cameras) + "), found " +
                std::to_string(timing.size()));
  for (const CameraTiming& t : timing)
    if (!std::isfinite(t.phase_offset) || !std::isfinite(t.clock_offset) || std::abs(t.phase_offset) > 10)
      throw Error("SequenceOptions.timing: expected finite offsets (phase within 10 s)");
  std::vector<char> bumped(num_cameras, 0);
  for (const CameraBump& b : bumps) {
    if (b.camera < 0 || b.camera >= num_cameras)
      throw Error("SequenceOptions.bumps: camera " + std::to_string(b.camera) + ": no such rig camera");
    if (b.first_frame < 0) throw Error("SequenceOptions.bumps: first_frame must be >= 0");
    if (bumped[b.camera]++) throw Error("SequenceOptions.bumps: at most one bump per camera");
  }
  if (threads < 0 || threads > 256)
    throw Error("SequenceOptions.threads: expected 0 to 256, found " + std::to_string(threads));
}

Pose TurnedAboutCentre(const Pose& cam_from_world, const Eigen::Vector3d& axis_in_camera, double degrees) {
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(degrees * M_PI / 180.0, axis_in_camera.normalized()));
  const Eigen::Vector3d centre = cam_from_world.SourceOriginInTarget();
  const Eigen::Quaterniond rotation = turn * cam_from_world.rotation;
  return Pose(rotation, -(rotation * centre));
}

int SequenceFrameCount(const SequenceOptions& options, const Trajectories& trajectories) {
  if (options.num_frames > 0) return options.num_frames;
  if (trajectories.NumFrames() == 0 || !(trajectories.Rate() > 0)) return 0;
  const double span = (trajectories.NumFrames() - 1) / trajectories.Rate();
  return static_cast<int>(std::floor(span * options.rate_hz + 1e-9)) + 1;
}

double ExposureTime(const SequenceOptions& options, const RenderNoiseOptions& noise, int camera, int64_t frame) {
  double t = frame / options.rate_hz + TimingOf(options, camera).phase_offset;
  if (noise.jitter > 0)
    t += noise.jitter *
         HashNormal(noise.seed, kJitterStream ^ (static_cast<uint64_t>(camera) << 40), static_cast<uint64_t>(frame));
  return t;
}

double ClockTime(const SequenceOptions& options, const RenderNoiseOptions& noise, int camera, int64_t frame) {
  return ExposureTime(options, noise, camera, frame) + TimingOf(options, camera).clock_offset;
}

Trajectories ResampleTrajectories(const Trajectories& in, double rate_hz, int num_frames) {
  GLINT_CHECK(rate_hz > 0 && num_frames >= 0);
  Trajectories out(in.Labels(), num_frames, rate_hz);
  for (int k = 0; k < num_frames; ++k) {
    const auto p = InterpolateMarkers(in, k / rate_hz);
    for (int m = 0; m < in.NumMarkers(); ++m)
      if (p[m]) out.SetMeasured(k, m, *p[m]);
  }
  return out;
}

std::vector<ScriptedOcclusion> RescaleOcclusions(const std::vector<ScriptedOcclusion>& occlusions,
                                                 double from_rate,
                                                 double to_rate) {
  GLINT_CHECK(from_rate > 0 && to_rate > 0);
  std::vector<ScriptedOcclusion> out;
  for (ScriptedOcclusion s : occlusions) {
    // Hidden from the instant of first_frame up to (not including) the instant after last_frame.
    const double t0 = s.first_frame / from_rate, t1 = (s.last_frame + 1) / from_rate;
    s.first_frame = static_cast<int>(std::ceil(t0 * to_rate - 1e-9));
    s.last_frame = static_cast<int>(std::ceil(t1 * to_rate - 1e-9)) - 1;
    if (s.last_frame >= s.first_frame) out.push_back(s);
  }
  return out;
}

RenderTruthOptions TruthForScene(const Scene& scene, double render_rate_hz, RenderTruthOptions base) {
  base.marker_diameter = scene.marker_diameter;
  const double rate = scene.trajectories.Rate() > 0 ? scene.trajectories.Rate() : render_rate_hz;
  for (const ScriptedOcclusion& s : RescaleOcclusions(scene.occlusions, rate, render_rate_hz))
    base.scripted.push_back(s);
  return base;
}

void RenderSequence(const SequenceOptions& options,
                    const RenderTruthOptions& truth,
                    const RenderNoiseOptions& noise,
                    const Rig& rig,
                    const Trajectories& trajectories,
                    const FrameSink& sink,
                    const ProgressCallback& progress) {
  options.Check(rig.NumCameras());
  CheckOptions(truth);
  CheckOptions(noise);
  if (!(trajectories.Rate() > 0)) throw Error("RenderSequence: the trajectories have no frame rate");
  const int frames = SequenceFrameCount(options, trajectories);
  const int cams = rig.NumCameras();
  const int64_t jobs = static_cast<int64_t>(frames) * cams;
  if (jobs == 0) {
    if (progress) progress(0, frames);
    return;
  }
  int threads = options.threads > 0 ? options.threads
                                    : std::min(8, std::max(1, static_cast<int>(std::thread::hardware_concurrency())));
  threads = static_cast<int>(std::min<int64_t>(threads, jobs));

  Rig bumped_rig = rig;
  std::vector<int64_t> first_bumped(cams, std::numeric_limits<int64_t>::max());
  for (const CameraBump& b : options.bumps) {
    bumped_rig.cameras[b.camera].cam_from_world = b.cam_from_world;
    first_bumped[b.camera] = b.first_frame;
  }
  std::atomic<int64_t> next{0};
  std::atomic<int64_t> done{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  // Frame instants finish in job order only roughly; report the count of completed jobs / cameras.
  auto work = [&](bool report) {
    try {
      FrameRenderer renderer(truth, noise, rig);
      std::optional<FrameRenderer> moved;  // the rig with every bumped camera's new pose
      if (!options.bumps.empty()) moved.emplace(truth, noise, bumped_rig);
      Image8 image;
      std::vector<MarkerTruth2D> t2d;
      while (!failed.load()) {
        const int64_t job = next.fetch_add(1);
        if (job >= jobs) break;
        RenderedFrame f;
        f.frame = job / cams;
        f.camera = static_cast<int>(job % cams);
        f.exposure_time = ExposureTime(options, noise, f.camera, f.frame);
        f.clock_time = ClockTime(options, noise, f.camera, f.frame);
        FrameRenderer& r = f.frame >= first_bumped[f.camera] ? *moved : renderer;
        r.Render(f.camera, f.frame, InterpolateMarkers(trajectories, f.exposure_time), &image, &t2d);
        f.image = &image;
        f.truth = &t2d;
        sink(f);
        const int64_t finished = done.fetch_add(1) + 1;
        if (report && progress) progress(static_cast<int>(finished / cams), frames);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      failed = true;
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(work, false);
  work(true);
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  if (progress) progress(frames, frames);
}

}  // namespace glint::synthetic
