#include "capture/frame_grouper.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/error.h"

namespace glint::capture {
namespace {

// Least-squares line y ≈ a + b x over a sliding window, with the sums kept relative to the first
// sample for conditioning.
class RunningLineFit {
 public:
  // Samples further than `reject` from an established line (kClockSettledFrames or more samples) are
  // outliers (a frame that sat in a queue): they are not fitted.
  void Add(double x, double y, int window, double min_span, double reject) {
    if (size() >= kClockSettledFrames && std::abs(y - Predict(x)) > reject) return;
    if (samples_.empty() && n_total_ == 0) {
      x0_ = x;
      y0_ = y;
    }
    ++n_total_;
    const double u = x - x0_, v = y - y0_;
    samples_.push_back({u, v});
    su_ += u;
    sv_ += v;
    suu_ += u * u;
    suv_ += u * v;
    while (static_cast<int>(samples_.size()) > window) {
      const auto& s = samples_.front();
      su_ -= s.first;
      sv_ -= s.second;
      suu_ -= s.first * s.first;
      suv_ -= s.first * s.second;
      samples_.pop_front();
    }
    Solve(min_span);
  }
  bool empty() const { return samples_.empty(); }
  int size() const { return static_cast<int>(samples_.size()); }
  double Predict(double x) const { return y0_ + a_ + b_ * (x - x0_); }
  double Inverse(double y) const { return x0_ + (y - y0_ - a_) / b_; }
  double slope() const { return b_; }

 private:
  void Solve(double min_span) {
    const double n = static_cast<double>(samples_.size());
    const double span = samples_.back().first - samples_.front().first;
    const double mu = su_ / n, mv = sv_ / n;
    const double var = suu_ / n - mu * mu;
    if (samples_.size() >= 3 && span >= min_span && var > 0.0) {
      b_ = (suv_ / n - mu * mv) / var;
      if (!(b_ > 0.5 && b_ < 2.0)) b_ = 1.0;  // nonsense (clock jumps): fall back to offset only
    } else {
      b_ = 1.0;
    }
    a_ = mv - b_ * mu;
  }

  std::deque<std::pair<double, double>> samples_;
  double x0_ = 0.0, y0_ = 0.0;
  double su_ = 0.0, sv_ = 0.0, suu_ = 0.0, suv_ = 0.0;
  double a_ = 0.0, b_ = 1.0;
  int64_t n_total_ = 0;
};

// The largest of the last `window` values pushed (a monotonic queue: O(1) per value).
class WindowMax {
 public:
  void Add(double v, int window) {
    while (!values_.empty() && values_.back().second <= v) values_.pop_back();
    values_.emplace_back(count_++, v);
    while (values_.front().first <= count_ - 1 - window) values_.pop_front();
  }
  int64_t count() const { return count_; }
  double max() const { return values_.front().second; }  // count() > 0

 private:
  std::deque<std::pair<int64_t, double>> values_;  // (index, value), values decreasing
  int64_t count_ = 0;
};

}  // namespace

std::string FrameGrouperOptions::Check() const {
  if (num_cameras < 1) return "num_cameras: must be >= 1";
  if (!(frame_rate > 0.0)) return "frame_rate: must be > 0";
  if (reference_camera < 0 || reference_camera >= num_cameras) return "reference_camera: not a camera index";
  if (!(max_delay_frames >= 0.0)) return "max_delay_frames: must be >= 0";
  if (!frame_id_offsets.empty() && static_cast<int>(frame_id_offsets.size()) != num_cameras)
    return "frame_id_offsets: one per camera, or empty";
  if (fit_window < 2) return "fit_window: must be >= 2";
  if (!(min_fit_span >= 0.0)) return "min_fit_span: must be >= 0";
  if (!(inactive_after_frames >= 0.0)) return "inactive_after_frames: must be >= 0 (0: off)";
  if (lag_window < 0) return "lag_window: must be >= 0 (0: off)";
  if (!(lag_margin_frames > 0.0)) return "lag_margin_frames: must be > 0";
  if (!exposure_offsets.empty() && static_cast<int>(exposure_offsets.size()) != num_cameras)
    return "exposure_offsets: one per camera, or empty";
  for (const double o : exposure_offsets)
    if (!std::isfinite(o) || std::abs(o) >= 0.5 / frame_rate)
      return "exposure_offsets: each must be finite and below half a frame period in magnitude";
  return "";
}

struct FrameGrouper::Impl {
  FrameGrouperOptions options;
  double period = 0.0;
  std::vector<RunningLineFit> fits;
  struct OpenSet {
    double key = 0.0;  // frame units: frame id (kFrameId) or host time / period (kTimestamp)
    int64_t index = 0;
    bool key_from_reference = false;
    FrameSet set;
  };
  std::deque<OpenSet> open;  // ordered by key
  bool any_emitted = false;
  double last_emitted_key = 0.0;
  int64_t last_emitted_index = -1;
  double newest_key = -1e300;
  bool any_pushed = false;
  double first_key = 0.0;           // of the first frame pushed: silence is counted from there
  std::vector<char> marked_active;  // per camera, SetActive
  // Per camera: newest_key when a set that waited max_delay_frames for it went out without it; sets
  // opened after that do not wait for it until it delivers (1e300: none).
  std::vector<double> timed_out_at;
  std::vector<double> last_key;      // per camera, newest key pushed (-1e300: none yet)
  std::vector<char> delivered;       // per camera, has pushed a frame
  std::vector<double> first_key_of;  // per camera, the key of its first frame
  // Per camera: its slots absent from emitted sets since its newest frame (stats.after_last).
  std::vector<int64_t> pending_after_last;
  // Per camera: how far behind the newest data its frames came (lag_window).
  std::vector<WindowMax> lag;
  std::vector<FrameSet> ready;
  FrameGrouperStats stats;

