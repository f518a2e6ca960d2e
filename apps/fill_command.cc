// glint fill: fill the gaps of a trajectory file (C3D, TRC, CSV) with one of predict/'s methods.

#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "core/error.h"
#include "core/trc.h"
#include "predict/method.h"
#include "predict/offline.h"

namespace glint::apps {
namespace {

struct FillArgs {
  bool list = false;
  std::string method = "offline";
  std::string in, out;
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
  const Trajectories output = predict::FillWithMethod(method->method, input);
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
  cmd->footer(
      "A file with no gaps comes out equal. A marker missing from the first frame stays missing until it\n"
      "is first seen (causal methods) or is filled from after (offline methods).\n"
      "Example: glint fill --method rigid walk.c3d walk_filled.c3d");
  cmd->callback([args] { RunFill(*args); });
}

}  // namespace glint::apps
