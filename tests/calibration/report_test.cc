#include "calibration/report.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "capture/synthetic/rig_layouts.h"
#include "core/error.h"

namespace glint::calibration {
namespace {

CalibrationReport SomeReport() {
  CalibrationReport rep;
  synthetic::RingLayoutOptions ring;
  rep.rig = synthetic::MakeRingRig(ring);
  for (const auto& cam : rep.rig.cameras) {
    CameraStats st;
    st.name = cam.name;
    st.samples = 100;
    st.rms_px = 0.2;
    st.focal_sigma_px = 12.5;
    st.grid = CoverageGrid(8, 6, cam.intrinsics.width, cam.intrinsics.height);
    st.grid.Add(10, 10);
    rep.cameras.push_back(st);
  }
  rep.rms_px = 0.2;
  rep.has_wand = true;
  rep.wand_samples = 10;
  rep.wand_error_std_mm = 0.1;
  rep.focal_weak = true;
  return rep;
}

TEST(Report, JsonHoldsPerCameraFigures) {
  const auto doc = nlohmann::json::parse(ReportJson(SomeReport()));
  ASSERT_EQ(doc["cameras"].size(), 4u);
  EXPECT_EQ(doc["cameras"][0]["samples"], 100);
  EXPECT_NEAR(doc["cameras"][0]["coverage"].get<double>(), 1.0 / 48.0, 1e-12);
  EXPECT_NEAR(doc["wand"]["length_error_std_mm"].get<double>(), 0.1, 1e-12);
  EXPECT_EQ(doc["cameras"][0]["focal_px"].get<double>(), 1100.0);
  EXPECT_EQ(doc["cameras"][0]["focal_sd_px"].get<double>(), 12.5);
  EXPECT_TRUE(doc["focal_weak"].get<bool>());
}

TEST(Report, PngIsWritten) {
  const std::string path = (std::filesystem::temp_directory_path() / "glint_report_test.png").string();
  WriteReportPng(path, SomeReport());
  EXPECT_GT(std::filesystem::file_size(path), 1000u);
  std::filesystem::remove(path);
  EXPECT_THROW(WriteReportPng("/nonexistent/dir/report.png", SomeReport()), Error);
}

}  // namespace
}  // namespace glint::calibration
