// glint bench nodes: capture nodes and the host over loopback TCP in one process, against local
// cameras of the same run (nodes/node_bench.h): bytes per frame, added latency, clock error against
// the injected offsets, frames lost; and the same with 32 nodes (the host side of a large rig). With
// --serve it is one node of the bench (a process in a namespace of its own), with --remote the host
// of such nodes (tests/nodes/nodes_veth_bench.py makes the namespaces and veth pairs).

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/flag_checks.h"
#include "core/error.h"
#include "nodes/node_bench.h"

namespace glint::apps {
namespace {

nlohmann::json QuantilesJson(const nodes::NodeBenchQuantiles& q) {
  return {{"count", q.count}, {"p50_ms", 1e3 * q.p50}, {"p99_ms", 1e3 * q.p99}, {"max_ms", 1e3 * q.max}};
}

nlohmann::json ResultJson(const nodes::NodeBenchOptions& o, const nodes::NodeBenchResult& r) {
  return {{"nodes", r.nodes},
          {"cameras_per_node", o.cameras_per_node},
          {"local_cameras", r.local_cameras},
          {"rate_hz", o.rate_hz},
          {"blobs", o.blobs},
          {"seconds", o.seconds},
          {"bytes_per_frame_per_camera", r.frame_bytes},
          {"latency_local", QuantilesJson(r.local)},
          {"latency_node", QuantilesJson(r.node)},
          {"added_p50_ms", 1e3 * (r.node.p50 - r.local.p50)},
          {"added_p99_ms", 1e3 * (r.node.p99 - r.local.p99)},
          {"clock_error_after_settle", QuantilesJson(r.clock)},
          {"frames_produced", r.produced},
          {"frames_received", r.received},
          {"frames_lost", r.produced - r.received},
          {"host_cpu_us_per_frame", 1e6 * r.host_cpu_per_frame},
          {"host_cpu_us_per_set", 1e6 * r.host_cpu_per_frame * r.node_cameras},
          {"clock_source",
           r.clock_source == 2   ? "PTP disciplined"
           : r.clock_source == 1 ? "PTP measured"
                                 : "round trips"},
          {"clock_agrees", r.clock_agrees},
          {"reported_offset_error_us", 1e6 * r.reported_offset_error},
          {"round_trip_offset_error_us", 1e6 * r.round_trip_offset_error}};
}

void PrintResult(const char* title, const nodes::NodeBenchOptions& o, const nodes::NodeBenchResult& r) {
  std::printf("%s: %d nodes x %d cameras + %d local cameras, %.0f Hz, %d blobs, %.1f s\n",
              title,
              r.nodes,
              o.cameras_per_node,
              r.local_cameras,
              o.rate_hz,
              o.blobs,
              o.seconds);
  std::printf("  bytes per frame per camera: %zu (one ZeroMQ frame)\n", r.frame_bytes);
  std::printf(
      "  latency (capture to the host's read), p50 / p99 / max ms: local %.3f / %.3f / %.3f, nodes %.3f / "
      "%.3f / %.3f; added by the nodes p50 %.3f ms, p99 %.3f ms\n",
      1e3 * r.local.p50,
      1e3 * r.local.p99,
      1e3 * r.local.max,
      1e3 * r.node.p50,
      1e3 * r.node.p99,
      1e3 * r.node.max,
      1e3 * (r.node.p50 - r.local.p50),
      1e3 * (r.node.p99 - r.local.p99));
  std::printf(
      "  clock error against the injected offsets after %.1f s: p50 %.1f us, p99 %.1f us, max %.1f us (%lld "
      "frames)\n",
      o.settle,
      1e6 * r.clock.p50,
      1e6 * r.clock.p99,
      1e6 * r.clock.max,
      static_cast<long long>(r.clock.count));
  std::printf(
      "  frames: %lld produced by the node cameras, %lld received, %lld lost; host CPU %.1f us per frame "
      "(%.1f us per set of %d)\n",
      static_cast<long long>(r.produced),
      static_cast<long long>(r.received),
      static_cast<long long>(r.produced - r.received),
      1e6 * r.host_cpu_per_frame,
      1e6 * r.host_cpu_per_frame * r.node_cameras,
      r.node_cameras);
}

std::atomic<bool> g_bench_node_stop{false};
extern "C" void OnBenchNodeSignal(int) { g_bench_node_stop = true; }

// --remote tcp://A:P@OFFSET,...: each node's endpoint and its clock's offset (s) against the host's.
std::vector<nodes::NodeBenchRemote> ParseRemote(const std::string& list) {
  std::vector<nodes::NodeBenchRemote> out;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ',');) {
    const size_t at = item.rfind('@');
    nodes::NodeBenchRemote r;
    r.endpoint = item.substr(0, at);
    try {
      size_t used = 0;
      if (at == std::string::npos) throw std::invalid_argument("no @");
      r.clock_offset = std::stod(item.substr(at + 1), &used);
      if (used != item.size() - at - 1) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      throw Error("--remote \"" + item + "\": expected tcp://ADDR:PORT@OFFSET_SECONDS");
    }
    out.push_back(r);
  }
  if (out.empty()) throw Error("--remote: expected tcp://ADDR:PORT@OFFSET_SECONDS,...");
  return out;
}

}  // namespace

