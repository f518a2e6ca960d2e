// Simulated GigE Vision cameras: Aravis's ArvGvFakeCamera with our fill callback, clocks and faults.

#include "capture/fake_gige_cameras.h"

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>

#include <arpa/inet.h>
#include <arv.h>
#include <fcntl.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include "capture/camera_source.h"
#include "capture/host_clock.h"
#include "core/error.h"

namespace glint::capture {
namespace {

std::atomic<bool> g_private_namespace{false};

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

bool WriteFile(const char* path, const std::string& text) {
  const int fd = ::open(path, O_WRONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  ::close(fd);
  return ok;
}

// A socket for the interface ioctls (any AF_INET datagram socket will do).
class IoctlSocket {
 public:
  IoctlSocket() : fd_(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0)) {}
  ~IoctlSocket() {
    if (fd_ >= 0) ::close(fd_);
  }
  IoctlSocket(const IoctlSocket&) = delete;
  IoctlSocket& operator=(const IoctlSocket&) = delete;
  int fd() const { return fd_; }

 private:
  int fd_;
};

void SetName(ifreq* request, const std::string& name) {
  std::memset(request, 0, sizeof(*request));
  std::strncpy(request->ifr_name, name.c_str(), IFNAMSIZ - 1);
}

std::string BringLoopbackUp() {
  IoctlSocket s;
  if (s.fd() < 0) return Errno("socket");
  ifreq request{};
  SetName(&request, "lo");
  if (::ioctl(s.fd(), SIOCGIFFLAGS, &request) != 0) return Errno("reading the flags of lo");
  request.ifr_flags = static_cast<short>(request.ifr_flags | IFF_UP | IFF_RUNNING);
  if (::ioctl(s.fd(), SIOCSIFFLAGS, &request) != 0) return Errno("bringing lo up");
  return "";
}

in_addr LoopbackAddress(int camera) {
  in_addr a{};
  a.s_addr = htonl(INADDR_LOOPBACK + static_cast<uint32_t>(camera));
  return a;
}

std::string ToString(in_addr a) {
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &a, text, sizeof(text));
  return text;
}

// Adds 127.0.0.(c+1) as the alias lo:c (the ifconfig way: getifaddrs() then lists it under that label,
// which is how ArvGvFakeCamera finds the interface to bind). Camera 0 uses lo's own 127.0.0.1.
std::string AddLoopbackAlias(int camera) {
  if (camera == 0) return "";
  IoctlSocket s;
  if (s.fd() < 0) return Errno("socket");
  ifreq request{};
  SetName(&request, "lo:" + std::to_string(camera));
  auto* sin = reinterpret_cast<sockaddr_in*>(&request.ifr_addr);
  sin->sin_family = AF_INET;
  sin->sin_addr = LoopbackAddress(camera);
  if (::ioctl(s.fd(), SIOCSIFADDR, &request) != 0)
    return Errno("adding " + ToString(sin->sin_addr) + " as lo:" + std::to_string(camera));
  SetName(&request, "lo:" + std::to_string(camera));
  sin->sin_family = AF_INET;
  sin->sin_addr.s_addr = htonl(0xffffffffu);
  if (::ioctl(s.fd(), SIOCSIFNETMASK, &request) != 0) return Errno("netmask of lo:" + std::to_string(camera));
  return "";
}

double Entry(const std::vector<double>& v, int i) { return i < static_cast<int>(v.size()) ? v[i] : 0.0; }

// The default image: a diagonal ramp that moves by one pixel per frame.
void DefaultFill(int camera, int64_t frame_index, Image8* image) {
  for (int y = 0; y < image->height; ++y) {
    uint8_t* row = image->pixels.data() + static_cast<size_t>(y) * image->width;
    for (int x = 0; x < image->width; ++x) row[x] = static_cast<uint8_t>(x + y + frame_index + 37 * camera);
  }
}

}  // namespace

std::string FakeGigECamerasOptions::Check() const {
  if (num_cameras < 1 || num_cameras > 200) return "num_cameras: must be in [1, 200]";
  if (width < 16 || height < 16 || width > 2048 || height > 2048)
    return "width/height: must be in [16, 2048] (the fake sensor is 2048x2048)";
  if (!(frame_rate > 0.0 && frame_rate <= 1000.0)) return "frame_rate: must be in (0, 1000] fps";
  if (serial_prefix.empty() || serial_prefix.size() > 12) return "serial_prefix: 1 to 12 characters";
  if (static_cast<int>(clock_offsets.size()) > num_cameras) return "clock_offsets: more entries than cameras";
  if (static_cast<int>(clock_drifts.size()) > num_cameras) return "clock_drifts: more entries than cameras";
  for (double o : clock_offsets)
    if (!(o >= 0.0 && o < 1e9)) return "clock_offsets: each must be in [0, 1e9) s (camera clocks are unsigned)";
  for (double d : clock_drifts)
    if (!(std::fabs(d) < 0.01)) return "clock_drifts: each must be in (-0.01, 0.01)";
  return "";
}

