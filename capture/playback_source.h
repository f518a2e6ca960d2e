#pragma once
// Recorded footage as a camera source: one camera of a recording folder (core/recording.h; PNG or PGM
// image sequences, 8 or 16 bit, or a video file read with OpenCV and converted to gray), delivered at
// the recorded rate (timestamps.csv, scaled by `speed`) or as fast as the caller grabs. Frame ids are
// the recorded frame indices and device timestamps the recorded times, so every replay delivers
// identical frames with identical ids and timestamps; only host_timestamp differs. A blob-only
// recording (rig.json, timestamps.csv and blobs.csv, no images) delivers each frame's recorded blobs
// as detected upstream (Frame::blobs) with no image.
//
// Frames of the wrong size (not width x height, or, with those 0, not the size of the first frame
// delivered) are skipped here, as AravisSource does, rather than passed on for the pipeline to reject:
// each is counted in Stats().incomplete and wrong_size_frames(), last_error() names the file and both
// sizes, and playback goes on (state kStreaming) with the next frame.

#include <cstdint>
#include <memory>
#include <string>

#include "capture/camera_source.h"
#include "core/recording.h"

namespace glint::capture {

struct PlaybackSourceOptions {
  std::string folder;         // the recording folder
  std::string camera;         // camera name in the recording (cam0, ...)
  int camera_index = 0;       // Frame::camera
  bool realtime = false;      // pace frames at the recorded timestamps; false: as fast as possible
  double speed = 1.0;         // realtime only: 2 plays twice as fast
  double rate_hz = 120.0;     // timestamps (frame / rate_hz) when the recording has no timestamps.csv row
  bool preload = false;       // decode every frame at Start() (for replays that must keep up with live rates)
  int width = 0, height = 0;  // pixels, the camera's frame size (e.g. from the rig); 0: the first frame's

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

class PlaybackSource : public CameraSource {
 public:
  explicit PlaybackSource(const PlaybackSourceOptions& options);  // throws glint::Error if !Check()
  // Shares an index already read (several cameras of one recording).
  PlaybackSource(const PlaybackSourceOptions& options, const RecordingIndex& index);
  ~PlaybackSource() override;
  PlaybackSource(const PlaybackSource&) = delete;
  PlaybackSource& operator=(const PlaybackSource&) = delete;

  std::string Describe() const override;
  // Fails (kFailed) when the folder or the camera is missing or a preloaded frame does not decode.
  bool Start() override;
  void Stop() override;
  // nullopt with state kEnded after the last frame; with state kFailed if a frame does not decode.
  std::optional<Frame> Grab(double timeout_s) override;
  CameraSourceStats Stats() const override;
  SourceState state() const override;
  std::string last_error() const override;

  // Realtime only: the first frame is due at `monotonic` (CLOCK_MONOTONIC, s) instead of when it is
  // first delivered, and the others from it, so that replays started on several computers at one
  // agreed instant run in step (capture nodes: nodes/node_server.h). 0: when first delivered. Call
  // after Start and before the first Grab.
  void SetStartTime(double monotonic);
  int64_t num_frames() const;         // valid after Start (videos: as OpenCV reports)
  int64_t wrong_size_frames() const;  // frames skipped because of their size (also in Stats().incomplete)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace glint::capture
