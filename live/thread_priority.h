#pragma once
// Real-time scheduling for the live pipeline's threads: under SCHED_FIFO a thread that wakes (a frame
// arrived, a set is ready) preempts every normal process at once, so other work on the host (a
// compiler, a viewer) does not show up in the latency tail. Needs CAP_SYS_NICE (or root, or an
// RLIMIT_RTPRIO); without it the call fails and the thread keeps normal scheduling.

#include <string>

namespace glint::live {

// The SCHED_FIFO priority `glint live` and `glint bench live` ask for by default when frames come at
// camera rate: above every normal process, below the kernel's threaded interrupt handlers (50) that
// deliver the frames, as capture software on a dedicated host runs. Lossless replays, which keep both
// cores busy, stay normal.
inline constexpr int kDefaultRealtimePriority = 40;

// Puts the calling thread under SCHED_FIFO at `priority` (1..99). False (with the reason in *error)
// when the system refuses.
bool SetCurrentThreadRealtime(int priority, std::string* error);

}  // namespace glint::live
