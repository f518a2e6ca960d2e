// glint studio: the browser UI (studio/): serves the web app and its WebSocket API, runs the rig's
// cameras through the live pipeline or replays a recording, until Ctrl-C.

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "core/recording.h"
#include "nodes/node_source.h"
#include "studio/studio.h"
#include "studio/web_server.h"

namespace glint::apps {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnStudioInterrupt(int) { g_stop = true; }

struct StudioArgs {
  std::string rig, recording, record_to, bind = "127.0.0.1", web, refined_rig, samples;
  std::vector<std::string> streams;
  int port = 8080;
  double speed = 1.0;
  bool no_loop = false;
};

// The rig file the studio will run on (its --rig, else the recording's rig.json, as studio::Studio
// chooses), read as glint live reads it: bad camera fields are refused at start naming the file.
// Nothing to check in setup mode, where the page writes the rig.
void CheckStudioRig(const studio::StudioOptions& o) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!o.rig_path.empty() && fs::exists(o.rig_path, ec)) {
    ReadRigForUse(o.rig_path);
  } else if (!o.recording.empty() && fs::is_regular_file(fs::path(o.recording) / kRecordingRigFile, ec)) {
    ReadRigForUse((fs::path(o.recording) / kRecordingRigFile).string());
  }
}

void RunStudio(const StudioArgs& a) {
  if (!a.refined_rig.empty()) CheckOutputFile("--refined-rig", a.refined_rig);  // at start, as glint live does
  if (!a.record_to.empty()) CheckOutputFolder("--record-to", a.record_to);
  studio::StudioOptions o;
  o.rig_path = a.rig;
  o.recording = a.recording;
  o.record_root = a.record_to;
  o.refined_rig_path = a.refined_rig;
  o.wand_samples_path = a.samples;
  o.streams = a.streams;
  o.server.bind = a.bind;
  o.server.port = a.port;
  o.server.web_root = a.web.empty() ? studio::DefaultWebRoot() : a.web;
  if (a.bind != "127.0.0.1") o.server.token = studio::RandomToken();
  o.speed = a.speed;
  o.loop = !a.no_loop;
  // Node cameras have no image here: their nodes send pictures for the tiles (docs/nodes.md).
  nodes::NodeConnectionOptions node_pictures;
  node_pictures.picture_rate = std::min(o.viewer.pictures.rate_hz, nodes::kMaxPictureRate);
  node_pictures.picture_width = o.viewer.pictures.tile_width;
  // Takes, thresholds and masks reach the node cameras through the hub (docs/nodes.md).
  o.nodes = std::make_shared<nodes::NodeHub>();
  nodes::RegisterNodeBackend(node_pictures, o.nodes);
  g_stop = false;
  const auto old_int = std::signal(SIGINT, OnStudioInterrupt);
  const auto old_term = std::signal(SIGTERM, OnStudioInterrupt);
  for (bool again = true; again;) {
    CheckStudioRig(o);
    auto s = std::make_unique<studio::Studio>(o);
    std::printf("glint studio: open %s\n", s->Url().c_str());
    std::fflush(stdout);
    again = s->Run(g_stop);  // true: the page wrote the rig (setup mode): start again on it
    if (const auto saved = s->SavedWandPath()) o.wand_samples_path = *saved;  // a calibration's own samples now
    o.server.port = s->port();                                                // the page reconnects to the same address
  }
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  std::printf("glint studio: stopped\n");
}

}  // namespace

void AddStudioCommand(CLI::App& app) {
  auto args = std::make_shared<StudioArgs>();
  CLI::App* cmd =
      app.add_subcommand("studio", "Browser UI: watch the cameras, blobs and 3D markers live; review a recording");
  cmd->add_option("--rig",
                  args->rig,
                  "Rig file (cameras with a \"source\"); thresholds and the page's calibration are saved here (with "
                  "--recording it may not exist yet: written at the first save; alone, a new file: the page makes it)");
  cmd->add_option(
      "--recording", args->recording, "Recording folder: replayed live (looped) and reviewed frame by frame");
  cmd->add_option(
      "--refined-rig",
      args->refined_rig,
      "Where the page's 'save refined rig' writes the rig with the re-estimated pose of a camera that moved "
      "(default: beside the rig file, NAME.refined.json)");
  cmd->add_option("--samples",
                  args->samples,
                  "Trajectory file (.trc, .c3d, .csv) drawn in the volume layer as where the wand was seen (default: "
                  "the rig's RIG.wand.trc, written by glint calibrate wand and the page's calibration)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--record-to", args->record_to, "Folder for takes recorded from the page (DIR/take001, ...)");
  cmd->add_option("--stream",
                  args->streams,
                  "Send every live frame there too, as glint live does (udp://, osc://, vrpn://, natnet://); listed in "
                  "the page");
  cmd->add_option("--port", args->port, "TCP port (0: any free port)")->capture_default_str();
  cmd->add_option("--bind",
                  args->bind,
                  "Address to listen on; any other than 127.0.0.1 requires a random token (printed in the URL)")
      ->capture_default_str();
  cmd->add_option("--speed", args->speed, "Replay speed of --recording, (0, 16] (1: its own frame rate)")
      ->capture_default_str();
  cmd->add_flag("--no-loop", args->no_loop, "Replay --recording once");
  cmd->add_option("--web", args->web, "Folder of the built web app (default: the build's studio/web)");
  cmd->footer(
      "Prints the URL to open. The page shows a tile per camera (live picture, blobs, fps, drops, threshold),\n"
      "the markers in 3D by provenance, latency per stage, a calibration wizard (wand take with live coverage,\n"
      "calibration, floor, save), and with --recording a scrubber over its frames.\n"
      "Example: glint studio --recording take1 --port 8080   (then open http://127.0.0.1:8080/)");
  cmd->callback([args] { RunStudio(*args); });
}

}  // namespace glint::apps
