#pragma once
// Aravis camera source: GigE Vision and USB3 Vision cameras through libaravis 0.8 (the SDK stays in
// aravis_source.cc). Opens a camera by serial number, Aravis device id / name, or IP address;
// configures pixel format (Mono8, Mono10, Mono12, Mono16), region of interest, exposure, gain, frame
// rate, trigger mode (free running, software, hardware line) and the GigE packet size; streams into a
// pool of buffers. Each frame carries the camera's own timestamp (GigE: the leader's timestamp, in
// seconds of the camera's tick clock) and the host arrival time (CLOCK_MONOTONIC). The GigE block id
// (16-bit, 0 skipped) is unwrapped into a 64-bit frame counter; gaps in it are dropped frames; buffers
// that arrive with missing packets are counted as incomplete and not delivered.
//
// Frames of the wrong size (not the width x height the camera reported when it was opened: a camera
// reconfigured behind our back, a firmware fault) are rejected here, not passed on for the pipeline to
// reject: each is counted in Stats().incomplete and in wrong_size_frames(), last_error() names the
// camera, the frame and both sizes, and the state stays kStreaming (frames of the right size still
// come through). Every frame Grab() delivers therefore has the size width() x height().
//
// A camera that disappears (control link lost, or no frame for `stall_timeout` while free running) is
// reported as kDisconnected. Closing it and, with `reconnect`, opening it again every
// `reconnect_interval` happen on a background thread, so Grab() never blocks longer than its timeout:
// while disconnected it waits (up to its timeout) for that thread to have the camera back, then goes
// on streaming and counts Stats().reconnects. The reopened camera counts its frames anew; Frame::
// frame_id goes on from where it was (frames missed while it was away are not counted as dropped).
// A stall shorter than `stall_timeout` is not a disconnection: Grab() times out (Stats().timeouts)
// until frames come again. Stop() cancels the background thread without waiting for a slow step to
// end (Aravis spends about 7.5 s of GVCP retries closing a GigE camera that vanished, 2.5 s on an open
// that fails): the thread finishes that step on its own, touching nothing of the source, and ends.
//
// GigE on loopback / as root: Aravis's packet-socket receive path sees nothing on `lo`, so it is
// disabled by default (use_packet_socket = false); the plain UDP socket path is used, with a large
// socket buffer so that a whole frame fits (net.core.rmem_max caps it).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "capture/camera_source.h"

namespace glint::capture {

enum class AravisTrigger {
  kFreeRunning,  // the camera runs at frame_rate
  kSoftware,     // a frame per SoftwareTrigger() call
  kHardware,     // a frame per edge on trigger_line (hardware-synchronised rigs)
};

struct AravisSourceOptions {
  // Which camera: a serial number, an Aravis device id ("Aravis-Fake-GV01"), or an IP address
  // ("192.168.1.20"; for GigE cameras the most reliable). Empty: the first camera found.
  std::string camera;
  std::string pixel_format = "Mono8";  // Mono8, Mono10, Mono12 or Mono16
  int roi_x = 0, roi_y = 0;            // pixels
  int roi_width = 0, roi_height = 0;   // pixels; 0 leaves the camera's current size
  double exposure_us = -1.0;           // microseconds; < 0 leaves it
  double gain = -1.0;                  // camera units (usually dB); < 0 leaves it
  double frame_rate = 0.0;             // fps (free running); 0 leaves it
  AravisTrigger trigger = AravisTrigger::kFreeRunning;
  std::string trigger_line = "Line0";  // hardware trigger source
  int packet_size = 0;                 // GigE bytes per packet; 0 leaves the camera's; -1 negotiates
  int num_buffers = 0;                 // buffers in the stream's pool; 0: 0.25 s of frames (at least 8)
  int socket_buffer_bytes = 4 << 20;   // GigE receive socket buffer (0: Aravis's automatic choice)
  bool use_packet_socket = false;      // GigE: Aravis's packet-socket receive path (root only, not on lo)
  bool packet_resend = true;           // GigE: ask the camera to resend missing packets
  double stall_timeout = 2.0;          // s without any frame while free running = disconnected; 0: never
  bool reconnect = true;               // reopen a camera that disappeared
  double reconnect_interval = 0.5;     // s between reopen attempts
  int camera_index = 0;                // Frame::camera

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

struct AravisCameraInfo {
  std::string id;  // Aravis device id
  std::string vendor;
  std::string model;
  std::string serial;
  std::string address;   // IP address (GigE) or bus address
  std::string protocol;  // "GigEVision", "USB3Vision", "Fake"
};

// Where the frames a camera sent went: each is delivered, lost for a reason, sent before the first
// frame this source saw, or left unread when it stopped. Stop() stops the camera's acquisition and
// then takes in the frames still on their way, so that after it Total() equals the camera's own count
// of frames sent (checked against arv-fake-gv-camera's log: tests/capture/aravis_standalone_test.py;
// but for the frames on the wire when a camera disappeared). Counted per source across reconnections.
struct AravisFrameAccount {
  int64_t delivered = 0;        // whole frames Grab delivered (Stats().frames)
  int64_t missing_packets = 0;  // lost: packets missing, resends not asked for or not answered in time
  int64_t timed_out = 0;        // lost: still incomplete when the stream's frame timeout expired
  int64_t damaged = 0;          // lost: any other buffer status, a wrong size or an undecodable payload
  int64_t underrun = 0;         // lost: the stream had no free buffer for them (Aravis counted underruns)
  int64_t unseen = 0;           // lost: gaps in the frame ids without underruns (nothing of them came)
  // Frame ids the camera used before the first frame seen per connection (a camera that counts from 1
  // when acquisition starts; 0 for one whose counter goes on from an earlier acquisition).
  int64_t before_first = 0;
  int64_t after_last = 0;  // arrived whole after the last Grab, up to the end of the acquisition (Stop)

  int64_t Lost() const { return missing_packets + timed_out + damaged + underrun + unseen; }
  int64_t Total() const { return delivered + Lost() + before_first + after_last; }
  // "delivered D + lost L (missing packets ..., ...) + before the first frame B + after the last A".
  std::string Format() const;
};

// Every camera Aravis finds (GigE discovery broadcasts on all interfaces, USB3 Vision on the bus).
std::vector<AravisCameraInfo> ListAravisCameras();

class AravisSource : public CameraSource {
 public:
  explicit AravisSource(const AravisSourceOptions& options);  // throws glint::Error if !Check()
  ~AravisSource() override;
  AravisSource(const AravisSource&) = delete;
  AravisSource& operator=(const AravisSource&) = delete;

  std::string Describe() const override;
  bool Start() override;
  void Stop() override;
  std::optional<Frame> Grab(double timeout_s) override;
  CameraSourceStats Stats() const override;
  SourceState state() const override;
  std::string last_error() const override;
  bool free_running() const override { return true; }

  // GenICam exposure, gain, frame rate (capture/camera_controls.h), on the grabbing thread.
  CameraControlReading SetControl(CameraControl control, double value) override;

  // Software trigger mode: asks the camera for one frame. False if not streaming.
  bool SoftwareTrigger();

  // What the camera reports (valid after Start).
  std::string serial() const;
  int width() const;
  int height() const;
  double frame_rate() const;
  int packet_size() const;  // GigE, 0 otherwise
  // Frames rejected because their size was not width() x height() (also counted as incomplete).
  int64_t wrong_size_frames() const;
  // Every frame of the camera accounted for (since Start).
  AravisFrameAccount Account() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace glint::capture
