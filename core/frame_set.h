#pragma once
// The 2D observations of every camera for one instant, as grouped by capture/ (by trigger id or by
// timestamp) and consumed by reconstruct/.

#include <cstdint>
#include <vector>

#include "core/blob.h"

namespace glint {

struct CameraObservation {
  int camera = -1;         // index into the rig's camera list
  int64_t frame_id = -1;   // the camera's own frame counter (sequence number)
  double timestamp = 0.0;  // seconds, on the one clock shared by all cameras (after offset correction)
  bool present = false;    // false if this camera delivered no frame for this instant
  BlobList blobs;
};

struct FrameSet {
  int64_t index = 0;                       // frame index of the set (0-based, consecutive at the nominal rate)
  double timestamp = 0.0;                  // seconds, the set's nominal instant
  std::vector<CameraObservation> cameras;  // one entry per rig camera, in rig order

  int NumPresent() const {
    int n = 0;
    for (const auto& c : cameras) n += c.present ? 1 : 0;
    return n;
  }
};

}  // namespace glint
