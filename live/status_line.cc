#include <cstdio>
#include <string>
#include <utility>

#include "live/live_pipeline.h"

namespace glint::live {

std::string FormatStatusLine(const LiveStats& s) {
  std::string line;
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%6.1f s ", s.elapsed);
  line += buf;
  for (const LiveCameraStats& c : s.cameras) {
    const int64_t drops = c.source_dropped + c.queue_dropped;
    const char* note =
        c.state == capture::SourceState::kStreaming ? (c.stalled ? " STALLED" : "") : capture::SourceStateName(c.state);
    std::snprintf(buf,
                  sizeof(buf),
                  "| %s %5.1f fps %lld drop %4.1f blobs%s%s ",
                  c.name.c_str(),
                  c.fps,
                  static_cast<long long>(drops),
                  c.blobs_per_frame,
                  *note && *note != ' ' ? " " : "",
                  note);
    line += buf;
    if (c.wrong_size > 0) {
      std::snprintf(buf, sizeof(buf), "(%lld wrong size) ", static_cast<long long>(c.wrong_size));
      line += buf;
    }
    if (c.clock_valid) {  // a capture node's camera: the node's clock against the host's
      // With PTP on the node (linuxptp): PTP's estimate, checked against the round trips'.
      const char* source = c.clock_source == 2 ? (c.clock_agrees ? "(PTP) " : "(PTP disagrees: round trips) ")
                           : c.clock_source == 1
                               ? (c.clock_agrees ? "(PTP measured) " : "(PTP disagrees: round trips) ")
                               : "";
      std::snprintf(
          buf, sizeof(buf), "clock %+.3f ms ±%.3f %s", 1e3 * c.clock_offset, 1e3 * c.clock_uncertainty, source);
      line += buf;
    }
  }
  std::snprintf(buf,
                sizeof(buf),
                "| %d markers (%d predicted) | latency %.2f / %.2f ms (median / p99) | %lld sets dropped",
                s.markers,
                s.predicted,
                1e3 * s.end_to_end_recent.Quantile(0.5),
                1e3 * s.end_to_end_recent.Quantile(0.99),
                static_cast<long long>(s.sets_dropped));
  line += buf;
  if (!s.recording_error.empty())
    line += " | recording stopped";
  else if (s.recording)
    line += " | recording";
  return line;
}

}  // namespace glint::live

namespace glint::live {

std::string FormatRunSummary(const LiveStats& s) {
  std::string out;
  char buf[400];  // the longest line (sets) is about 230 characters
  for (const LiveCameraStats& c : s.cameras) {
    std::snprintf(buf,
                  sizeof(buf),
                  "  %-8s %7lld frames  %4lld lost by the source  %4lld dropped (queue full)  %4lld wrong size  "
                  "%4lld before the run  %5.1f blobs/frame  %s\n",
                  c.name.c_str(),
                  static_cast<long long>(c.frames),
                  static_cast<long long>(c.source_dropped),
                  static_cast<long long>(c.queue_dropped),
                  static_cast<long long>(c.wrong_size),
                  static_cast<long long>(c.before_run),
                  c.frames > 0 ? static_cast<double>(c.blobs) / static_cast<double>(c.frames) : 0.0,
                  capture::SourceStateName(c.state));
    out += buf;
  }
  std::snprintf(buf,
                sizeof(buf),
                "  sets:    %lld output, %lld dropped (reconstruction behind), %lld instants skipped, "
                "%lld complete, %lld camera frames late; camera slots empty: %lld missing, %lld before "
                "the camera's first frame, %lld after its last\n",
                static_cast<long long>(s.frames_output),
                static_cast<long long>(s.sets_dropped),
                static_cast<long long>(s.frames_skipped),
                static_cast<long long>(s.grouper.complete_sets),
                static_cast<long long>(s.grouper.late),
                static_cast<long long>(s.grouper.missing),
                static_cast<long long>(s.grouper.before_first),
                static_cast<long long>(s.grouper.after_last));
  out += buf;
  LatencyHistogram detection;
  for (const LiveCameraStats& c : s.cameras) detection.Merge(c.detection);
  const std::pair<const char*, const LatencyHistogram*> rows[] = {{"detection", &detection},
                                                                  {"grouping", &s.grouping},
                                                                  {"reconstruction", &s.reconstruction},
                                                                  {"fill", &s.fill},
                                                                  {"end to end", &s.end_to_end}};
  out += "  latency (ms)        median     p99     max\n";
  for (const auto& [name, h] : rows) {
    std::snprintf(buf,
                  sizeof(buf),
                  "    %-15s %8.3f %7.3f %7.3f\n",
                  name,
                  1e3 * h->Quantile(0.5),
                  1e3 * h->Quantile(0.99),
                  1e3 * h->max());
    out += buf;
  }
  if (s.first_output_after >= 0.0) {
    std::snprintf(
        buf,
        sizeof(buf),
        "  first output %.3f s after the start (every camera sending); its latency %.3f ms; the first second's "
        "p99 %.3f ms, max %.3f ms\n",
        s.first_output_after,
        1e3 * s.first_latency,
        1e3 * s.end_to_end_first_second.Quantile(0.99),
        1e3 * s.end_to_end_first_second.max());
    out += buf;
  }
  if (s.settled_after >= 0.0) {
    std::snprintf(
        buf,
        sizeof(buf),
        "  clock models settled (%d frames per camera) %.3f s after the start; end to end of the first set after "
        "it %.3f ms, of the second after it p99 %.3f ms, max %.3f ms (frame period %.3f ms)\n",
        capture::kClockSettledFrames,
        s.settled_after,
        1e3 * s.first_settled_latency,
        1e3 * s.end_to_end_settled_second.Quantile(0.99),
        1e3 * s.end_to_end_settled_second.max(),
        1e3 * s.frame_period);
    out += buf;
  }
  return out;
}

}  // namespace glint::live
