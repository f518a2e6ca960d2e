// glint listen: receives a Glint live stream (udp:// or osc://, live/stream_receiver.h) and prints a
// line per frame (or a JSON line with every marker and body), then what arrived and what was lost.
// Stops at Ctrl-C, after --frames frames or after --duration seconds.

#include <atomic>
#include <charconv>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "capture/camera_source.h"
#include "core/error.h"
#include "live/latency_histogram.h"
#include "live/stream_receiver.h"

namespace glint::apps {
namespace {

struct ListenArgs {
  std::string url;
  bool json = false;
  int64_t frames = 0;     // 0: no limit
  double duration = 0.0;  // s; 0: no limit
  bool quiet = false;
};

std::atomic<live::StreamReceiver*> g_receiver{nullptr};
std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<live::StreamReceiver*>::is_always_lock_free, "used from a signal handler");

extern "C" void OnListenInterrupt(int) {
  g_interrupted = true;
  if (live::StreamReceiver* r = g_receiver.load()) r->Stop();  // an atomic store and a write(2)
}

// Installs the Ctrl-C (and SIGTERM) handler for its lifetime. No SA_RESTART: poll returns at once.
class InterruptScope {
 public:
  explicit InterruptScope(live::StreamReceiver* receiver) {
    g_interrupted = false;
    g_receiver = receiver;
    struct sigaction action {};
    action.sa_handler = OnListenInterrupt;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, &old_int_);
    sigaction(SIGTERM, &action, &old_term_);
  }
  ~InterruptScope() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
    g_receiver = nullptr;
  }
  InterruptScope(const InterruptScope&) = delete;
  InterruptScope& operator=(const InterruptScope&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

// Stops the receiver after `seconds` (never if 0) unless finished first.
class Deadline {
 public:
  Deadline(live::StreamReceiver* receiver, double seconds) {
    if (seconds <= 0.0) return;
    thread_ = std::thread([this, receiver, seconds] {
      std::unique_lock<std::mutex> lock(mutex_);
      if (!done_cv_.wait_for(lock, std::chrono::duration<double>(seconds), [this] { return done_; })) {
        receiver->Stop();
      }
    });
  }
  ~Deadline() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    done_cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  Deadline(const Deadline&) = delete;
  Deadline& operator=(const Deadline&) = delete;

 private:
  std::mutex mutex_;
  std::condition_variable done_cv_;
  bool done_ = false;
  std::thread thread_;
};

// A JSON line built by appending: numbers in their shortest round-trip form (float32 values as
// float32, so 0.19514 stays 0.19514), strings escaped by nlohmann.
class JsonLine {
 public:
  JsonLine& Key(const char* key) {
    Separate();
    text_ += '"';
    text_ += key;
    text_ += "\":";
    fresh_ = true;
    return *this;
  }
  template <typename T>
  JsonLine& Number(T v) {
    Separate();
    char buffer[64];
    const auto result = std::to_chars(buffer, buffer + sizeof(buffer), v);
    text_.append(buffer, result.ptr);
    return *this;
  }
  JsonLine& Bool(bool v) {
    Separate();
    text_ += v ? "true" : "false";
    return *this;
  }
  JsonLine& Null() {
    Separate();
    text_ += "null";
    return *this;
  }
  JsonLine& String(const std::string& s) {
    Separate();
    text_ += nlohmann::json(s).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    return *this;
  }
  JsonLine& Open(char bracket) {
    Separate();
    text_ += bracket;
    fresh_ = true;
    return *this;
  }
  JsonLine& Close(char bracket) {
    text_ += bracket;
    fresh_ = false;
    return *this;
  }
  const std::string& text() const { return text_; }

 private:
  void Separate() {
    if (!fresh_ && !text_.empty()) text_ += ',';
    fresh_ = false;
  }
  std::string text_;
  bool fresh_ = true;
};

void OptionalSeconds(JsonLine* j, const char* key, const std::optional<double>& v) {
  j->Key(key);
  if (v) {
    j->Number(*v);
  } else {
    j->Null();
  }
}

std::string FrameJson(const live::ReceivedFrame& r) {
  const live::LiveFrame& f = r.frame;
  JsonLine j;
  j.Open('{').Key("frame").Number(f.frame_index).Key("sequence").Number(r.sequence);
  j.Key("t").Number(f.timestamp).Key("cameras").Number(f.cameras);
  j.Key("capture_host_time").Number(f.capture_host_time).Key("send_host_time").Number(r.send_host_time);
  j.Key("receive_host_time").Number(r.receive_host_time).Key("same_host_clock").Bool(r.same_host_clock);
  OptionalSeconds(&j, "latency_s", r.Latency());
  OptionalSeconds(&j, "transit_s", r.TransitTime());
  j.Key("markers").Open('[');
  for (const live::LiveMarker& m : f.markers) {
    j.Open('{').Key("id").Number(m.id);
    for (int k = 0; k < 3; ++k) j.Key(k == 0 ? "x" : k == 1 ? "y" : "z").Number(static_cast<float>(m.position[k]));
    j.Key("residual").Number(m.residual_m).Key("cameras").Number(m.cameras).Key("predicted").Bool(m.predicted);
    // Version 2 packets carry the covariance: its RMS 3D uncertainty (m), null where unknown.
    const double rms = m.covariance.RmsError();
    j.Key("uncertainty");
    if (rms > 0.0)
      j.Number(static_cast<float>(rms));
    else
      j.Null();
    j.Close('}');
  }
  j.Close(']').Key("bodies").Open('[');
  for (const live::LiveRigidBody& b : f.bodies) {
    j.Open('{').Key("id").Number(b.id).Key("name").String(b.name).Key("tracked").Bool(b.tracked);
    j.Key("position").Open('[');
    for (int k = 0; k < 3; ++k) j.Number(static_cast<float>(b.world_from_body.translation[k]));
    j.Close(']').Key("quaternion_xyzw").Open('[');
    for (int k = 0; k < 4; ++k) j.Number(static_cast<float>(b.world_from_body.rotation.coeffs()[k]));
    j.Close(']').Key("rms").Number(b.rms_m).Key("markers").Number(b.markers).Close('}');
  }
  j.Close(']').Close('}');
  return j.text();
}

std::string FrameText(const live::ReceivedFrame& r) {
  const live::LiveFrame& f = r.frame;
  size_t predicted = 0;
  for (const live::LiveMarker& m : f.markers) predicted += m.predicted ? 1 : 0;
  size_t tracked = 0;
  for (const live::LiveRigidBody& b : f.bodies) tracked += b.tracked ? 1 : 0;
  char line[256];
  std::snprintf(line,
                sizeof(line),
                "frame %lld  t %.6f s  markers %zu  predicted %zu  bodies %zu/%zu tracked",
                static_cast<long long>(f.frame_index),
                f.timestamp,
                f.markers.size(),
                predicted,
                tracked,
                f.bodies.size());
  std::string text = line;
  if (const std::optional<double> latency = r.Latency()) {
    std::snprintf(line, sizeof(line), "  latency %.3f ms", *latency * 1e3);
    text += line;
  }
  return text;
}

// What the summary reports beyond the receiver's counters.
struct Tally {
  int64_t frames = 0;
  double first_arrival = 0.0;  // s, CLOCK_MONOTONIC
  double last_arrival = 0.0;
  live::LatencyHistogram latency;  // capture to arrival, frames on this host's clock
  live::LatencyHistogram transit;  // send to arrival

  void Add(const live::ReceivedFrame& r) {
    if (frames++ == 0) first_arrival = r.receive_host_time;
    last_arrival = r.receive_host_time;
    if (const auto v = r.Latency()) latency.Add(*v);
    if (const auto v = r.TransitTime()) transit.Add(*v);
  }
  // Frames per second between the first and the last arrival; 0 with fewer than 2 frames.
  double Rate() const {
    const double span = last_arrival - first_arrival;
    return frames >= 2 && span > 0.0 ? static_cast<double>(frames - 1) / span : 0.0;
  }
};

double LossShare(const live::StreamReceiverStats& s) {
  const double expected = static_cast<double>(s.frames + s.frames_missing);
  return expected > 0.0 ? static_cast<double>(s.frames_missing) / expected : 0.0;
}

std::string SummaryJson(const std::string& url,
                        const Tally& t,
                        const live::StreamReceiverStats& s,
                        double elapsed,
                        const char* stopped_by) {
  JsonLine j;
  j.Open('{').Key("summary").Open('{').Key("url").String(url).Key("stopped_by").String(stopped_by);
  j.Key("elapsed_s").Number(elapsed).Key("frames").Number(s.frames).Key("rate_hz").Number(t.Rate());
  j.Key("datagrams").Number(s.datagrams).Key("bytes").Number(s.bytes).Key("rejected").Number(s.rejected);
  j.Key("abandoned").Number(s.abandoned).Key("gaps").Number(s.gaps).Key("frames_missing").Number(s.frames_missing);
  j.Key("loss").Number(LossShare(s)).Key("restarts").Number(s.restarts);
  j.Key("last_rejection").String(s.last_rejection);
  for (const auto& [key, h] :
       {std::pair<const char*, const live::LatencyHistogram*>{"latency", &t.latency}, {"transit", &t.transit}}) {
    j.Key(key).Open('{').Key("frames").Number(h->count());
    const bool any = h->count() > 0;
    OptionalSeconds(&j, "median_s", any ? std::optional<double>(h->Quantile(0.5)) : std::nullopt);
    OptionalSeconds(&j, "p99_s", any ? std::optional<double>(h->Quantile(0.99)) : std::nullopt);
    OptionalSeconds(&j, "max_s", any ? std::optional<double>(h->max()) : std::nullopt);
    j.Close('}');
  }
  j.Close('}').Close('}');
  return j.text();
}

void PrintSummaryText(const std::string& url,
                      const Tally& t,
                      const live::StreamReceiverStats& s,
                      double elapsed,
                      const char* stopped_by) {
  std::printf("glint listen %s: %llu frames in %.2f s (%.1f Hz), stopped by %s\n",
              url.c_str(),
              static_cast<unsigned long long>(s.frames),
              elapsed,
              t.Rate(),
              stopped_by);
  std::printf("  datagrams %llu (%llu bytes), rejected %llu, abandoned frames %llu\n",
              static_cast<unsigned long long>(s.datagrams),
              static_cast<unsigned long long>(s.bytes),
              static_cast<unsigned long long>(s.rejected),
              static_cast<unsigned long long>(s.abandoned));
  std::printf("  sequence gaps %llu (%llu frames missing, %.2f %% lost), restarts %llu\n",
              static_cast<unsigned long long>(s.gaps),
              static_cast<unsigned long long>(s.frames_missing),
              100.0 * LossShare(s),
              static_cast<unsigned long long>(s.restarts));
  if (!s.last_rejection.empty()) std::printf("  last rejected: %s\n", s.last_rejection.c_str());
  if (t.latency.count() > 0) {
    std::printf("  latency, capture to arrival: median %.3f ms, p99 %.3f ms, max %.3f ms over %lld frames\n",
                t.latency.Quantile(0.5) * 1e3,
                t.latency.Quantile(0.99) * 1e3,
                t.latency.max() * 1e3,
                static_cast<long long>(t.latency.count()));
  } else if (t.frames > 0) {
    std::printf("  latency: not measured (the frames carry no host times on this host's clock)\n");
  }
  if (t.transit.count() > 0) {
    std::printf("  transit, send to arrival: median %.3f ms, p99 %.3f ms\n",
                t.transit.Quantile(0.5) * 1e3,
                t.transit.Quantile(0.99) * 1e3);
  }
}

void RunListen(const ListenArgs& a) {
  live::StreamReceiver receiver(a.url);
  const std::string url = receiver.Url();
  if (!a.quiet) std::fprintf(stderr, "glint listen: receiving on %s (Ctrl-C stops)\n", url.c_str());
  Tally tally;
  const double start = capture::MonotonicNow();
  {
    const InterruptScope interrupt(&receiver);
    const Deadline deadline(&receiver, a.duration);
    receiver.Run([&](const live::ReceivedFrame& r) {
      tally.Add(r);
      if (!a.quiet) {
        std::printf("%s\n", (a.json ? FrameJson(r) : FrameText(r)).c_str());
        std::fflush(stdout);
      }
      if (a.frames > 0 && tally.frames >= a.frames) receiver.Stop();
    });
  }
  const double elapsed = capture::MonotonicNow() - start;
  const char* stopped_by = g_interrupted                              ? "the user"
                           : a.frames > 0 && tally.frames >= a.frames ? "--frames"
                                                                      : "--duration";
  const live::StreamReceiverStats stats = receiver.Stats();
  if (a.json) {
    std::printf("%s\n", SummaryJson(url, tally, stats, elapsed, stopped_by).c_str());
  } else {
    PrintSummaryText(url, tally, stats, elapsed, stopped_by);
  }
  std::fflush(stdout);
}

}  // namespace

void AddListenCommand(CLI::App& app) {
  auto args = std::make_shared<ListenArgs>();
  auto* cmd = app.add_subcommand(
      "listen", "receives a Glint live stream (udp:// or osc://) and prints its frames, losses and latency");
  cmd->add_option("url",
                  args->url,
                  "udp://HOST:PORT or osc://HOST:PORT[?dialect=natnet]: HOST is a local address (0.0.0.0: all) "
                  "or a multicast group to join (iface=NAME picks the interface)")
      ->required();
  cmd->add_flag("--json", args->json, "one JSON object per frame with every marker and body; the summary last");
  cmd->add_option("--frames", args->frames, "stop after N frames (0: no limit)")->check(FiniteRange(0, 1e15));
  cmd->add_option("--duration", args->duration, "stop after S seconds (0: no limit)")->check(FiniteRange(0, 1e7));
  cmd->add_flag("--quiet", args->quiet, "no line per frame: the summary only");
  cmd->callback([args] { RunListen(*args); });
}

}  // namespace glint::apps
