#pragma once
// The calibration report a user reads: per camera reprojection RMS, sample count and image coverage,
// the wand length error (mean, std, mm) and the camera positions; as JSON and as a PNG picture of the
// rig from above and from the side (cameras drawn as frusta, coloured and labelled by their error).

#include <string>
#include <vector>

#include "calibration/wand.h"
#include "core/rig.h"

namespace glint::calibration {

struct CalibrationReport {
  Rig rig;
  std::vector<CameraStats> cameras;  // per rig camera (same order)
  double rms_px = 0.0;
  bool has_wand = false;
  double wand_error_mean_mm = 0.0, wand_error_std_mm = 0.0;
  int wand_samples = 0;
  std::vector<Eigen::Vector3d> points;  // sample positions to draw (world, metres), may be empty
  bool focal_weak = false;              // WandResult::focal_weak
};

CalibrationReport MakeReport(const WandResult& result);

// JSON text of the report (units: px, mm, m as named in the keys).
std::string ReportJson(const CalibrationReport& report);
void WriteReportJson(const std::string& path, const CalibrationReport& report);

// A 1200x600 PNG: top view (x, y) on the left, side view (x, z) on the right. Throws glint::Error if
// the file cannot be written.
void WriteReportPng(const std::string& path, const CalibrationReport& report);

}  // namespace glint::calibration
