#include "live/stream_osc.h"

#include <chrono>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lo/lo.h>

#include "live/osc_args.h"
#include "live/stream.h"
#include "live/stream_synthetic.h"

namespace glint::live {
namespace {

// One OSC message as a liblo server received it.
struct Received {
  std::string path;
  std::string types;
  std::vector<double> numbers;  // the i, h, f, d arguments in order
  std::vector<std::string> strings;
};

// A liblo server thread on a free UDP port that keeps every message it receives.
class OscReceiver {
 public:
  OscReceiver() {
    server_ = lo_server_thread_new(nullptr, nullptr);  // nullptr: any free port
    EXPECT_NE(server_, nullptr);
    lo_server_thread_add_method(server_, nullptr, nullptr, &OscReceiver::Handle, this);
    lo_server_thread_start(server_);
  }
  ~OscReceiver() { lo_server_thread_free(server_); }
  int port() const { return lo_server_thread_get_port(server_); }

  // Waits up to 2 s for at least `count` messages and returns what came.
  std::vector<Received> WaitFor(size_t count) {
    std::unique_lock<std::mutex> lock(mutex_);
    arrived_.wait_for(lock, std::chrono::seconds(2), [&] { return messages_.size() >= count; });
    return messages_;
  }

 private:
  static int Handle(const char* path, const char* types, lo_arg** argv, int argc, lo_message, void* self) {
    Received r;
    r.path = path;
    r.types = types;
    for (int i = 0; i < argc; ++i) {
      switch (types[i]) {
        case 'i':
          r.numbers.push_back(OscArgAs<int32_t>(argv, i));
          break;
        case 'h':
          r.numbers.push_back(static_cast<double>(OscArgAs<int64_t>(argv, i)));
          break;
        case 'f':
          r.numbers.push_back(OscArgAs<float>(argv, i));
          break;
        case 'd':
          r.numbers.push_back(OscArgAs<double>(argv, i));
          break;
        case 's':
          r.strings.push_back(OscArgString(argv, i));
          break;
        default:
          break;
      }
    }
    auto* receiver = static_cast<OscReceiver*>(self);
    {
      std::lock_guard<std::mutex> lock(receiver->mutex_);
      receiver->messages_.push_back(std::move(r));
    }
    receiver->arrived_.notify_all();
    return 0;
  }

