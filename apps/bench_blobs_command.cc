// glint bench blobs: the blob detector against the memory-read floor and OpenCV's pipelines.

#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "capture/blobs/blob_bench.h"
#include "capture/blobs/run_scan.h"
#include "core/error.h"

namespace glint::apps {

void AddBenchBlobsCommand(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("blobs", "Blob detection speed and accuracy against the read floor and OpenCV");
  struct Args {
    bool json = false;
    bool quick = false;
    int reps = 60;
    uint64_t seed = 1;
    std::vector<std::string> sizes;
    std::vector<int> markers;
    std::string profile;
    bool avx2 = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_flag("--json", args->json, "print one JSON object instead of a table");
  cmd->add_flag("--quick", args->quick, "only 640x480 with 60 markers, fewer repetitions");
  cmd->add_option("--reps", args->reps, "timed repetitions per method and frame (median reported)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--seed", args->seed, "seed of the rendered frames");
  cmd->add_option("--size", args->sizes, "frame size WxH (repeatable; default 640x480, 1280x1024, 2048x1536)");
  cmd->add_option("--markers", args->markers, "markers per frame (repeatable; default 20, 60, 200)")
      ->check(CLI::Range(1, 100000));
  cmd->add_flag("--avx2",
                args->avx2,
                "the detector's AVX2 scan and an AVX2 floor where the CPU has AVX2, the SSE2 scan timed beside it");
  cmd->add_option("--profile",
                  args->profile,
                  "warm|cold: only the detector, --reps times on the first size and marker count (for a profiler)")
      ->check(CLI::IsMember({"warm", "cold"}));
  cmd->callback([args] {
    blobs::BlobBenchOptions o;
    o.repetitions = args->reps;
    o.seed = args->seed;
    o.allow_avx2 = args->avx2;
    if (args->quick) {
      o.sizes = {{640, 480}};
      o.marker_counts = {60};
      o.repetitions = std::min(o.repetitions, 20);
    }
    if (!args->sizes.empty()) o.sizes.clear();
    for (const std::string& size : args->sizes) {
      int w = 0, h = 0;
      char tail = 0;
      if (std::sscanf(size.c_str(), "%dx%d%c", &w, &h, &tail) != 2)
        throw Error("bench blobs: --size must be WxH, e.g. 1280x1024, is \"" + size + "\"");
      o.sizes.emplace_back(w, h);
    }
    if (!args->markers.empty()) o.marker_counts = args->markers;
    const std::string why = o.Check();
    if (!why.empty()) throw Error("bench blobs: " + why);
    if (!args->profile.empty()) {
      const size_t found = blobs::ProfileBlobDetector(o, args->profile == "cold");
      std::printf("%d detections of %dx%d, %d markers (%s): %zu blobs in the last\n",
                  o.repetitions,
                  o.sizes[0].first,
                  o.sizes[0].second,
                  o.marker_counts[0],
                  args->profile.c_str(),
                  found);
      return;
    }
    const auto rows =
        blobs::RunBlobBench(o, [](const std::string& msg) { std::fprintf(stderr, "bench blobs: %s\n", msg.c_str()); });
    if (args->json) {
      nlohmann::json out = nlohmann::json::object();
      out["benchmark"] = "blobs";
      out["threshold"] = o.threshold;
      out["repetitions"] = o.repetitions;
      out["simd"] = blobs::ScanPathName(blobs::ChooseScanPath(o.allow_avx2));
      nlohmann::json list = nlohmann::json::array();
      for (const auto& r : rows)
        list.push_back({{"width", r.width},
                        {"height", r.height},
                        {"markers", r.markers},
                        {"method", r.method},
                        {"cache", r.cache},
                        {"time_us", r.time_us},
                        {"ratio_to_floor", r.ratio_to_floor},
                        {"mean_error_px", r.mean_error},
                        {"median_error_px", r.median_error},
                        {"max_error_px", r.max_error},
                        {"recall", r.recall},
                        {"false_positives", r.false_positives}});
      out["rows"] = list;
      out["headline_cache"] = blobs::kHeadlineCache;
      nlohmann::json targets = nlohmann::json::array();
      for (const auto& t : blobs::EvaluateBlobTargets(rows))
        targets.push_back({{"width", t.width},
                           {"height", t.height},
                           {"markers", t.markers},
                           {"cache", t.cache},
                           {"headline", t.cache == blobs::kHeadlineCache},
                           {"glint_us", t.glint_us},
                           {"floor_us", t.floor_us},
                           {"ratio_to_floor", t.ratio_to_floor},
                           {"floor_met", t.floor_met},
                           {"best_opencv", t.best_opencv},
                           {"opencv_us", t.opencv_us},
                           {"speedup", t.speedup},
                           {"opencv_met", t.opencv_met}});
      out["targets"] = targets;
      std::cout << out.dump(2) << "\n";
      return;
    }
    std::printf("%-5s %-11s %7s %-14s %10s %8s %9s %9s %9s %7s %5s\n",
                "cache",
                "frame",
                "markers",
                "method",
                "time_us",
                "x_floor",
                "mean_px",
                "median_px",
                "max_px",
                "recall",
                "fp");
    for (const auto& r : rows) {
      const std::string frame = std::to_string(r.width) + "x" + std::to_string(r.height);
      if (r.method == "read_floor") {
        std::printf("%-5s %-11s %7d %-14s %10.1f %8.2f %9s %9s %9s %7s %5s\n",
                    r.cache.c_str(),
                    frame.c_str(),
                    r.markers,
                    r.method.c_str(),
                    r.time_us,
                    1.0,
                    "-",
                    "-",
                    "-",
                    "-",
                    "-");
        continue;
      }
      std::printf("%-5s %-11s %7d %-14s %10.1f %8.2f %9.4f %9.4f %9.4f %6.1f%% %5d\n",
                  r.cache.c_str(),
                  frame.c_str(),
                  r.markers,
                  r.method.c_str(),
                  r.time_us,
                  r.ratio_to_floor,
                  r.mean_error,
                  r.median_error,
                  r.max_error,
                  100.0 * r.recall,
                  r.false_positives);
    }
    const auto targets = blobs::EvaluateBlobTargets(rows);
    if (targets.empty()) return;
    std::printf(
        "\ntargets (60 markers): glint <= %.2fx the read floor cold and <= %.0fx warm (issue 20), >= %.0fx faster "
        "than the fastest OpenCV pipeline (issue 3).\nScan and floor: %s. Headline: the %s floor (a live frame "
        "arrives by DMA and is first read from memory; the warm floor sums a frame\nalready in the CPU caches, "
        "which no live frame is). Warm rows are shown beside it.\n",
        blobs::kColdFloorTarget,
        blobs::kWarmFloorTarget,
        blobs::kOpenCvTarget,
        blobs::ScanPathName(blobs::ChooseScanPath(o.allow_avx2)),
        blobs::kHeadlineCache);
    std::printf("%-11s %-5s %-8s %9s %9s %8s %-7s %-14s %9s %8s %-7s\n",
                "frame",
                "cache",
                "",
                "glint_us",
                "floor_us",
                "x_floor",
                "floor",
                "fastest_cv",
                "cv_us",
                "speedup",
                "cv");
    for (const auto& t : targets) {
      const std::string frame = std::to_string(t.width) + "x" + std::to_string(t.height);
      std::printf("%-11s %-5s %-8s %9.1f %9.1f %8.2f %-7s %-14s %9.1f %8.2f %-7s\n",
                  frame.c_str(),
                  t.cache.c_str(),
                  t.cache == blobs::kHeadlineCache ? "headline" : "",
                  t.glint_us,
                  t.floor_us,
                  t.ratio_to_floor,
                  t.floor_met ? "met" : "NOT met",
                  t.best_opencv.c_str(),
                  t.opencv_us,
                  t.speedup,
                  t.opencv_met ? "met" : "NOT met");
    }
  });
}

}  // namespace glint::apps
