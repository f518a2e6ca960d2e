#include "calibration/wand_scenario.h"

#include <cmath>
#include <random>

#include "calibration/wand_simulation.h"
#include "core/error.h"
#include "core/options.h"

namespace glint::calibration {

std::string WandScenarioOptions::Check() const {
  if (one_marker_frames < 0 || three_marker_frames < 1)
    return std::string("wand scenario: one_marker_frames must be >= 0 and three_marker_frames >= 1");
  if (wand.size() != 3) return std::string("wand scenario: wand must list three marker offsets");
  if (std::string problem = WandSpec{wand}.Check(); !problem.empty()) return problem;
  if (!(noise_px >= 0.0)) return std::string("wand scenario: noise_px must be >= 0");
  if (!(outlier_rate >= 0.0 && outlier_rate <= 1.0))
    return std::string("wand scenario: outlier_rate must be in [0, 1]");
  if (!(focal_error > -0.5 && focal_error < 0.5))
    return std::string("wand scenario: focal_error must be in (-0.5, 0.5)");
  if (!(principal_point_offset_px >= 0.0)) return std::string("wand scenario: principal_point_offset_px must be >= 0");
  return {};
}

WandScenario MakeWandScenario(const WandScenarioOptions& o, const Rig& base) {
  CheckOptions(o);
  WandScenario s;
  s.truth = base;
  std::mt19937 rng(o.seed + 1000u);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (Camera& cam : s.truth.cameras) {
    cam.intrinsics.cx = 0.5 * (cam.intrinsics.width - 1) + o.principal_point_offset_px * u(rng);
    cam.intrinsics.cy = 0.5 * (cam.intrinsics.height - 1) + o.principal_point_offset_px * u(rng);
  }
  s.rough = s.truth;
  for (Camera& cam : s.rough.cameras) {
    cam.intrinsics.fx *= 1.0 + o.focal_error;
    cam.intrinsics.fy *= 1.0 + o.focal_error;
    cam.intrinsics.cx = 0.5 * (cam.intrinsics.width - 1);
    cam.intrinsics.cy = 0.5 * (cam.intrinsics.height - 1);
    cam.intrinsics.dist = {0, 0, 0, 0, 0};
    cam.cam_from_world = Pose::Identity();
  }
  WandSimulationOptions sim;
  sim.offsets = o.wand;
  sim.frames = o.three_marker_frames;
  sim.noise_px = o.noise_px;
  sim.replace_rate = o.outlier_rate;
  sim.seed = o.seed;
  s.sequences.push_back(SimulateWand(sim, s.truth));
  sim.offsets = {0.0};
  sim.frames = o.one_marker_frames;
  sim.seed = o.seed + 1u;
  if (o.one_marker_frames > 0) s.sequences.push_back(SimulateWand(sim, s.truth));
  return s;
}

double ExpectedRmsPerAxis(const WandResult& r, double noise_px) {
  if (r.inlier_observations <= 0) return 0.0;
  const double dof = 1.0 - static_cast<double>(r.free_parameters - r.distance_terms) / (2.0 * r.inlier_observations);
  return noise_px * std::sqrt(std::max(0.0, dof));
}

WandScenarioResult RunWandScenario(const WandOptions& options, const WandScenario& scenario, double noise_px) {
  WandScenarioResult out;
  WandOptions own = options;
  own.use_initial_poses = false;
  out.own = CalibrateWand(own, scenario.rough, scenario.sequences);
  WandOptions known = options;
  known.use_initial_poses = true;
  out.from_truth = CalibrateWand(known, scenario.truth, scenario.sequences);
  out.own_vs_from_truth = CompareRigs(out.from_truth.rig, out.own.rig, true);
  out.own_vs_truth = CompareRigs(scenario.truth, out.own.rig, true);
  out.rms_axis_px = out.own.rms_px / std::sqrt(2.0);
  out.expected_rms_axis_px = ExpectedRmsPerAxis(out.own, noise_px);
  return out;
}

}  // namespace glint::calibration
