// glint bench fill: the gap-filling protocol of issue 6 on complete real recordings (predict/evaluation.h):
// gaps inserted at random markers and onsets with a fixed seed, filled by every method, compared with
// the truth. Prints a table, optionally writes PNG plots and prints one JSON object.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/plot.h"
#include "core/error.h"
#include "core/options.h"
#include "core/trc.h"
#include "predict/evaluation.h"
#include "predict/fill_uncertainty.h"

namespace glint::apps {
namespace {

struct BenchFillArgs {
  bool json = false;
  std::string data;                // folder holding mocap_120hz/ and mocap/
  std::vector<std::string> files;  // explicit files instead
  bool other = false;              // the complete files of mocap/ instead of the 120 Hz set
  bool per_file = false;           // also a table per file
  std::vector<std::string> methods;
  std::vector<double> lengths = {0.1, 0.25, 0.5, 1.0, 2.0};
  int trials = 25;
  int repeats = 3;
  double context = predict::GapProtocolOptions().context;  // s of data kept before (and after) a gap
  uint64_t seed = predict::GapProtocolOptions().seed;
  std::string plots;         // folder for PNG plots (empty: none)
  int limb = 0;              // > 0: also the whole-limb condition with this many markers
  bool uncertainty = false;  // also the fill uncertainty: coverage of the 95 % ellipsoid, fitted model
  std::string trials_out;    // CSV of every trial's mean error (empty: none)
};

// The complete files of mocap/ (data/README.md: no missing samples).
const char* const kOtherCompleteFiles[] = {"ktk_tennis_serve.c3d",
                                           "ezc3d_Qualisys.c3d",
                                           "c3dorg_sample13_Dance.c3d",
                                           "osim_subject01_walk1.trc",
                                           "osim_rajagopal_motion_capture_run.trc",
                                           "btk_SprintMotion.trc"};

struct Row {
  std::string method;
  bool causal = false;
  bool cluster = false;
  double length = 0.0;
  int limb = 0;                   // > 0: the whole-limb condition
  predict::ErrorSummary summary;  // pooled over the files
  std::vector<predict::ErrorSummary> per_file;
};

// The single-marker errors of one method pooled over every file and gap length, for --uncertainty.
struct Pooled {
  std::vector<double> errors, horizons_s, mahalanobis2, motion_m;
};

// The factor that puts 95 % of squared Mahalanobis distances `d2` inside: sqrt(95th percentile / χ²₃).
double NeededFactor(std::vector<double> d2) {
  const size_t q = static_cast<size_t>(0.95 * static_cast<double>(d2.size() - 1));
  std::nth_element(d2.begin(), d2.begin() + static_cast<long>(q), d2.end());
  return std::sqrt(d2[q] / predict::kChi2Dof3Quantile95);
}

// The fit behind predict::MotionFactor and the offline NeighbourGrowth of one method, from its
// samples per condition (1 marker, 3 markers, limb). d² without the factor (d² times factor²: the
// input carries no covariance and interior fills no deformation floor) of the single-marker samples
// with a SupportMotion, in kBins bins of equal count by motion: per bin the factor needed (95 % of
// the bin inside); the slope a of a least-squares line through log factor against log motion (mm),
// b so that exp(b) motion^a puts 95 % of them all inside, and its range over the bins (lo, hi).
// Then with that factor (clamped as MotionFactor clamps it): every condition's coverage and the
// factor its NeighbourGrowth must be multiplied by to reach 95 %. Printed to paste into
// fill_uncertainty.cc.
void PrintMotionFit(const predict::MethodInfo& method, const std::vector<Pooled>& conditions) {
  const uint8_t id = static_cast<uint8_t>(method.method);
  auto bare = [&](const Pooled& p, size_t i) {
    const double f = predict::MotionFactor(id, p.motion_m[i]);
    return p.mahalanobis2[i] * f * f;
  };
  std::vector<std::pair<double, double>> samples;  // motion m, d² without the factor
  const Pooled& single = conditions[0];
  for (size_t i = 0; i < single.motion_m.size(); ++i)
    if (single.motion_m[i] >= 0.0 && single.mahalanobis2[i] >= 0.0)
      samples.emplace_back(single.motion_m[i], bare(single, i));
  constexpr size_t kBins = 8;
  if (samples.size() < 20 * kBins) return;
  std::sort(samples.begin(), samples.end());
  std::vector<double> x, y;  // log motion mm, log factor needed, of the bins within MotionFactor's bounds
  std::printf("%-14s", method.name);
  for (size_t b = 0; b < kBins; ++b) {
    const size_t lo = samples.size() * b / kBins, hi = samples.size() * (b + 1) / kBins;
    std::vector<double> d2;
    for (size_t i = lo; i < hi; ++i) d2.push_back(samples[i].second);
    const double needed = NeededFactor(d2), mm = 1e3 * samples[(lo + hi) / 2].first;
    std::printf(" %.2g:x%.2f", mm, needed);
    if (needed < predict::kMotionFactorFloor || needed > predict::kMotionFactorCeiling) continue;
    x.push_back(std::log(std::max(1e-3, mm)));
    y.push_back(std::log(needed));
  }
  if (x.size() < 2) return;
  const double n = static_cast<double>(x.size());
  double mx = 0.0, my = 0.0, sxx = 0.0, sxy = 0.0;
  for (size_t b = 0; b < x.size(); ++b) mx += x[b] / n, my += y[b] / n;
  for (size_t b = 0; b < x.size(); ++b) sxx += (x[b] - mx) * (x[b] - mx), sxy += (x[b] - mx) * (y[b] - my);
  const double a = sxx > 0.0 ? sxy / sxx : 0.0;
  double c = my - a * mx, hi = 0.0;
  auto fitted = [&](double motion_m) {
    const double f = std::exp(c) * std::pow(std::max(1e-3, 1e3 * motion_m), a);
    return std::clamp(std::min(f, hi), predict::kMotionFactorFloor, predict::kMotionFactorCeiling);
  };
  auto single_coverage = [&] {
    std::vector<double> d2;
    for (const auto& [motion, bare_d2] : samples) d2.push_back(bare_d2 / (fitted(motion) * fitted(motion)));
    return predict::Coverage95(d2);
  };
  // b (with the top of the line's range over the bins, hi, moving along) by bisection: 95 % of the
  // single-marker samples inside.
  double step = 2.0;
  for (int it = 0; it < 40; ++it, step *= 0.5) {
    hi = std::exp(c + a * x.back());
    c += single_coverage() < 0.95 ? step : -step;
  }
  hi = std::exp(c + a * x.back());
  std::printf("\n%-14s fit: {%.3f, %.3f, %.3f} (a, b, hi);", "", a, c, hi);
  for (size_t k = 0; k < conditions.size(); ++k) {
    const Pooled& p = conditions[k];
    std::vector<double> d2;
    for (size_t i = 0; i < p.mahalanobis2.size(); ++i) {
      if (p.mahalanobis2[i] < 0.0) continue;
      const double f = p.motion_m[i] >= 0.0 ? fitted(p.motion_m[i]) : 1.0;
      d2.push_back(p.motion_m[i] >= 0.0 ? bare(p, i) / (f * f) : p.mahalanobis2[i]);
    }
    if (d2.size() < 20) continue;
    std::printf(" condition %zu: %.1f %%, growth x%.3f", k, 100.0 * predict::Coverage95(d2), NeededFactor(d2));
  }
  std::printf("\n");
}

// Per method: the coverage of the 95 % ellipsoid by the table in predict/fill_uncertainty.cc, and
// (for `fit`, the single-marker condition the tables are of) the table these errors give (horizon s:
// σ mm per axis from the 95th percentile; fill_uncertainty.h).
void PrintUncertainty(const char* condition,
                      bool fit,
                      const std::vector<predict::MethodInfo>& methods,
                      const std::vector<Pooled>& pooled) {
  std::printf("\nfill uncertainty, %s, every gap length pooled (predict/fill_uncertainty.h):\n", condition);
  std::printf(
      "%-14s %9s %9s |%s\n", "method", "samples", "coverage", fit ? " fitted: horizon s: sigma per axis mm" : "");
  for (size_t k = 0; k < methods.size(); ++k) {
    const Pooled& p = pooled[k];
    std::printf("%-14s %9zu %8.1f%% |", methods[k].name, p.errors.size(), 100.0 * predict::Coverage95(p.mahalanobis2));
    if (fit)
      for (const predict::FillErrorKnot& knot : predict::FitFillErrorModel(p.errors, p.horizons_s))
        std::printf(" %.3g:%.2f", knot.horizon_s, 1e3 * knot.sigma_m);
    std::printf("\n");
  }
}

std::string BaseName(const std::string& path) { return std::filesystem::path(path).filename().string(); }

// The pairs of channels that duplicate each other (predict::DuplicateChannels), as "A = B".
std::vector<std::string> DuplicatePairs(const Trajectories& data, double tolerance_m) {
  std::vector<std::string> pairs;
  const std::vector<std::vector<int>> duplicates = predict::DuplicateChannels(data, tolerance_m);
  for (int m = 0; m < data.NumMarkers(); ++m)
    for (int d : duplicates[m])
      if (d > m) pairs.push_back(data.Label(m) + " = " + data.Label(d));
  return pairs;
}

// One CSV line per trial: where the gap was, which markers, and the method's mean error over it.
void WriteTrials(std::ostream& out,
                 const std::string& file,
                 const Trajectories& data,
                 const char* condition,
                 double length,
                 const char* method,
                 const std::vector<predict::GapTrial>& trials,
                 const predict::GapErrors& errors) {
  for (size_t k = 0; k < trials.size() && k < errors.trial_mean.size(); ++k) {
    std::string labels;
    for (int m : trials[k].markers) labels += (labels.empty() ? "" : "+") + data.Label(m);
    char line[160];
    std::snprintf(line,
                  sizeof(line),
                  ",%s,%.2f,%s,%zu,%d,%.2f\n",
                  condition,
                  length,
                  method,
                  k,
                  trials[k].onset,
                  1e3 * errors.trial_mean[k]);
    out << file << "," << labels << line;
  }
}

void PrintRow(const predict::GapProtocolOptions& protocol,
              const std::string& method,
              const char* condition,
              double length,
              const predict::ErrorSummary& s) {
  std::printf("%-9s %6.2f %-14s %8.1f %8.1f %8.1f |",
              condition,
              length,
              method.c_str(),
              1e3 * s.mean,
              1e3 * s.median,
              1e3 * s.p95);
  for (size_t h = 0; h < s.horizon_mean.size(); ++h) {
    if (protocol.horizons[h] < length)
      std::printf(" %7.1f", 1e3 * s.horizon_mean[h]);
    else
      std::printf(" %7s", "-");
  }
  std::printf(" | %9.2f\n", s.us_per_sample);
  std::fflush(stdout);
}

void RunBenchFill(const BenchFillArgs& a) {
  std::vector<std::string> files = a.files;
  if (files.empty()) {
    std::string data = a.data;
    if (data.empty()) {
      const char* env = std::getenv("GLINT_DATA");
      data = env ? env : "../shared/data";  // beside the checkout (DESIGN.md), when run from it
    }
    if (a.other) {
      for (const char* name : kOtherCompleteFiles) files.push_back(data + "/mocap/" + name);
    } else {
      for (const char* name : {"85_02.c3d", "HDM_bd_05-01_01_120.c3d"}) files.push_back(data + "/mocap_120hz/" + name);
    }
  }
  std::vector<predict::MethodInfo> methods;
  if (a.methods.empty()) {
    methods = predict::AllMethods();
  } else {
    for (const std::string& name : a.methods) {
      const predict::MethodInfo* m = predict::FindMethod(name);
      if (!m) throw Error("--methods: unknown method \"" + name + "\" (glint fill --list names them)");
      methods.push_back(*m);
    }
  }
  std::vector<Trajectories> data;
  for (const std::string& f : files) {
    data.push_back(ReadTrajectories(f));
    if (!(data.back().Rate() > 0.0)) throw Error(f + ": frame rate unknown");
    if (predict::CompleteMarkers(data.back()).size() < 3) throw Error(f + ": fewer than 3 complete markers");
  }
  predict::GapProtocolOptions protocol;
  protocol.trials = a.trials;
  protocol.context = a.context;
  protocol.seed = a.seed;
  protocol.timing_repeats = a.repeats;
  CheckOptions(protocol, "glint bench fill");
  std::vector<std::vector<std::string>> duplicates;  // per file
  for (const Trajectories& d : data) duplicates.push_back(DuplicatePairs(d, protocol.duplicate_tolerance));

  std::vector<Row> rows;
  // Per condition (1 marker, 3 markers, limb), per method.
  std::vector<std::vector<Pooled>> for_uncertainty(3, std::vector<Pooled>(methods.size()));
  std::ofstream trials_out;
  if (!a.trials_out.empty()) {
    trials_out.open(a.trials_out);
    if (!trials_out) throw Error("--trials-out: cannot write " + a.trials_out);
    trials_out << "file,markers,condition,gap_s,method,trial,onset_frame,mean_mm\n";
  }
  if (!a.json) {
    std::printf("pooled over %zu file(s):", files.size());
    for (const std::string& f : files) std::printf(" %s", BaseName(f).c_str());
    for (size_t i = 0; i < files.size(); ++i) {
      if (duplicates[i].empty()) continue;
      std::printf(
          "\n%s: channels that duplicate each other (within %g m wherever both are measured), hidden "
          "together:",
          BaseName(files[i]).c_str(),
          protocol.duplicate_tolerance);
      for (const std::string& pair : duplicates[i]) std::printf(" %s;", pair.c_str());
    }
    std::printf("\n%-9s %-6s %-14s %8s %8s %8s |%s| %9s\n",
                "condition",
                "gap s",
                "method",
                "mean mm",
                "median",
                "p95",
                " error at 50/100/150/250/500 ms (mm)        ",
                "us/sample");
  }
  char limb_label[32];
  std::snprintf(limb_label, sizeof(limb_label), "limb %d", a.limb);
  for (int cluster = 0; cluster < (a.limb > 0 ? 3 : 2); ++cluster)
    for (double length : a.lengths) {
      // Same gaps for every method: trials per file drawn from one seed per (file, length, condition).
      std::vector<std::vector<predict::GapTrial>> trials;
      for (size_t i = 0; i < data.size(); ++i) {
        const uint64_t seed =
            protocol.seed + 1000 * i + static_cast<uint64_t>(std::llround(length * 100)) + 100000 * cluster;
        trials.push_back(cluster == 2 ? predict::MakeLimbTrials(protocol, data[i], length, a.limb, seed)
                                      : predict::MakeGapTrials(protocol, data[i], length, cluster != 0, seed));
      }
      for (size_t k = 0; k < methods.size(); ++k) {
        const predict::MethodInfo& m = methods[k];
        predict::GapErrors pooled;
        Row row{m.name, m.causal, cluster == 1, length, cluster == 2 ? a.limb : 0, {}, {}};
        for (size_t i = 0; i < data.size(); ++i) {
          predict::GapErrors one;
          predict::EvaluateGaps(protocol, m.method, data[i], trials[i], &one);
          row.per_file.push_back(predict::Summarise(one));
          if (trials_out.is_open())
            WriteTrials(trials_out,
                        BaseName(files[i]),
                        data[i],
                        cluster == 2 ? limb_label : (cluster ? "3 markers" : "1 marker"),
                        length,
                        m.name,
                        trials[i],
                        one);
          {
            Pooled& u = for_uncertainty[cluster][k];
            u.errors.insert(u.errors.end(), one.errors.begin(), one.errors.end());
            u.horizons_s.insert(u.horizons_s.end(), one.horizons_s.begin(), one.horizons_s.end());
            u.mahalanobis2.insert(u.mahalanobis2.end(), one.mahalanobis2.begin(), one.mahalanobis2.end());
            u.motion_m.insert(u.motion_m.end(), one.motion_m.begin(), one.motion_m.end());
          }
          pooled.errors.insert(pooled.errors.end(), one.errors.begin(), one.errors.end());
          pooled.horizon_sum.resize(one.horizon_sum.size(), 0.0);
          pooled.horizon_count.resize(one.horizon_count.size(), 0);
          for (size_t h = 0; h < one.horizon_sum.size(); ++h) {
            pooled.horizon_sum[h] += one.horizon_sum[h];
            pooled.horizon_count[h] += one.horizon_count[h];
          }
          pooled.seconds += one.seconds;
          pooled.missing_samples += one.missing_samples;
          pooled.unfilled += one.unfilled;
        }
        row.summary = predict::Summarise(pooled);
        const char* condition = cluster == 2 ? limb_label : (cluster ? "3 markers" : "1 marker");
        if (!a.json) PrintRow(protocol, m.name, condition, length, row.summary);
        rows.push_back(row);
      }
    }

  if (a.uncertainty && !a.json) {
    PrintUncertainty("1 marker", true, methods, for_uncertainty[0]);
    PrintUncertainty("3 markers", false, methods, for_uncertainty[1]);
    if (a.limb > 0) PrintUncertainty(limb_label, false, methods, for_uncertainty[2]);
    std::printf(
        "\nmotion factor (predict::MotionFactor) fitted on the 1-marker gaps; per bin of SupportMotion: motion mm: "
        "factor needed; then per condition (0: 1 marker, 1: 3 markers, 2: limb) the coverage with the fitted "
        "factor and the factor its NeighbourGrowth needs for 95 %%\n");
    for (size_t k = 0; k < methods.size(); ++k) {
      std::vector<Pooled> conditions;
      for (int cluster = 0; cluster < (a.limb > 0 ? 3 : 2); ++cluster)
        conditions.push_back(for_uncertainty[cluster][k]);
      PrintMotionFit(methods[k], conditions);
    }
  }

  if (a.per_file && !a.json) {
    for (int cluster = 0; cluster < 2; ++cluster) {
      std::printf("\nmean error (mm) per file, %s; columns: gap length (s)\n", cluster ? "3 markers" : "1 marker");
      for (size_t i = 0; i < files.size(); ++i) {
        std::printf("%s (%.4g Hz, %d frames, %zu complete markers)\n",
                    BaseName(files[i]).c_str(),
                    data[i].Rate(),
                    data[i].NumFrames(),
                    predict::CompleteMarkers(data[i]).size());
        std::printf("  %-14s", "method");
        for (double l : a.lengths) std::printf(" %7.2f", l);
        std::printf("\n");
        for (const predict::MethodInfo& m : methods) {
          std::printf("  %-14s", m.name);
          for (double l : a.lengths)
            for (const Row& r : rows)
              if (r.method == m.name && r.cluster == (cluster != 0) && r.limb == 0 && r.length == l) {
                if (r.per_file[i].samples > 0)
                  std::printf(" %7.1f", 1e3 * r.per_file[i].mean);
                else
                  std::printf(" %7s", "-");
              }
          std::printf("\n");
        }
      }
    }
  }

  if (!a.plots.empty()) {
    std::filesystem::create_directories(a.plots);
    std::vector<double> horizons_ms;
    for (double h : protocol.horizons) horizons_ms.push_back(1e3 * h);
    for (int cluster = 0; cluster < 2; ++cluster) {
      Panel by_length{
          std::string("mean error vs gap length, ") + (cluster ? "marker + 2 rigid neighbours" : "single marker"),
          "gap length (s)",
          "mean error (mm)",
          true,
          {}};
      char title[128];
      std::snprintf(title,
                    sizeof(title),
                    "mean error vs horizon (gaps of %g s), %s",
                    a.lengths.back(),
                    cluster ? "3 markers" : "1 marker");
      Panel by_horizon{title, "horizon after the gap onset (ms)", "mean error (mm)", true, {}};
      for (size_t k = 0; k < methods.size(); ++k) {
        Curve cl{methods[k].name,
                 {},
                 {},
                 static_cast<int>(k),
                 methods[k].causal ? Curve::Style::kSolid : Curve::Style::kDashed,
                 true,
                 2};
        Curve ch = cl;
        for (const Row& r : rows) {
          if (r.cluster != (cluster != 0) || r.limb != 0 || r.method != methods[k].name) continue;
          cl.x.push_back(r.length);
          cl.y.push_back(1e3 * r.summary.mean);
          if (r.length == a.lengths.back())
            for (size_t h = 0; h < protocol.horizons.size(); ++h)
              if (protocol.horizons[h] < r.length) {
                ch.x.push_back(horizons_ms[h]);
                ch.y.push_back(1e3 * r.summary.horizon_mean[h]);
              }
        }
        by_length.curves.push_back(cl);
        by_horizon.curves.push_back(ch);
      }
      const std::string tag = cluster ? "cluster3" : "single";
      WriteFigure(a.plots + "/fill_error_vs_gap_" + tag + ".png", {by_length});
      WriteFigure(a.plots + "/fill_error_vs_horizon_" + tag + ".png", {by_horizon});
    }
    if (!a.json) std::printf("plots written to %s\n", a.plots.c_str());
  }

  if (a.json) {
    nlohmann::json j;
    j["files"] = files;
    j["trials"] = protocol.trials;
    j["seed"] = protocol.seed;
    j["history_s"] = protocol.history;
    j["context_s"] = protocol.context;
    j["horizons_s"] = protocol.horizons;
    j["timing_repeats"] = protocol.timing_repeats;
    j["duplicate_tolerance_m"] = protocol.duplicate_tolerance;
    nlohmann::json dup = nlohmann::json::object();
    for (size_t i = 0; i < files.size(); ++i) dup[BaseName(files[i])] = duplicates[i];
    j["duplicates"] = dup;  // per file, "A = B": hidden together (predict::DuplicateChannels)
    auto summary_json = [](const predict::ErrorSummary& s) {
      std::vector<double> h_mm;
      for (double h : s.horizon_mean) h_mm.push_back(1e3 * h);
      return nlohmann::json{{"mean_mm", 1e3 * s.mean},
                            {"median_mm", 1e3 * s.median},
                            {"p95_mm", 1e3 * s.p95},
                            {"horizon_mean_mm", h_mm},
                            {"us_per_missing_marker_frame", s.us_per_sample},
                            {"samples", s.samples},
                            {"unfilled", s.unfilled}};
    };
    nlohmann::json results = nlohmann::json::array();
    for (const Row& r : rows) {
      nlohmann::json o = summary_json(r.summary);
      o["method"] = r.method;
      o["causal"] = r.causal;
      o["condition"] = r.limb > 0 ? "limb" : (r.cluster ? "cluster3" : "single");
      o["gap_s"] = r.length;
      if (a.per_file) {
        nlohmann::json per = nlohmann::json::object();
        for (size_t i = 0; i < files.size(); ++i) per[BaseName(files[i])] = summary_json(r.per_file[i]);
        o["per_file"] = per;
      }
      results.push_back(o);
    }
    j["results"] = results;
    std::cout << j.dump(2) << "\n";
  }
}

}  // namespace

void AddBenchFillCommand(CLI::App& bench) {
  auto args = std::make_shared<BenchFillArgs>();
  CLI::App* cmd =
      bench.add_subcommand("fill", "Gap filling on complete real recordings: error per method and gap length");
  cmd->add_flag("--json", args->json, "Print one JSON object instead of the table");
  cmd->add_option(
      "--data",
      args->data,
      "Data folder holding mocap_120hz/ (default: $GLINT_DATA, else ../shared/data from the current folder)");
  cmd->add_option("--file", args->files, "Complete trajectory file(s) to use instead of the 120 Hz set");
  cmd->add_flag(
      "--other", args->other, "Use the other complete files of mocap/ (tennis, Qualisys, Dance, walk, run, sprint)");
  cmd->add_flag("--per-file", args->per_file, "Also print the mean error per file (and per file in --json)");
  cmd->add_option("--repeats", args->repeats, "Fill each trial this many times and time the fastest")
      ->capture_default_str();
  cmd->add_option("--methods", args->methods, "Methods to run (default: all)")->delimiter(',');
  cmd->add_option("--lengths", args->lengths, "Gap lengths, s")->delimiter(',')->capture_default_str();
  cmd->add_option("--trials", args->trials, "Gaps per file, gap length and condition")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the gap positions")->capture_default_str();
  cmd->add_option("--context",
                  args->context,
                  "s of the recording kept before a gap (and after it, offline); a live system has the whole take "
                  "so far")
      ->capture_default_str();
  cmd->add_option(
         "--limb", args->limb, "Also hide a whole limb: this many markers grown along the constraint matrix (e.g. 6)")
      ->check(CLI::Range(0, 64));
  cmd->add_flag("--uncertainty",
                args->uncertainty,
                "Also the fill uncertainty: coverage of the 95 % ellipsoid per method and the error model fitted to "
                "the errors (predict/fill_uncertainty.h)");
  cmd->add_option("--trials-out",
                  args->trials_out,
                  "Write every trial (file, markers, condition, gap, method, onset frame, mean error mm) to this CSV");
  cmd->add_option("--plots", args->plots, "Folder to write PNG plots to (error vs gap length, vs horizon)");
  cmd->footer(
      "Protocol: a gap at a random complete marker and onset (at least 2 s of history before it), alone or with\n"
      "the marker's two most rigid neighbours; Euclidean error over the gap frames; runtime per missing marker\n"
      "per frame (causal: the Push calls of the gap frames; offline: the whole fill call), best of --repeats.\n"
      "A channel that duplicates a hidden marker (same position within 1e-6 m wherever both are measured)\n"
      "is hidden with it; the duplicates found are printed.\n"
      "Examples: glint bench fill --plots docs/figures    glint bench fill --other --per-file");
  cmd->callback([args] { RunBenchFill(*args); });
}

}  // namespace glint::apps
