// A small VRPN client built on VRPN's own client library (the third-party peer in ../shared/peers/vrpn):
// opens a vrpn_Tracker_Remote for every NAME@HOST:PORT given and prints every report it gets, one line
// each, at full precision, for tests/interop/vrpn_interop_test.py to compare with Glint's UDP stream:
//
//   connected NAME                                   (once its connection is up)
//   report NAME SENSOR SEC USEC X Y Z QX QY QZ QW    (position m, quaternion in VRPN's x y z w order)
//
// Usage: vrpn_test_client SECONDS NAME@HOST:PORT...   (runs for SECONDS, then exits 0)

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "vrpn_Connection.h"
#include "vrpn_Tracker.h"

namespace {

struct Tracker {
  std::string name;
  std::unique_ptr<vrpn_Tracker_Remote> remote;
  bool connected = false;
};

void VRPN_CALLBACK OnReport(void* data, const vrpn_TRACKERCB r) {
  const Tracker* t = static_cast<const Tracker*>(data);
  std::printf("report %s %d %ld %06ld %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
              t->name.c_str(),
              static_cast<int>(r.sensor),
              static_cast<long>(r.msg_time.tv_sec),
              static_cast<long>(r.msg_time.tv_usec),
              r.pos[0],
              r.pos[1],
              r.pos[2],
              r.quat[0],
              r.quat[1],
              r.quat[2],
              r.quat[3]);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s SECONDS NAME@HOST:PORT...\n", argv[0]);
    return 2;
  }
  const double seconds = std::atof(argv[1]);
  std::vector<std::unique_ptr<Tracker>> trackers;
  for (int i = 2; i < argc; ++i) {
    auto t = std::make_unique<Tracker>();
    const std::string device = argv[i];
    t->name = device.substr(0, device.find('@'));
    t->remote = std::make_unique<vrpn_Tracker_Remote>(device.c_str());
    t->remote->register_change_handler(t.get(), OnReport);
    trackers.push_back(std::move(t));
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    for (auto& t : trackers) {
      t->remote->mainloop();
      if (!t->connected && t->remote->connectionPtr() && t->remote->connectionPtr()->connected()) {
        t->connected = true;
        std::printf("connected %s\n", t->name.c_str());
      }
    }
    std::fflush(stdout);
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  return 0;
}
