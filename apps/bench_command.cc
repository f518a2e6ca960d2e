// glint bench: measured speed and accuracy, each benchmark a subcommand of its own.

#include <CLI/CLI.hpp>

#include "apps/commands.h"

namespace glint::apps {

void AddBenchCommand(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "Benchmarks: speed and accuracy measured side by side");
  bench->require_subcommand(1);
  AddBenchBlobsCommand(*bench);
  AddBenchFillCommand(*bench);
  AddBenchReconstructCommand(*bench);
  AddBenchPiazzaCommand(*bench);
  AddBenchCalibrateCommand(*bench);
  AddBenchLiveCommand(*bench);
  AddBenchStreamsCommand(*bench);
  AddBenchNodesCommand(*bench);
}

}  // namespace glint::apps
