#include "nodes/node_hub.h"

#include <cstdio>

namespace glint::nodes {

void NodeHub::SetRecording(const std::string& take) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (take == take_) return;
  take_ = take;
  record_version_ = ++version_;
  if (!take.empty()) recordings_.clear();  // a new take: the last one's answers go
}

void NodeHub::SetDetector(int camera, int threshold, const Image8& mask) {
  if (camera < 0) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (static_cast<size_t>(camera) >= detectors_.size()) detectors_.resize(camera + 1);
  Detector& d = detectors_[camera];
  d.version = ++version_;
  d.threshold = threshold;
  d.mask = mask.pixels.empty() ? nullptr : std::make_shared<const Image8>(mask);
}

void NodeHub::SetPictureWidth(int camera, int width) {
  if (camera < 0) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (static_cast<size_t>(camera) >= detectors_.size()) detectors_.resize(camera + 1);
  detectors_[camera].picture_width = width;
}

NodeHub::Wanted NodeHub::Get(int camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  Wanted w;
  w.record_version = record_version_;
  w.take = take_;
  if (camera >= 0 && static_cast<size_t>(camera) < detectors_.size()) {
    const Detector& d = detectors_[camera];
    w.detector_version = d.version;
    w.threshold = d.threshold;
    w.mask = d.mask;
    w.picture_width = d.picture_width;
  }
  return w;
}

void NodeHub::Report(const NodeRecording& recording) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (NodeRecording& r : recordings_)
    if (r.camera == recording.camera && r.address == recording.address) {
      r = recording;
      return;
    }
  recordings_.push_back(recording);
}

std::vector<NodeRecording> NodeHub::Recordings() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return recordings_;
}

std::vector<std::string> NodeHub::RecordingLines() const {
  std::vector<std::string> lines;
  for (const NodeRecording& r : Recordings()) {
    char frames[32];
    std::snprintf(frames, sizeof frames, "%lld", static_cast<long long>(r.frames));
    std::string line = "node camera " + r.camera + " @" + r.address + ": ";
    if (!r.folder.empty())
      line += std::string(r.recording ? "recording" : "recorded") + " " + frames + " frames into " + r.folder +
              " on the node";
    else
      line += "take " + r.take + " not recorded";
    if (!r.error.empty()) line += (r.folder.empty() ? ": " : "; ") + r.error;
    lines.push_back(line);
  }
  return lines;
}

void NodeHub::Say(const std::string& message) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (messages_.size() < 100) messages_.push_back(message);
}

std::vector<std::string> NodeHub::TakeMessages() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> m;
  m.swap(messages_);
  return m;
}

}  // namespace glint::nodes
