#pragma once
// glint bench nodes: N capture nodes (NodeServer) with M cameras each and the host's sources
// (NodeSource) in one process over TCP on loopback, each node with its own simulated clock offset
// (the injected truth), beside local cameras of the same kind read in the same run. The cameras are
// synthetic blob cameras: paced at the rate, each frame `blobs` blobs (no image, so detection is not
// measured), stamped with the instant it was due (CLOCK_MONOTONIC, carried as its device timestamp,
// which is how the host knows the truth). Measured per frame at the host's reading thread:
//  - latency: reading instant - capture instant, for node cameras and for the local ones;
//  - clock error: the host-clock capture instant the node's estimate gives - the true one;
//  - frames the node cameras produced against frames the host received (lost);
//  - bytes of a frame message; the host's reading threads' CPU time per frame received.
//
// Over real network stacks (tests/nodes/nodes_veth_bench.py): each node is a process of its own
// (RunNodeBenchNode: `glint bench nodes --serve`) in its own network and time namespaces, reached over
// a veth pair; the host (`--remote`) is told each node's endpoint and its injected clock offset (the
// truth), and counts as lost the frame ids missing between the first and the last it received.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "nodes/ptp_clock.h"

namespace glint::nodes {

// A node in another process (and network and time namespace): where it listens, and how far its
// CLOCK_MONOTONIC is ahead of the host's (the truth the clock error is measured against).
struct NodeBenchRemote {
  std::string endpoint;       // tcp://ADDR:PORT
  double clock_offset = 0.0;  // s, node clock - host clock
};

struct NodeBenchOptions {
  int nodes = 4;                        // capture nodes, each a NodeServer with its own port and clock
  int cameras_per_node = 2;             // synthetic blob cameras per node
  int local_cameras = 2;                // the same cameras read locally (the baseline of the same run)
  double rate_hz = 120.0;               // frames per second per camera
  int blobs = 50;                       // blobs per frame
  double seconds = 6.0;                 // s of streaming
  double warm_up = 1.0;                 // s at the start left out of the latency figures
  double settle = 5.0;                  // s after which the clock error is measured (the filter has settled)
  double clock_spacing = 1.7;           // s: node k's clock is offset by (k + 1) * clock_spacing
  std::vector<NodeBenchRemote> remote;  // non-empty: these nodes (RunNodeBenchNode), none in process

  std::string Check() const;  // empty if usable, else what is wrong, naming the field
};

// Quantiles of a set of durations (s).
struct NodeBenchQuantiles {
  int64_t count = 0;
  double p50 = 0.0, p99 = 0.0, max = 0.0;
};

struct NodeBenchResult {
  int nodes = 0, node_cameras = 0, local_cameras = 0;
  size_t frame_bytes = 0;           // bytes of one frame message (its ZeroMQ frame) with `blobs` blobs
  NodeBenchQuantiles local;         // latency of the local cameras
  NodeBenchQuantiles node;          // latency of the node cameras
  NodeBenchQuantiles clock;         // |clock error| of the node cameras' frames after `settle`
  int64_t produced = 0;             // frames the node cameras produced
  int64_t received = 0;             // of them, frames the host received
  int64_t local_frames = 0;         // frames the local cameras delivered
  double host_cpu_per_frame = 0.0;  // s of the host's reading threads' CPU per frame received
  // At the end, over the node cameras (capture::CameraSourceStats): the source of the clock estimate
  // (the lowest: 0 round trips, 1 PTP measured, 2 PTP disciplined), whether PTP and the round trips
  // agreed everywhere, and the largest error of the reported offset and of the round trips' own
  // against the truth.
  int clock_source = 0;
  bool clock_agrees = true;
  double reported_offset_error = 0.0;    // s
  double round_trip_offset_error = 0.0;  // s
};

NodeBenchResult RunNodeBench(const NodeBenchOptions& options);  // throws glint::Error on bad options

// One node of the bench in this process: `cameras` synthetic blob cameras named n<node>c<j>, served
// at `listen` for `seconds` or until `stop` (the cameras start with the first host's hello).
struct NodeBenchNodeOptions {
  std::string listen = "tcp://127.0.0.1:7300";  // ZeroMQ endpoint to bind
  int node = 0;                                 // its index (the cameras' names)
  int cameras = 2;                              // synthetic blob cameras
  double rate_hz = 120.0;                       // frames per second per camera
  int blobs = 50;                               // blobs per frame
  double seconds = 30.0;                        // s of serving at most
  PtpOptions ptp;                               // where ptp4l answers: the node's clock by PTP too

  std::string Check() const;  // empty if usable, else what is wrong, naming the field
};
// Frames the cameras produced.
int64_t RunNodeBenchNode(const NodeBenchNodeOptions& options, const std::atomic<bool>& stop);

}  // namespace glint::nodes
