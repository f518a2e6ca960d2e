// libFuzzer harness: Glint's UDP packets (live/stream_udp_packet.cc) through the receiving side's
// assembler. The input is a sequence of datagrams, each prefixed by its 2-byte little-endian size;
// the CRC of each is fixed up (a forged datagram has a valid CRC), unless the size's top bit is set.

#include <cstdint>
#include <vector>

#include "core/error.h"
#include "live/stream_udp_packet.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  glint::live::UdpFrameAssembler assembler;
  size_t at = 0;
  while (at + 2 <= size) {
    const uint16_t word = static_cast<uint16_t>(data[at] | (data[at + 1] << 8));
    at += 2;
    const size_t n = std::min<size_t>(word & 0x7fff, size - at);
    std::vector<uint8_t> d(data + at, data + at + n);
    at += n;
    if (!(word & 0x8000) && d.size() >= 8) {
      const uint32_t crc = glint::live::Crc32(d.data() + 8, d.size() - 8);
      for (int b = 0; b < 4; ++b) d[4 + b] = static_cast<uint8_t>(crc >> (8 * b));
    }
    try {
      assembler.Add(d.data(), d.size());
    } catch (const glint::Error&) {
    }
  }
  return 0;
}
