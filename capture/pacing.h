#pragma once
// Pacing of sources that deliver frames at given instants (recorded footage, frames held in memory,
// synthetic cameras): a Grab waits for the frame that is due, at most for its timeout.

#include <algorithm>
#include <chrono>
#include <thread>

#include "capture/camera_source.h"

namespace glint::capture {

// Sleeps until `due` (CLOCK_MONOTONIC seconds, MonotonicNow) and returns true, if that is within
// `timeout_s`; else sleeps the whole timeout, counts it in stats->timeouts and returns false (the
// frame is not due yet: Grab returns nothing).
inline bool WaitUntilDue(double due, double timeout_s, CameraSourceStats* stats) {
  const double wait = due - MonotonicNow();
  if (wait > timeout_s) {
    std::this_thread::sleep_for(std::chrono::duration<double>(std::max(0.0, timeout_s)));
    ++stats->timeouts;
    return false;
  }
  if (wait > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
  return true;
}

}  // namespace glint::capture