std::string EnterPrivateNetworkNamespace() {
  if (g_private_namespace) return "";
  const uid_t uid = ::geteuid();
  const gid_t gid = ::getegid();
  // Root needs only a network namespace; anyone else first takes a user namespace, in which the
  // process holds every capability (CAP_NET_ADMIN over the new network namespace included), mapping
  // its own uid and gid so that files it creates keep their owner.
  const bool entered_as_root = uid == 0 && ::unshare(CLONE_NEWNET) == 0;
  if (!entered_as_root) {
    if (::unshare(CLONE_NEWUSER | CLONE_NEWNET) != 0)
      return Errno("unshare(CLONE_NEWUSER | CLONE_NEWNET) (user namespaces disabled, or the process has threads)");
    if (!WriteFile("/proc/self/setgroups", "deny") ||
        !WriteFile("/proc/self/uid_map", std::to_string(uid) + " " + std::to_string(uid) + " 1\n") ||
        !WriteFile("/proc/self/gid_map", std::to_string(gid) + " " + std::to_string(gid) + " 1\n"))
      return Errno("writing the uid/gid map of the new user namespace");
  }
  const std::string why = BringLoopbackUp();
  if (!why.empty()) return why;
  g_private_namespace = true;
  return "";
}

struct FakeGigECameras::Impl {
  struct Camera {
    Impl* owner = nullptr;
    int index = 0;
    std::string address, serial;
    // Stored (release) once the camera is set up and before the fill callback is installed; Fill
    // loads it (acquire) on the fake's thread, so what was set before is visible there. Aravis's own
    // hand-over of the callback is a GMutex (futex), which ThreadSanitizer cannot see.
    std::atomic<ArvGvFakeCamera*> gv{nullptr};
    std::atomic<int64_t> served{0};
    bool stalled = false;
    uint32_t saved_trigger_mode = 0, saved_trigger_source = 0;
    Image8 scratch;  // the fill callback's image (its thread only)
  };

  FakeGigECamerasOptions options;
  std::vector<std::unique_ptr<Camera>> cameras;

  Camera& At(int camera) {
    if (camera < 0 || camera >= static_cast<int>(cameras.size()))
      throw Error("fake GigE cameras: no camera " + std::to_string(camera) + " (have " +
                  std::to_string(cameras.size()) + ")");
    return *cameras[camera];
  }

  static void Fill(ArvBuffer* buffer, void* data, guint32 /*exposure_us*/, guint32 /*gain*/, ArvPixelFormat format) {
    auto* cam = static_cast<Camera*>(data);
    const FakeGigECamerasOptions& o = cam->owner->options;
    const int64_t k = cam->served++;
    ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(cam->gv.load(std::memory_order_acquire));
    // The fake sends a frame at every multiple of its frame period on the real-time clock (waking a
    // little late, or a whole period late under load): stamp the frame with that instant, taken onto
    // CLOCK_MONOTONIC, as a camera stamps the start of its exposure.
    guint32 period_us = 0;
    arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US, &period_us);
    // The real-time clock (microseconds, as g_get_real_time) and CLOCK_MONOTONIC at one instant.
    const RealtimeAtMonotonic now = MeasureRealtimeAtMonotonic();
    const int64_t real_us = now.realtime / 1000;
    const int64_t late_us = period_us > 0 ? real_us % period_us : 0;
    const double host_t = 1e-9 * static_cast<double>(now.monotonic) - 1e-6 * static_cast<double>(late_us);
    const double t = Entry(o.clock_offsets, cam->index) + (1.0 + Entry(o.clock_drifts, cam->index)) * host_t;
    arv_buffer_set_timestamp(buffer, static_cast<guint64>(std::llround(t * 1e9)));
    if (format != ARV_PIXEL_FORMAT_MONO_8) return;  // the host asked for another format: leave the fake's
    guint32 w = 0, h = 0;
    arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, &w);
    arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, &h);
    size_t unused = 0;
    auto* dst = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &unused)));
    const size_t n = static_cast<size_t>(w) * h;
    if (dst == nullptr || n == 0 || arv_fake_camera_get_payload(fake) < n) return;
    if (cam->scratch.width != static_cast<int>(w) || cam->scratch.height != static_cast<int>(h))
      cam->scratch = Image8(static_cast<int>(w), static_cast<int>(h));
    if (o.fill)
      o.fill(cam->index, k, &cam->scratch);
    else
      DefaultFill(cam->index, k, &cam->scratch);
    std::memcpy(dst, cam->scratch.pixels.data(), n);
  }

  void Launch(Camera* cam) {
    ArvGvFakeCamera* gv = arv_gv_fake_camera_new(cam->address.c_str(), cam->serial.c_str());
    if (gv == nullptr || !arv_gv_fake_camera_is_running(gv)) {
      if (gv != nullptr) g_object_unref(gv);
      throw Error("fake GigE camera " + cam->serial + ": cannot listen on " + cam->address +
                  ":3956 (port in use, or the address is missing: more than one camera needs "
                  "EnterPrivateNetworkNamespace())");
    }
    cam->gv.store(gv, std::memory_order_release);
    ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(gv);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, static_cast<guint32>(options.width));
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, static_cast<guint32>(options.height));
    arv_fake_camera_write_register(fake,
                                   ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US,
                                   static_cast<guint32>(std::lround(1e6 / options.frame_rate)));
    cam->stalled = false;
    arv_fake_camera_set_fill_pattern(fake, &Impl::Fill, cam);
  }

  void Halt(Camera* cam) {
    if (cam->gv != nullptr) g_object_unref(cam->gv);  // joins the fake's thread, closes its sockets
    cam->gv = nullptr;
  }
};

