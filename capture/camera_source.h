#pragma once
// The camera source interface: one object per camera, delivering owned grayscale frames with the
// camera's own frame counter, the camera's clock and the host's CLOCK_MONOTONIC arrival time.
// Backends: V4L2 (capture/v4l2_source.h), Aravis GigE / USB3 Vision (capture/aravis_source.h) and
// recorded footage (capture/playback_source.h). Device SDK types never appear in these headers.
//
// Threading: a source is driven by one thread (Start, Grab, Stop, Stats, state); it is not shared.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <time.h>

#include "capture/camera_controls.h"
#include "core/blob.h"
#include "core/error.h"
#include "core/image.h"

namespace glint::capture {

// Seconds on the host's CLOCK_MONOTONIC (the clock of Frame::host_timestamp).
inline double MonotonicNow() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// A camera's picture made elsewhere for viewing (a capture node's downscaled JPEG, nodes/): shown as is.
struct EncodedPicture {
  std::vector<uint8_t> jpeg;  // JPEG bytes (grayscale)
  int width = 0, height = 0;  // px, the camera image it was made from
  int64_t frame_id = -1;      // of that image
  double scale = 1.0;         // picture / camera image pixels
  BlobList blobs;             // the blobs of that image
};

// One image from one camera. The image is owned: it stays valid after the next Grab.
struct Frame {
  int camera = 0;                 // index of the camera in the rig (CameraSource options)
  int64_t frame_id = -1;          // the camera's frame counter (V4L2 sequence, GigE block id unwrapped,
                                  // recorded frame index); gaps mean dropped frames
  double device_timestamp = 0.0;  // s, the camera's clock (V4L2: kernel CLOCK_MONOTONIC at capture)
  double host_timestamp = 0.0;    // s, CLOCK_MONOTONIC when the frame reached the host
  int bit_depth = 8;              // significant bits per pixel (8, 10, 12 or 16)
  std::variant<Image8, Image16> image;
  // Set when the blobs were detected upstream (a capture node, nodes/): the image is then empty and
  // the live pipeline neither checks its size nor detects.
  std::shared_ptr<BlobList> blobs;
  // Set now and then with `blobs`: the camera's picture as the node made it (capture/picture.h).
  std::shared_ptr<const EncodedPicture> picture;

  bool Is16Bit() const { return std::holds_alternative<Image16>(image); }
  const Image8& image8() const { return std::get<Image8>(image); }  // throws std::bad_variant_access if 16-bit
  const Image16& image16() const { return std::get<Image16>(image); }
  int width() const { return Is16Bit() ? image16().width : image8().width; }
  int height() const { return Is16Bit() ? image16().height : image8().height; }
};

// Counters since Start().
struct CameraSourceStats {
  int64_t frames = 0;      // frames delivered by Grab
  int64_t dropped = 0;     // frames lost before they reached us (gaps in the frame counter)
  int64_t incomplete = 0;  // frames that arrived damaged (missing packets, driver error flag, short
                           // payload, undecodable MJPEG) and were discarded
  int64_t timeouts = 0;    // Grab calls that returned nothing because the timeout expired
  int64_t reconnects = 0;  // times the camera was reopened after it had disappeared
  // Network sources (a capture node): messages ignored, and the remote clock against the host's.
  int64_t foreign = 0;             // malformed or foreign messages ignored
  bool clock_valid = false;        // the two fields below hold an estimate
  double clock_offset = 0.0;       // s, remote clock - host clock
  double clock_uncertainty = 0.0;  // s, bound on the offset's error
  // Where the estimate comes from: 0 the message round trips (NTP-style), 1 PTP measuring the remote
  // clock (linuxptp, not disciplined), 2 PTP disciplining it; with PTP, the round trips' estimate
  // (the check) and whether it agrees within both uncertainties.
  int clock_source = 0;
  double clock_round_trip_offset = 0.0;  // s
  bool clock_agrees = true;
};

enum class SourceState {
  kStopped,       // not started (or stopped)
  kStreaming,     // delivering frames
  kEnded,         // recorded footage only: no more frames
  kDisconnected,  // the device went away (unplugged, ENODEV, control link lost); see last_error()
  kFailed,        // Start() failed; see last_error()
};
inline const char* SourceStateName(SourceState state) {
  switch (state) {
    case SourceState::kStopped:
      return "stopped";
    case SourceState::kStreaming:
      return "streaming";
    case SourceState::kEnded:
      return "ended";
    case SourceState::kDisconnected:
      return "disconnected";
    case SourceState::kFailed:
      return "failed";
  }
  return "?";
}

class CameraSource {
 public:
  virtual ~CameraSource() = default;

  // A short human-readable description ("v4l2 /dev/video0 (UVC Camera)", "aravis GV01 @127.0.0.1").
  virtual std::string Describe() const = 0;

  // Opens / configures the device as the options say and starts streaming. Returns false (state
  // kFailed, last_error() says why) when the device is missing or refuses the configuration.
  virtual bool Start() = 0;
  // Stops streaming and releases the device. Idempotent.
  virtual void Stop() = 0;

  // Waits at most `timeout_s` seconds for the next frame. nullopt on timeout, at the end of recorded
  // footage, or when the device is gone (state() tells which). Never blocks longer than the timeout
  // (plus the time to copy one frame).
  virtual std::optional<Frame> Grab(double timeout_s) = 0;

  virtual CameraSourceStats Stats() const = 0;
  virtual SourceState state() const = 0;
  virtual std::string last_error() const = 0;

  // True for a live camera, whose frames come on its own clock once started whether or not they are
  // grabbed (a stream that is not read fills its buffers and then loses frames); false for recorded
  // footage, which waits to be read.
  virtual bool free_running() const { return false; }

  // Sets a device control while streaming (capture/camera_controls.h: which, in what units) and
  // returns what the device reports afterwards. Called on the thread that calls Grab. Throws
  // glint::Error naming the camera and why (no device controls: recorded footage; not connected;
  // refused by the device).
  virtual CameraControlReading SetControl(CameraControl control, double /*value*/) {
    throw Error(Describe() + ": " + CameraControlName(control) + ": this source has no device controls");
  }
};

}  // namespace glint::capture
