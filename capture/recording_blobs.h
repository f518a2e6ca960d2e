#pragma once
// The one reader of recording folders (core/recording.h) for everything above it: the blobs of
// every rig camera per frame, from the recording's blobs.csv (written by glint detect or the
// recorder) or detected in its images. glint reconstruct (pipeline.h), glint calibrate, glint demo
// and the end-to-end test all read recordings through it.

#include <string>
#include <vector>

#include "capture/blobs/blob_detector.h"
#include "core/frame_set.h"
#include "core/progress.h"
#include "core/recording.h"
#include "core/rig.h"

namespace glint::capture {

struct RecordingBlobsOptions {
  bool use_recorded = true;      // read <folder>/blobs.csv when the recording has one
  BlobDetectorOptions detector;  // otherwise detect with these options
  int threads = 0;               // detection threads; 0: the hardware's, at most one per camera

  std::string Check() const;  // empty if usable, else what is wrong
};

// Throws glint::Error naming the camera (and the file) where the rig does not match the recording:
// a rig camera without images, an image whose size differs from the rig's, or video input.
void CheckRigMatchesRecording(const Rig& rig, const RecordingIndex& recording);

// The blobs of every rig camera per frame index of a recording folder, one FrameSet per index from
// the first to the last frame any rig camera has (FrameSet::index counts from 0, frame_id is the
// index in the file names; a camera without that frame is not present; timestamps are left at 0).
// From blobs.csv (rows of cameras the rig does not have are ignored) or detected in the images;
// a blob-only recording (RecordingIndex::blobs_only) only from its blobs.csv (glint::Error without
// options.use_recorded). The blobs of a camera whose rig entry says "mirrored": true are unmirrored
// (mirrored_cameras.h: x -> width - 1 - x, the rig's unmirrored picture). *from_csv says which. Throws glint::Error
// naming the camera or file where the rig does not match the recording (CheckRigMatchesRecording), an image cannot be
// read, or blobs.csv has blobs for a frame without an image (blob-only: without a timestamps.csv row).
std::vector<FrameSet> RecordingBlobs(const RecordingBlobsOptions& options,
                                     const Rig& rig,
                                     const std::string& folder,
                                     bool* from_csv = nullptr,
                                     const Progress& progress = nullptr);

// The frame rate of a recording from its timestamps.csv (median period of `camera`'s frames, to
// 1 mHz); 0 when the recording has no usable timestamps for it.
double RecordingRateHz(const RecordingIndex& recording, const std::string& camera);

}  // namespace glint::capture