FakeGigECameras::FakeGigECameras(const FakeGigECamerasOptions& options) : impl_(std::make_unique<Impl>()) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("fake GigE camera options: " + why);
  impl_->options = options;
  for (int c = 0; c < options.num_cameras; ++c) {
    auto cam = std::make_unique<Impl::Camera>();
    cam->owner = impl_.get();
    cam->index = c;
    cam->address = ToString(LoopbackAddress(c));
    cam->serial = options.serial_prefix + std::to_string(c);
    impl_->cameras.push_back(std::move(cam));
  }
  for (int c = 1; c < options.num_cameras; ++c) {
    if (!g_private_namespace)
      throw Error("fake GigE cameras: " + std::to_string(options.num_cameras) +
                  " cameras need several loopback addresses: call EnterPrivateNetworkNamespace() first");
    const std::string err = AddLoopbackAlias(c);  // setting an alias that exists again is fine
    if (!err.empty()) throw Error("fake GigE cameras: " + err);
  }
  try {
    for (auto& cam : impl_->cameras) impl_->Launch(cam.get());
  } catch (...) {
    for (auto& cam : impl_->cameras) impl_->Halt(cam.get());
    throw;
  }
}

FakeGigECameras::~FakeGigECameras() {
  for (auto& cam : impl_->cameras) impl_->Halt(cam.get());
}

int FakeGigECameras::num_cameras() const { return static_cast<int>(impl_->cameras.size()); }
std::string FakeGigECameras::Address(int camera) const { return impl_->At(camera).address; }
std::string FakeGigECameras::Serial(int camera) const { return impl_->At(camera).serial; }

void FakeGigECameras::Stop(int camera) { impl_->Halt(&impl_->At(camera)); }

void FakeGigECameras::Restart(int camera) {
  Impl::Camera& cam = impl_->At(camera);
  if (cam.gv == nullptr) impl_->Launch(&cam);
}

bool FakeGigECameras::running(int camera) const {
  const Impl::Camera& cam = impl_->At(camera);
  return cam.gv != nullptr && arv_gv_fake_camera_is_running(cam.gv);
}

// The fake camera waits for a software trigger when the frame-start trigger (selector 0: registers
// 0x300 mode, 0x304 source) is on with source Software (1), and nobody triggers it.
void FakeGigECameras::Stall(int camera) {
  Impl::Camera& cam = impl_->At(camera);
  if (cam.gv == nullptr || cam.stalled) return;
  ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(cam.gv);
  arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE, &cam.saved_trigger_mode);
  arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOURCE, &cam.saved_trigger_source);
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOURCE, 1);
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE, 1);
  cam.stalled = true;
}

void FakeGigECameras::Unstall(int camera) {
  Impl::Camera& cam = impl_->At(camera);
  if (cam.gv == nullptr || !cam.stalled) return;
  ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(cam.gv);
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE, cam.saved_trigger_mode);
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOURCE, cam.saved_trigger_source);
  cam.stalled = false;
}

void FakeGigECameras::SetFrameSize(int camera, int width, int height) {
  Impl::Camera& cam = impl_->At(camera);
  if (width < 1 || height < 1) throw Error("fake GigE cameras: SetFrameSize needs a positive size");
  if (cam.gv == nullptr) return;
  ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(cam.gv);
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, static_cast<guint32>(width));
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, static_cast<guint32>(height));
}

void FakeGigECameras::SetLostPacketRatio(int camera, double ratio) {
  Impl::Camera& cam = impl_->At(camera);
  if (!(ratio >= 0.0 && ratio <= 1.0)) throw Error("fake GigE cameras: lost packet ratio must be in [0, 1]");
  if (cam.gv != nullptr) g_object_set(cam.gv, "gvsp-lost-ratio", ratio, nullptr);
}

int64_t FakeGigECameras::frames_served(int camera) const { return impl_->At(camera).served.load(); }

}  // namespace glint::capture
