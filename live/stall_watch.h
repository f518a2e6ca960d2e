#pragma once
// The machine's own stalls, watched while something else runs: one thread pinned to each CPU this
// process may use, doing nothing but sleep for `period_s` and note how late it woke. Run above the
// threads being measured (a higher SCHED_FIFO priority), a wake-up later than `stall_s` is a stall
// of that CPU: something outside them (the kernel, another tenant of the host) held it. Used by glint
// bench live to tell the pipeline's own latency tail from the machine's.

#include <atomic>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "live/latency_histogram.h"

namespace glint::live {

struct StallWatchOptions {
  double period_s = 0.001;    // each thread wakes this often
  double stall_s = 0.002;     // a wake-up at least this late is a stall
  int realtime_priority = 0;  // SCHED_FIFO priority of the threads (thread_priority.h); 0: normal
  int cpus = 0;               // threads, one pinned to each of the first `cpus` CPUs allowed; 0: all
};

class StallWatch {
 public:
  explicit StallWatch(const StallWatchOptions& options);  // starts the threads
  ~StallWatch();                                          // stops them
  StallWatch(const StallWatch&) = delete;
  StallWatch& operator=(const StallWatch&) = delete;

  void Stop();  // idempotent

  // After Stop(): the stalls seen, [due, woke] on CLOCK_MONOTONIC (s), in no particular order.
  std::vector<std::pair<double, double>> Stalls() const;
  // After Stop(): the longest stall that overlaps [t0, t1] (s), 0 if none does.
  double LongestOverlap(double t0, double t1) const;
  // After Stop(): the lateness of every wake-up of every thread (s).
  LatencyHistogram Lateness() const;

 private:
  void Watch(int cpu);

  StallWatchOptions options_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::vector<std::pair<double, double>> stalls_;
  LatencyHistogram lateness_;
  std::vector<std::thread> threads_;
};

}  // namespace glint::live
