#include "nodes/node_takes.h"

#include <filesystem>

#include "capture/recorder.h"
#include "core/error.h"

namespace glint::nodes {

NodeTakes::NodeTakes(std::string root, std::vector<std::string> camera_names)
    : root_(std::move(root)), names_(std::move(camera_names)) {
  for (size_t i = 0; i < names_.size(); ++i) cameras_.push_back(std::make_unique<Camera>());
}

NodeTakes::~NodeTakes() = default;

ReplyMessage NodeTakes::Reply(int camera, bool ok, const std::string& text) const {
  ReplyMessage r;
  r.camera = names_[camera];
  r.kind = ControlKind::kRecord;
  r.ok = ok;
  r.text = text;
  r.recording = cameras_[camera]->recorder != nullptr;
  r.frames = cameras_[camera]->frames;
  return r;
}

ReplyMessage NodeTakes::Start(int camera, const std::string& take) {
  std::lock_guard<std::mutex> lock(mutex_);
  Camera& c = *cameras_.at(camera);
  const std::string who = "node camera " + names_[camera];
  if (root_.empty())
    return Reply(camera, false, who + ": this node records on request only with glint node --record-to DIR");
  if (const std::string why = CheckTakeName(take); !why.empty()) return Reply(camera, false, who + ": " + why);
  std::shared_ptr<capture::Recorder> running = running_.lock();
  if (c.recorder) {
    if (running_take_ == take) return Reply(camera, true, c.folder);  // already (a repeated request)
    return Reply(camera, false, who + ": recording take " + running_take_ + " already; stop it first");
  }
  if (running && running_take_ != take)
    return Reply(camera, false, who + ": the node records take " + running_take_ + " already; stop it first");
  if (!running) {
    capture::RecorderOptions ro;
    ro.folder = (std::filesystem::path(root_) / take).string();
    ro.camera_names = names_;
    ro.record_blobs = true;
    try {
      running = std::make_shared<capture::Recorder>(ro);
    } catch (const Error& e) {
      return Reply(camera, false, who + ": " + e.what());
    }
    running_ = running;
    running_take_ = take;
  }
  c.recorder = running;
  c.folder = running->folder();
  c.frames = 0;
  c.error.clear();
  return Reply(camera, true, c.folder);
}

ReplyMessage NodeTakes::Stop(int camera) {
  std::lock_guard<std::mutex> wait(cameras_.at(camera)->writing);  // a frame being written is counted
  std::lock_guard<std::mutex> lock(mutex_);
  Camera& c = *cameras_.at(camera);
  c.recorder.reset();  // the take's files are complete after each frame (capture/recorder.h)
  if (!c.error.empty()) return Reply(camera, false, c.folder + ": " + c.error);
  return Reply(camera, true, c.folder);
}

void NodeTakes::Write(int camera, const capture::Frame& frame, const BlobList& blobs) {
  std::lock_guard<std::mutex> writing(cameras_.at(camera)->writing);
  std::shared_ptr<capture::Recorder> recorder;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    recorder = cameras_[camera]->recorder;
  }
  if (!recorder) return;
  std::string failed;
  try {
    recorder->Write(frame, &blobs);
  } catch (const Error& e) {
    failed = e.what();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  Camera& c = *cameras_[camera];
  if (failed.empty()) {
    ++c.frames;
    return;
  }
  c.error = failed;
  error_ = names_[camera] + ": " + failed;
  c.recorder.reset();
}

bool NodeTakes::recording(int camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return cameras_.at(camera)->recorder != nullptr;
}

int64_t NodeTakes::frames(int camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return cameras_.at(camera)->frames;
}

std::string NodeTakes::error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

}  // namespace glint::nodes
