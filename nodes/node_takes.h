#pragma once
// The takes hosts ask a capture node to record on its own disk (ControlKind::kRecord,
// docs/nodes.md): each take is a recording folder `root`/TAKE (capture/recorder.h, the format of
// glint live --record) holding the node's cameras that were asked to record it; one take at a time.
// A host names only the take, never a path (CheckTakeName). Thread-safe: the sender thread starts
// and stops, the capture threads write.

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "capture/camera_source.h"
#include "core/blob.h"
#include "nodes/node_protocol.h"

namespace glint::capture {
class Recorder;
}

namespace glint::nodes {

class NodeTakes {
 public:
  // `root` empty: the node records nothing on request (every start is refused, saying why).
  NodeTakes(std::string root, std::vector<std::string> camera_names);
  ~NodeTakes();

  // Camera `camera` records `take` from now on (a second camera joins the take running); the reply's
  // text is the folder, or why not (another take runs, the folder cannot be made or holds one).
  ReplyMessage Start(int camera, const std::string& take);
  // Camera `camera` stops; the reply says the folder and the frames it recorded into it.
  ReplyMessage Stop(int camera);
  // The frame into the take camera `camera` records, if any (capture thread; Frame::camera is the
  // node's camera index). A disk that refuses stops that camera's recording (the reply to its stop
  // and the status line say why); the blobs go on.
  void Write(int camera, const capture::Frame& frame, const BlobList& blobs);
  bool recording(int camera) const;
  int64_t frames(int camera) const;
  std::string error() const;  // the latest failure (empty: none)

 private:
  struct Camera {
    std::mutex writing;  // held by Write while it writes, so that Stop counts every frame written
    std::shared_ptr<capture::Recorder> recorder;  // the take it records (null: none)
    std::string folder;                           // of its current or last take
    int64_t frames = 0;                           // recorded into it
    std::string error;                            // why its recording stopped
  };
  ReplyMessage Reply(int camera, bool ok, const std::string& text) const;

  std::string root_;
  std::vector<std::string> names_;
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<Camera>> cameras_;  // under mutex_ (but `writing`)
  std::weak_ptr<capture::Recorder> running_;      // the take running (shared by its cameras)
  std::string running_take_;
  std::string error_;
};

}  // namespace glint::nodes
