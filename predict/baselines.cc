#include "predict/baselines.h"

#include <algorithm>

#include "core/error.h"
#include "core/options.h"

namespace glint::predict {

namespace {
bool IsMeasured(const Sample& s) { return s.provenance == Provenance::kMeasured; }
}  // namespace

void HoldLastFiller::Reset(int num_markers, double rate_hz) {
  GLINT_CHECK(num_markers >= 0 && rate_hz > 0.0);
  last_.assign(num_markers, Eigen::Vector3d::Zero());
  seen_.assign(num_markers, 0);
}

void HoldLastFiller::Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) {
  GLINT_CHECK(frame.size() == last_.size());
  filled->resize(frame.size());
  for (size_t i = 0; i < frame.size(); ++i) {
    if (IsMeasured(frame[i])) {
      last_[i] = frame[i].position;
      seen_[i] = 1;
      (*filled)[i] = frame[i];
    } else {
      (*filled)[i] = seen_[i] ? PredictedSample(last_[i], Method()) : Sample();
    }
  }
}

std::string ConstantVelocityOptions::Check() const {
  if (window < 2) return "ConstantVelocityOptions.window must be >= 2 frames";
  return {};
}

ConstantVelocityFiller::ConstantVelocityFiller(const ConstantVelocityOptions& options) : options_(options) {
  CheckOptions(options);
}

void ConstantVelocityFiller::Reset(int num_markers, double rate_hz) {
  GLINT_CHECK(num_markers >= 0 && rate_hz > 0.0);
  History empty;
  empty.positions.assign(options_.window, Eigen::Vector3d::Zero());
  empty.frames.assign(options_.window, 0);
  history_.assign(num_markers, empty);
  frame_ = 0;
}

void ConstantVelocityFiller::Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) {
  GLINT_CHECK(frame.size() == history_.size());
  filled->resize(frame.size());
  const int w = options_.window;
  for (size_t i = 0; i < frame.size(); ++i) {
    History& hist = history_[i];
    if (IsMeasured(frame[i])) {
      hist.positions[hist.count % w] = frame[i].position;
      hist.frames[hist.count % w] = frame_;
      ++hist.count;
      hist.fitted = false;
      (*filled)[i] = frame[i];
      continue;
    }
    if (hist.count == 0) {
      (*filled)[i] = Sample();
      continue;
    }
    if (!hist.fitted) {  // least-squares line over the kept samples, frames relative to the newest
      const int n = std::min(hist.count, w);
      const int newest = hist.frames[(hist.count - 1) % w];
      double st = 0.0, stt = 0.0;
      Eigen::Vector3d sp = Eigen::Vector3d::Zero(), stp = Eigen::Vector3d::Zero();
      for (int k = 0; k < n; ++k) {
        const int slot = (hist.count - 1 - k) % w;
        const double t = hist.frames[slot] - newest;
        st += t;
        stt += t * t;
        sp += hist.positions[slot];
        stp += t * hist.positions[slot];
      }
      const double det = n * stt - st * st;
      if (n >= 2 && det > 0.0) {
        hist.b = (n * stp - st * sp) / det;
        hist.a = (sp - hist.b * st) / n;
      } else {
        hist.b.setZero();
        hist.a = hist.positions[(hist.count - 1) % w];
      }
      hist.a -= hist.b * newest;  // line in absolute frame numbers
      hist.fitted = true;
    }
    (*filled)[i] = PredictedSample(hist.a + hist.b * frame_, Method());
  }
  ++frame_;
}

std::string KalmanOptions::Check() const {
  if (!(accel_sigma > 0.0)) return "KalmanOptions.accel_sigma must be > 0 m/s^2";
  if (!(measurement_sigma > 0.0)) return "KalmanOptions.measurement_sigma must be > 0 m";
  if (!(initial_velocity_sigma > 0.0)) return "KalmanOptions.initial_velocity_sigma must be > 0 m/s";
  return {};
}

KalmanFiller::KalmanFiller(const KalmanOptions& options) : options_(options) { CheckOptions(options); }

void KalmanFiller::Reset(int num_markers, double rate_hz) {
  GLINT_CHECK(num_markers >= 0 && rate_hz > 0.0);
  h_ = 1.0 / rate_hz;
  states_.assign(num_markers, State());
}

void KalmanFiller::Push(const std::vector<Sample>& frame, std::vector<Sample>* filled) {
  GLINT_CHECK(frame.size() == states_.size());
  filled->resize(frame.size());
  const double h = h_;
  Eigen::Matrix2d F;
  F << 1.0, h, 0.0, 1.0;
  const double qa = options_.accel_sigma * options_.accel_sigma;
  Eigen::Matrix2d Q;
  Q << qa * h * h * h * h / 4.0, qa * h * h * h / 2.0, qa * h * h * h / 2.0, qa * h * h;
  const double r = options_.measurement_sigma * options_.measurement_sigma;
  for (size_t i = 0; i < frame.size(); ++i) {
    State& s = states_[i];
    const bool measured = IsMeasured(frame[i]);
    if (!s.initialised) {
      if (measured) {
        s.initialised = true;
        s.p = frame[i].position;
        s.v.setZero();
        s.P << r, 0.0, 0.0, options_.initial_velocity_sigma * options_.initial_velocity_sigma;
        (*filled)[i] = frame[i];
      } else {
        (*filled)[i] = Sample();
      }
      continue;
    }
    // Predict.
    s.p += s.v * h;
    s.P = F * s.P * F.transpose() + Q;
    if (!measured) {
      (*filled)[i] = PredictedSample(s.p, Method());
      continue;
    }
    // Update with the measured position (H = [1 0]).
    const double innovation_var = s.P(0, 0) + r;
    const Eigen::Vector2d K = s.P.col(0) / innovation_var;
    const Eigen::Vector3d y = frame[i].position - s.p;
    s.p += K(0) * y;
    s.v += K(1) * y;
    const Eigen::Matrix2d I_KH = (Eigen::Matrix2d() << 1.0 - K(0), 0.0, -K(1), 1.0).finished();
    s.P = I_KH * s.P * I_KH.transpose() + r * K * K.transpose();  // Joseph form
    (*filled)[i] = frame[i];
  }
}

}  // namespace glint::predict
