#pragma once
// Cameras whose driver mirrors the picture horizontally (a webcam with V4L2 horizontal_flip on) and
// whose rig entry says so with "mirrored": true (glint calibrate board writes it, README "calibrate
// board"). Such a camera's rig intrinsics and pose are those of the true, unmirrored picture: a blob
// at x in the delivered picture is at width - 1 - x in it (pixel centres at integers, OpenCV). The
// blobs are unmirrored where they meet the rig (RecordingBlobs for recordings; the live pipeline
// before grouping), so detection, the viewer's overlays and recorded blobs.csv stay as the camera
// delivered them, and every consumer above (reconstruction, the wand calibration, the camera
// monitor) sees blobs that agree with the rig.

#include <vector>

#include "core/blob.h"
#include "core/frame_set.h"
#include "core/rig.h"

namespace glint::capture {

// Per rig camera: its "mirrored" field (false where absent). Throws glint::Error naming the camera
// when the field is not true or false.
std::vector<char> MirroredCameras(const Rig& rig);

// x -> width - 1 - x for every blob (width: the camera's image width, pixels).
void UnmirrorBlobs(int width, BlobList* blobs);

// UnmirrorBlobs on every present camera of `set` that `mirrored` marks (rig order).
void UnmirrorBlobs(const Rig& rig, const std::vector<char>& mirrored, FrameSet* set);

}  // namespace glint::capture
