#pragma once
// What the browsers see of a running live pipeline: attached to a LivePipeline before its Run, it
// taps every camera's frames into the PictureEncoder (pictures, off the hot path), keeps the last
// LiveFrame (the sink: one copy under a short lock) and the last LiveStats (the status handler), and
// a broadcaster thread sends markers messages (marker_rate per second) and status messages
// (status_interval) to every client of a WebServer. Nothing here ever makes a pipeline thread wait.

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/rig.h"
#include "live/live_pipeline.h"
#include "studio/picture_encoder.h"
#include "studio/web_server.h"

namespace glint::studio {

struct LiveViewerOptions {
  PictureEncoderOptions pictures;
  double marker_rate = 30.0;     // markers messages per second, at most
  double status_interval = 0.5;  // s between status messages

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

class LiveViewer {
 public:
  // `server` must outlive the viewer. Starts the broadcaster thread.
  LiveViewer(const LiveViewerOptions& options, const Rig& rig, WebServer* server);
  ~LiveViewer();  // stops the broadcaster and the encoder
  LiveViewer(const LiveViewer&) = delete;
  LiveViewer& operator=(const LiveViewer&) = delete;

  // Before pipeline.Run: the frame tap, a sink and the status handler (replaces any other).
  // `also` (may be empty) sees every frame and its blobs first, on the camera's thread; it must be
  // quick and leave the frame as it is.
  void Attach(live::LivePipeline& pipeline, live::LiveFrameTap also = nullptr);

  void SetFullView(int camera) { encoder_.SetFullView(camera); }  // rig index, -1: none
  // Camera `camera`'s last picture again, its blobs detected anew by `detector` (picture_encoder.h).
  void Redraw(int camera, const capture::BlobDetector& detector) { encoder_.Redraw(camera, detector); }
  // Before any pipeline is attached: sees every frame the encoder takes (picture_encoder.h).
  void SetObserver(PictureEncoder::Observer observer) { encoder_.SetObserver(std::move(observer)); }
  void SetThresholds(const std::vector<int>& thresholds);  // shown in the status
  void SetReviewState(const std::string& state);           // shown in the status
  void SetFinalStats(const live::LiveStats& stats);        // after a Run

  std::string StatusText() const;                // the status message now (protocol.h)
  int64_t runs() const { return runs_.load(); }  // pipelines attached
  PictureStats pictures() const { return encoder_.Stats(); }

 private:
  void BroadcastLoop();

  const LiveViewerOptions options_;
  const Rig rig_;
  WebServer* server_;
  PictureEncoder encoder_;
  mutable std::mutex mutex_;
  live::LiveStats stats_;        // under mutex_
  bool have_stats_ = false;      // under mutex_
  std::vector<int> thresholds_;  // under mutex_
  std::string review_state_;     // under mutex_
  std::mutex frame_mutex_;
  live::LiveFrame frame_;  // under frame_mutex_
  int64_t frame_seq_ = 0;  // under frame_mutex_
  std::atomic<int64_t> runs_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace glint::studio