void AddBenchNodesCommand(CLI::App& bench) {
  auto* cmd = bench.add_subcommand(
      "nodes", "Capture nodes over loopback TCP against local cameras: bytes, added latency, clock error, losses");
  struct Args {
    bool json = false;
    bool no_large = false;
    int large_nodes = 32;
    double large_seconds = 3.0;
    nodes::NodeBenchOptions options;
    std::string serve, remote, ptp;
    int node = 0;
  };
  auto args = std::make_shared<Args>();
  cmd->add_flag("--json", args->json, "print one JSON object instead of a table");
  cmd->add_option("--nodes", args->options.nodes, "nodes of the first run")->capture_default_str();
  cmd->add_option("--cameras", args->options.cameras_per_node, "cameras per node")->capture_default_str();
  cmd->add_option("--rate", args->options.rate_hz, "frames per second per camera")
      ->check(FiniteRange(1, 1000))
      ->capture_default_str();
  cmd->add_option("--blobs", args->options.blobs, "blobs per frame")->capture_default_str();
  cmd->add_option("--duration", args->options.seconds, "seconds of the first run")
      ->check(FiniteRange(2, 600))
      ->capture_default_str();
  cmd->add_option("--large-nodes", args->large_nodes, "nodes of the second run (the host side of a large rig)")
      ->capture_default_str();
  cmd->add_flag("--no-large", args->no_large, "skip the second run");
  cmd->add_option("--serve", args->serve, "be one node of the bench at this endpoint (tcp://ADDR:PORT), until SIGTERM");
  cmd->add_option("--ptp", args->ptp, "with --serve: ptp4l's management socket (the node's clock by PTP)");
  cmd->add_option("--node", args->node, "with --serve: the node's index (its cameras are n<node>c<j>)")
      ->check(CLI::Range(0, 63));
  cmd->add_option("--remote",
                  args->remote,
                  "the host of nodes in other processes: tcp://ADDR:PORT@CLOCK_OFFSET_S,... (node k = item k)");
  cmd->callback([args] {
    if (!args->serve.empty()) {
      nodes::NodeBenchNodeOptions no;
      no.listen = args->serve;
      no.node = args->node;
      no.cameras = args->options.cameras_per_node;
      no.rate_hz = args->options.rate_hz;
      no.blobs = args->options.blobs;
      no.seconds = args->options.seconds;
      no.ptp.socket = args->ptp;
      g_bench_node_stop = false;
      std::signal(SIGTERM, OnBenchNodeSignal);
      std::signal(SIGINT, OnBenchNodeSignal);
      const int64_t produced = nodes::RunNodeBenchNode(no, g_bench_node_stop);
      std::printf("node %d: %lld frames produced\n", no.node, static_cast<long long>(produced));
      return;
    }
    if (!args->remote.empty()) {
      args->options.remote = ParseRemote(args->remote);
      args->no_large = true;
    }
    nodes::NodeBenchOptions first = args->options;
    first.settle = std::min(first.settle, first.seconds - 1.0);
    first.warm_up = std::min(first.warm_up, 0.5 * first.seconds);
    const nodes::NodeBenchResult r = nodes::RunNodeBench(first);
    nodes::NodeBenchOptions large = first;
    large.nodes = args->large_nodes;
    large.seconds = args->large_seconds;
    large.settle = 0.8 * large.seconds;
    large.warm_up = 0.5;
    nodes::NodeBenchResult rl;
    if (!args->no_large) rl = nodes::RunNodeBench(large);
    if (args->json) {
      const char* transport = args->remote.empty() ? "ZeroMQ over TCP on loopback, one process"
                                                   : "ZeroMQ over TCP to node processes (--remote)";
      nlohmann::json j = {{"benchmark", "nodes"}, {"transport", transport}, {"run", ResultJson(first, r)}};
      if (!args->no_large) j["large"] = ResultJson(large, rl);
      std::printf("%s\n", j.dump(2).c_str());
      return;
    }
    PrintResult("glint bench nodes", first, r);
    if (!args->no_large) PrintResult("host side of a large rig", large, rl);
    std::printf("targets: added p99 <= 1 ms, clock error <= 100 us after 5 s, 0 frames lost\n");
  });
}

}  // namespace glint::apps
