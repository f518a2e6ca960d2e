#pragma once
// V4L2 camera source, written against the kernel API (not OpenCV's VideoCapture): device selection
// by path, bus info or USB serial; format negotiation (GREY, Y10, Y16, YUYV, MJPEG, all delivered as
// grayscale); resolution and frame rate (VIDIOC_S_FMT / VIDIOC_S_PARM); exposure and gain controls;
// mmap streaming with a pool of driver buffers. Frames carry the kernel's capture timestamp (the driver
// must stamp CLOCK_MONOTONIC, V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) and its sequence number: a gap in the
// sequence is counted as dropped frames (the driver had no free buffer, or the sensor skipped).
//
// Every image is copied out of the driver buffer and the buffer is queued again at once, so the driver
// never starves while the caller holds frames; frames are lost only when the caller does not Grab for
// longer than num_buffers frame periods (counted in dropped).

#include <memory>
#include <string>
#include <vector>

#include "capture/camera_source.h"
#include "capture/v4l2_device.h"

namespace glint::capture {

enum class V4l2PixelFormat {
  kAuto,   // the first of GREY, Y16, Y10, YUYV, MJPEG that the device offers
  kGrey,   // 8-bit luminance
  kY10,    // 10-bit luminance in 16-bit little-endian words
  kY16,    // 16-bit luminance
  kYuyv,   // packed 4:2:2, the Y samples are kept
  kMjpeg,  // motion JPEG, decoded to gray (lossy: not for measurement-grade rigs)
};
const char* V4l2PixelFormatName(V4l2PixelFormat format);
// "auto", "GREY", "Y10", "Y16", "YUYV", "MJPG" (case-insensitive). False for anything else.
bool ParseV4l2PixelFormat(const std::string& text, V4l2PixelFormat* format);

struct V4l2SourceOptions {
  // Which device: "/dev/videoN" (a path), "bus:<bus_info>" (VIDIOC_QUERYCAP bus_info, stable across
  // reboots for a fixed USB port, e.g. "bus:usb-0000:00:14.0-3"), "serial:<USB serial>" or
  // "card:<card name>" (first match). Non-path selectors scan V4l2Device::ListDevices().
  std::string device = "/dev/video0";
  V4l2PixelFormat format = V4l2PixelFormat::kAuto;
  int width = 640;  // pixels; the driver's choice must match exactly
  int height = 480;
  double frame_rate = 0.0;  // frames per second (VIDIOC_S_PARM); 0 leaves the driver's rate
  int exposure = -1;        // V4L2_CID_EXPOSURE_ABSOLUTE in 100 µs units, manual exposure; -1 leaves it
  int gain = -1;            // V4L2_CID_GAIN; -1 leaves it
  int num_buffers = 4;      // driver buffers requested (the driver may grant more)
  int camera_index = 0;     // Frame::camera

  // Empty if usable, else what is wrong, in words.
  std::string Check() const;
};

// A device found by ListV4l2Devices.
struct V4l2DeviceInfo {
  std::string path;                  // /dev/videoN
  std::string driver;                // VIDIOC_QUERYCAP driver
  std::string card;                  // VIDIOC_QUERYCAP card
  std::string bus_info;              // VIDIOC_QUERYCAP bus_info
  std::string serial;                // USB serial, "" if unknown
  std::vector<std::string> formats;  // fourcc codes offered for capture
};

// Every video capture node (metadata and output nodes are skipped).
std::vector<V4l2DeviceInfo> ListV4l2Devices(const std::shared_ptr<V4l2Device>& device = SystemV4l2Device());

class V4l2Source : public CameraSource {
 public:
  explicit V4l2Source(const V4l2SourceOptions& options,
                      std::shared_ptr<V4l2Device> device = SystemV4l2Device());  // throws glint::Error if !Check()
  ~V4l2Source() override;
  V4l2Source(const V4l2Source&) = delete;
  V4l2Source& operator=(const V4l2Source&) = delete;

  std::string Describe() const override;
  bool Start() override;
  void Stop() override;
  std::optional<Frame> Grab(double timeout_s) override;
  CameraSourceStats Stats() const override;
  SourceState state() const override;
  std::string last_error() const override;
  bool free_running() const override { return true; }
  // V4L2 exposure, gain, frame rate (capture/camera_controls.h), on the grabbing thread.
  CameraControlReading SetControl(CameraControl control, double value) override;

  // What was negotiated (valid after Start): fourcc ("GREY", ...), size and rate.
  std::string negotiated_format() const;
  int negotiated_width() const;
  int negotiated_height() const;
  double negotiated_frame_rate() const;  // 0 if the driver did not say
  int num_buffers() const;               // driver buffers granted

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace glint::capture
