#pragma once
// Which cameras of a rig are miscalibrated, judged from what they see: a camera whose pose or lens is
// clearly wrong rarely agrees with the others. Over a window of frames, for every marker that at
// least two other cameras support, each present camera c that should see it (in front, inside its
// image) either supports it or not; and the marker's projection into c lies some distance from c's
// nearest blob (its reprojection error where c supports the marker). Per camera:
//
//   support rate = markers c supports / markers c should see
//   offset       = the lower quartile (offset_quantile) of the distances from those markers'
//                  projections to c's nearest blob, pixels
//
// A camera is wrong when its offset exceeds max_offset_ratio times the median camera's offset and
// min_offset_px. A camera rotated by 1 degree (about 19 px at f = 1100 px) or moved by 3 cm at 3 m
// (11 px) supports almost nothing and its nearest blobs lie pixels away; occlusion hides markers
// from a good camera (their nearest blobs are other markers', far away) but the markers it does see
// sit at the centroid noise, so a low quantile stays there unless most of them are hidden.
// Such cameras are excluded only when at least min_good_cameras good ones remain and the wrong ones
// are fewer than the good ones (otherwise nobody can tell which side is right): then the verdicts
// only warn. Pixels, metres.

#include <cstdint>
#include <string>
#include <vector>

#include "core/frame_set.h"
#include "core/rig.h"
#include "reconstruct/correspondence.h"

namespace glint::reconstruct {

struct CameraCheckOptions {
  bool enabled = true;            // false: no camera is ever excluded
  int frames = 60;                // frames with markers in the window (0.5 s at 120 Hz)
  int min_expected = 40;          // markers a camera should have seen before it is judged
  double offset_quantile = 0.25;  // which quantile of the nearest-blob distances is the offset
  double max_offset_ratio = 5.0;  // wrong above this times the median camera's offset ...
  double min_offset_px = 1.0;     // ... and above this, pixels
  double search_px = 40.0;        // nearest blobs farther than this count as this far, pixels
  int min_good_cameras = 3;       // cameras that must remain for an exclusion to be safe

  // Empty if the options are usable, else what is wrong, in words.
  std::string Check() const;
};

struct CameraVerdict {
  int camera = -1;
  std::string name;
  int64_t expected = 0;       // markers the camera should have seen
  int64_t supported = 0;      // of which it supports
  double support_rate = 0.0;  // supported / expected
  double offset_px = 0.0;     // offset_quantile of the distances to the nearest blob, pixels
  bool judged = false;        // expected >= min_expected
  bool wrong = false;         // fails the test above
  bool excluded = false;      // wrong, and excluding it is safe
  std::string message;        // one line naming the camera and its figures (wrong cameras only)
};

// Accumulates the evidence frame by frame. Cameras in `excluded` (rig order, may be empty) are left out.
class CameraCheck {
 public:
  CameraCheck(const CameraCheckOptions& options, const Rig& rig);

  // Adds one frame: its blobs and the markers reconstructed from them. Frames without markers do not
  // count towards the window.
  void Add(const FrameSet& frame, const std::vector<Marker3D>& markers, const std::vector<char>& excluded);

  // True once `frames` frames with markers have been added.
  bool Complete() const { return frames_ >= options_.frames; }

  // The verdict on every camera (rig order) from the evidence so far.
  std::vector<CameraVerdict> Judge(const std::vector<char>& excluded) const;

 private:
  struct Evidence {
    int64_t expected = 0, supported = 0;
    std::vector<float> offsets;
  };
  CameraCheckOptions options_;
  const Rig* rig_;
  std::vector<Evidence> evidence_;
  int frames_ = 0;
};

}  // namespace glint::reconstruct