  // A host time on the reference camera's clock (the host clock until the reference has a frame).
  double ReferenceFromHost(double host) const {
    const auto& ref = fits[options.reference_camera];
    return ref.empty() ? host : ref.Inverse(host);
  }
  // Camera c's device time on the reference camera's clock.
  double ToReference(int c, double device_t) const { return ReferenceFromHost(fits[c].Predict(device_t)); }
  // How long after the reference camera camera c exposes (FrameGrouperOptions::exposure_offsets), s.
  double ExposureOffset(int c) const {
    const auto& o = options.exposure_offsets;
    return o.empty() ? 0.0 : o[c] - o[options.reference_camera];
  }

  bool Active(int c) const {
    if (!marked_active[c]) return false;
    if (options.inactive_after_frames <= 0.0 || !any_pushed) return true;
    return newest_key - std::max(last_key[c], first_key) <= options.inactive_after_frames;
  }
  bool Started(int c) const { return delivered[c] != 0; }
  // How long (periods of newer data) a set waits for camera c: max_delay_frames, but for a camera
  // that has not delivered its first frame yet when silence is inferred, only until a frame of the
  // next instant arrives (a camera that starts late, or never, must not hold every set of its first
  // periods for the whole wait: at most one period).
  double WaitFor(int c) const {
    if (!Started(c) && options.inactive_after_frames > 0.0) return std::min(0.5, options.max_delay_frames);
    if (options.lag_window > 0 && lag[c].count() > 0)
      return std::min(options.max_delay_frames, lag[c].max() + options.lag_margin_frames);
    return options.max_delay_frames;
  }
  // How much longer than its key the set waits: -1 when every active camera has delivered to it, or
  // has already delivered a frame of a later instant (frames of one camera come in order: its slot
  // here stays empty), or a set before this one waited for it in vain while this one was not yet
  // open; else the longest WaitFor of the cameras it still waits for. `*skipped_inactive` is set when
  // a camera is absent for one of the last two reasons.
  double Waiting(const OpenSet& o, bool* skipped_inactive) const {
    *skipped_inactive = false;
    double wait = -1.0;
    for (int c = 0; c < options.num_cameras; ++c) {
      if (o.set.cameras[c].present || last_key[c] >= o.key + 0.5) continue;
      if (Active(c) && o.key <= timed_out_at[c]) {
        wait = std::max(wait, WaitFor(c));
      } else {
        *skipped_inactive = true;
      }
    }
    return wait;
  }

  FrameSet NewSet() const {
    FrameSet s;
    s.cameras.resize(options.num_cameras);
    for (int c = 0; c < options.num_cameras; ++c) s.cameras[c].camera = c;
    return s;
  }

