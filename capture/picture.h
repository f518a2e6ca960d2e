#pragma once
// Small pictures of a camera for people to look at (glint studio's tiles, a capture node's pictures
// for the studio): an image reduced by keeping the brightest pixel of each k x k block (markers of a
// pixel or two stay visible), scaled the rest of the way (cv::INTER_AREA) and encoded as JPEG (OpenCV).

#include <cstdint>
#include <vector>

#include "capture/camera_source.h"

namespace glint::capture {

// `from`'s image reduced by `k` in each direction into `to`'s image (bit depth kept), each pixel the
// brightest of its k x k block, reusing to's pixel buffer (no allocation once it has grown). k <= 1
// copies. Reads the image once and writes 1/k^2 of it.
void ReduceBrightest(const Frame& from, int k, Frame* to);

// Downscales an 8- or 16-bit image to at most `max_width` pixels wide (16-bit: scaled by its bit
// depth to 8 bits) and encodes it as JPEG (`quality` 1..100). *scale = picture / image pixels.
// Nothing for an empty image.
std::vector<uint8_t> EncodePicture(const Frame& frame, int max_width, int quality, double* scale);

// A picture at most `max_width` wide of `frame`: ReduceBrightest by width / max_width, then
// EncodePicture (`work` holds the reduced image between calls). Empty jpeg for an empty image.
EncodedPicture MakePicture(const Frame& frame, int max_width, int quality, Frame* work);

}  // namespace glint::capture
