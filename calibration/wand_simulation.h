#pragma once
// Synthetic wand recordings without images: wand poses in a box inside the capture volume, their
// markers projected with core's Project (so the rig's distortion applies), Gaussian centroid noise,
// and outlier blobs (ghosts at random positions, reflections at fixed spots of each camera). Used by
// the calibration tests and by `glint bench calibrate`. Ground truth and noise are separate options;
// every run is a pure function of its options (seeded).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calibration/wand.h"
#include "core/rig.h"

namespace glint::calibration {

struct WandSimulationOptions {
  // Ground truth.
  int frames = 400;                                   // wand poses, one frame each
  std::vector<double> offsets = GlintWand().offsets;  // the wand (WandSpec::offsets), metres
  Eigen::Vector3d box_min{-1.0, -1.0, 0.5};           // wand centres uniform in this box, world, metres
  Eigen::Vector3d box_max{1.0, 1.0, 1.8};
  // Noise and outliers.
  double noise_px = 0.1;           // centroid noise, standard deviation per image axis, pixels
  double replace_rate = 0.0;       // per blob: replaced by an outlier, half ghosts, half reflections
  int reflection_spots = 4;        // fixed reflection positions per camera used by the replacements
  double ghost_rate = 0.0;         // per camera-frame: probability of one extra blob at a random position
  bool static_reflection = false;  // a bright spot in every frame of camera 1 (removed as static)
  unsigned seed = 1;

  [[nodiscard]] std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// The wand markers of every frame (WandSpec order), world, metres.
using WandTruth = std::vector<std::vector<Eigen::Vector3d>>;

// Centres uniform in the box, directions uniform on the sphere; a marker is a blob in a camera when it
// is in front of it and its noisy centroid falls inside the image. `truth` (optional) receives the
// true markers.
WandSequence SimulateWand(const WandSimulationOptions& options, const Rig& rig, WandTruth* truth = nullptr);

}  // namespace glint::calibration
