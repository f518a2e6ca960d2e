#include "live/stream_bench.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace glint::live {
namespace {

TEST(StreamBench, MeasuresEveryStreamBesideSendtoAndEveryOneDelivers) {
  StreamBenchOptions o;
  o.frames_per_round = 20;
  o.rounds = 1;
  const auto rows = RunStreamBench(o);
  ASSERT_EQ(rows.size(), 5u);
  const char* names[] = {"sendto", "udp", "osc", "vrpn", "natnet"};
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].protocol, names[i]);
    EXPECT_EQ(rows[i].frames, 20u);
    EXPECT_GT(rows[i].median_us, 0.0);
    EXPECT_GT(rows[i].received, 0u) << rows[i].protocol;
    EXPECT_GT(rows[i].bytes_per_frame, 0u) << rows[i].protocol;
  }
  EXPECT_EQ(rows[0].ratio_to_sendto, 1.0);
  // 2 bodies and 50 markers, one 88-byte Pos_Quat report each (fewer when the niced server thread,
  // behind on a loaded machine, dropped queued frames: counted as errors).
  EXPECT_LE(rows[3].bytes_per_frame, 52u * 88u + 20u);
  EXPECT_GT(rows[3].bytes_per_frame + rows[3].errors, 0u);
  o.rounds = 0;
  EXPECT_THROW(RunStreamBench(o), Error);
}

}  // namespace
}  // namespace glint::live
