#pragma once
// Labelled 3D marker trajectories: markers × frames, in metres, with a validity, a residual and a
// provenance per sample. This is what C3D/TRC files hold, what reconstruct/ produces and what
// predict/ fills.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/error.h"

namespace glint {

// Where a sample came from. kMissing samples have no valid position.
enum class Provenance : uint8_t {
  kMissing = 0,
  kMeasured = 1,   // reconstructed from camera observations (or read as valid from a file)
  kPredicted = 2,  // estimated causally in real time (only the past was used)
  kFilled = 3,     // filled offline (both sides of a gap were used)
};

const char* ProvenanceName(Provenance p);

// The frame rates Glint reads and writes (README, "Trajectory files"): 0 for unknown, else within
// [kMinRateHz, kMaxRateHz]. Beyond them a rate is a fault of the file (a time column would
// overflow, a filler would size its history from it).
inline constexpr double kMinRateHz = 1e-3;
inline constexpr double kMaxRateHz = 1e5;
inline bool RateInRange(double rate_hz) { return rate_hz == 0.0 || (rate_hz >= kMinRateHz && rate_hz <= kMaxRateHz); }

// A sample's 3×3 position covariance (m², world axes), held as its upper triangle in single precision:
// xx, xy, xz, yy, yz, zz. All zero where unknown (a file that does not carry it).
struct PositionCovariance {
  std::array<float, 6> upper{};

  bool Known() const { return upper[0] > 0.0f && upper[3] > 0.0f && upper[5] > 0.0f; }
  Eigen::Matrix3d Matrix() const;
  // The upper triangle of `m` (symmetrised); unknown (zeros) if m is not finite.
  static PositionCovariance From(const Eigen::Matrix3d& m);
  // sigma_m² on the diagonal.
  static PositionCovariance Isotropic(double sigma_m);
  // The RMS 3D error it predicts, sqrt(trace), metres; negative where unknown. The one number a format
  // with a single residual per sample carries (C3D, NatNet; docs/accuracy.md).
  double RmsError() const;
  // The squared Mahalanobis distance of an error (m) under it; negative where unknown or singular.
  double Mahalanobis2(const Eigen::Vector3d& error) const;
};

struct Sample {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // metres
  PositionCovariance covariance;                       // of `position`; unknown (zeros) where not estimated
  float residual = -1.0f;                              // metres; negative where unknown or missing
  uint8_t camera_mask = 0;                             // bit i set: camera i (of the first 7) contributed, as in C3D
  Provenance provenance = Provenance::kMissing;
  uint8_t method = 0;  // which predictor/filler produced a non-measured sample (0 = none)

  bool Valid() const { return provenance != Provenance::kMissing; }
};

class Trajectories {
 public:
  Trajectories() = default;
  Trajectories(std::vector<std::string> labels, int num_frames, double rate_hz);

  int NumMarkers() const { return static_cast<int>(labels_.size()); }
  int NumFrames() const { return num_frames_; }
  double Rate() const { return rate_hz_; }  // frames per second
  void SetRate(double rate_hz) { rate_hz_ = rate_hz; }
  // The frame number of frame 0 as the source counts it (C3D's first_frame, TRC's Frame#).
  int FirstFrame() const { return first_frame_; }
  void SetFirstFrame(int first) { first_frame_ = first; }

  const std::vector<std::string>& Labels() const { return labels_; }
  const std::string& Label(int marker) const { return labels_.at(marker); }
  void SetLabel(int marker, std::string label) { labels_.at(marker) = std::move(label); }
  // -1 if no marker has this label.
  int FindMarker(const std::string& label) const;

  Sample& At(int frame, int marker) {
    GLINT_CHECK(frame >= 0 && frame < num_frames_ && marker >= 0 && marker < NumMarkers());
    return samples_[static_cast<size_t>(frame) * labels_.size() + marker];
  }
  const Sample& At(int frame, int marker) const {
    GLINT_CHECK(frame >= 0 && frame < num_frames_ && marker >= 0 && marker < NumMarkers());
    return samples_[static_cast<size_t>(frame) * labels_.size() + marker];
  }
  // Sets a valid measured sample.
  void SetMeasured(int frame, int marker, const Eigen::Vector3d& position, float residual = 0.0f);
  void SetMissing(int frame, int marker) { At(frame, marker) = Sample(); }
  bool Valid(int frame, int marker) const { return At(frame, marker).Valid(); }

  void AddMarker(std::string label);  // appended, missing in every frame
  void Resize(int num_frames);        // new frames are missing

  // Fraction of marker-samples that are missing (0 for an empty set).
  double MissingFraction() const;
  // Number of samples with the given provenance.
  int64_t Count(Provenance p) const;

  // Same labels, frames, rate and samples (positions compared exactly).
  bool operator==(const Trajectories& other) const;
  bool operator!=(const Trajectories& other) const { return !(*this == other); }

 private:
  std::vector<std::string> labels_;
  int num_frames_ = 0;
  double rate_hz_ = 0.0;
  int first_frame_ = 1;
  std::vector<Sample> samples_;  // frame-major: [frame * NumMarkers() + marker]
};

}  // namespace glint
