#pragma once
// A blob detector that drops the blobs overlapping a static-reflection mask given as an image
// (255 = masked, 0 = not), as glint studio learns and saves it (studio/reflection_mask.h) and as a
// capture node receives it from the host (nodes/node_protocol.h): one home for both.

#include "capture/blobs/blob_detector.h"
#include "core/image.h"

namespace glint::capture {

// A detector with `options` that drops blobs overlapping `mask`; no mask if it is empty or all 0.
BlobDetector DetectorWithMask(const BlobDetectorOptions& options, const Image8& mask);

}  // namespace glint::capture
