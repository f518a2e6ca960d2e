#include "predict/piazza.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/options.h"

namespace glint::predict {

std::string PiazzaOptions::Check() const {
  if (backlog_frames < 4) return "PiazzaOptions.backlog_frames must be at least 4 (four samples P1..P4)";
  if (!(rest_speed >= 0.0)) return "PiazzaOptions.rest_speed must be >= 0 m/s";
  if (!(parallel_sine >= 0.0 && parallel_sine < 1.0)) return "PiazzaOptions.parallel_sine must be in [0, 1)";
  if (!(max_radius > 0.0)) return "PiazzaOptions.max_radius must be > 0 m";
  return {};
}

namespace {

// Distance from p to the line through `origin` along `dir` (|dir| > 0).
double DistanceToLine(const Eigen::Vector3d& p, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) {
  const Eigen::Vector3d u = dir.normalized();
  const Eigen::Vector3d w = p - origin;
  return (w - w.dot(u) * u).norm();
}

// Mutually closest points of the lines a + t*u and b + s*w (6). False if they are parallel.
bool ClosestPoints(const Eigen::Vector3d& a,
                   const Eigen::Vector3d& u,
                   const Eigen::Vector3d& b,
                   const Eigen::Vector3d& w,
                   Eigen::Vector3d* h,
                   Eigen::Vector3d* q) {
  const Eigen::Vector3d r = a - b;
  const double uu = u.dot(u), uw = u.dot(w), ww = w.dot(w);
  const double ur = u.dot(r), wr = w.dot(r);
  const double denom = uu * ww - uw * uw;
  if (!(denom > 1e-12 * uu * ww)) return false;
  const double t = (uw * wr - ww * ur) / denom;
  const double s = (uu * wr - uw * ur) / denom;
  *h = a + t * u;
  *q = b + s * w;
  return true;
}

bool AllFinite(const Eigen::Vector3d& v) { return v.allFinite(); }

}  // namespace

std::optional<Eigen::Vector3d> PiazzaPredict(const PiazzaOptions& options,
                                             const std::vector<Eigen::Vector3d>& backlog,
                                             double rate_hz,
                                             PiazzaTerms* terms) {
  CheckOptions(options);
  GLINT_CHECK_MSG(rate_hz > 0.0, "PiazzaPredict: rate_hz must be > 0, got " << rate_hz);
  PiazzaTerms local;
  PiazzaTerms& out = terms ? *terms : local;
  out = PiazzaTerms();

  const int total = static_cast<int>(backlog.size());
  const int k = std::min(total, options.backlog_frames);
  if (k == 0) return std::nullopt;
  const int newest = total - 1;
  const double h = 1.0 / rate_hz;
  const double dt = h;  // (13): one frame ahead
  const Eigen::Vector3d& p1 = backlog[newest];

  if (k == 1) {
    out.linear = out.circular = p1;
    return p1;
  }
  if (k < 4) {  // too short for P1..P4: one linear step over what there is
    const Eigen::Vector3d v = (p1 - backlog[newest - (k - 1)]) / ((k - 1) * h);
    out.linear = out.circular = p1 + v * dt;
    return out.linear;
  }

  const int s = (k - 1) / 3;
  out.spacing = s;
  const Eigen::Vector3d& p2 = backlog[newest - s];
  const Eigen::Vector3d& p3 = backlog[newest - 2 * s];
  const Eigen::Vector3d& p4 = backlog[newest - 3 * s];
  const double span = s * h;
  const Eigen::Vector3d v1 = (p1 - p2) / span;
  const Eigen::Vector3d v2 = (p2 - p3) / span;
  const Eigen::Vector3d v3 = (p3 - p4) / span;

  // (2), (3), (8-9), (13)
  const Eigen::Vector3d p0 = (p1 + p2 + p3) / 3.0;
  out.linear = p1 + v1 * dt;
  const bool moving = v1.norm() > options.rest_speed;
  if (moving) {
    out.line_error = (DistanceToLine(p1, p0, v1) + DistanceToLine(p2, p0, v1) + DistanceToLine(p3, p0, v1)) / 3.0;
  } else {
    out.line_error = ((p1 - p0).norm() + (p2 - p0).norm() + (p3 - p0).norm()) / 3.0;
  }
  out.circular = out.linear;

  // (4)-(7), (10), (14)-(20)
  const Eigen::Vector3d n1 = v1.cross(v2);
  const Eigen::Vector3d n2 = v2.cross(v3);
  bool circle = moving && v2.norm() > options.rest_speed && v3.norm() > options.rest_speed &&
                n1.norm() > options.parallel_sine * v1.norm() * v2.norm() &&
                n2.norm() > options.parallel_sine * v2.norm() * v3.norm();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  if (circle) {
    const Eigen::Vector3d d1 = v1.cross(n1);  // (5)
    const Eigen::Vector3d d2 = v2.cross(n2);
    Eigen::Vector3d hq, qq;
    circle = ClosestPoints((p1 + p2) / 2.0, d1, (p2 + p3) / 2.0, d2, &hq, &qq);  // (6)
    if (circle) centre = (hq + qq) / 2.0;
  }
  double radius = 0.0;
  if (circle) {
    radius = (p1 - centre).norm();  // (7)
    circle = AllFinite(centre) && radius > 0.0 && radius <= options.max_radius;
  }
  if (circle) {
    const Eigen::Vector3d axis = n1.normalized();
    const Eigen::Vector3d c1 = p1 - centre;
    const Eigen::Vector3d c2 = p2 - centre;
    const double phi = std::atan2(c2.cross(c1).dot(axis), c2.dot(c1));  // (14-19)
    const double omega = phi / span;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(omega * dt, axis));
    const Eigen::Vector3d predicted = centre + q * c1;  // (20)
    if (AllFinite(predicted)) {
      out.circle_valid = true;
      out.centre = centre;
      out.axis = axis;
      out.radius = radius;
      out.omega = omega;
      out.circular = predicted;
      out.circle_error = (std::abs((p1 - centre).norm() - radius) + std::abs((p2 - centre).norm() - radius) +
                          std::abs((p3 - centre).norm() - radius)) /
                         3.0;  // (10)
    }
  }

  // (11-12)
  const double sum = out.line_error + out.circle_error;
  out.alpha = (out.circle_valid && sum > 0.0) ? std::clamp(out.line_error / sum, 0.0, 1.0) : 0.0;
  // (21)
  const Eigen::Vector3d blended = out.linear * (1.0 - out.alpha) + out.circular * out.alpha;
  if (!AllFinite(blended)) return p1;  // only for non-finite input
  return blended;
}

Backlog::Backlog(int capacity) : ring_(static_cast<size_t>(std::max(capacity, 1))) {}

void Backlog::Push(const Eigen::Vector3d& position) {
  // No division: the causal fillers push every marker every frame (issue 20).
  const int cap = Capacity();
  if (size_ < cap) {
    const int slot = head_ + size_;
    ring_[slot < cap ? slot : slot - cap] = position;
    ++size_;
  } else {
    ring_[head_] = position;
    if (++head_ == cap) head_ = 0;
  }
}

const Eigen::Vector3d& Backlog::operator[](int i) const {
  GLINT_CHECK(i >= 0 && i < size_);
  return ring_[(head_ + i) % Capacity()];
}

void Backlog::CopyTo(std::vector<Eigen::Vector3d>* out) const {
  out->resize(size_);
  for (int i = 0; i < size_; ++i) (*out)[i] = (*this)[i];
}

}  // namespace glint::predict
