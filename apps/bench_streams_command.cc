// glint bench streams: the cost per frame of each live stream beside a raw sendto (live/stream_bench.h).

#include <cstdio>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "live/stream_bench.h"

namespace glint::apps {

void AddBenchStreamsCommand(CLI::App& bench) {
  auto* cmd =
      bench.add_subcommand("streams", "Cost per frame of the udp, osc, vrpn and natnet streams beside a raw sendto");
  struct Args {
    bool json = false;
    live::StreamBenchOptions options;
  };
  auto args = std::make_shared<Args>();
  cmd->add_flag("--json", args->json, "print one JSON object instead of a table");
  cmd->add_option("--markers", args->options.markers, "markers per frame")->capture_default_str();
  cmd->add_option("--bodies", args->options.bodies, "rigid bodies per frame")->capture_default_str();
  cmd->add_option("--frames", args->options.frames_per_round, "frames per protocol and round")->capture_default_str();
  cmd->add_option("--rounds", args->options.rounds, "rounds over all protocols")->capture_default_str();
  cmd->add_option("--rate", args->options.rate_hz, "frames per second while measuring")->capture_default_str();
  cmd->callback([args] {
    const auto rows = live::RunStreamBench(args->options);
    if (args->json) {
      nlohmann::json list = nlohmann::json::array();
      for (const auto& r : rows) {
        list.push_back({{"protocol", r.protocol},
                        {"median_us", r.median_us},
                        {"p99_us", r.p99_us},
                        {"ratio_to_sendto", r.ratio_to_sendto},
                        {"bytes_per_frame", r.bytes_per_frame},
                        {"frames", r.frames},
                        {"received", r.received},
                        {"errors", r.errors}});
      }
      nlohmann::json out = {{"benchmark", "streams"},
                            {"markers", args->options.markers},
                            {"bodies", args->options.bodies},
                            {"rate_hz", args->options.rate_hz},
                            {"rows", list}};
      std::printf("%s\n", out.dump(2).c_str());
      return;
    }
    std::printf("bench streams: %d markers, %d bodies, %d frames x %d rounds per protocol at %.0f Hz, loopback\n",
                args->options.markers,
                args->options.bodies,
                args->options.frames_per_round,
                args->options.rounds,
                args->options.rate_hz);
    std::printf("  %-8s %10s %10s %10s %12s %10s %10s\n",
                "stream",
                "median us",
                "p99 us",
                "x sendto",
                "bytes/frame",
                "received",
                "errors");
    for (const auto& r : rows) {
      std::printf("  %-8s %10.2f %10.2f %10.2f %12zu %10llu %10llu\n",
                  r.protocol.c_str(),
                  r.median_us,
                  r.p99_us,
                  r.ratio_to_sendto,
                  r.bytes_per_frame,
                  static_cast<unsigned long long>(r.received),
                  static_cast<unsigned long long>(r.errors));
    }
    std::printf(
        "  (time on the sending thread; vrpn's own thread then sends to its client; received: datagrams,\n"
        "   for vrpn over UDP, natnet unicast)\n");
  });
}

}  // namespace glint::apps