  void Emit(OpenSet&& o) {
    o.set.index = o.index;
    // Each present camera's slot holds its device timestamp until now: onto the reference clock.
    for (auto& cam : o.set.cameras)
      if (cam.present) cam.timestamp = ToReference(cam.camera, cam.timestamp) - ExposureOffset(cam.camera);
    if (options.mode == FrameGrouperOptions::Mode::kTimestamp) {
      o.set.timestamp = ReferenceFromHost(o.key * period);
    } else {
      const auto& ref = o.set.cameras[options.reference_camera];
      double sum = 0.0;
      int n = 0;
      for (const auto& cam : o.set.cameras)
        if (cam.present) sum += cam.timestamp, ++n;
      o.set.timestamp = ref.present ? ref.timestamp : (n > 0 ? sum / n : 0.0);
    }
    const int present = o.set.NumPresent();
    // An absent camera that has not started is before its first frame; one that has is after its
    // latest frame until it delivers again (then the slot was a gap in its stream: missing).
    for (const auto& cam : o.set.cameras) {
      if (cam.present) continue;
      if (!Started(cam.camera) || o.key < first_key_of[cam.camera] - 0.5) {
        ++stats.before_first;
      } else if (last_key[cam.camera] >= o.key + 0.5) {
        ++stats.missing;  // it has moved past this instant
      } else {
        ++pending_after_last[cam.camera];
      }
    }
    stats.complete_sets += present == options.num_cameras ? 1 : 0;
    ++stats.sets;
    any_emitted = true;
    last_emitted_key = o.key;
    last_emitted_index = o.index;
    ready.push_back(std::move(o.set));
  }

  void EmitReady() {
    while (!open.empty()) {
      OpenSet& front = open.front();
      bool skipped_inactive = false;
      const double wait = Waiting(front, &skipped_inactive);
      const bool complete = wait < 0.0;
      // (1e-6 frames of slack: host-clock keys are sums of rounded times.)
      if (!complete && newest_key <= front.key + wait + 1e-6) break;
      stats.inactive_sets += complete && skipped_inactive ? 1 : 0;
      // A camera a set waited for in vain is, with silence inferred, not waited for by the sets opened
      // from now on until it delivers: in a gap of its frames they go out at once rather than each
      // after the wait. The sets already open keep their wait, so a camera that is only late loses
      // no more than this one frame.
      // (A camera that has not started is waited for one period by every set until it is silent for
      // inactive_after_frames, so that its first frame is not lost.)
      if (!complete && options.inactive_after_frames > 0.0)
        for (int c = 0; c < options.num_cameras; ++c)
          if (!front.set.cameras[c].present && last_key[c] < front.key + 0.5 && Started(c))
            timed_out_at[c] = std::min(timed_out_at[c], newest_key);
      OpenSet o = std::move(front);
      open.pop_front();
      Emit(std::move(o));
    }
  }

