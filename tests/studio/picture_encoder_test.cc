#include "studio/picture_encoder.h"

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace glint::studio {
namespace {

// A 640 x 512 8-bit frame with `n` bright 3 x 3 spots of value `level` on a dark background.
capture::Frame Spots(int n, uint8_t level, int64_t id) {
  capture::Frame f;
  f.frame_id = id;
  Image8 im;
  im.width = 640;
  im.height = 512;
  im.pixels.assign(640 * 512, 5);
  for (int k = 0; k < n; ++k)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) im.pixels[(100 + dy) * 640 + 60 + 70 * k + dx] = level;
  f.image = std::move(im);
  return f;
}

// The pictures an encoder sends: header JSON of each.
struct Pictures {
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<nlohmann::json> headers;

  void Add(const std::string& m) {
    uint32_t n = 0;
    std::memcpy(&n, m.data(), 4);
    std::lock_guard<std::mutex> lock(mutex);
    headers.push_back(nlohmann::json::parse(m.substr(4, n)));
    cv.notify_all();
  }
  nlohmann::json WaitFor(size_t count) {
    std::unique_lock<std::mutex> lock(mutex);
    if (!cv.wait_for(lock, std::chrono::seconds(5), [&] { return headers.size() >= count; })) return nullptr;
    return headers[count - 1];
  }
};

// A capture node's camera (nodes/): no image here, a picture made on the node now and then. The
// picture goes out as it came, with its own frame's blobs, whenever it comes; frames without one send
// nothing (no empty tiles).
TEST(PictureEncoder, ANodesPictureIsSentAsItCameWithItsBlobs) {
  Pictures got;
  std::mutex bytes_mutex;
  std::string last;
  PictureEncoder encoder(PictureEncoderOptions(), {"cam0", "cam1"}, [&](std::string m) {
    {
      std::lock_guard<std::mutex> lock(bytes_mutex);
      last = m;
    }
    got.Add(m);
  });
  capture::Frame bare;
  bare.camera = 1;
  bare.frame_id = 40;
  BlobList frame_blobs;
  frame_blobs.blobs.resize(2);
  encoder.Offer(bare, frame_blobs);  // no image, no picture: nothing
  auto picture = std::make_shared<capture::EncodedPicture>();
  picture->jpeg = {0xff, 0xd8, 0xff, 0xd9};
  picture->width = 1280;
  picture->height = 1024;
  picture->frame_id = 41;
  picture->scale = 0.25;
  picture->blobs.blobs.resize(3);
  picture->blobs.blobs[2].x = 640.5;
  for (int i = 0; i < 2; ++i) {  // twice at once: a node's pictures are not held back by the tiles' rate
    capture::Frame f;
    f.camera = 1;
    f.frame_id = 42 + i;
    f.picture = picture;
    encoder.Offer(f, frame_blobs);
    const nlohmann::json h = got.WaitFor(1 + i);
    ASSERT_FALSE(h.is_null());
    EXPECT_EQ(h["name"], "cam1");
    EXPECT_EQ(h["frame"], 41);
    EXPECT_EQ(h["width"], 1280);
    EXPECT_EQ(h["height"], 1024);
    EXPECT_EQ(h["scale"], 0.25);
    ASSERT_EQ(h["blobs"].size(), 3u);
    EXPECT_EQ(h["blobs"][2][0], 640.5);
    std::lock_guard<std::mutex> lock(bytes_mutex);
    EXPECT_EQ(last.substr(last.size() - 4), std::string("\xff\xd8\xff\xd9"));
  }
  EXPECT_EQ(encoder.Stats().encoded, 2);
}

TEST(PictureEncoder, RedrawSendsTheLastFrameWithBlobsDetectedAgain) {
  Pictures got;
  PictureEncoder encoder(PictureEncoderOptions(), {"cam0"}, [&](std::string m) { got.Add(m); });
  int observed = 0;
  encoder.SetObserver([&](int camera, const capture::Frame& f) {
    EXPECT_EQ(camera, 0);
    EXPECT_EQ(f.width(), 640);
    ++observed;
  });
  capture::BlobDetectorOptions o;
  capture::BlobDetector detector(o);
  capture::Frame f = Spots(5, 200, 17);
  const BlobList blobs = detector.Detect(f.image8().View());
  ASSERT_EQ(blobs.blobs.size(), 5u);
  encoder.Offer(f, blobs);
  const nlohmann::json first = got.WaitFor(1);
  ASSERT_FALSE(first.is_null());
  EXPECT_EQ(first["frame"], 17);
  EXPECT_EQ(first["blobs"].size(), 5u);
  EXPECT_EQ(observed, 1);

  // No new frame: the redraw alone brings the picture of frame 17 with the new detector's blobs.
  o.threshold = 201;
  encoder.Redraw(0, capture::BlobDetector(o));
  const nlohmann::json again = got.WaitFor(2);
  ASSERT_FALSE(again.is_null());
  EXPECT_EQ(again["frame"], 17);
  EXPECT_EQ(again["blobs"].size(), 0u);
  o.threshold = 48;
  encoder.Redraw(0, capture::BlobDetector(o));
  EXPECT_EQ(got.WaitFor(3)["blobs"].size(), 5u);
  EXPECT_EQ(observed, 1);
}

TEST(PictureEncoder, RedrawBeforeAnyFrameSendsNothing) {
  Pictures got;
  PictureEncoder encoder(PictureEncoderOptions(), {"cam0", "cam1"}, [&](std::string m) { got.Add(m); });
  encoder.Redraw(1, capture::BlobDetector(capture::BlobDetectorOptions()));
  encoder.Redraw(7, capture::BlobDetector(capture::BlobDetectorOptions()));  // no such camera: ignored
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::lock_guard<std::mutex> lock(got.mutex);
  EXPECT_TRUE(got.headers.empty());
}

}  // namespace
}  // namespace glint::studio
