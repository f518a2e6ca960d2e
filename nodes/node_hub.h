#pragma once
// What the host wants of its capture nodes besides their frames, set by glint live / glint studio
// and carried out by each camera's NodeSource (nodes/node_source.h) with control messages
// (ControlMessage, docs/nodes.md): recording the raw frames on the nodes' own disks (a take name;
// each node records under its --record-to folder), and the studio's detector (threshold and
// static-reflection mask) per rig camera. The sources report back what their nodes recorded and any
// refusal. Thread-safe: the app's threads set, the sources' grabbing threads read and report.

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/image.h"

namespace glint::nodes {

// One node camera's recording of a take, as its node last answered.
struct NodeRecording {
  std::string camera;      // the rig camera's name on the node
  std::string address;     // the node's endpoint
  std::string take;        // what was asked
  std::string folder;      // where the node records (or recorded) it, on the node's disk
  int64_t frames = 0;      // frames of this camera recorded into it
  bool recording = false;  // still recording
  std::string error;       // the node's refusal or failure (empty: none)
};

class NodeHub {
 public:
  // Every node camera records into `take` (a folder name, no path: CheckTakeName) on its node from
  // now on, and stops when it is set to "" (or when its source stops).
  void SetRecording(const std::string& take);
  // Camera `camera` (rig index)'s detector on its node: threshold and mask (255 = masked; empty: none).
  void SetDetector(int camera, int threshold, const Image8& mask);
  // The width of camera `camera`'s pictures from its node (the studio's full-size view); 0: the
  // width the node backend was registered with (the tiles').
  void SetPictureWidth(int camera, int width);
  // The latest answer about each node camera's recording of the current or last take.
  std::vector<NodeRecording> Recordings() const;
  // One line per node camera: where it recorded the take and how many frames (or why not).
  std::vector<std::string> RecordingLines() const;
  // Messages for the user since the last call (a refused detector, a recording that failed).
  std::vector<std::string> TakeMessages();

  // For the sources. A version changes with every Set call that concerns the camera.
  struct Wanted {
    uint64_t record_version = 0;
    std::string take;               // "" : not recording
    uint64_t detector_version = 0;  // 0: never set (the node's own detector applies)
    int threshold = 0;
    std::shared_ptr<const Image8> mask;
    int picture_width = 0;  // px (0: the connection's own)
  };
  Wanted Get(int camera) const;
  void Report(const NodeRecording& recording);
  void Say(const std::string& message);

 private:
  struct Detector {
    uint64_t version = 0;
    int threshold = 0;
    std::shared_ptr<const Image8> mask;
    int picture_width = 0;
  };
  mutable std::mutex mutex_;
  uint64_t version_ = 0;  // of every change
  uint64_t record_version_ = 0;
  std::string take_;
  std::vector<Detector> detectors_;  // by rig camera
  std::vector<NodeRecording> recordings_;
  std::vector<std::string> messages_;
};

}  // namespace glint::nodes