  void Push(int c, int64_t frame_id, double device_t, double host_t, BlobList blobs) {
    GLINT_CHECK_MSG(c >= 0 && c < options.num_cameras, "camera " << c << " of " << options.num_cameras);
    ++stats.frames;
    fits[c].Add(device_t, host_t, options.fit_window, options.min_fit_span, 0.5 * period);
    double key;
    if (options.mode == FrameGrouperOptions::Mode::kFrameId) {
      key = static_cast<double>(frame_id + (options.frame_id_offsets.empty() ? 0 : options.frame_id_offsets[c]));
    } else {
      // Host clock (defined from the camera's first frame), at the exposure instant it corresponds to.
      key = (fits[c].Predict(device_t) - ExposureOffset(c)) / period;
    }
    if (!any_pushed) first_key = key;
    any_pushed = true;
    marked_active[c] = 1;  // it delivers: it has rejoined
    if (!delivered[c]) first_key_of[c] = key;
    delivered[c] = 1;
    stats.missing += pending_after_last[c];  // the slots it left empty were a gap, not its end
    pending_after_last[c] = 0;
    timed_out_at[c] = 1e300;
    if (options.lag_window > 0) lag[c].Add(std::max(0.0, newest_key - key), options.lag_window);
    last_key[c] = std::max(last_key[c], key);
    if (any_emitted && key < last_emitted_key + 0.5) {
      ++stats.late;
      return;
    }
    newest_key = std::max(newest_key, key);

    // The nearest open set within half a period.
    int best = -1;
    double best_d = 0.5;
    for (int i = 0; i < static_cast<int>(open.size()); ++i) {
      const double d = std::abs(open[i].key - key);
      if (d < best_d) best_d = d, best = i;
    }
    if (best < 0) {
      OpenSet o;
      o.key = key;
      o.set = NewSet();
      auto pos = std::upper_bound(open.begin(), open.end(), key, [](double k, const OpenSet& s) { return k < s.key; });
      // The index follows the set before it (open or last emitted).
      if (pos != open.begin()) {
        const OpenSet& prev = *(pos - 1);
        o.index = prev.index + std::max<int64_t>(1, std::llround(key - prev.key));
      } else if (any_emitted) {
        o.index = last_emitted_index + std::max<int64_t>(1, std::llround(key - last_emitted_key));
      } else {
        o.index = 0;
      }
      best = static_cast<int>(pos - open.begin());
      open.insert(pos, std::move(o));
    }
    OpenSet& s = open[best];
    CameraObservation& obs = s.set.cameras[c];
    if (obs.present) {
      ++stats.duplicates;
      return;
    }
    obs.present = true;
    obs.frame_id = frame_id;
    obs.timestamp = device_t;  // onto the reference clock when emitted (the fits are freshest then)
    obs.blobs = std::move(blobs);
    if (c == options.reference_camera && options.mode == FrameGrouperOptions::Mode::kTimestamp) {
      s.key = key;  // the reference camera's own instant anchors the set
      s.key_from_reference = true;
    }
    EmitReady();
  }
};

FrameGrouper::FrameGrouper(const FrameGrouperOptions& options) : impl_(std::make_unique<Impl>()) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("frame grouper options: " + why);
  impl_->options = options;
  impl_->period = 1.0 / options.frame_rate;
  impl_->fits.resize(options.num_cameras);
  impl_->marked_active.assign(options.num_cameras, 1);
  impl_->timed_out_at.assign(options.num_cameras, 1e300);
  impl_->last_key.assign(options.num_cameras, -1e300);
  impl_->pending_after_last.assign(options.num_cameras, 0);
  impl_->delivered.assign(options.num_cameras, 0);
  impl_->first_key_of.assign(options.num_cameras, 0.0);
  impl_->lag.resize(options.num_cameras);
}

FrameGrouper::~FrameGrouper() = default;
FrameGrouper::FrameGrouper(FrameGrouper&&) noexcept = default;
FrameGrouper& FrameGrouper::operator=(FrameGrouper&&) noexcept = default;

void FrameGrouper::Push(int camera, int64_t frame_id, double device_timestamp, double host_timestamp, BlobList blobs) {
  impl_->Push(camera, frame_id, device_timestamp, host_timestamp, std::move(blobs));
}

void FrameGrouper::SetActive(int camera, bool active) {
  GLINT_CHECK_MSG(camera >= 0 && camera < impl_->options.num_cameras,
                  "camera " << camera << " of " << impl_->options.num_cameras);
  impl_->marked_active[camera] = active ? 1 : 0;
  if (active) impl_->timed_out_at[camera] = 1e300;
  if (active) impl_->last_key[camera] = std::max(impl_->last_key[camera], impl_->newest_key);  // silence restarts
  impl_->EmitReady();
}

bool FrameGrouper::IsActive(int camera) const {
  GLINT_CHECK(camera >= 0 && camera < impl_->options.num_cameras);
  return impl_->Active(camera);
}

std::vector<FrameSet> FrameGrouper::Pop() {
  std::vector<FrameSet> out;
  out.swap(impl_->ready);
  return out;
}

std::vector<FrameSet> FrameGrouper::Flush() {
  while (!impl_->open.empty()) {
    auto o = std::move(impl_->open.front());
    impl_->open.pop_front();
    impl_->Emit(std::move(o));
  }
  return Pop();
}

FrameGrouperStats FrameGrouper::stats() const {
  FrameGrouperStats s = impl_->stats;
  for (const int64_t n : impl_->pending_after_last) s.after_last += n;
  return s;
}

bool FrameGrouper::ClockSettled() const {
  bool any = false;
  for (const auto& fit : impl_->fits) {
    if (fit.empty()) continue;
    if (fit.size() < kClockSettledFrames) return false;
    any = true;
  }
  return any;
}

ClockEstimate FrameGrouper::Clock(int camera) const {
  GLINT_CHECK(camera >= 0 && camera < impl_->options.num_cameras);
  ClockEstimate e;
  e.samples = impl_->fits[camera].size();
  if (e.samples == 0) return e;
  const double t0 = impl_->ToReference(camera, 0.0), t1 = impl_->ToReference(camera, 1.0);
  e.offset = t0;
  e.drift = (t1 - t0) - 1.0;
  return e;
}

}  // namespace glint::capture
