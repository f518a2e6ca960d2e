#pragma once
// Baseline causal fillers, each per marker and independent of the others (see causal_filler.h for
// the conventions): hold the last position, constant velocity over the last frames, and a
// constant-velocity Kalman filter.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "predict/causal_filler.h"

namespace glint::predict {

// Holds the last known position of each marker through its gap.
class HoldLastFiller : public CausalFiller {
 public:
  FillMethod Method() const override { return FillMethod::kHoldLast; }
  void Reset(int num_markers, double rate_hz) override;
  void Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) override;

 private:
  std::vector<Eigen::Vector3d> last_;
  std::vector<uint8_t> seen_;
};

struct ConstantVelocityOptions {
  int window = 5;  // measured frames the least-squares line is fitted to (>= 2)

  std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

// Fits position = a + b*frame by least squares to the last `window` measured samples of the marker
// and extrapolates that line through the gap (with one sample: hold).
class ConstantVelocityFiller : public CausalFiller {
 public:
  explicit ConstantVelocityFiller(const ConstantVelocityOptions& options = {});
  FillMethod Method() const override { return FillMethod::kConstantVelocity; }
  void Reset(int num_markers, double rate_hz) override;
  void Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) override;

 private:
  struct History {
    std::vector<Eigen::Vector3d> positions;  // ring of the last `window` measured samples
    std::vector<int> frames;
    int count = 0;  // samples pushed so far
    bool fitted = false;
    Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();
  };
  ConstantVelocityOptions options_;
  std::vector<History> history_;
  int frame_ = 0;
};

// Noise model: per axis, state (position, velocity); the acceleration is white noise, piecewise
// constant over a frame, with standard deviation accel_sigma (process noise
// Q = accel_sigma^2 [h^4/4 h^3/2; h^3/2 h^2], h the frame period); measurements are the position
// with independent Gaussian noise of standard deviation measurement_sigma. The three axes share the
// same model and hence one 2x2 covariance. In a gap the filter only predicts (constant velocity).
struct KalmanOptions {
  double accel_sigma = 20.0;            // m/s^2, standard deviation of the white-noise acceleration
  double measurement_sigma = 0.001;     // m, standard deviation of a measured position
  double initial_velocity_sigma = 1.0;  // m/s, prior on the velocity at a marker's first sample

  std::string Check() const;  // empty if usable, else what is wrong (core/options.h)
};

class KalmanFiller : public CausalFiller {
 public:
  explicit KalmanFiller(const KalmanOptions& options = {});
  FillMethod Method() const override { return FillMethod::kKalman; }
  void Reset(int num_markers, double rate_hz) override;
  void Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) override;

 private:
  struct State {
    bool initialised = false;
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
    Eigen::Matrix2d P = Eigen::Matrix2d::Zero();  // covariance of (position, velocity), per axis
  };
  KalmanOptions options_;
  double h_ = 0.0;
  std::vector<State> states_;
};

}  // namespace glint::predict
