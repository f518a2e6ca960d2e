#include "capture/blobs/run_scan.h"

#include <emmintrin.h>

namespace glint::blobs {

uint64_t BrightMask64(const uint8_t* row, int x, int end, uint8_t threshold) {
  if (end - x < 64) {
    uint64_t bits = 0;
    for (int i = 0; x + i < end; ++i) bits |= static_cast<uint64_t>(row[x + i] >= threshold) << i;
    return bits;
  }
  return BrightBits64(row + x, _mm_set1_epi8(static_cast<char>(threshold - 1)));
}

uint64_t BrightMask64(const uint16_t* row, int x, int end, uint16_t threshold) {
  if (end - x < 64) {
    uint64_t bits = 0;
    for (int i = 0; x + i < end; ++i) bits |= static_cast<uint64_t>(row[x + i] >= threshold) << i;
    return bits;
  }
  const __m128i tm1 = _mm_set1_epi16(static_cast<short>(threshold - 1));
  const __m128i zero = _mm_setzero_si128();
  __m128i v[8];
  __m128i any = zero;
  for (int k = 0; k < 8; ++k) {
    v[k] = _mm_subs_epu16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x + 8 * k)), tm1);
    any = _mm_or_si128(any, v[k]);
  }
  if (_mm_movemask_epi8(_mm_cmpeq_epi16(any, zero)) == 0xFFFF) return 0;
  uint64_t dark = 0;
  for (int k = 0; k < 4; ++k) {
    // Pack two 8-lane compare results (0 / -1 per lane) into 16 bytes: one bit per pixel.
    const __m128i packed = _mm_packs_epi16(_mm_cmpeq_epi16(v[2 * k], zero), _mm_cmpeq_epi16(v[2 * k + 1], zero));
    dark |= static_cast<uint64_t>(static_cast<unsigned>(_mm_movemask_epi8(packed))) << (16 * k);
  }
  return ~dark;
}

uint64_t SumPixels(const uint8_t* data, int width, int height, std::ptrdiff_t stride_bytes) {
  uint64_t total = 0;
  const __m128i zero = _mm_setzero_si128();
  for (int y = 0; y < height; ++y) {
    const uint8_t* row = data + y * stride_bytes;
    __m128i acc = _mm_setzero_si128();
    int x = 0;
    for (; x + 64 <= width; x += 64) {
      const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x));
      const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x + 16));
      const __m128i c = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x + 32));
      const __m128i d = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x + 48));
      acc = _mm_add_epi64(acc,
                          _mm_add_epi64(_mm_add_epi64(_mm_sad_epu8(a, zero), _mm_sad_epu8(b, zero)),
                                        _mm_add_epi64(_mm_sad_epu8(c, zero), _mm_sad_epu8(d, zero))));
    }
    alignas(16) uint64_t lanes[2];
    _mm_store_si128(reinterpret_cast<__m128i*>(lanes), acc);
    total += lanes[0] + lanes[1];
    for (; x < width; ++x) total += row[x];
  }
  return total;
}

}  // namespace glint::blobs
