#include "live/compact_frames.h"

#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "capture/blobs/blob_detector.h"
#include "capture/blobs/blob_field.h"
#include "core/error.h"

namespace glint::live {
namespace {

capture::Frame FieldFrame(uint64_t seed) {
  blobs::BlobFieldOptions fo;
  fo.seed = seed;
  capture::Frame f;
  f.camera = 2;
  f.frame_id = 40 + static_cast<int64_t>(seed);
  f.device_timestamp = 1.5;
  f.image = blobs::RenderBlobField(fo).image;
  return f;
}

TEST(CompactFrames, DetectionAtOrAboveKeepAboveSeesTheOriginalFrame) {
  CompactFrames frames;
  frames.width = 640;
  frames.height = 480;
  frames.keep_above = 16;
  frames.fill = 8;
  const capture::Frame a = FieldFrame(1), b = FieldFrame(2);
  frames.frames.push_back(MakeCompactFrame(a, frames));
  frames.frames.push_back(MakeCompactFrame(b, frames));
  size_t kept = 0;
  for (const auto& r : frames.frames[1].runs) kept += r.pixels.size();
  EXPECT_LT(kept, 640u * 480u / 20);  // marker footage is mostly dark

  capture::Frame e;
  ExpandFrame(frames, 1, &e);
  EXPECT_EQ(e.camera, 2);
  EXPECT_EQ(e.frame_id, b.frame_id);
  EXPECT_EQ(e.device_timestamp, 1.5);
  const auto& original = b.image8().pixels;
  const auto& expanded = e.image8().pixels;
  ASSERT_EQ(original.size(), expanded.size());
  for (size_t i = 0; i < original.size(); ++i)
    ASSERT_EQ(original[i] >= 16 ? original[i] : 8, expanded[i]) << "pixel " << i;

  for (int threshold : {16, 48, 120}) {
    capture::BlobDetectorOptions o;
    o.threshold = threshold;
    capture::BlobDetector detector(o);
    const BlobList want = detector.Detect(b.image8().View()), got = detector.Detect(e.image8().View());
    ASSERT_EQ(want.blobs.size(), got.blobs.size()) << threshold;
    for (size_t i = 0; i < want.blobs.size(); ++i) {
      EXPECT_EQ(want.blobs[i].x, got.blobs[i].x);
      EXPECT_EQ(want.blobs[i].y, got.blobs[i].y);
      EXPECT_EQ(want.blobs[i].area, got.blobs[i].area);
    }
  }
}

TEST(CompactFrames, ReplacingOneExpandedFrameByAnotherGivesTheOther) {
  CompactFrames frames;
  frames.width = 640;
  frames.height = 480;
  frames.keep_above = 16;
  frames.fill = 8;
  for (uint64_t seed = 1; seed <= 3; ++seed) frames.frames.push_back(MakeCompactFrame(FieldFrame(seed), frames));
  Image8 image(640, 480), want(640, 480);
  ExpandPixels(frames, 0, &image);
  for (const auto& [from, to] : std::vector<std::pair<size_t, size_t>>{{0, 1}, {1, 2}, {2, 2}, {2, 0}}) {
    ReplacePixels(frames, from, to, &image);
    ExpandPixels(frames, to, &want);
    ASSERT_EQ(image.pixels, want.pixels) << from << " -> " << to;
  }
  Image8 small(64, 48);
  EXPECT_THROW(ReplacePixels(frames, 0, 1, &small), Error);
}

TEST(CompactFrames, RejectsSixteenBitAndOtherSizes) {
  CompactFrames frames;
  frames.width = 640;
  frames.height = 480;
  capture::Frame small;
  small.image = Image8(64, 48);
  EXPECT_THROW(MakeCompactFrame(small, frames), Error);
  capture::Frame deep;
  deep.image = Image16(640, 480);
  EXPECT_THROW(MakeCompactFrame(deep, frames), Error);
}

}  // namespace
}  // namespace glint::live
