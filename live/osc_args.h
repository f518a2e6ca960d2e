#pragma once

#include <cstdint>
#include <cstring>

#include <lo/lo.h>

namespace glint::live {

// liblo's argument pointers point into the message, where OSC aligns every argument to 4 bytes, while
// lo_arg is a union with 8-byte members: each value is read by copying its bytes, never through a
// (possibly misaligned) lo_arg member (found by UBSan in fuzz_osc and in the OSC tests).
template <typename T>
T OscArgAs(lo_arg* const* a, int k) {
  T value;
  std::memcpy(&value, reinterpret_cast<const unsigned char*>(a[k]), sizeof(value));
  return value;
}
inline const char* OscArgString(lo_arg* const* a, int k) { return reinterpret_cast<const char*>(a[k]); }

}  // namespace glint::live
