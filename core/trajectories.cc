#include "core/trajectories.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace glint {

const char* ProvenanceName(Provenance p) {
  switch (p) {
    case Provenance::kMissing:
      return "missing";
    case Provenance::kMeasured:
      return "measured";
    case Provenance::kPredicted:
      return "predicted";
    case Provenance::kFilled:
      return "filled";
  }
  return "unknown";
}

Trajectories::Trajectories(std::vector<std::string> labels, int num_frames, double rate_hz)
    : labels_(std::move(labels)), num_frames_(num_frames), rate_hz_(rate_hz) {
  GLINT_CHECK(num_frames >= 0);
  samples_.assign(static_cast<size_t>(num_frames) * labels_.size(), Sample());
}

int Trajectories::FindMarker(const std::string& label) const {
  for (int i = 0; i < NumMarkers(); ++i)
    if (labels_[i] == label) return i;
  return -1;
}

void Trajectories::SetMeasured(int frame, int marker, const Eigen::Vector3d& position, float residual) {
  Sample& s = At(frame, marker);
  s.position = position;
  s.residual = residual;
  s.covariance = PositionCovariance();
  s.provenance = Provenance::kMeasured;
  s.method = 0;
}

void Trajectories::AddMarker(std::string label) {
  const size_t old_m = labels_.size();
  std::vector<Sample> grown(static_cast<size_t>(num_frames_) * (old_m + 1));
  for (int f = 0; f < num_frames_; ++f)
    for (size_t m = 0; m < old_m; ++m) grown[f * (old_m + 1) + m] = samples_[f * old_m + m];
  samples_ = std::move(grown);
  labels_.push_back(std::move(label));
}

void Trajectories::Resize(int num_frames) {
  GLINT_CHECK(num_frames >= 0);
  num_frames_ = num_frames;
  samples_.resize(static_cast<size_t>(num_frames) * labels_.size());
}

double Trajectories::MissingFraction() const {
  if (samples_.empty()) return 0.0;
  return static_cast<double>(Count(Provenance::kMissing)) / static_cast<double>(samples_.size());
}

int64_t Trajectories::Count(Provenance p) const {
  int64_t n = 0;
  for (const Sample& s : samples_) n += (s.provenance == p) ? 1 : 0;
  return n;
}

Eigen::Matrix3d PositionCovariance::Matrix() const {
  const auto& u = upper;
  Eigen::Matrix3d m;
  m << u[0], u[1], u[2], u[1], u[3], u[4], u[2], u[4], u[5];
  return m;
}

PositionCovariance PositionCovariance::From(const Eigen::Matrix3d& m) {
  PositionCovariance c;
  if (!m.allFinite()) return c;
  const Eigen::Matrix3d s = 0.5 * (m + m.transpose());
  c.upper = {static_cast<float>(s(0, 0)),
             static_cast<float>(s(0, 1)),
             static_cast<float>(s(0, 2)),
             static_cast<float>(s(1, 1)),
             static_cast<float>(s(1, 2)),
             static_cast<float>(s(2, 2))};
  return c;
}

PositionCovariance PositionCovariance::Isotropic(double sigma_m) {
  PositionCovariance c;
  const auto v = static_cast<float>(sigma_m * sigma_m);
  c.upper = {v, 0.0f, 0.0f, v, 0.0f, v};
  return c;
}

double PositionCovariance::RmsError() const {
  if (!Known()) return -1.0;
  return std::sqrt(static_cast<double>(upper[0]) + upper[3] + upper[5]);
}

double PositionCovariance::Mahalanobis2(const Eigen::Vector3d& error) const {
  if (!Known()) return -1.0;
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(Matrix());
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) return -1.0;
  return error.dot(ldlt.solve(error));
}

bool Trajectories::operator==(const Trajectories& o) const {
  if (labels_ != o.labels_ || num_frames_ != o.num_frames_ || rate_hz_ != o.rate_hz_ ||
      first_frame_ != o.first_frame_ || samples_.size() != o.samples_.size())
    return false;
  for (size_t i = 0; i < samples_.size(); ++i) {
    const Sample& a = samples_[i];
    const Sample& b = o.samples_[i];
    if (a.provenance != b.provenance) return false;
    if (a.Valid() && (a.position != b.position || a.residual != b.residual || a.camera_mask != b.camera_mask))
      return false;
  }
  return true;
}

}  // namespace glint
