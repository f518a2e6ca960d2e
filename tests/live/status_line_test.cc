#include <string>

#include <gtest/gtest.h>

#include "live/live_pipeline.h"

namespace glint::live {
namespace {

// Every line of the end-of-run summary is whole, even with counts of many digits (the sets line was
// once cut at 200 characters, losing its end and its newline).
TEST(RunSummary, LinesAreWholeWithLargeCounts) {
  LiveStats s;
  LiveCameraStats c;
  c.name = "a_long_camera_name";
  c.frames = 123456789012;
  c.source_dropped = 123456789;
  c.queue_dropped = 123456789;
  c.wrong_size = 123456789;
  s.cameras = {c, c};
  s.frames_output = 123456789012;
  s.sets_dropped = 123456789012;
  s.frames_skipped = 123456789012;
  s.grouper.complete_sets = 123456789012;
  s.grouper.late = 123456789012;
  s.grouper.missing = 123456789012;
  s.grouper.before_first = 123456789012;
  s.grouper.after_last = 987654321098;
  const std::string text = FormatRunSummary(s);
  EXPECT_NE(text.find("987654321098 after its last\n  latency (ms)"), std::string::npos) << text;
  EXPECT_NE(text.find("123456789012 frames"), std::string::npos) << text;
}

}  // namespace
}  // namespace glint::live
