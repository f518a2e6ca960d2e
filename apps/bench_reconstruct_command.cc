// glint bench reconstruct: speed of correspondence + triangulation + tracking (8 cameras × 50 markers,
// epipolar index against brute-force all-pairs matching on the same frames) and accuracy against the
// truth (precision, recall, ghost rate, ID swaps, RMSE) for ring rigs of 4, 6 and 8 cameras with real
// human motion (CMU 85_02 by default, 120 Hz) projected (synthetic::ProjectFrame) with 0.1 px centroid noise,
// each marker hidden from the cameras whose view of it the body blocks (reconstruct/body_occlusion.h:
// torso, head and limb capsules built from the motion's own markers in every frame); and, of the offline
// trajectories (SequenceReconstructor::Finish, broken tracks joined), the track breaks and ID swaps.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "capture/synthetic/observations.h"
#include "capture/synthetic/rig_layouts.h"
#include "capture/synthetic/scenes.h"
#include "capture/synthetic/sequence.h"
#include "core/camera.h"
#include "core/error.h"
#include "core/options.h"
#include "core/rig_covariance.h"
#include "reconstruct/body_occlusion.h"
#include "reconstruct/pipeline.h"

namespace glint::apps {
namespace {

struct BenchReconstructArgs {
  bool json = false;
  std::string data;
  std::string motion;  // empty: <data>/mocap_120hz/85_02.c3d
  std::string occlusion = "body";
  int max_unexplained = reconstruct::CorrespondenceOptions().max_unexplained_views_two_view;
  double noise = 0.1;
  double duration = 3.0;
  int speed_frames = 300;
  double speed_k1 = 0.0;  // radial distortion of the speed run's rig (0: pinhole cameras)
  uint64_t seed = 1;
  bool profile = false;              // only the epipolar-index speed run, once (for a profiler)
  bool profile_calibration = false;  // with profile: the rig with a calibration covariance
  bool list_swaps = false;           // print every ID swap of the accuracy runs (frame, ID, the two truth markers)
  bool no_join = false;              // the offline trajectories without joining broken tracks
  int min_frames_to_coast = reconstruct::TrackerOptions().min_frames_to_coast;
  int reacquire_max_coast_frames = reconstruct::TrackerOptions().reacquire_max_coast_frames;
  double new_track_gate = reconstruct::TrackerOptions().new_track_gate;
};

struct Accuracy {
  int cameras = 0;
  int64_t all = 0;    // valid truth samples (marker x frame)
  int64_t truth = 0;  // of which visible in >= 2 cameras: the reconstructible ones
  int64_t output = 0, correct = 0, swaps = 0;
  int64_t foreign_blobs = 0;                     // correct markers supported by a blob of another marker too
  int excluded = 0;                              // good cameras the calibration check excluded (should be 0)
  int64_t views_in_image = 0, views_hidden = 0;  // marker-camera pairs inside the image, of which hidden
  double sq = 0.0;
  double us_per_frame = 0.0;
  std::vector<std::string> swap_lines;  // one line per ID swap (--list-swaps)
  // The offline trajectories (SequenceReconstructor::Finish: tracks joined, short ones dropped), each
  // measured sample matched to the nearest truth marker within 5 mm.
  int trajectories = 0;       // output trajectories
  int breaks = 0;             // trajectories beyond the first of each truth marker (by their majority marker)
  int64_t offline_swaps = 0;  // changes of the matched truth marker along a trajectory
  int joined = 0;             // tracks joined (PipelineSummary::tracks_joined)
};

// The offline trajectories (Finish's) counted against the truth, breaks and ID swaps: each measured sample
// matched to the nearest truth marker within 5 mm, each trajectory counted for its majority marker.
void ScoreTrajectories(const Trajectories& out, const Trajectories& motion, Accuracy* acc) {
  acc->trajectories = out.NumMarkers();
  std::vector<int> columns_of_truth(motion.NumMarkers(), 0);
  for (int c = 0; c < out.NumMarkers(); ++c) {
    std::map<int, int> votes;
    int previous = -1;
    for (int f = 0; f < out.NumFrames() && f < motion.NumFrames(); ++f) {
      if (!out.Valid(f, c)) continue;
      int point = -1;
      double nearest = 0.005;
      for (int m = 0; m < motion.NumMarkers(); ++m) {
        if (!motion.Valid(f, m)) continue;
        const double e = (out.At(f, c).position - motion.At(f, m).position).norm();
        if (e < nearest) nearest = e, point = m;
      }
      if (point < 0) continue;
      ++votes[point];
      acc->offline_swaps += previous >= 0 && point != previous ? 1 : 0;
      previous = point;
    }
    int point = -1, most = 0;
    for (const auto& [k, n] : votes)
      if (n > most) point = k, most = n;
    if (point >= 0) ++columns_of_truth[point];
  }
  for (int n : columns_of_truth) acc->breaks += std::max(0, n - 1);
}

Accuracy RunAccuracy(const reconstruct::PipelineOptions& options,
                     const Trajectories& motion,
                     const reconstruct::BodyOcclusion* body,
                     int cameras,
                     double noise,
                     uint64_t seed) {
  synthetic::RingLayoutOptions ring;
  ring.num_cameras = cameras;
  const Rig rig = synthetic::MakeRingRig(ring);
  reconstruct::SequenceReconstructor seq(options, rig);
  std::mt19937 rng(static_cast<uint32_t>(seed + cameras));
  synthetic::ObservationOptions observe;
  observe.noise_px = noise;
  Accuracy acc;
  acc.cameras = cameras;
  std::map<int, int> truth_of_id, last_frame_of_id;
  double seconds = 0.0;
  for (int f = 0; f < motion.NumFrames(); ++f) {
    std::vector<std::optional<Eigen::Vector3d>> pts(motion.NumMarkers());
    for (int m = 0; m < motion.NumMarkers(); ++m)
      if (motion.Valid(f, m)) pts[m] = motion.At(f, m).position;
    std::vector<std::vector<int>> blob_point;
    // Markers the body hides from a camera (BodyOcclusion::Hidden), counted among those in the image.
    const std::vector<reconstruct::Capsule> occluders =
        body ? body->Occluders(pts) : std::vector<reconstruct::Capsule>();
    const auto hidden = [&](int c, int k) {
      ++acc.views_in_image;
      const Eigen::Vector3d centre = rig.cameras[c].cam_from_world.SourceOriginInTarget();
      const bool h = !occluders.empty() && reconstruct::BodyOcclusion::Hidden(occluders, centre, *pts[k]);
      acc.views_hidden += h ? 1 : 0;
      return h;
    };
    const FrameSet fs = synthetic::ProjectFrame(observe, rig, pts, rng, &blob_point, hidden);
    for (int m = 0; m < motion.NumMarkers(); ++m) {
      acc.all += pts[m] ? 1 : 0;
      int views = 0;
      for (int c = 0; c < cameras; ++c)
        for (int k : blob_point[c]) views += k == m ? 1 : 0;
      acc.truth += views >= 2 ? 1 : 0;
    }
    std::vector<char> claimed(motion.NumMarkers(), 0);
    const auto t0 = std::chrono::steady_clock::now();
    const reconstruct::FrameResult& r = seq.Push(fs);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (size_t i = 0; i < r.markers.size(); ++i) {
      const auto& mk = r.markers[i];
      ++acc.output;
      // The truth marker most of its blobs belong to (a blob of another marker that projects within
      // the gate, e.g. the one in front of a hidden marker, may support it too).
      std::map<int, int> votes;
      for (size_t v = 0; v < mk.observations.size(); ++v) ++votes[blob_point[mk.observations[v].camera][mk.blobs[v]]];
      int point = -1, most = 0;
      for (const auto& [k, n] : votes)
        if (n > most) point = k, most = n;
      if (point < 0 || 2 * most <= mk.NumViews() || claimed[point]) continue;
      const double e = (mk.position - *pts[point]).norm();
      if (e > 0.005) continue;
      ++acc.correct;
      acc.foreign_blobs += most < mk.NumViews() ? 1 : 0;
      claimed[point] = 1;
      acc.sq += e * e;
      const int last_seen = last_frame_of_id.count(r.ids[i]) ? last_frame_of_id[r.ids[i]] : -1;
      last_frame_of_id[r.ids[i]] = f;
      auto it = truth_of_id.find(r.ids[i]);
      if (it == truth_of_id.end()) {
        truth_of_id[r.ids[i]] = point;
      } else if (it->second != point) {
        ++acc.swaps;
        const std::vector<std::string>& labels = motion.Labels();
        const double apart = pts[it->second] ? (*pts[it->second] - *pts[point]).norm() : -1.0;
        char line[256];
        std::snprintf(
            line,
            sizeof(line),
            "%d cameras, frame %d: ID %d (last seen frame %d) was %s, now %s (%d views; the two %.3f m apart; %s)",
            cameras,
            f,
            r.ids[i],
            last_seen,
            labels[it->second].c_str(),
            labels[point].c_str(),
            mk.NumViews(),
            apart,
            pts[it->second] ? "the old marker is in the frame" : "the old marker is not in the frame");
        acc.swap_lines.emplace_back(line);
        it->second = point;
      }
    }
  }
  acc.us_per_frame = 1e6 * seconds / motion.NumFrames();
  for (const auto& v : seq.CameraVerdicts()) acc.excluded += v.excluded ? 1 : 0;

  reconstruct::PipelineSummary summary;
  const Trajectories out = seq.Finish(120.0, &summary);
  acc.joined = summary.tracks_joined;
  ScoreTrajectories(out, motion, &acc);
  return acc;
}

// 50 markers on smooth random paths (±0.4 m around random centres in the volume).
std::vector<std::vector<std::optional<Eigen::Vector3d>>> SpeedFrames(int frames, uint64_t seed) {
  std::mt19937 rng(static_cast<uint32_t>(seed));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> centre, phase;
  for (int k = 0; k < 50; ++k) {
    centre.emplace_back(1.2 * u(rng), 1.2 * u(rng), 1.0 + 0.5 * u(rng));
    phase.emplace_back(3 * u(rng), 3 * u(rng), 3 * u(rng));
  }
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> out(frames);
  for (int f = 0; f < frames; ++f)
    for (int k = 0; k < 50; ++k) {
      const double t = f / 120.0;
      out[f].push_back(centre[k] + 0.4 * Eigen::Vector3d(std::sin(1.3 * t + phase[k].x()),
                                                         std::sin(1.1 * t + phase[k].y()),
                                                         0.5 * std::sin(0.9 * t + phase[k].z())));
    }
  return out;
}

// The rig with a calibration covariance on every camera (pose, fx, fy, k1, k2, and the cross blocks
// between all cameras, as glint calibrate wand writes): what the calibration term of each marker's
// covariance costs (the values do not change the work).
Rig WithCalibrationCovariance(const Rig& rig) {
  Rig out = rig;
  for (int c = 0; c < out.NumCameras(); ++c) {
    CalibrationCovariance cov;
    cov.intrinsics = {0, 1, 4, 5};
    Eigen::VectorXd sd(10);
    sd << 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 0.1, 0.1, 1e-4, 1e-4;
    cov.matrix = sd.cwiseAbs2().asDiagonal();
    for (int d = c + 1; d < out.NumCameras(); ++d) cov.cross[out.cameras[d].name] = 0.1 * cov.matrix;
    SetCalibrationCovariance(cov, &out.cameras[c]);
  }
  return out;
}

// CPU time of the calling thread, seconds (excludes the time it waits for a core on a busy machine).
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Wall time per frame of SequenceReconstructor::Push over `frames`, µs (only Push is timed: the
// frames' blobs and noise are made beforehand); *cpu_us, when given, the thread's CPU time per frame.
double SpeedRun(const Rig& rig,
                const std::vector<FrameSet>& frames,
                bool index,
                bool camera_check,
                int64_t* pair_tests,
                bool per_view_noise = true,
                double* cpu_us = nullptr) {
  reconstruct::PipelineOptions o;
  o.correspondence.use_epipolar_index = index;
  o.correspondence.per_view_noise = per_view_noise;
  o.camera_check.enabled = camera_check;
  reconstruct::SequenceReconstructor seq(o, rig);
  *pair_tests = 0;
  const double c0 = ThreadCpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  for (const FrameSet& fs : frames) *pair_tests += seq.Push(fs).stats.pair_tests;
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (cpu_us) *cpu_us = 1e6 * (ThreadCpuSeconds() - c0) / frames.size();
  return 1e6 * s / frames.size();
}

void RunBench(const BenchReconstructArgs& a) {
  std::string data = a.data;
  if (data.empty()) {
    const char* env = std::getenv("GLINT_DATA");
    data = env && *env ? env : "../shared/data";
  }
  const std::string path = a.motion.empty() ? data + "/mocap_120hz/85_02.c3d" : a.motion;
  if (a.occlusion != "body" && a.occlusion != "none")
    throw Error("--occlusion \"" + a.occlusion + "\": expected body or none");
  synthetic::MotionOptions mo;
  mo.duration = a.duration;
  const synthetic::Scene scene = synthetic::LoadMotionScene(path, mo);
  const Trajectories motion =
      synthetic::ResampleTrajectories(scene.trajectories, 120.0, static_cast<int>(std::floor(a.duration * 120.0)));

  // Speed.
  synthetic::RingLayoutOptions ring;
  ring.num_cameras = 8;
  ring.k1 = a.speed_k1;
  const Rig rig8 = synthetic::MakeRingRig(ring);
  std::mt19937 rng(static_cast<uint32_t>(a.seed));
  synthetic::ObservationOptions observe;
  observe.noise_px = a.noise;
  std::vector<FrameSet> frames;
  for (const auto& pts : SpeedFrames(a.speed_frames, a.seed)) {
    std::vector<std::vector<int>> bp;
    frames.push_back(synthetic::ProjectFrame(observe, rig8, pts, rng, &bp));
  }
  int64_t tests_index = 0, tests_brute = 0;
  if (a.profile) {
    double cpu_us = 0.0;
    const double us = SpeedRun(a.profile_calibration ? WithCalibrationCovariance(rig8) : rig8,
                               frames,
                               true,
                               true,
                               &tests_index,
                               true,
                               &cpu_us);
    std::printf(
        "epipolar index %.1f us/frame, %.1f us/frame of thread CPU time (one run, for a profiler)\n", us, cpu_us);
    return;
  }
  // Each variant 3 times, interleaved, the fastest kept (the machine may be busy).
  double us_index = 1e30, us_brute = 1e30, us_no_check = 1e30, us_uniform = 1e30, us_calibration = 1e30;
  double cpu_index = 1e30, cpu_brute = 1e30;  // the same runs' thread CPU time, the least of 3
  const Rig rig8_covariance = WithCalibrationCovariance(rig8);
  for (int rep = 0; rep < 3; ++rep) {
    int64_t unused = 0;
    double cpu = 0.0;
    us_index = std::min(us_index, SpeedRun(rig8, frames, true, true, &tests_index, true, &cpu));
    cpu_index = std::min(cpu_index, cpu);
    us_uniform = std::min(us_uniform, SpeedRun(rig8, frames, true, true, &unused, false));
    us_calibration = std::min(us_calibration, SpeedRun(rig8_covariance, frames, true, true, &unused));
    us_no_check = std::min(us_no_check, SpeedRun(rig8, frames, true, false, &unused));
    us_brute = std::min(us_brute, SpeedRun(rig8, frames, false, true, &tests_brute, true, &cpu));
    cpu_brute = std::min(cpu_brute, cpu);
  }

  std::unique_ptr<reconstruct::BodyOcclusion> body;
  if (a.occlusion == "body") {
    body = std::make_unique<reconstruct::BodyOcclusion>(reconstruct::BodyOcclusionOptions(), motion.Labels());
    if (body->NumParts() == 0)
      throw Error(path +
                  ": no marker has a Plug-in Gait name (LFWT, C7, LKNE, ...): the body cannot occlude; "
                  "use --occlusion none");
  }
  reconstruct::PipelineOptions options;
  options.correspondence.max_unexplained_views_two_view = a.max_unexplained;
  options.track_join.enabled = !a.no_join;
  options.tracker.min_frames_to_coast = a.min_frames_to_coast;
  options.tracker.reacquire_max_coast_frames = a.reacquire_max_coast_frames;
  options.tracker.new_track_gate = a.new_track_gate;
  CheckOptions(options, "glint bench reconstruct");
  std::vector<Accuracy> rows;
  for (int cams : {4, 6, 8}) rows.push_back(RunAccuracy(options, motion, body.get(), cams, a.noise, a.seed));
  if (a.list_swaps)
    for (const Accuracy& r : rows)
      for (const std::string& line : r.swap_lines) std::fprintf(stderr, "ID swap: %s\n", line.c_str());

  if (a.json) {
    nlohmann::json j;
    j["speed"] = {{"cameras", 8},
                  {"markers", 50},
                  {"frames", a.speed_frames},
                  {"us_per_frame_epipolar_index", us_index},
                  {"us_per_frame_brute_force", us_brute},
                  {"cpu_us_per_frame_epipolar_index", cpu_index},
                  {"cpu_us_per_frame_brute_force", cpu_brute},
                  {"us_per_frame_index_without_camera_check", us_no_check},
                  {"us_per_frame_index_uniform_noise_covariance", us_uniform},
                  {"us_per_frame_index_calibration_covariance", us_calibration},
                  {"pair_tests_per_frame_index", static_cast<double>(tests_index) / a.speed_frames},
                  {"pair_tests_per_frame_brute", static_cast<double>(tests_brute) / a.speed_frames}};
    for (const Accuracy& r : rows)
      j["accuracy"].push_back(
          {{"cameras", r.cameras},
           {"file", path},
           {"frames", motion.NumFrames()},
           {"markers", motion.NumMarkers()},
           {"noise_px", a.noise},
           {"occlusion", a.occlusion},
           {"visible_2plus", r.all ? static_cast<double>(r.truth) / r.all : 1.0},
           {"recall", r.truth ? static_cast<double>(r.correct) / r.truth : 1.0},
           {"recall_all", r.all ? static_cast<double>(r.correct) / r.all : 1.0},
           {"precision", r.output ? static_cast<double>(r.correct) / r.output : 1.0},
           {"ghost_rate", r.output ? static_cast<double>(r.output - r.correct) / r.output : 0.0},
           {"id_swaps", r.swaps},
           {"cameras_excluded", r.excluded},
           {"views_hidden_by_body", r.views_in_image ? static_cast<double>(r.views_hidden) / r.views_in_image : 0.0},
           {"shared_blob_rate", r.correct ? static_cast<double>(r.foreign_blobs) / r.correct : 0.0},
           {"rmse_mm", r.correct ? 1000.0 * std::sqrt(r.sq / r.correct) : 0.0},
           {"us_per_frame", r.us_per_frame},
           {"offline_trajectories", r.trajectories},
           {"offline_track_breaks", r.breaks},
           {"offline_id_swaps", r.offline_swaps},
           {"offline_tracks_joined", r.joined}});
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::printf("Speed, 8 cameras x 50 markers, %d frames, %.2g px noise (correspondence + triangulation + tracking):\n",
              a.speed_frames,
              a.noise);
  std::printf("  epipolar index  %8.1f us/frame  (%.0f pair tests per frame; thread CPU time %.1f us/frame)\n",
              us_index,
              static_cast<double>(tests_index) / a.speed_frames,
              cpu_index);
  std::printf("  index, no calibration check %8.1f us/frame (the check runs over the first 60 frames)\n", us_no_check);
  std::printf(
      "  index, one noise for every view %8.1f us/frame (per-marker covariance from each view's noise: %.3fx)\n",
      us_uniform,
      us_index / us_uniform);
  std::printf(
      "  index, rig with a calibration covariance %8.1f us/frame (the calibration term of the covariance: %.3fx)\n",
      us_calibration,
      us_calibration / us_index);
  std::printf("  brute force     %8.1f us/frame  (%.0f pair tests per frame; thread CPU time %.1f us/frame)\n",
              us_brute,
              static_cast<double>(tests_brute) / a.speed_frames,
              cpu_brute);
  std::printf("\nAccuracy, %s: %d markers, %d frames at 120 Hz, %.2g px noise, ring rigs, occlusion: %s:\n",
              path.c_str(),
              motion.NumMarkers(),
              motion.NumFrames(),
              a.noise,
              body ? "by the body (torso, head, limb capsules)" : "none");
  std::printf(
      "  cameras  hidden  visible>=2   recall  recall(all)  precision  ghost rate  ID swaps  RMSE mm  shared  "
      "us/frame\n");
  for (const Accuracy& r : rows)
    std::printf("  %7d  %5.1f%%    %6.2f%%  %6.2f%%     %6.2f%%    %6.2f%%    %6.3f%%  %8lld  %7.3f  %5.2f%%  %8.1f\n",
                r.cameras,
                r.views_in_image ? 100.0 * r.views_hidden / r.views_in_image : 0.0,
                r.all ? 100.0 * r.truth / r.all : 100.0,
                r.truth ? 100.0 * r.correct / r.truth : 100.0,
                r.all ? 100.0 * r.correct / r.all : 100.0,
                r.output ? 100.0 * r.correct / r.output : 100.0,
                r.output ? 100.0 * (r.output - r.correct) / r.output : 0.0,
                static_cast<long long>(r.swaps),
                r.correct ? 1000.0 * std::sqrt(r.sq / r.correct) : 0.0,
                r.correct ? 100.0 * r.foreign_blobs / r.correct : 0.0,
                r.us_per_frame);
  std::printf("Offline trajectories (SequenceReconstructor::Finish, broken tracks %s):\n",
              a.no_join ? "not joined (--no-join)" : "joined");
  std::printf("  cameras  trajectories  breaks  ID swaps  joined\n");
  for (const Accuracy& r : rows)
    std::printf("  %7d  %12d  %6d  %8lld  %6d\n",
                r.cameras,
                r.trajectories,
                r.breaks,
                static_cast<long long>(r.offline_swaps),
                r.joined);
  int excluded = 0;
  for (const Accuracy& r : rows) excluded += r.excluded;
  std::printf("(cameras excluded by the calibration check, all rigs being right: %d)\n", excluded);
  std::printf(
      "(hidden: marker views inside a camera's image that the body blocks; visible>=2: marker samples\n"
      " seen by >= 2 cameras; recall counts those (the reconstructible ones), recall(all) every marker\n"
      " sample of the motion; an output marker is true when most of its blobs are one\n"
      " marker's, within 5 mm of it, that marker not yet claimed in the frame; ghost rate: the others;\n"
      " shared: true markers that also use a blob of another marker, e.g. of one in front of it;\n"
      " offline: each measured sample of a trajectory matched to the nearest truth marker within 5 mm;\n"
      " breaks: trajectories beyond one per truth marker (by the marker most of their samples are);\n"
      " ID swaps: changes of the matched marker along a trajectory.)\n");
}

}  // namespace

void AddBenchReconstructCommand(CLI::App& bench) {
  auto args = std::make_shared<BenchReconstructArgs>();
  CLI::App* cmd = bench.add_subcommand("reconstruct", "Correspondence, triangulation and tracking: speed and accuracy");
  cmd->add_flag("--json", args->json, "Print one JSON object instead of the table");
  cmd->add_option("--data",
                  args->data,
                  "Folder holding mocap_120hz/ (default: $GLINT_DATA, else ../shared/data from the current folder)");
  cmd->add_option("--noise", args->noise, "Centroid noise, px")->capture_default_str();
  cmd->add_option("--motion", args->motion, "C3D/TRC full-body motion (default: DATA/mocap_120hz/85_02.c3d)");
  cmd->add_option("--occlusion", args->occlusion, "body: the body hides markers (capsules from its markers); none")
      ->capture_default_str();
  cmd->add_option("--duration", args->duration, "Seconds of the motion to use")->capture_default_str();
  cmd->add_option("--max-unexplained",
                  args->max_unexplained,
                  "Two-view ghost test: cameras that should see a two-view point and have no blob there, at most")
      ->capture_default_str();
  cmd->add_option("--speed-frames", args->speed_frames, "Frames of the speed run")->capture_default_str();
  cmd->add_option("--speed-k1", args->speed_k1, "Radial distortion k1 of the speed run's cameras (e.g. -0.08)")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the noise")->capture_default_str();
  cmd->add_flag("--list-swaps", args->list_swaps, "Print every ID swap of the accuracy runs to stderr");
  cmd->add_flag("--no-join", args->no_join, "Offline trajectories without joining broken tracks (track_join.h)");
  cmd->add_option("--min-frames-to-coast",
                  args->min_frames_to_coast,
                  "Tracker: a track measured in fewer frames retires instead of coasting (1: every track coasts)")
      ->capture_default_str();
  cmd->add_option("--reacquire-max-coast-frames",
                  args->reacquire_max_coast_frames,
                  "Tracker: a track coasted this long is re-acquired only with neighbour evidence (121: never needed)")
      ->capture_default_str();
  cmd->add_option("--new-track-gate",
                  args->new_track_gate,
                  "Tracker: gate of a track measured in one frame, m (0: the ordinary gate)")
      ->capture_default_str();
  cmd->add_flag("--profile", args->profile, "Only the epipolar-index speed run, once (to run under a profiler)");
  cmd->add_flag("--profile-calibration",
                args->profile_calibration,
                "With --profile: the speed run's rig with a calibration covariance (the calibration term's cost)");
  cmd->callback([args] { RunBench(*args); });
}

}  // namespace glint::apps
