#include "calibration/report.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace glint::calibration {
namespace {

// Finite numbers only: the report never carries NaN.
double Finite(double v) { return std::isfinite(v) ? v : 0.0; }

// Green below 0.3 px, yellow at 0.6, red from 1 px.
cv::Scalar ErrorColour(double rms) {
  const double a = std::clamp((rms - 0.3) / 0.7, 0.0, 1.0);
  return cv::Scalar(40, 220 * (1.0 - a) + 30, 60 + 195 * a);  // BGR
}

struct View {
  cv::Rect area;
  int u, v;            // world axes drawn horizontally and vertically (0 x, 1 y, 2 z)
  double scale = 1.0;  // pixels per metre
  Eigen::Vector2d centre;
  cv::Point Map(const Eigen::Vector3d& p) const {
    const double x = (p[u] - centre.x()) * scale + area.x + area.width / 2.0;
    const double y = -(p[v] - centre.y()) * scale + area.y + area.height / 2.0;
    return cv::Point(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
  }
};

// A camera's label: its text and the camera's centre in the picture.
struct Label {
  std::string text;
  cv::Point anchor;
};

constexpr int kLabelFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kLabelScale = 0.45;
constexpr int kLabelGap = 6;  // px between a camera and its label, and between two labels

// The label's box on the side of the camera away from the view's middle (so that it reads outward,
// off the frustum), moved inside the view.
cv::Rect OutwardBox(const cv::Point& anchor, const cv::Size& text, const cv::Rect& area) {
  const cv::Point middle(area.x + area.width / 2, area.y + area.height / 2);
  const int x = anchor.x >= middle.x ? anchor.x + kLabelGap : anchor.x - kLabelGap - text.width;
  const int y = anchor.y > middle.y ? anchor.y + kLabelGap : anchor.y - kLabelGap - text.height;
  const int right = area.x + area.width - text.width - 2;
  const int bottom = area.y + area.height - text.height - 2;
  return cv::Rect(std::clamp(x, area.x + 2, std::max(area.x + 2, right)),
                  std::clamp(y, area.y + 2, std::max(area.y + 2, bottom)),
                  text.width,
                  text.height);
}

bool Overlaps(const cv::Rect& box, const std::vector<cv::Rect>& taken) {
  const cv::Rect padded(box.x - kLabelGap / 2, box.y - kLabelGap / 2, box.width + kLabelGap, box.height + kLabelGap);
  return std::any_of(taken.begin(), taken.end(), [&](const cv::Rect& t) { return (padded & t).area() > 0; });
}

// Draws the labels inside `area`, each outward of its camera, stepping a label down (then up) past
// the ones already placed when they would overlap, as cameras stacked in one view do.
void DrawLabels(cv::Mat& img, const std::vector<Label>& labels, const cv::Rect& area) {
  std::vector<cv::Rect> taken;
  for (const Label& label : labels) {
    int baseline = 0;
    const cv::Size text = cv::getTextSize(label.text, kLabelFont, kLabelScale, 1, &baseline);
    const cv::Size box_size(text.width, text.height + baseline);
    const cv::Rect first = OutwardBox(label.anchor, box_size, area);
    cv::Rect box = first;
    const int step = box_size.height + kLabelGap;
    for (int k = 1; Overlaps(box, taken) && k <= 2 * area.height / step; ++k) {
      const int dy = (k + 1) / 2 * step * (k % 2 == 1 ? 1 : -1);  // down, up, further down, ...
      box = first + cv::Point(0, dy);
      if (box.y < area.y + 2 || box.br().y > area.br().y - 2) box = first;
    }
    taken.push_back(box);
    cv::putText(img,
                label.text,
                cv::Point(box.x, box.y + text.height),
                kLabelFont,
                kLabelScale,
                cv::Scalar(40, 40, 40),
                1,
                cv::LINE_AA);
  }
}

}  // namespace

CalibrationReport MakeReport(const WandResult& r) {
  CalibrationReport rep;
  rep.rig = r.rig;
  rep.cameras = r.cameras;
  rep.rms_px = r.rms_px;
  rep.has_wand = r.wand_samples > 0;
  rep.wand_error_mean_mm = r.wand_error_mean_mm;
  rep.wand_error_std_mm = r.wand_error_std_mm;
  rep.wand_samples = r.wand_samples;
  rep.points = r.points;
  rep.focal_weak = r.focal_weak;
  return rep;
}

std::string ReportJson(const CalibrationReport& rep) {
  nlohmann::json doc;
  doc["format"] = "glint-calibration-report";
  doc["version"] = 1;
  doc["rms_px"] = Finite(rep.rms_px);
  doc["focal_weak"] = rep.focal_weak;
  if (rep.has_wand)
    doc["wand"] = {{"samples", rep.wand_samples},
                   {"length_error_mean_mm", Finite(rep.wand_error_mean_mm)},
                   {"length_error_std_mm", Finite(rep.wand_error_std_mm)}};
  nlohmann::json cams = nlohmann::json::array();
  for (int c = 0; c < rep.rig.NumCameras(); ++c) {
    const Camera& cam = rep.rig.cameras[c];
    const Eigen::Vector3d centre = cam.CentreInWorld();
    nlohmann::json j = {{"name", cam.name},
                        {"position_m", {Finite(centre.x()), Finite(centre.y()), Finite(centre.z())}}};
    if (c < static_cast<int>(rep.cameras.size())) {
      const CameraStats& st = rep.cameras[c];
      j["samples"] = st.samples;
      j["rejected"] = st.rejected;
      j["rms_px"] = Finite(st.rms_px);
      j["focal_px"] = Finite(cam.intrinsics.fx);
      j["focal_sd_px"] = Finite(st.focal_sigma_px);  // 0: held, or no covariance
      j["coverage"] = Finite(st.grid.Coverage());
      j["grid"] = {{"cols", st.grid.cols}, {"rows", st.grid.rows}, {"counts", st.grid.counts}};
    }
    cams.push_back(j);
  }
  doc["cameras"] = cams;
  return doc.dump(2) + "\n";
}

void WriteReportJson(const std::string& path, const CalibrationReport& rep) {
  std::ofstream out(path);
  if (!out) throw Error(path + ": cannot write the calibration report");
  out << ReportJson(rep);
  if (!out) throw Error(path + ": write failed");
}

void WriteReportPng(const std::string& path, const CalibrationReport& rep) {
  cv::Mat img(600, 1200, CV_8UC3, cv::Scalar(250, 250, 250));
  std::vector<Eigen::Vector3d> all = rep.points;
  for (const auto& cam : rep.rig.cameras) all.push_back(cam.CentreInWorld());
  View views[2];
  views[0].area = cv::Rect(0, 40, 600, 520);
  views[0].u = 0;
  views[0].v = 1;
  views[1].area = cv::Rect(600, 40, 600, 520);
  views[1].u = 0;
  views[1].v = 2;
  for (View& view : views) {
    Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
    for (const auto& p : all) {
      lo = lo.cwiseMin(Eigen::Vector2d(p[view.u], p[view.v]));
      hi = hi.cwiseMax(Eigen::Vector2d(p[view.u], p[view.v]));
    }
    if (all.empty()) lo = hi = Eigen::Vector2d::Zero();
    view.centre = 0.5 * (lo + hi);
    const double span = std::max({hi.x() - lo.x(), hi.y() - lo.y(), 0.1});
    view.scale = 0.8 * std::min(view.area.width, view.area.height) / span;
    cv::rectangle(img, view.area, cv::Scalar(200, 200, 200), 1);
    for (const auto& p : rep.points) cv::circle(img, view.Map(p), 1, cv::Scalar(180, 150, 120), cv::FILLED);
    std::vector<Label> labels;
    for (int c = 0; c < rep.rig.NumCameras(); ++c) {
      const Camera& cam = rep.rig.cameras[c];
      const double rms = c < static_cast<int>(rep.cameras.size()) ? rep.cameras[c].rms_px : 0.0;
      const cv::Scalar colour = ErrorColour(rms);
      // Frustum: the centre and the four image corners at 0.4 m depth.
      const Pose world_from_cam = cam.cam_from_world.Inverse();
      const CameraIntrinsics& in = cam.intrinsics;
      std::vector<cv::Point> corners;
      const double depth = 0.4;
      for (const auto& px : {Eigen::Vector2d(0, 0),
                             Eigen::Vector2d(in.width, 0),
                             Eigen::Vector2d(in.width, in.height),
                             Eigen::Vector2d(0, in.height)}) {
        const Eigen::Vector3d ray((px.x() - in.cx) / in.fx, (px.y() - in.cy) / in.fy, 1.0);
        corners.push_back(view.Map(world_from_cam * (depth * ray)));
      }
      const cv::Point o = view.Map(cam.CentreInWorld());
      for (size_t k = 0; k < 4; ++k) {
        cv::line(img, o, corners[k], colour, 2, cv::LINE_AA);
        cv::line(img, corners[k], corners[(k + 1) % 4], colour, 2, cv::LINE_AA);
      }
      char label[96];
      std::snprintf(label, sizeof(label), "%s %.2fpx", cam.name.c_str(), rms);
      labels.push_back({label, o});
    }
    DrawLabels(img, labels, view.area);
  }
  cv::putText(img,
              "top (x right, y up)",
              cv::Point(10, 30),
              cv::FONT_HERSHEY_SIMPLEX,
              0.6,
              cv::Scalar(0, 0, 0),
              1,
              cv::LINE_AA);
  cv::putText(img,
              "side (x right, z up)",
              cv::Point(610, 30),
              cv::FONT_HERSHEY_SIMPLEX,
              0.6,
              cv::Scalar(0, 0, 0),
              1,
              cv::LINE_AA);
  char footer[160];
  if (rep.has_wand)
    std::snprintf(footer,
                  sizeof(footer),
                  "RMS %.3f px   wand length error %.2f +- %.2f mm (%d samples)",
                  rep.rms_px,
                  rep.wand_error_mean_mm,
                  rep.wand_error_std_mm,
                  rep.wand_samples);
  else
    std::snprintf(footer, sizeof(footer), "RMS %.3f px", rep.rms_px);
  cv::putText(img, footer, cv::Point(10, 585), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw Error(path + ": cannot write the report image (expected a writable .png path)");
}

}  // namespace glint::calibration
