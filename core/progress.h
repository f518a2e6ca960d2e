#pragma once
// Progress of long work (reading a recording, rendering, detecting, calibrating) for a caller that
// shows it: a command's stderr line, the studio's progress bar.

#include <functional>

namespace glint {

// Called with a stage name ("detect", "read blobs", "render wand", ...) and the work done so far out of
// total (done == total: the stage is finished). May be empty: no progress is reported.
using Progress = std::function<void(const char* stage, int done, int total)>;

}  // namespace glint
