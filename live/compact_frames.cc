#include "live/compact_frames.h"

#include <algorithm>
#include <cstring>
#include <string>

#include "core/error.h"

namespace glint::live {

CompactFrame MakeCompactFrame(const capture::Frame& frame, const CompactFrames& into) {
  if (frame.Is16Bit())
    throw Error("compact frames: frame " + std::to_string(frame.frame_id) + " is 16-bit; 8-bit only");
  const Image8& image = frame.image8();
  if (image.width != into.width || image.height != into.height)
    throw Error("compact frames: frame " + std::to_string(frame.frame_id) + " is " + std::to_string(image.width) + "x" +
                std::to_string(image.height) + ", expected " + std::to_string(into.width) + "x" +
                std::to_string(into.height));
  CompactFrame c;
  c.camera = frame.camera;
  c.frame_id = frame.frame_id;
  c.device_timestamp = frame.device_timestamp;
  c.bit_depth = frame.bit_depth;
  for (int y = 0; y < image.height; ++y) {
    const uint8_t* row = image.pixels.data() + static_cast<size_t>(y) * image.width;
    for (int x = 0; x < image.width;) {
      if (row[x] < into.keep_above) {
        ++x;
        continue;
      }
      const int x0 = x;
      while (x < image.width && row[x] >= into.keep_above) ++x;
      c.runs.push_back({y, x0, std::vector<uint8_t>(row + x0, row + x)});
    }
  }
  return c;
}

namespace {

// Frame k's kept runs into `image` (frames.width x frames.height, the rest already the fill value).
void CopyRuns(const CompactFrames& frames, size_t k, Image8* image) {
  for (const CompactFrame::Run& r : frames.frames.at(k).runs)
    std::memcpy(
        image->pixels.data() + static_cast<size_t>(r.y) * frames.width + r.x0, r.pixels.data(), r.pixels.size());
}

}  // namespace

void ExpandPixels(const CompactFrames& frames, size_t k, Image8* image) {
  if (image->width != frames.width || image->height != frames.height)
    throw Error("compact frames: an image of " + std::to_string(image->width) + "x" + std::to_string(image->height) +
                " for frames of " + std::to_string(frames.width) + "x" + std::to_string(frames.height));
  std::fill(image->pixels.begin(), image->pixels.end(), frames.fill);
  CopyRuns(frames, k, image);
}

void ReplacePixels(const CompactFrames& frames, size_t from, size_t k, Image8* image) {
  if (image->width != frames.width || image->height != frames.height ||
      image->pixels.size() != static_cast<size_t>(frames.width) * frames.height)
    throw Error("compact frames: an image of " + std::to_string(image->width) + "x" + std::to_string(image->height) +
                " for frames of " + std::to_string(frames.width) + "x" + std::to_string(frames.height));
  for (const CompactFrame::Run& r : frames.frames.at(from).runs)
    std::memset(image->pixels.data() + static_cast<size_t>(r.y) * frames.width + r.x0, frames.fill, r.pixels.size());
  CopyRuns(frames, k, image);
}

void ExpandFrame(const CompactFrames& frames, size_t k, capture::Frame* out) {
  const CompactFrame& c = frames.frames.at(k);
  out->camera = c.camera;
  out->frame_id = c.frame_id;
  out->device_timestamp = c.device_timestamp;
  out->bit_depth = c.bit_depth;
  // Allocated with the fill value: the frame is written once, then its runs (zeroing it first and
  // filling it after wrote every pixel twice, in the replay's detection stage).
  Image8 image(frames.width, frames.height, frames.fill);
  CopyRuns(frames, k, &image);
  out->image = std::move(image);
}

}  // namespace glint::live
