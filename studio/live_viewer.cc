#include "studio/live_viewer.h"

#include <chrono>
#include <optional>

#include "core/error.h"
#include "studio/protocol.h"

namespace glint::studio {
namespace {

std::vector<std::string> CameraNames(const Rig& rig) {
  std::vector<std::string> names;
  for (const Camera& cam : rig.cameras) names.push_back(cam.name);
  return names;
}

}  // namespace

std::string LiveViewerOptions::Check() const {
  if (!(marker_rate > 0.0 && marker_rate <= 240.0)) return "marker_rate: expected (0, 240] per second";
  if (!(status_interval >= 0.05 && status_interval <= 10.0)) return "status_interval: expected 0.05..10 s";
  return pictures.Check();
}

LiveViewer::LiveViewer(const LiveViewerOptions& options, const Rig& rig, WebServer* server)
    : options_(options),
      rig_(rig),
      server_(server),
      encoder_(options.pictures, CameraNames(rig), [server](std::string message) {
        server->Broadcast(BinaryMessage(std::move(message), true));
      }) {
  GLINT_CHECK(server_ != nullptr);
  const std::string why = options.Check();
  if (!why.empty()) throw Error("live viewer: " + why);
  thresholds_.assign(rig.cameras.size(), 0);
  thread_ = std::thread([this] { BroadcastLoop(); });
}

LiveViewer::~LiveViewer() {
  stop_ = true;
  thread_.join();
}

void LiveViewer::Attach(live::LivePipeline& pipeline, live::LiveFrameTap also) {
  pipeline.SetFrameTap([this, also = std::move(also)](capture::Frame& f, const BlobList& b) {
    if (also) also(f, b);
    encoder_.Offer(f, b);
  });
  pipeline.AddSink([this](const live::LiveFrame& f) {
    std::lock_guard<std::mutex> lock(frame_mutex_);
    frame_ = f;
    ++frame_seq_;
  });
  pipeline.SetStatusHandler([this](const live::LiveStats& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_ = s;
    have_stats_ = true;
  });
  ++runs_;
}

void LiveViewer::SetThresholds(const std::vector<int>& thresholds) {
  std::lock_guard<std::mutex> lock(mutex_);
  thresholds_ = thresholds;
}

void LiveViewer::SetReviewState(const std::string& state) {
  std::lock_guard<std::mutex> lock(mutex_);
  review_state_ = state;
}

void LiveViewer::SetFinalStats(const live::LiveStats& stats) {
  std::lock_guard<std::mutex> lock(mutex_);
  stats_ = stats;
  have_stats_ = true;
}

std::string LiveViewer::StatusText() const {
  live::LiveStats s;
  std::vector<int> t;
  std::string review;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    s = stats_;
    t = thresholds_;
    review = review_state_;
    if (!have_stats_) {
      for (const Camera& cam : rig_.cameras) {
        s.cameras.emplace_back();
        s.cameras.back().name = cam.name;
      }
    }
  }
  return StatusJson(s, t, server_->Clients(), encoder_.Stats(), review, runs_.load());
}

void LiveViewer::BroadcastLoop() {
  using Clock = std::chrono::steady_clock;
  const auto marker_period = std::chrono::duration<double>(1.0 / options_.marker_rate);
  const auto status_period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.status_interval));
  auto next_status = Clock::now();
  int64_t sent_seq = 0;
  while (!stop_) {
    std::this_thread::sleep_for(marker_period);
    encoder_.SetActive(server_->NumClients() > 0);
    std::optional<live::LiveFrame> f;
    {
      std::lock_guard<std::mutex> lock(frame_mutex_);
      if (frame_seq_ != sent_seq) {
        f = frame_;
        sent_seq = frame_seq_;
      }
    }
    if (f) server_->Broadcast(TextMessage(MarkersJson(*f), true));
    if (Clock::now() >= next_status) {
      next_status = Clock::now() + status_period;
      server_->Broadcast(TextMessage(StatusText()));
    }
  }
}

}  // namespace glint::studio
