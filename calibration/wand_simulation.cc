#include "calibration/wand_simulation.h"

#include <random>

#include "core/error.h"
#include "core/options.h"

namespace glint::calibration {

std::string WandSimulationOptions::Check() const {
  if (frames < 0) return std::string("wand simulation: frames must be >= 0");
  if (std::string problem = WandSpec{offsets}.Check(); !problem.empty()) return problem;
  if (!(box_min.array() <= box_max.array()).all()) return std::string("wand simulation: box_min must be <= box_max");
  if (!(noise_px >= 0.0)) return std::string("wand simulation: noise_px must be >= 0");
  if (!(replace_rate >= 0.0 && replace_rate <= 1.0))
    return std::string("wand simulation: replace_rate must be in [0, 1]");
  if (!(ghost_rate >= 0.0 && ghost_rate <= 1.0)) return std::string("wand simulation: ghost_rate must be in [0, 1]");
  if (reflection_spots < 1) return std::string("wand simulation: reflection_spots must be >= 1");
  return {};
}

WandSequence SimulateWand(const WandSimulationOptions& o, const Rig& rig, WandTruth* truth) {
  CheckOptions(o);
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const int num_cameras = rig.NumCameras();
  auto random_pixel = [&](const CameraIntrinsics& in) {
    return Eigen::Vector2d(u01(rng) * (in.width - 1), u01(rng) * (in.height - 1));
  };
  std::vector<std::vector<Eigen::Vector2d>> spots(num_cameras);
  for (int c = 0; c < num_cameras; ++c)
    for (int k = 0; k < o.reflection_spots; ++k) spots[c].push_back(random_pixel(rig.cameras[c].intrinsics));
  auto blob_at = [&](const Eigen::Vector2d& px) {
    Blob2D b;
    b.x = px.x() + o.noise_px * gauss(rng);
    b.y = px.y() + o.noise_px * gauss(rng);
    return b;
  };

  WandSequence seq;
  seq.wand.offsets = o.offsets;
  const double mid = 0.5 * (o.offsets.front() + o.offsets.back());
  for (int f = 0; f < o.frames; ++f) {
    const Eigen::Vector3d centre =
        o.box_min + (o.box_max - o.box_min).cwiseProduct(Eigen::Vector3d(u01(rng), u01(rng), u01(rng)));
    const Eigen::Vector3d dir = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
    std::vector<Eigen::Vector3d> markers;
    for (double along : o.offsets) markers.push_back(centre + (along - mid) * dir);
    if (truth) truth->push_back(markers);
    FrameSet fs;
    fs.index = f;
    fs.timestamp = f / 120.0;
    for (int c = 0; c < num_cameras; ++c) {
      CameraObservation co;
      co.camera = c;
      co.frame_id = f;
      co.timestamp = fs.timestamp;
      co.present = true;
      const CameraIntrinsics& in = rig.cameras[c].intrinsics;
      for (const auto& X : markers) {
        Eigen::Vector2d px;
        if (!Project(rig.cameras[c], X, &px)) continue;
        Blob2D b = blob_at(px);
        if (b.x < 0 || b.y < 0 || b.x > in.width - 1 || b.y > in.height - 1) continue;
        if (u01(rng) < o.replace_rate)
          b = u01(rng) < 0.5 ? blob_at(random_pixel(in)) : blob_at(spots[c][rng() % spots[c].size()]);
        co.blobs.blobs.push_back(b);
      }
      if (u01(rng) < o.ghost_rate) co.blobs.blobs.push_back(blob_at(random_pixel(in)));
      if (o.static_reflection && c == 1) co.blobs.blobs.push_back(blob_at({200.3, 150.7}));
      fs.cameras.push_back(std::move(co));
    }
    seq.frames.push_back(std::move(fs));
  }
  return seq;
}

}  // namespace glint::calibration
