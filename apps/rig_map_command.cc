// glint rig-map: where in the volume a rig can measure, and how well (reconstruct/volume_map.h): the
// number of cameras that see a marker and the expected 3D precision, over a grid, drawn as floor-plan
// slices at a few heights and a side slice, with the cameras; a summary on stdout.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "core/error.h"
#include "core/rig.h"
#include "core/trajectories.h"
#include "core/trc.h"
#include "geometry/statistics.h"
#include "reconstruct/volume_map.h"

namespace glint::apps {
namespace {

struct RigMapArgs {
  std::string rig;
  std::string out;
  double marker_mm = 14.0;
  double spacing = 0.1;
  double noise = 0.0;
  std::vector<double> bounds;
  std::vector<double> heights = {0.1, 1.0, 1.8};
  std::string samples;  // a trajectory file whose samples are drawn (the wand of a calibration take)
};

// A slice of the grid: its two in-plane axes (0 x, 1 y, 2 z) and the fixed index along the third.
struct Slice {
  int u_axis = 0, v_axis = 1, fixed_axis = 2, fixed_index = 0;
  std::string title;
};

constexpr int kCellPx = 8;         // figure pixels per grid cell at 0.1 m
constexpr double kLogLoMm = 0.01;  // precision colour scale, mm (log)
constexpr double kLogHiMm = 10.0;

int Count(const reconstruct::VolumeMap& m, int axis) { return axis == 0 ? m.nx : axis == 1 ? m.ny : m.nz; }

size_t CellIndex(const reconstruct::VolumeMap& m, const Slice& s, int u, int v) {
  int ijk[3];
  ijk[s.u_axis] = u;
  ijk[s.v_axis] = v;
  ijk[s.fixed_axis] = s.fixed_index;
  return m.Index(ijk[0], ijk[1], ijk[2]);
}

cv::Scalar PrecisionColour(double mm) {
  const double t = std::clamp(std::log(mm / kLogLoMm) / std::log(kLogHiMm / kLogLoMm), 0.0, 1.0);
  cv::Mat one(1, 1, CV_8UC1, cv::Scalar(255.0 * t));
  cv::Mat colour;
  cv::applyColorMap(one, colour, cv::COLORMAP_TURBO);
  const cv::Vec3b c = colour.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

// 0 and 1 camera: dark greys (no 3D there); 2 and more: viridis from dark blue (2) to yellow (most).
cv::Scalar CountColour(int cameras, int most) {
  if (cameras == 0) return cv::Scalar(20, 20, 20);
  if (cameras == 1) return cv::Scalar(80, 80, 80);
  const double t = most <= 2 ? 1.0 : static_cast<double>(cameras - 2) / (most - 2);
  cv::Mat one(1, 1, CV_8UC1, cv::Scalar(40.0 + 215.0 * t));
  cv::Mat colour;
  cv::applyColorMap(one, colour, cv::COLORMAP_VIRIDIS);
  const cv::Vec3b c = colour.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

// One panel: the slice's cells (camera count or precision), the cameras projected onto it.
cv::Mat DrawPanel(const reconstruct::VolumeMap& m,
                  const Rig& rig,
                  const Slice& s,
                  bool precision,
                  const std::vector<Eigen::Vector3d>& samples) {
  const int cell = std::max(2, static_cast<int>(std::lround(kCellPx * m.spacing / 0.1)));
  const int nu = Count(m, s.u_axis), nv = Count(m, s.v_axis);
  const int margin = 64;
  cv::Mat panel(nv * cell + 2 * margin, nu * cell + 2 * margin, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int v = 0; v < nv; ++v)
    for (int u = 0; u < nu; ++u) {
      const size_t i = CellIndex(m, s, u, v);
      const cv::Scalar colour = precision ? (m.rms_error_m[i] < 0 ? CountColour(std::min<int>(m.cameras[i], 1), 2)
                                                                  : PrecisionColour(1e3 * m.rms_error_m[i]))
                                          : CountColour(m.cameras[i], rig.NumCameras());
      const cv::Point corner(margin + u * cell, margin + (nv - 1 - v) * cell);  // v up
      cv::rectangle(panel, corner, corner + cv::Point(cell - 1, cell - 1), colour, cv::FILLED);
    }
  auto to_px = [&](const Eigen::Vector3d& p) {
    const double u = (p(s.u_axis) - m.origin(s.u_axis)) / m.spacing, v = (p(s.v_axis) - m.origin(s.v_axis)) / m.spacing;
    return cv::Point(margin + static_cast<int>(std::lround((u + 0.5) * cell)),
                     margin + static_cast<int>(std::lround((nv - 0.5 - v) * cell)));
  };
  // Samples seen from above (floor plans) or from the side, whatever their third coordinate.
  if (!precision)
    for (const Eigen::Vector3d& p : samples) cv::circle(panel, to_px(p), 1, cv::Scalar(255, 255, 255), cv::FILLED);
  for (const Camera& camera : rig.cameras) {
    const Eigen::Vector3d c = camera.CentreInWorld();
    const Eigen::Vector3d axis = camera.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ();
    const cv::Point at = to_px(c);
    cv::arrowedLine(panel, at, to_px(c + 0.6 * axis), cv::Scalar(0, 0, 200), 2, cv::LINE_AA, 0, 0.3);
    cv::circle(panel, at, 6, cv::Scalar(0, 0, 200), cv::FILLED, cv::LINE_AA);
    cv::putText(
        panel, camera.name, at + cv::Point(8, -8), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(panel,
              s.title + (precision ? ": RMS 3D error" : ": cameras that see a marker"),
              cv::Point(margin, 25),
              cv::FONT_HERSHEY_SIMPLEX,
              0.5,
              cv::Scalar(0, 0, 0),
              1,
              cv::LINE_AA);
  return panel;
}

// The legend row: the count colours and the precision colour scale with its ticks.
cv::Mat DrawLegend(int width, int most) {
  cv::Mat legend(70, width, CV_8UC3, cv::Scalar(255, 255, 255));
  int x = 40;
  for (int n = 0; n <= most; ++n) {
    cv::rectangle(legend, cv::Point(x, 15), cv::Point(x + 18, 33), CountColour(n, most), cv::FILLED);
    cv::putText(legend, std::to_string(n), cv::Point(x + 4, 50), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
    x += 24;
  }
  cv::putText(legend, "cameras", cv::Point(x + 4, 30), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
  const int bar_x = std::max(x + 110, width / 2), bar_w = std::max(100, width - bar_x - 80);
  for (int i = 0; i < bar_w; ++i) {
    const double mm = kLogLoMm * std::pow(kLogHiMm / kLogLoMm, static_cast<double>(i) / (bar_w - 1));
    cv::line(legend, cv::Point(bar_x + i, 15), cv::Point(bar_x + i, 33), PrecisionColour(mm));
  }
  for (double mm : {0.01, 0.1, 1.0, 10.0}) {
    const int at =
        bar_x + static_cast<int>(std::lround((bar_w - 1) * std::log(mm / kLogLoMm) / std::log(kLogHiMm / kLogLoMm)));
    char text[16];
    std::snprintf(text, sizeof text, "%g", mm);
    cv::putText(legend, text, cv::Point(at - 8, 50), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
  }
  cv::putText(legend, "mm RMS", cv::Point(bar_x + bar_w + 8, 30), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
  return legend;
}

std::vector<Slice> Slices(const reconstruct::VolumeMap& m, const std::vector<double>& heights) {
  std::vector<Slice> slices;
  for (double z : heights) {
    const int k = static_cast<int>(std::lround((z - m.origin.z()) / m.spacing));
    if (k < 0 || k >= m.nz) continue;
    char title[64];
    std::snprintf(title, sizeof title, "floor plan at z = %.2f m", m.origin.z() + k * m.spacing);
    slices.push_back({0, 1, 2, k, title});
  }
  const int mid = m.ny / 2;
  char title[64];
  std::snprintf(title, sizeof title, "side view (x, z) at y = %.2f m", m.origin.y() + mid * m.spacing);
  slices.push_back({0, 2, 1, mid, title});
  return slices;
}

void WriteMapFigure(const std::string& path,
                    const reconstruct::VolumeMap& m,
                    const Rig& rig,
                    const std::vector<double>& heights,
                    const std::vector<Eigen::Vector3d>& samples) {
  std::vector<cv::Mat> rows;
  int width = 0;
  for (const Slice& s : Slices(m, heights)) {
    cv::Mat row;
    cv::hconcat(DrawPanel(m, rig, s, false, samples), DrawPanel(m, rig, s, true, samples), row);
    width = std::max(width, row.cols);
    rows.push_back(row);
  }
  for (cv::Mat& row : rows)
    if (row.cols < width)
      cv::copyMakeBorder(row, row, 0, 0, 0, width - row.cols, cv::BORDER_CONSTANT, cv::Scalar::all(255));
  rows.push_back(DrawLegend(width, rig.NumCameras()));
  cv::Mat figure;
  cv::vconcat(rows, figure);
  if (!cv::imwrite(path, figure)) throw Error(path + ": cannot write the map (a .png path in a writable folder?)");
}

void PrintSummary(const reconstruct::VolumeMap& m, const Rig& rig) {
  size_t two = 0, three = 0;
  std::vector<double> mm;
  for (size_t i = 0; i < m.size(); ++i) {
    two += m.cameras[i] >= 2;
    three += m.cameras[i] >= 3;
    if (m.rms_error_m[i] >= 0) mm.push_back(1e3 * m.rms_error_m[i]);
  }
  std::printf("grid: %d x %d x %d points, %.3f m apart, from (%.2f, %.2f, %.2f) m\n",
              m.nx,
              m.ny,
              m.nz,
              m.spacing,
              m.origin.x(),
              m.origin.y(),
              m.origin.z());
  for (int c = 0; c < rig.NumCameras(); ++c)
    std::printf("  %-12s centroid noise %.3f px per axis\n", rig.cameras[c].name.c_str(), m.camera_noise_px[c]);
  std::printf("seen by >= 2 cameras: %.1f %% of the grid; by >= 3: %.1f %%\n",
              100.0 * two / m.size(),
              100.0 * three / m.size());
  if (mm.empty()) return;
  std::printf("expected RMS 3D error where triangulable: median %.3f mm, 90th percentile %.3f mm, worst %.3f mm\n",
              geometry::Quantile(mm, 0.5),
              geometry::Quantile(mm, 0.9),
              *std::max_element(mm.begin(), mm.end()));
}

// Every measured sample of a trajectory file (metres, the rig's world frame).
std::vector<Eigen::Vector3d> ReadSamples(const std::string& path) {
  std::vector<Eigen::Vector3d> samples;
  if (path.empty()) return samples;
  const Trajectories t = ReadTrajectories(path);
  for (int f = 0; f < t.NumFrames(); ++f)
    for (int k = 0; k < t.NumMarkers(); ++k) {
      const Sample& sample = t.At(f, k);
      if (sample.Valid() && sample.position.allFinite()) samples.push_back(sample.position);
    }
  std::printf("%zu samples of %s drawn (white dots on the camera-count panels)\n", samples.size(), path.c_str());
  return samples;
}

}  // namespace

void AddRigMapCommand(CLI::App& app) {
  auto args = std::make_shared<RigMapArgs>();
  CLI::App* cmd =
      app.add_subcommand("rig-map", "Map the volume: cameras that see a marker and the expected 3D precision");
  cmd->footer(
      "Centroid noise per camera: --noise, else the rig file's wand_noise_px (from glint calibrate wand), else its\n"
      "wand_rms_px / sqrt(2) (older rigs), else 0.1 px.\n"
      "Example: glint rig-map rig.json --out map.png");
  cmd->add_option("RIG", args->rig, "Rig file (rig.json)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Figure to write (PNG)")->required();
  cmd->add_option("--marker-size", args->marker_mm, "Marker diameter, mm")
      ->capture_default_str()
      ->check(FiniteRange(0.1, 1000));
  cmd->add_option("--spacing", args->spacing, "Grid spacing, m")->capture_default_str()->check(FiniteRange(0.005, 10));
  cmd->add_option("--noise", args->noise, "Centroid noise per axis for every camera, px (0: from the rig)")
      ->capture_default_str()
      ->check(FiniteRange(0, 100));
  cmd->add_option("--bounds", args->bounds, "Volume: min x, y, z, max x, y, z in m (default: the cameras' box)")
      ->expected(6)
      ->delimiter(',')
      ->check(FiniteRange(-1e4, 1e4));
  cmd->add_option("--heights", args->heights, "Heights of the floor-plan slices, m")
      ->delimiter(',')
      ->capture_default_str()
      ->check(FiniteRange(-1e4, 1e4));
  cmd->add_option(
         "--samples",
         args->samples,
         "Trajectory file (.c3d, .trc, .csv) whose samples to draw: e.g. a wand take through glint reconstruct")
      ->check(CLI::ExistingFile);
  cmd->callback([args] {
    CheckOutputFile("--out", args->out);
    const Rig rig = ReadRig(args->rig);
    const std::vector<Eigen::Vector3d> samples = ReadSamples(args->samples);
    reconstruct::VolumeMapOptions o;
    o.marker_diameter = args->marker_mm / 1000.0;
    o.spacing = args->spacing;
    o.noise_px = args->noise;
    for (size_t i = 0; i < args->bounds.size(); ++i) o.bounds(static_cast<int>(i)) = args->bounds[i];
    const reconstruct::VolumeMap map = reconstruct::ComputeVolumeMap(rig, o);
    PrintSummary(map, rig);
    WriteMapFigure(args->out, map, rig, args->heights, samples);
    std::printf("wrote %s\n", args->out.c_str());
  });
}

}  // namespace glint::apps
