#pragma once
// The glint subcommands. Each Add*Command registers one subcommand with its options on `app`; the
// callback parses nothing else, calls the libraries, and throws glint::Error for bad input, which
// main() prints and turns into exit code 1.

namespace CLI {
class App;
}

namespace glint::apps {

void AddInfoCommand(CLI::App& app);
void AddSynthCommand(CLI::App& app);
void AddDemoCommand(CLI::App& app);
void AddBenchCommand(CLI::App& app);
void AddDetectCommand(CLI::App& app);
void AddFillCommand(CLI::App& app);
void AddCamerasCommand(CLI::App& app);
void AddReconstructCommand(CLI::App& app);
void AddCalibrateCommand(CLI::App& app);
void AddLiveCommand(CLI::App& app);
void AddListenCommand(CLI::App& app);
void AddStudioCommand(CLI::App& app);
void AddImportPointsCommand(CLI::App& app);
void AddRigMapCommand(CLI::App& app);
void AddNodeCommand(CLI::App& app);

// Benchmarks, registered on the `bench` subcommand.
void AddBenchBlobsCommand(CLI::App& bench);
void AddBenchFillCommand(CLI::App& bench);
void AddBenchPiazzaCommand(CLI::App& bench);
void AddBenchReconstructCommand(CLI::App& bench);
void AddBenchCalibrateCommand(CLI::App& bench);
void AddBenchLiveCommand(CLI::App& bench);
void AddBenchStreamsCommand(CLI::App& bench);
void AddBenchNodesCommand(CLI::App& bench);

}  // namespace glint::apps