  lo_server_thread server_ = nullptr;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::vector<Received> messages_;
};

LiveFrame MakeFrame(int markers, int bodies) {
  SyntheticLiveFrameOptions options;
  options.markers = markers;
  options.bodies = bodies;
  options.frame_index = 5000000000LL;  // beyond 32 bits
  return SyntheticLiveFrame(options, 3);
}

std::string Url(const OscReceiver& receiver, const std::string& query = "") {
  return "osc://127.0.0.1:" + std::to_string(receiver.port()) + query;
}

TEST(OscStream, LibloServerReceivesTheGlintAddressSpace) {
  OscReceiver receiver;
  auto stream = OpenLiveStream(Url(receiver));
  const LiveFrame frame = MakeFrame(50, 2);
  stream->Send(frame);
  const std::vector<Received> got = receiver.WaitFor(1 + 50 + 2);
  ASSERT_EQ(got.size(), 53u);
  EXPECT_EQ(stream->Stats().datagrams_sent, 1u);  // 50 markers: one bundle of about 3.3 kB

  EXPECT_EQ(got[0].path, "/glint/frame");
  EXPECT_EQ(got[0].types, "hdddiii");
  EXPECT_EQ(got[0].numbers[0], 5000000000.0);
  EXPECT_EQ(got[0].numbers[1], frame.timestamp);
  EXPECT_EQ(got[0].numbers[2], frame.capture_host_time);
  EXPECT_GT(got[0].numbers[3], 0.0);  // send host time
  EXPECT_EQ(got[0].numbers[4], 4);
  EXPECT_EQ(got[0].numbers[5], 50);
  EXPECT_EQ(got[0].numbers[6], 2);
  for (int i = 0; i < 50; ++i) {
    const Received& r = got[1 + i];
    const LiveMarker& m = frame.markers[i];
    ASSERT_EQ(r.path, "/glint/marker");
    ASSERT_EQ(r.types, "iffffii");
    EXPECT_EQ(r.numbers[0], m.id);
    EXPECT_EQ(r.numbers[1], static_cast<float>(m.position.x()));
    EXPECT_EQ(r.numbers[2], static_cast<float>(m.position.y()));
    EXPECT_EQ(r.numbers[3], static_cast<float>(m.position.z()));
    EXPECT_EQ(r.numbers[4], m.residual_m);
    EXPECT_EQ(r.numbers[5], m.cameras);
    EXPECT_EQ(r.numbers[6], m.predicted ? 1 : 0);
  }
  for (int i = 0; i < 2; ++i) {
    const Received& r = got[51 + i];
    const LiveRigidBody& b = frame.bodies[i];
    ASSERT_EQ(r.path, "/glint/rigid");
    ASSERT_EQ(r.types, "isfffffffifi");
    EXPECT_EQ(r.strings[0], b.name);
    EXPECT_EQ(r.numbers[0], b.id);
    EXPECT_EQ(r.numbers[1], static_cast<float>(b.world_from_body.translation.x()));
    EXPECT_EQ(r.numbers[4], static_cast<float>(b.world_from_body.rotation.x()));
    EXPECT_EQ(r.numbers[7], static_cast<float>(b.world_from_body.rotation.w()));
    EXPECT_EQ(r.numbers[8], b.tracked ? 1 : 0);
    EXPECT_EQ(r.numbers[9], b.rms_m);
    EXPECT_EQ(r.numbers[10], b.markers);
  }
}

TEST(OscStream, NatNetDialectSendsWhatNatNetBridgesSend) {
  OscReceiver receiver;
  auto stream = OpenLiveStream(Url(receiver, "?dialect=natnet"));
  const LiveFrame frame = MakeFrame(3, 1);
  stream->Send(frame);
  const std::vector<Received> got = receiver.WaitFor(1 + 3 + 3 + 1);
  ASSERT_EQ(got.size(), 8u);
  EXPECT_EQ(got[0].path, "/frame/start");
  EXPECT_EQ(got[0].numbers[0], static_cast<int32_t>(frame.frame_index));
  EXPECT_EQ(got[1].path, "/marker");
  EXPECT_EQ(got[1].types, "isfff");
  EXPECT_EQ(got[1].strings[0], "position");
  EXPECT_EQ(got[1].numbers[1], static_cast<float>(frame.markers[0].position.x()));
  EXPECT_EQ(got[4].path, "/rigidbody");
  EXPECT_EQ(got[4].types, "isi");
  EXPECT_EQ(got[4].strings[0], "tracked");
  EXPECT_EQ(got[5].types, "isfff");
  EXPECT_EQ(got[5].strings[0], "position");
  EXPECT_EQ(got[6].types, "isffff");
  EXPECT_EQ(got[6].strings[0], "quat");
  EXPECT_EQ(got[6].numbers[4], static_cast<float>(frame.bodies[0].world_from_body.rotation.w()));
  EXPECT_EQ(got[7].path, "/frame/end");
}

TEST(OscStream, LargeFramesSplitIntoBundlesThatEachFit) {
  const LiveFrame frame = MakeFrame(500, 3);
  DatagramBatch batch;
  const OscEncodeResult result = EncodeOscFrame(frame, OscDialect::kGlint, 1.0, 1400, &batch);
  EXPECT_EQ(result.bundles, batch.count());
  EXPECT_GT(batch.count(), 20u);  // 500 markers of 60 bytes each
  for (size_t i = 0; i < batch.count(); ++i) {
    EXPECT_LE(batch.size(i), 1400u);
    EXPECT_EQ(std::string(reinterpret_cast<const char*>(batch.data(i))), "#bundle");
  }
  // Every message arrives, in order.
  OscReceiver receiver;
  auto stream = OpenLiveStream(Url(receiver, "?mtu=1400"));
  stream->Send(frame);
  const std::vector<Received> got = receiver.WaitFor(1 + 500 + 3);
  ASSERT_EQ(got.size(), 504u);
  EXPECT_EQ(got[0].path, "/glint/frame");
  EXPECT_EQ(got[500].numbers[0], frame.markers[499].id);
  EXPECT_EQ(got[503].strings[0], frame.bodies[2].name);
}

TEST(OscStream, EmptyFramesAndNonFiniteValues) {
  OscReceiver receiver;
  auto stream = OpenLiveStream(Url(receiver));
  LiveFrame frame = MakeFrame(2, 1);
  frame.markers[0].position.z() = std::numeric_limits<double>::infinity();
  frame.bodies[0].world_from_body.rotation.x() = std::numeric_limits<double>::quiet_NaN();
  frame.bodies[0].tracked = true;
  stream->Send(LiveFrame{});
  stream->Send(frame);
  const std::vector<Received> got = receiver.WaitFor(1 + 1 + 1 + 1);
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(got[0].numbers[5], 0);  // no markers
  EXPECT_EQ(got[1].numbers[5], 1);  // the infinite marker is left out
  EXPECT_EQ(got[2].numbers[0], frame.markers[1].id);
  EXPECT_EQ(got[3].numbers[7], 1.0);  // identity pose, untracked
  EXPECT_EQ(got[3].numbers[8], 0);
  for (const Received& r : got) {
    for (double v : r.numbers) EXPECT_TRUE(std::isfinite(v)) << r.path;
  }
}

}  // namespace
}  // namespace glint::live
