#include "capture/blobs/blob_bench.h"

#include <gtest/gtest.h>

namespace glint::blobs {
namespace {

BlobBenchRow Row(const char* method, const char* cache, double us, int markers = 60) {
  BlobBenchRow r;
  r.width = 640;
  r.height = 480;
  r.markers = markers;
  r.method = method;
  r.cache = cache;
  r.time_us = us;
  return r;
}

TEST(BlobBenchTargets, RatiosComeFromTheSameConditionAndTheFastestOpenCvPipeline) {
  std::vector<BlobBenchRow> rows = {Row("read_floor", "warm", 3.0),
                                    Row("glint", "warm", 12.0),
                                    Row("cv_contours", "warm", 50.0),
                                    Row("cv_components", "warm", 40.0),
                                    Row("read_floor", "cold", 10.0),
                                    Row("glint", "cold", 12.0),
                                    Row("cv_contours", "cold", 80.0),
                                    Row("cv_simpleblob", "cold", 300.0),
                                    Row("glint", "warm", 1.0, 20)};  // another marker count: ignored
  for (BlobBenchRow& r : rows) r.ratio_to_floor = r.time_us / (r.cache == std::string("warm") ? 3.0 : 10.0);
  const std::vector<BlobBenchTarget> t = EvaluateBlobTargets(rows, 60);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].cache, "warm");
  EXPECT_DOUBLE_EQ(t[0].floor_us, 3.0);
  EXPECT_DOUBLE_EQ(t[0].ratio_to_floor, 4.0);
  EXPECT_FALSE(t[0].floor_met);
  EXPECT_EQ(t[0].best_opencv, "cv_components");
  EXPECT_DOUBLE_EQ(t[0].speedup, 40.0 / 12.0);
  EXPECT_FALSE(t[0].opencv_met);
  EXPECT_EQ(t[1].cache, "cold");
  EXPECT_DOUBLE_EQ(t[1].ratio_to_floor, 1.2);
  EXPECT_TRUE(t[1].floor_met);  // cold: <= 1.25x
  EXPECT_EQ(t[1].best_opencv, "cv_contours");
  EXPECT_TRUE(t[1].opencv_met);  // 80 / 12 > 4
  // 1.3x the floor meets the warm target (2x), not the cold one (1.25x).
  rows[1].time_us = 3.9;
  rows[1].ratio_to_floor = 1.3;
  rows[5].time_us = 13.0;
  rows[5].ratio_to_floor = 1.3;
  const std::vector<BlobBenchTarget> u = EvaluateBlobTargets(rows, 60);
  EXPECT_TRUE(u[0].floor_met);
  EXPECT_FALSE(u[1].floor_met);
}

}  // namespace
}  // namespace glint::blobs
