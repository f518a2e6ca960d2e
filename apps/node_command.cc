// glint node: a capture node (nodes/node_server.h, docs/nodes.md): runs the named cameras of a rig on
// this computer, detects their blobs and publishes them over ZeroMQ to the host that reconstructs.
// A camera whose rig source is itself of backend "node" (the host's view) is opened from its
// "local" object, so that host and nodes can share one rig file.

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "capture/camera_config.h"
#include "core/error.h"
#include "core/rig.h"
#include "nodes/node_server.h"

namespace glint::apps {
namespace {

struct NodeArgs {
  std::string rig;
  std::string cameras;
  nodes::NodeServerOptions server;
  double duration = 0.0;
  bool quiet = false;
};

std::atomic<bool> g_node_stop{false};
extern "C" void OnNodeInterrupt(int) { g_node_stop = true; }

// The source this node opens for rig camera `index`.
std::unique_ptr<capture::CameraSource> OpenNodeCamera(Rig rig, int index, const std::string& rig_path) {
  capture::CameraSourceConfig config = capture::ParseCameraSource(rig, index, rig_path);
  if (config.backend == capture::CameraSourceConfig::Backend::kNode) {
    if (config.node.local_source.empty())
      throw Error(rig_path + ": camera \"" + rig.cameras[index].name +
                  "\".source is a node's camera without a \"local\" object saying what this node opens");
    rig.cameras[index].extra["source"] = config.node.local_source;
    config =
        capture::ParseCameraSource(rig, index, rig_path + " (\"local\" of camera " + rig.cameras[index].name + ")");
  }
  if (config.backend == capture::CameraSourceConfig::Backend::kNode)
    throw Error(rig_path + ": camera \"" + rig.cameras[index].name + "\": a node cannot forward another node's camera");
  if (config.backend == capture::CameraSourceConfig::Backend::kPlayback) {
    // A relative folder is taken relative to the rig file (else to the working directory), as in glint live.
    const std::filesystem::path dir = std::filesystem::path(rig_path).parent_path();
    auto& folder = config.playback.folder;
    if (std::filesystem::path(folder).is_relative() && std::filesystem::exists(dir / folder))
      folder = (dir / folder).string();
  }
  return capture::OpenCameraSource(config);
}

void RunNode(const NodeArgs& a) {
  const Rig rig = ReadRig(a.rig);
  std::vector<std::string> names;
  std::vector<std::unique_ptr<capture::CameraSource>> sources;
  std::stringstream list(a.cameras);
  for (std::string name; std::getline(list, name, ',');) {
    if (name.empty()) continue;
    int index = -1;
    for (int c = 0; c < rig.NumCameras(); ++c)
      if (rig.cameras[c].name == name) index = c;
    if (index < 0) throw Error("--cameras: " + a.rig + " has no camera \"" + name + "\"");
    if (std::find(names.begin(), names.end(), name) != names.end())
      throw Error("--cameras: camera \"" + name + "\" is named twice");
    names.push_back(name);
    sources.push_back(OpenNodeCamera(rig, index, a.rig));
  }
  if (names.empty()) throw Error("--cameras: expected camera names, as cam3,cam4");
  nodes::NodeServer server(a.server, names, std::move(sources));
  std::fprintf(stderr,
               "glint node: %zu camera%s on %s%s%s\n",
               names.size(),
               names.size() == 1 ? "" : "s",
               server.endpoint().c_str(),
               a.server.host.empty() ? "" : (", host " + a.server.host).c_str(),
               a.server.token.empty() ? "" : ", token required");
  if (!a.server.record_folder.empty())
    std::fprintf(stderr, "glint node: recording to %s\n", a.server.record_folder.c_str());
  if (!a.server.record_root.empty())
    std::fprintf(stderr, "glint node: recording the hosts' takes into %s/TAKE\n", a.server.record_root.c_str());
  g_node_stop = false;
  const auto old_int = std::signal(SIGINT, OnNodeInterrupt);
  const auto old_term = std::signal(SIGTERM, OnNodeInterrupt);
  std::atomic<bool> stop{false};
  const double until = a.duration;
  server.Run(stop, [&](const nodes::NodeServerStats& s) {
    if (!a.quiet) std::fprintf(stderr, "%s\n", nodes::FormatNodeStatus(s).c_str());
    if (g_node_stop.load() || (until > 0.0 && s.elapsed >= until)) stop = true;
  });
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  std::printf("glint node: %s\n", nodes::FormatNodeStatus(server.Stats()).c_str());
}

}  // namespace

void AddNodeCommand(CLI::App& app) {
  auto args = std::make_shared<NodeArgs>();
  CLI::App* cmd =
      app.add_subcommand("node", "Capture node: run some of a rig's cameras here and send their blobs to the host");
  cmd->add_option("--rig", args->rig, "Rig file (the host's: a node camera's \"local\" source is opened)")->required();
  cmd->add_option("--cameras", args->cameras, "Comma-separated rig cameras this node runs, as cam3,cam4")->required();
  cmd->add_option("--listen", args->server.listen, "ZeroMQ endpoint to listen on, tcp://ADDR:PORT")
      ->capture_default_str();
  cmd->add_option("--host", args->server.host, "Serve only this host IPv4 address (default: any host with the token)");
  cmd->add_option("--token", args->server.token, "Serve only hosts whose rig source carries this \"token\"");
  cmd->add_option("--queue", args->server.queue, "Frames queued for sending before frames are dropped")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--hwm", args->server.high_water_mark, "Frames queued per host connection before dropping")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--threshold", args->server.detector.threshold, "Blob detection threshold (pixel value)")
      ->capture_default_str()
      ->check(FiniteRange(1, 65535));
  cmd->add_option("--record",
                  args->server.record_folder,
                  "Record the cameras' raw frames and blobs into this new folder (as glint live --record)");
  cmd->add_option("--record-to",
                  args->server.record_root,
                  "Record the takes the host asks for (glint live --record, the studio's record button) into "
                  "DIR/TAKE, as --record does");
  cmd->add_option("--ptp",
                  args->server.ptp.socket,
                  "ptp4l's management socket, asked for this computer's PTP state (empty: no PTP)")
      ->capture_default_str();
  cmd->add_option("--duration", args->duration, "Stop after this many seconds")->check(FiniteRange(0, 1e7));
  cmd->add_flag("-q,--quiet", args->quiet, "No status line on stderr");
  cmd->footer(
      "The cameras start when the first host subscribes. Once a second stderr shows per camera the frames\n"
      "detected, sent and dropped (queue or link full), the host connections, the foreign messages ignored and\n"
      "the clock offset the host estimated. Pictures go to hosts that ask for them (glint studio). With --record\n"
      "a disk that refuses (full, removed) stops the recording with one message; the blobs go on. With\n"
      "--record-to the host starts and stops takes (DIR/TAKE) and hears how many frames were recorded; its\n"
      "studio sets the cameras' device controls and detectors (threshold, mask) here. Where\n"
      "linuxptp's ptp4l answers at --ptp, the node's clock by PTP goes to the host with each status.\n"
      "Messages and transport: docs/nodes.md.\n"
      "Example: glint node --rig rig.json --cameras cam3,cam4 --listen tcp://10.0.0.5:7300 --host 10.0.0.1");
  cmd->callback([args] { RunNode(*args); });
}

}  // namespace glint::apps
