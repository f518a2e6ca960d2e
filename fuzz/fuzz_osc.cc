// libFuzzer harness: the OSC stream decoder (live/stream_receiver.cc, both dialects) on datagrams as
// they would arrive. The input's first byte picks the dialect; the rest is a sequence of datagrams,
// each prefixed by its 2-byte little-endian size.

#include <cstdint>
#include <memory>

#include "core/error.h"
#include "live/stream_receiver.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // One receiver per dialect for the whole run (each binds a loopback port once).
  static std::unique_ptr<glint::live::StreamReceiver> glint_dialect, natnet_dialect;
  if (!glint_dialect) {
    glint::live::StreamReceiverOptions o;
    o.protocol = glint::live::StreamProtocol::kOsc;
    o.host = "127.0.0.1";
    o.port = 0;  // any free port
    glint_dialect = std::make_unique<glint::live::StreamReceiver>(o);
    o.osc_dialect = glint::live::OscDialect::kNatNetOsc;
    natnet_dialect = std::make_unique<glint::live::StreamReceiver>(o);
  }
  if (size < 1) return 0;
  glint::live::StreamReceiver& receiver = (data[0] & 1) ? *natnet_dialect : *glint_dialect;
  size_t at = 1;
  while (at + 2 <= size) {
    const size_t n = std::min<size_t>(static_cast<size_t>(data[at] | (data[at + 1] << 8)), size - at - 2);
    at += 2;
    receiver.Decode(data + at, n, [](const glint::live::ReceivedFrame&) {});
    at += n;
  }
  return 0;
}
