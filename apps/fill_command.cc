// glint fill: fill the gaps of a trajectory file (C3D, TRC, CSV) with one of predict/'s methods.

#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "core/error.h"
#include "core/options.h"
#include "core/trc.h"
#include "predict/fill_limits.h"
#include "predict/method.h"
#include "predict/offline.h"

namespace glint::apps {
namespace {

struct FillArgs {
  bool list = false;
  std::string method = "offline";
  std::string in, out;
  bool no_limits = false;         // keep every fill (issue 19: fills that do not invent)
  double max_edge = -1.0;         // s; < 0: the method's default (predict/fill_limits.h)
  double max_unsupported = -1.0;  // s; < 0: the method's default
};

void ListMethods() {
  std::printf("Gap-filling methods (glint fill --method NAME):\n");
  for (const predict::MethodInfo& m : predict::AllMethods())
    std::printf("  %-14s %-8s id %-3d %s\n",
                m.name,
                m.causal ? "causal" : "offline",
                static_cast<int>(m.method),
                m.description);
  std::printf("  %-14s          same as %s (the best causal method)\n",
              "causal",
              predict::FindMethod(predict::kBestCausal)->name);
  std::printf("  %-14s          same as %s (the best offline method; the default)\n",
              "offline",
              predict::FindMethod(predict::kBestOffline)->name);
  std::printf(
      "Causal methods use only the past of a missing marker (and the current frame of the others) and mark\n"
      "samples 'predicted'; offline ones use both sides of a gap and mark them 'filled'. In C3D output the\n"
      "provenance and method id of every non-measured sample are in POINT:GLINT_PROVENANCE (see core/c3d.h).\n");
}

void RunFill(const FillArgs& a) {
  if (a.list) {
    ListMethods();
    return;
  }
  if (a.in.empty() || a.out.empty()) throw Error("glint fill: give IN and OUT files (or --list)");
  const predict::MethodInfo* method = predict::FindMethod(a.method);
  if (!method) throw Error("--method \"" + a.method + "\": unknown method; glint fill --list names them");
  const Trajectories input = ReadTrajectories(a.in);
  if (method->causal && !(input.Rate() > 0.0))
    throw Error(a.in + ": the frame rate is unknown; the causal method \"" + std::string(method->name) + "\" needs it");
  Trajectories output = predict::FillWithMethod(method->method, input);
  predict::FillLimitsOptions limits = predict::DefaultFillLimits(method->method);
  limits.enabled = !a.no_limits;
  if (a.max_edge >= 0.0) limits.max_edge = a.max_edge;
  if (a.max_unsupported >= 0.0) limits.max_unsupported = a.max_unsupported;
  CheckOptions(limits, "glint fill");
  predict::FillLimitCounts cut;
  if (input.Rate() > 0.0) cut = predict::ApplyFillLimits(limits, method->causal, input, &output);
  WriteTrajectories(a.out, output);
  const int64_t filled = output.Count(Provenance::kPredicted) + output.Count(Provenance::kFilled) -
                         input.Count(Provenance::kPredicted) - input.Count(Provenance::kFilled);
  std::printf("%s: %d markers, %d frames, %lld samples missing; %s filled %lld, %lld left missing -> %s\n",
              a.in.c_str(),
              input.NumMarkers(),
              input.NumFrames(),
              static_cast<long long>(input.Count(Provenance::kMissing)),
              method->name,
              static_cast<long long>(filled),
              static_cast<long long>(output.Count(Provenance::kMissing)),
              a.out.c_str());
  // What the method itself did not fill (a marker never measured, a causal method before a marker's
  // first sample) is left missing too, beside what the limits took back.
  const int64_t unfilled = output.Count(Provenance::kMissing) - cut.Total();
  if (limits.enabled && input.Count(Provenance::kMissing) > 0)
    std::printf(
        "%lld samples left missing: edge gaps longer than %g s (%lld), no support (%lld; gaps longer than "
        "%g s without %d rigid neighbours measured), not filled by the method (%lld: "
        "e.g. a marker never measured)\n",
        static_cast<long long>(output.Count(Provenance::kMissing)),
        limits.max_edge,
        static_cast<long long>(cut.edge),
        static_cast<long long>(cut.unsupported),
        limits.max_unsupported,
        limits.min_neighbours,
        static_cast<long long>(unfilled));
}

}  // namespace

void AddFillCommand(CLI::App& app) {
  auto args = std::make_shared<FillArgs>();
  CLI::App* cmd = app.add_subcommand("fill", "Fill the gaps of a trajectory file (.c3d, .trc, .csv)");
  cmd->add_flag("--list", args->list, "List the methods, say which are causal, and exit");
  cmd->add_option("-m,--method", args->method, "Method name, or 'causal' / 'offline' (see --list)")
      ->capture_default_str();
  cmd->add_option("in", args->in, "Input trajectory file");
  cmd->add_option("out", args->out, "Output trajectory file (format from the extension)");
  cmd->add_option(
         "--max-edge", args->max_edge, "Longest extrapolation (s) without rigid neighbours measured (default 0.1)")
      ->check(FiniteRange(0.0, 1e6));
  cmd->add_option("--max-unsupported",
                  args->max_unsupported,
                  "Longest interior gap (s) filled without rigid neighbours measured (default 0.25)")
      ->check(FiniteRange(0.0, 1e6));
  cmd->add_flag("--no-limits", args->no_limits, "Fill every sample, supported or not");
  cmd->footer(
      "A file with no gaps comes out equal. A marker missing from the first frame stays missing until it\n"
      "is first seen (causal methods) or is filled from after (offline methods).\n"
      "Fills that nothing supports stay missing and are counted: a sample is kept where 3 of the marker's\n"
      "rigid neighbours are measured (neighbour-based methods), else only within --max-edge of the last or\n"
      "first measurement of an edge gap (every gap, for causal methods) and in interior gaps up to\n"
      "--max-unsupported (docs/prediction.md).\n"
      "Example: glint fill --method rigid walk.c3d walk_filled.c3d");
  cmd->callback([args] { RunFill(*args); });
}

}  // namespace glint::apps
