// glint detect: bright blobs (marker centroids) in one image or in every frame of a recording folder.

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <future>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "capture/blobs/blob_detector.h"
#include "capture/blobs/detection_workers.h"
#include "capture/image_io.h"
#include "core/error.h"
#include "core/recording.h"

namespace glint::apps {
namespace {

struct DetectArgs {
  std::string input;
  bool json = false;
  bool csv = false;
  bool quiet = false;
  capture::BlobDetectorOptions options;
  std::vector<int> roi;
};

BlobList DetectImage(capture::BlobDetector& detector, const capture::GrayImage& image) {
  return image.bits == 8 ? detector.Detect(image.image8.View()) : detector.Detect(image.image16.View());
}

void PrintBlobs(const DetectArgs& a, const BlobList& list) {
  if (a.json) {
    nlohmann::json j;
    j["file"] = a.input;
    j["cap_hit"] = list.cap_hit;
    nlohmann::json arr = nlohmann::json::array();
    for (const Blob2D& b : list.blobs)
      arr.push_back(
          {{"x", b.x}, {"y", b.y}, {"area", b.area}, {"peak", b.peak}, {"roundness", b.roundness}, {"flags", b.flags}});
    j["blobs"] = arr;
    std::cout << j.dump(2) << "\n";
    return;
  }
  if (a.csv) {
    std::printf("x,y,area,peak,roundness,flags\n");
    for (const Blob2D& b : list.blobs)
      std::printf("%.4f,%.4f,%.0f,%.0f,%.3f,%u\n", b.x, b.y, b.area, b.peak, b.roundness, b.flags);
    return;
  }
  std::printf("%s: %zu blobs%s\n",
              a.input.c_str(),
              list.blobs.size(),
              list.cap_hit ? " (the blob cap was reached: the list is incomplete)" : "");
  std::printf("%10s %10s %7s %6s %6s  %s\n", "x", "y", "area", "peak", "round", "flags");
  for (const Blob2D& b : list.blobs) {
    std::string flags;
    if (b.flags & Blob2D::kSaturated) flags += " saturated";
    if (b.flags & Blob2D::kTouchesBorder) flags += " border";
    if (b.flags & Blob2D::kSplit) flags += " split";
    std::printf("%10.3f %10.3f %7.0f %6.0f %6.2f %s\n", b.x, b.y, b.area, b.peak, b.roundness, flags.c_str());
  }
}

// Every frame of every camera; blobs.csv written beside the images.
void DetectRecording(const DetectArgs& a) {
  const RecordingIndex index = ReadRecordingIndex(a.input);
  const int cams = static_cast<int>(index.cameras.size());
  // The frame indices any camera has, in order: a gap in the numbering is skipped, not walked.
  std::vector<int64_t> indices;
  for (const auto& c : index.cameras) {
    if (!c.video.empty())
      throw Error(c.video + ": video recordings are not read by glint detect yet; use an image sequence");
    indices.insert(indices.end(), c.frames.begin(), c.frames.end());
  }
  std::sort(indices.begin(), indices.end());
  indices.erase(std::unique(indices.begin(), indices.end()), indices.end());
  const int64_t frames = static_cast<int64_t>(indices.size());
  capture::DetectionWorkers workers(a.options, cams);
  const std::string out_path = (std::filesystem::path(a.input) / kRecordingBlobsFile).string();
  BlobsCsvWriter writer(out_path);
  std::vector<int64_t> blob_count(cams, 0), frame_count(cams, 0), cap_hits(cams, 0);
  std::vector<size_t> next(cams, 0);  // position in each camera's frame list
  for (int64_t k = 0; k < frames; ++k) {
    const int64_t f = indices[static_cast<size_t>(k)];
    // Read every camera's image of this frame in parallel (decoding dominates), then detect.
    std::vector<std::future<capture::GrayImage>> reads(cams);
    std::vector<bool> present(cams, false);
    for (int c = 0; c < cams; ++c) {
      const auto& cam = index.cameras[c];
      if (next[c] < cam.frames.size() && cam.frames[next[c]] == f) {
        present[c] = true;
        ++next[c];
        const std::string path = FrameImagePath(a.input, cam.name, f, cam.extension);
        reads[c] = std::async(std::launch::async, [path] { return capture::ReadGrayImage(path); });
      }
    }
    std::vector<capture::GrayImage> images(cams);
    bool all8 = true;
    for (int c = 0; c < cams; ++c)
      if (present[c]) {
        images[c] = reads[c].get();
        all8 = all8 && images[c].bits == 8;
      }
    std::vector<BlobList> lists(cams);
    if (all8) {
      std::vector<ImageView8> views(cams);
      for (int c = 0; c < cams; ++c)
        if (present[c]) views[c] = images[c].image8.View();
      lists = workers.Detect(views);
    } else {
      for (int c = 0; c < cams; ++c)
        if (present[c]) lists[c] = DetectImage(workers.Detector(c), images[c]);
    }
    for (int c = 0; c < cams; ++c) {
      if (!present[c]) continue;
      writer.Write(index.cameras[c].name, f, lists[c]);
      blob_count[c] += static_cast<int64_t>(lists[c].blobs.size());
      ++frame_count[c];
      cap_hits[c] += lists[c].cap_hit ? 1 : 0;
    }
    if (!a.quiet && (k % 50 == 49 || k + 1 == frames))
      std::fprintf(stderr,
                   "detecting: frame %lld/%lld (%d cameras)\n",
                   static_cast<long long>(k + 1),
                   static_cast<long long>(frames),
                   cams);
  }
  std::printf("%s: blobs of %lld frames x %d cameras written to %s\n",
              a.input.c_str(),
              static_cast<long long>(frames),
              cams,
              out_path.c_str());
  std::printf("%-12s %8s %12s %10s\n", "camera", "frames", "blobs/frame", "cap hits");
  for (int c = 0; c < cams; ++c)
    std::printf("%-12s %8lld %12.2f %10lld\n",
                index.cameras[c].name.c_str(),
                static_cast<long long>(frame_count[c]),
                frame_count[c] ? static_cast<double>(blob_count[c]) / frame_count[c] : 0.0,
                static_cast<long long>(cap_hits[c]));
}

void RunDetect(DetectArgs a) {
  if (!a.roi.empty()) {
    if (a.roi.size() != 4) throw Error("--roi: expected X,Y,WIDTH,HEIGHT (pixels)");
    a.options.roi_x = a.roi[0];
    a.options.roi_y = a.roi[1];
    a.options.roi_width = a.roi[2];
    a.options.roi_height = a.roi[3];
  }
  const std::string why = a.options.Check();
  if (!why.empty()) throw Error("detector options: " + why);
  std::error_code ec;
  if (std::filesystem::is_directory(a.input, ec)) return DetectRecording(a);
  if (!std::filesystem::exists(a.input, ec))  // before OpenCV's imread, which prints a warning of its own
    throw Error(a.input + ": no such file or folder (expected an image or a recording folder)");
  capture::BlobDetector detector(a.options);
  PrintBlobs(a, DetectImage(detector, capture::ReadGrayImage(a.input)));
}

}  // namespace

void AddDetectCommand(CLI::App& app) {
  auto a = std::make_shared<DetectArgs>();
  auto* cmd =
      app.add_subcommand("detect",
                         "Find the bright blobs (marker centroids) in an image, or in every frame of a recording "
                         "folder (written to DIR/blobs.csv)");
  cmd->add_option("input", a->input, "An image file (PNG, PGM, TIFF, ...) or a recording folder")->required();
  cmd->add_flag("--json", a->json, "For an image: one JSON object");
  cmd->add_flag("--csv", a->csv, "For an image: CSV rows x,y,area,peak,roundness,flags");
  cmd->add_option("--threshold", a->options.threshold, "Absolute threshold, pixel units")->capture_default_str();
  cmd->add_option(
         "--relative", a->options.relative_threshold, "Threshold above the local background instead (0: absolute)")
      ->capture_default_str();
  cmd->add_option("--bits", a->options.bit_depth, "Bit depth of 16-bit images (10, 12, 16)")->capture_default_str();
  cmd->add_option("--min-area", a->options.min_area, "Smallest blob, pixels")
      ->capture_default_str()
      ->check(FiniteRange(1, 1e9));
  cmd->add_option("--max-area", a->options.max_area, "Largest blob, pixels")
      ->capture_default_str()
      ->check(FiniteRange(1, 1e9));
  cmd->add_option("--min-roundness", a->options.min_roundness, "Minor/major axis ratio")
      ->capture_default_str()
      ->check(FiniteRange(0, 1));
  cmd->add_option("--max-blobs", a->options.max_blobs, "Cap per frame")->capture_default_str();
  cmd->add_option("--roi", a->roi, "Region of interest X,Y,WIDTH,HEIGHT")->delimiter(',');
  cmd->add_flag(
      "--no-split", [a](int64_t) { a->options.split_touching = false; }, "Do not split touching markers");
  cmd->add_flag("-q,--quiet", a->quiet, "No progress output");
  cmd->callback([a] { RunDetect(*a); });
}

}  // namespace glint::apps
