// Controls from the host to a node over TCP on loopback (protocol version 4, docs/nodes.md): device
// controls answered with the device's reading or its error, the studio's detector (threshold, mask)
// reaching the node's detector, recording takes on the node's disk started and stopped by the host
// with what was recorded reported back, and controls from a stranger ignored and counted.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <memory>
#include <thread>

#include <gtest/gtest.h>
#include <zmq.hpp>

#include "capture/image_io.h"
#include "core/error.h"
#include "core/recording.h"
#include "nodes/node_hub.h"
#include "nodes/node_protocol.h"
#include "nodes/node_server.h"
#include "nodes/node_source.h"
#include "nodes/transport.h"
#include "tests/nodes/running_node.h"

namespace glint::nodes {
namespace {

using testing::FakeCamera;
using testing::FakeCameraScript;
using testing::GrabFrames;
using testing::HostSide;
using testing::Loopback;
using testing::RunningNode;
using testing::TempFolder;

// A fake camera with an exposure control in steps of 10 within [10, 5000], and a gain it refuses.
class ControlledCamera : public FakeCamera {
 public:
  using FakeCamera::FakeCamera;
  capture::CameraControlReading SetControl(capture::CameraControl control, double value) override {
    if (control != capture::CameraControl::kExposure)
      throw Error("fake /dev/video9: " + capture::CameraControlName(control) + ": refused by the device (scripted)");
    capture::CameraControlReading r;
    r.value = std::clamp(std::round(value / 10.0) * 10.0, 10.0, 5000.0);
    r.min = 10.0;
    r.max = 5000.0;
    return r;
  }
};

FakeCameraScript Paced(int frames, double rate) {
  FakeCameraScript s;
  s.frames = frames;
  s.rate_hz = rate;
  return s;
}

TEST(NodeControlLink, ADeviceControlIsAppliedOnTheNodeAndTheReadingOrTheErrorComesBack) {
  RunningNode node(Loopback(), std::make_unique<ControlledCamera>(Paced(400, 100)), "cam3");
  NodeSource source(HostSide(node.endpoint()));
  ASSERT_TRUE(source.Start());
  ASSERT_EQ(GrabFrames(source, 5, 10.0).size(), 5u);  // connected
  const capture::CameraControlReading r = source.SetControl(capture::CameraControl::kExposure, 1234.0);
  EXPECT_EQ(r.value, 1230.0);  // the device's own step
  EXPECT_EQ(r.min, 10.0);
  EXPECT_EQ(r.max, 5000.0);
  EXPECT_EQ(source.SetControl(capture::CameraControl::kExposure, 1e6).value, 5000.0);
  try {
    source.SetControl(capture::CameraControl::kGain, 3.0);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fake /dev/video9: gain: refused by the device"), std::string::npos)
        << e.what();
  }
  // Frames that came while the answers were awaited are delivered, in order, none lost.
  const std::vector<capture::Frame> after = GrabFrames(source, 20, 10.0);
  ASSERT_EQ(after.size(), 20u);
  for (size_t i = 1; i < after.size(); ++i) EXPECT_EQ(after[i].frame_id, after[i - 1].frame_id + 1);
  EXPECT_EQ(source.Stats().dropped, 0);
  EXPECT_EQ(node.Stats().cameras[0].controls, 2);  // the refused one is not counted as applied
}

TEST(NodeControlLink, RecordedFootageOnTheNodeHasNoDeviceControlsAndSaysSo) {
  RunningNode node(Loopback(), Paced(400, 100));
  NodeSource source(HostSide(node.endpoint()));
  ASSERT_TRUE(source.Start());
  ASSERT_EQ(GrabFrames(source, 3, 10.0).size(), 3u);
  try {
    source.SetControl(capture::CameraControl::kFrameRate, 60.0);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fake: frame_rate: this source has no device controls"), std::string::npos)
        << e.what();
  }
}

TEST(NodeControlLink, ANodeThatDoesNotAnswerIsAnErrorWithinTheTimeout) {
  zmq::socket_t mute(Context(), zmq::socket_type::router);  // answers hellos, never a control
  mute.set(zmq::sockopt::linger, 0);
  mute.bind("tcp://127.0.0.1:*");
  NodeConnectionOptions c;
  c.control_timeout = 0.3;
  NodeSource source(HostSide(mute.get(zmq::sockopt::last_endpoint)), c);
  ASSERT_TRUE(source.Start());
  try {
    source.SetControl(capture::CameraControl::kExposure, 100.0);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not answered yet"), std::string::npos) << e.what();
  }
  std::atomic<bool> stop{false};
  std::atomic<int> controls{0};
  std::thread node([&] {
    while (!stop) {
      zmq::message_t id, payload;
      if (!mute.recv(id, zmq::recv_flags::dontwait) || !mute.recv(payload, zmq::recv_flags::dontwait)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
      HelloMessage h;
      if (!DecodeHello(Bytes(payload), payload.size(), &h)) {
        ++controls;
        continue;
      }
      const auto pong = EncodePong({42, h.sequence, h.host_send, capture::MonotonicNow(), capture::MonotonicNow()});
      mute.send(id, zmq::send_flags::sndmore);
      mute.send(zmq::buffer(pong), zmq::send_flags::none);
    }
  });
  for (int i = 0; i < 100; ++i) source.Grab(0.01);  // the pongs give the node's session
  const double t0 = capture::MonotonicNow();
  try {
    source.SetControl(capture::CameraControl::kExposure, 100.0);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("exposure: no answer from the node within 0.3 s"), std::string::npos)
        << e.what();
  }
  const double waited = capture::MonotonicNow() - t0;
  EXPECT_GE(waited, 0.3);
  EXPECT_LT(waited, 1.0);
  stop = true;
  node.join();
  EXPECT_GE(controls.load(), 2);  // sent again while unanswered (every 0.25 s)
}

// The blobs of the frames from `from` on.
std::vector<size_t> BlobCounts(NodeSource& source, int frames) {
  std::vector<size_t> n;
  for (const capture::Frame& f : GrabFrames(source, frames, 10.0)) n.push_back(f.blobs ? f.blobs->blobs.size() : 99);
  return n;
}

TEST(NodeControlLink, TheStudiosThresholdAndMaskReachTheNodesDetector) {
  RunningNode node(Loopback(), Paced(2000, 200));  // FakeCamera: three 3x3 blobs of 200 on 5
  auto hub = std::make_shared<NodeHub>();
  NodeSource source(HostSide(node.endpoint()), {}, hub);
  ASSERT_TRUE(source.Start());
  for (size_t n : BlobCounts(source, 5)) EXPECT_EQ(n, 3u);  // the node's own threshold, 100
  hub->SetDetector(2, 250, Image8());                       // above the blobs' 200: none found
  auto wait_for = [&](size_t blobs) {
    for (int i = 0; i < 400; ++i) {
      const std::optional<capture::Frame> f = source.Grab(0.05);
      if (f && f->blobs && f->blobs->blobs.size() == blobs) return true;
    }
    return false;
  };
  ASSERT_TRUE(wait_for(0));
  for (size_t n : BlobCounts(source, 10)) EXPECT_EQ(n, 0u);
  EXPECT_EQ(node.Stats().cameras[0].threshold, 250);
  // Threshold 100 again with a mask over the bottom blob's row (FakeCamera: y = 8 + 2 * 48 / 3 = 40).
  Image8 mask;
  mask.width = mask.height = 64;
  mask.pixels.assign(64 * 64, 0);
  for (int y = 36; y < 45; ++y)
    for (int x = 0; x < 64; ++x) mask.pixels[y * 64 + x] = 255;
  hub->SetDetector(2, 100, mask);
  ASSERT_TRUE(wait_for(2));
  for (const capture::Frame& f : GrabFrames(source, 10, 10.0)) {
    ASSERT_EQ(f.blobs->blobs.size(), 2u);
    for (const Blob2D& b : f.blobs->blobs) EXPECT_LT(b.y, 36.0);
  }
  EXPECT_EQ(node.Stats().cameras[0].masked, 9 * 64);
  // A mask of another size than the camera's frames is refused, and the hub hears why.
  Image8 small = mask;
  small.width = small.height = 32;
  small.pixels.resize(32 * 32);
  hub->SetDetector(2, 120, small);
  std::vector<std::string> said;
  for (int i = 0; i < 200 && said.empty(); ++i) {
    source.Grab(0.05);
    said = hub->TakeMessages();
  }
  ASSERT_EQ(said.size(), 1u);
  EXPECT_NE(said[0].find("a mask of 32x32 px for frames of 64x64"), std::string::npos) << said[0];
  EXPECT_EQ(node.Stats().cameras[0].threshold, 100);  // the last detector applied stays
}

TEST(NodeControlLink, TheFullSizeViewAsksTheNodeForWiderPictures) {
  RunningNode node(Loopback(), Paced(2000, 200));
  auto hub = std::make_shared<NodeHub>();
  NodeConnectionOptions pictures;
  pictures.picture_rate = 30;
  pictures.picture_width = 32;  // the tiles'
  NodeSource source(HostSide(node.endpoint()), pictures, hub);
  ASSERT_TRUE(source.Start());
  auto next_picture_scale = [&] {
    for (int i = 0; i < 400; ++i) {
      const std::optional<capture::Frame> f = source.Grab(0.05);
      if (f && f->picture) return f->picture->scale;
    }
    return 0.0;
  };
  EXPECT_EQ(next_picture_scale(), 0.5);  // 64 px reduced to 32
  hub->SetPictureWidth(2, 1280);         // the full-size view: at most the camera's own width
  double scale = 0.0;
  for (int i = 0; i < 20 && scale != 1.0; ++i) scale = next_picture_scale();
  EXPECT_EQ(scale, 1.0);
  hub->SetPictureWidth(2, 0);  // back to the tile
  for (int i = 0; i < 20 && scale != 0.5; ++i) scale = next_picture_scale();
  EXPECT_EQ(scale, 0.5);
}

TEST(NodeControlLink, TheHostStartsAndStopsARecordingOnTheNodesDiskAndHearsWhatWasRecorded) {
  const std::string root = TempFolder("takes");
  NodeServerOptions o = Loopback();
  o.record_root = root;
  RunningNode node(o, Paced(100000, 200));
  auto hub = std::make_shared<NodeHub>();
  hub->SetRecording("take001");
  NodeSource source(HostSide(node.endpoint()), {}, hub);
  ASSERT_TRUE(source.Start());
  ASSERT_EQ(GrabFrames(source, 60, 10.0).size(), 60u);
  EXPECT_TRUE(node.Stats().cameras[0].take);
  source.Stop();  // stops the node's recording and waits for its count
  const std::vector<NodeRecording> recs = hub->Recordings();
  ASSERT_EQ(recs.size(), 1u);
  EXPECT_EQ(recs[0].camera, "cam3");
  EXPECT_EQ(recs[0].folder, root + "/take001");
  EXPECT_FALSE(recs[0].recording);
  EXPECT_EQ(recs[0].error, "");
  EXPECT_GE(recs[0].frames, 40);
  EXPECT_FALSE(node.Stats().cameras[0].take);
  // What the node says it recorded is what is on its disk, frame for frame.
  const RecordingIndex index = ReadRecordingIndex(root + "/take001");
  ASSERT_EQ(index.cameras.size(), 1u);
  EXPECT_EQ(static_cast<int64_t>(index.cameras[0].frames.size()), recs[0].frames);
  EXPECT_EQ(static_cast<int64_t>(index.timestamps.size()), recs[0].frames);
  ASSERT_EQ(hub->RecordingLines().size(), 1u);
  EXPECT_NE(hub->RecordingLines()[0].find("recorded " + std::to_string(recs[0].frames) + " frames into " + root),
            std::string::npos)
      << hub->RecordingLines()[0];
  // The same take again: the folder holds a recording, the node refuses, the host hears why.
  ASSERT_TRUE(source.Start());
  std::vector<NodeRecording> again;
  for (int i = 0; i < 200 && (again.empty() || again[0].error.empty()); ++i) {
    source.Grab(0.05);
    again = hub->Recordings();
  }
  ASSERT_EQ(again.size(), 1u);
  EXPECT_NE(again[0].error.find("take001"), std::string::npos) << again[0].error;
  EXPECT_FALSE(again[0].recording);
  // Stopping from the hub (the studio's record button) while the source runs.
  hub->SetRecording("take002");
  for (int i = 0; i < 200 && !node.Stats().cameras[0].take; ++i) source.Grab(0.05);
  ASSERT_TRUE(node.Stats().cameras[0].take);
  GrabFrames(source, 20, 10.0);
  hub->SetRecording("");
  for (int i = 0; i < 200 && node.Stats().cameras[0].take; ++i) source.Grab(0.05);
  EXPECT_FALSE(node.Stats().cameras[0].take);
  source.Grab(0.1);
  const std::vector<NodeRecording> last = hub->Recordings();
  ASSERT_EQ(last.size(), 1u);
  EXPECT_EQ(last[0].folder, root + "/take002");
  EXPECT_GE(last[0].frames, 15);
  EXPECT_EQ(static_cast<int64_t>(ReadRecordingIndex(root + "/take002").cameras[0].frames.size()), last[0].frames);
  source.Stop();
  std::filesystem::remove_all(root);
}

TEST(NodeControlLink, ANodeWithoutARecordRootRefusesAndTheHostHearsWhy) {
  RunningNode node(Loopback(), Paced(1000, 200));
  auto hub = std::make_shared<NodeHub>();
  hub->SetRecording("take001");
  NodeSource source(HostSide(node.endpoint()), {}, hub);
  ASSERT_TRUE(source.Start());
  std::vector<std::string> said;
  for (int i = 0; i < 200 && said.empty(); ++i) {
    source.Grab(0.05);
    said = hub->TakeMessages();
  }
  ASSERT_EQ(said.size(), 1u);
  EXPECT_NE(said[0].find("--record-to"), std::string::npos) << said[0];
  ASSERT_EQ(hub->RecordingLines().size(), 1u);
  EXPECT_NE(hub->RecordingLines()[0].find("take take001 not recorded"), std::string::npos) << hub->RecordingLines()[0];
}

TEST(NodeControlLink, ControlsWithAWrongTokenOrForAnotherCameraAreIgnoredAndCounted) {
  const std::string root = TempFolder("stranger");
  NodeServerOptions o = Loopback();
  o.token = "s3cret";
  o.record_root = root;
  RunningNode node(o, std::make_unique<ControlledCamera>(Paced(1000, 100)), "cam3");
  zmq::socket_t stranger(Context(), zmq::socket_type::dealer);
  stranger.set(zmq::sockopt::linger, 0);
  stranger.connect(node.endpoint());
  ControlMessage m;
  m.token = "guess";
  m.camera = "cam3";
  m.request = 1;
  m.kind = ControlKind::kRecord;
  m.record_on = true;
  m.take = "stolen";
  ControlMessage other = m;
  other.token = "s3cret";
  other.camera = "cam9";
  other.request = 2;
  for (const ControlMessage& c : {m, other}) {
    const auto bytes = EncodeControl(c);
    stranger.send(zmq::buffer(bytes), zmq::send_flags::none);
  }
  auto garbage = EncodeControl(m);
  garbage.resize(garbage.size() - 1);
  stranger.send(zmq::buffer(garbage), zmq::send_flags::none);
  for (int i = 0; i < 200 && node.Stats().foreign < 3; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(node.Stats().foreign, 3);
  zmq::pollitem_t item{static_cast<void*>(stranger), 0, ZMQ_POLLIN, 0};
  zmq::poll(&item, 1, std::chrono::milliseconds(200));
  EXPECT_FALSE(item.revents & ZMQ_POLLIN);  // no answer
  EXPECT_FALSE(std::filesystem::exists(root + "/stolen"));
  EXPECT_EQ(node.Stats().cameras[0].controls, 0);
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace glint::nodes
