#pragma once
// Frame grouping across cameras: turns per-camera frames (blob lists with frame ids and timestamps)
// into FrameSets, one per instant, going on with the cameras that delivered.
//
//  - kFrameId: hardware-synchronised cameras count the same trigger pulses, so frames with equal
//    frame_id (+ a per-camera id offset) belong together.
//  - kTimestamp: free-running cameras. Each camera's clock is mapped onto the reference camera's
//    clock: a running least-squares line host_time ≈ a_c + b_c · device_time is fitted per camera over
//    the last `fit_window` frames (host arrival times jitter; the fit averages the jitter out, and its
//    slope captures the clock drift; arrivals more than half a period off an established line are
//    not fitted). Frames are grouped on the host clock, h = fit_c(t_c), which every camera has from
//    its first frame on (so the order in which cameras start does not matter): a frame joins the open
//    set nearest in h within half a frame period, else starts a new set. Timestamps are put out on the
//    reference camera's clock, t_ref = fit_ref⁻¹(h), when the set is emitted; sets emitted before the
//    reference camera's first frame carry host-clock estimates instead. (Cameras whose transport
//    latency differs by a constant are biased by that constant; it must stay well below half a period.)
//
// A set is emitted when every active camera has delivered to it or has moved on (delivered a frame of
// a later instant: its frame of this one is lost), or when frames `max_delay_frames` periods newer
// have arrived from any camera (less for a camera whose frames have lately come with the others:
// lag_window; one period at most, with inactive_after_frames > 0, for a camera that has not
// delivered its first frame yet); cameras absent from an emitted set are counted as missing
// (or as before the camera's first frame, or after its newest: FrameGrouperStats), and
// frames that arrive for a set already emitted are counted as late and discarded. Sets come out in
// time order with consecutive indices (a gap in the indices means no camera saw that instant).
//
// Active cameras: a camera is not waited for while it is marked inactive (SetActive: the source said
// it is disconnected or stalled) or, with inactive_after_frames > 0 (the default), while nothing has
// come from it for that many periods of newer data. Either way its next frame makes it active again (it rejoins). With
// inactive_after_frames > 0, once a set has waited max_delay_frames for a camera in vain, the sets
// opened after that do not wait for it either until it delivers (those already open keep their wait).

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "core/frame_set.h"

namespace glint::capture {

struct FrameGrouperOptions {
  enum class Mode { kFrameId, kTimestamp };
  Mode mode = Mode::kTimestamp;
  int num_cameras = 0;
  double frame_rate = 120.0;              // Hz, nominal rate of every camera
  int reference_camera = 0;               // whose clock the set timestamps are on
  double max_delay_frames = 3.0;          // how long (in frame periods of newer data) a set waits
  std::vector<int64_t> frame_id_offsets;  // kFrameId: added to camera c's frame ids (empty: zeros)
  int fit_window = 600;                   // kTimestamp: frames per camera in the running clock fit
  double min_fit_span = 1.0;              // s of device time before the slope (drift) is fitted; slope 1 before
  // A camera silent for this many periods of newer data (from any camera) is not waited for until
  // it delivers again; 0: never inferred (only SetActive). A camera that merely lags the others by
  // more than this loses its frames as late (as one lagging by more than max_delay_frames does), so
  // replays whose cameras run far apart in time (the live pipeline's lossless mode) set 0.
  double inactive_after_frames = 8.0;
  // The wait adapted to each camera (lag_window > 0): a set waits for camera c no longer than c's
  // frames have lately been seen to lag (the largest lag of its last lag_window frames, in periods
  // of newer data already in from other cameras when its frame came) plus lag_margin_frames, capped
  // by max_delay_frames (from c's first frame on: a camera that falls silent just after it started,
  // as an Aravis fake camera does, must not hold the first sets max_delay_frames each). For
  // cameras that deliver together a missing frame then costs one period, not max_delay_frames (an
  // Aravis fake camera's 100 ms silences cost the bench's sets 3 periods each). A frame later than
  // its camera has been before is lost as late once, and raises the wait from then on. 0: off.
  int lag_window = 240;
  double lag_margin_frames = 0.5;
  // s per camera (empty: zeros): how long after the nominal instant camera c exposes (the rig's
  // "time_offset_s", calibrated from a wand); taken relative to the reference camera's. kTimestamp
  // groups each frame on its corrected exposure instant (host-clock estimate - offset: cameras whose
  // frames arrive that much later by design line up instead of sitting up to half a period apart),
  // and in both modes a set's per-camera timestamps are the corrected ones (the set's instant).
  // Reconstruction moves the blobs by the offsets (reconstruct/time_alignment.h).
  std::vector<double> exposure_offsets;

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

struct FrameGrouperStats {
  int64_t frames = 0;         // frames pushed
  int64_t sets = 0;           // sets emitted
  int64_t complete_sets = 0;  // with every camera
  // Camera slots absent from emitted sets, in three kinds: between the camera's first and newest
  // frames (missing: lost or late), before its first frame, and after its newest frame (it stopped,
  // or has not delivered again yet: such slots become missing when it does).
  int64_t missing = 0;
  int64_t before_first = 0;
  int64_t after_last = 0;
  int64_t late = 0;           // frames discarded because their set had been emitted
  int64_t duplicates = 0;     // frames discarded because their camera's slot was already filled
  int64_t inactive_sets = 0;  // sets emitted without waiting for a camera that was not active
};

// Frames in a camera's clock fit from which the fit rejects arrivals off its line (kTimestamp) and
// the camera's clock model counts as settled.
constexpr int kClockSettledFrames = 10;

// Camera c's clock against the reference camera's: t_ref ≈ offset + (1 + drift) · t_c.
struct ClockEstimate {
  double offset = 0.0;  // s
  double drift = 0.0;   // dimensionless (1e-6 = 1 ppm)
  int samples = 0;      // frames in the fit
};

class FrameGrouper {
 public:
  explicit FrameGrouper(const FrameGrouperOptions& options);  // throws glint::Error if !Check()
  ~FrameGrouper();
  FrameGrouper(FrameGrouper&&) noexcept;
  FrameGrouper& operator=(FrameGrouper&&) noexcept;

  // One camera frame: its id, its device timestamp (s, the camera's clock), its host arrival time
  // (s, CLOCK_MONOTONIC) and its blobs. Frames of one camera must come in order.
  void Push(int camera, int64_t frame_id, double device_timestamp, double host_timestamp, BlobList blobs);

  // Marks a camera as gone (false: sets no longer wait for it) or back (true). A frame pushed from an
  // inactive camera makes it active again. Sets that were only waiting for it become ready.
  void SetActive(int camera, bool active);
  // False while the camera is not waited for (marked inactive, or silent for inactive_after_frames).
  bool IsActive(int camera) const;

  // The sets that are ready, in order (each at most once).
  std::vector<FrameSet> Pop();
  // Every set still open, in order (end of stream).
  std::vector<FrameSet> Flush();

  FrameGrouperStats stats() const;
  ClockEstimate Clock(int camera) const;
  // True once some camera has delivered and every camera that has holds kClockSettledFrames frames
  // in its clock fit (the sets grouped from then on are on settled clocks).
  bool ClockSettled() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace glint::capture
