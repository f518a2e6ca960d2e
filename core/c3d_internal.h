#pragma once
// Binary helpers shared by the C3D reader and writer (not part of the public API).
// C3D stores 16-bit words and 32-bit floats in the byte order and float format of the processor
// that wrote it: Intel (little-endian IEEE), DEC (little-endian words, VAX F floats) or MIPS
// (big-endian IEEE). The file is a sequence of 512-byte blocks.

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace glint::c3d_internal {

constexpr size_t kBlock = 512;
constexpr uint8_t kKey = 0x50;
constexpr size_t kMaxLabelLength =
    255;  // a character parameter's first dimension is one byte  // header byte 1, and byte 1 of the parameter section

enum class Processor : uint8_t { kIntel = 84, kDec = 85, kMips = 86 };

const char* ProcessorName(Processor p);

inline uint16_t LoadU16(const uint8_t* p, Processor proc) {
  if (proc == Processor::kMips) return static_cast<uint16_t>((p[0] << 8) | p[1]);
  return static_cast<uint16_t>(p[0] | (p[1] << 8));
}

inline int16_t LoadI16(const uint8_t* p, Processor proc) { return static_cast<int16_t>(LoadU16(p, proc)); }

inline float LoadF32(const uint8_t* p, Processor proc) {
  uint32_t bits = 0;
  if (proc == Processor::kMips) {
    bits = (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
  } else if (proc == Processor::kIntel) {
    bits = p[0] | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
  } else {
    // VAX F float: the two 16-bit halves are swapped relative to IEEE, and the exponent bias is
    // 128 with the hidden bit at 0.1b, so the IEEE reading is 4 times the value. Exponent 0 is zero.
    bits = (uint32_t{p[2]}) | (uint32_t{p[3]} << 8) | (uint32_t{p[0]} << 16) | (uint32_t{p[1]} << 24);
    if (((bits >> 23) & 0xff) == 0) return 0.0f;
    float f;
    std::memcpy(&f, &bits, 4);
    return f / 4.0f;
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Little-endian (Intel) output buffer.
class Writer {
 public:
  void U8(uint8_t v) { bytes_.push_back(static_cast<char>(v)); }
  void I8(int8_t v) { U8(static_cast<uint8_t>(v)); }
  void U16(uint16_t v) {
    U8(static_cast<uint8_t>(v & 0xff));
    U8(static_cast<uint8_t>(v >> 8));
  }
  void I16(int16_t v) { U16(static_cast<uint16_t>(v)); }
  void F32(float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    U16(static_cast<uint16_t>(bits & 0xffff));
    U16(static_cast<uint16_t>(bits >> 16));
  }
  void Bytes(const std::string& s) { bytes_ += s; }
  void PadTo(size_t size) {
    if (bytes_.size() < size) bytes_.resize(size, '\0');
  }
  void PadToBlock() { PadTo((bytes_.size() + kBlock - 1) / kBlock * kBlock); }
  void PokeI16(size_t offset, int16_t v) {
    bytes_[offset] = static_cast<char>(static_cast<uint16_t>(v) & 0xff);
    bytes_[offset + 1] = static_cast<char>(static_cast<uint16_t>(v) >> 8);
  }
  size_t Size() const { return bytes_.size(); }
  std::string& Bytes() { return bytes_; }

 private:
  std::string bytes_;
};

}  // namespace glint::c3d_internal
