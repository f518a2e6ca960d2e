#pragma once
// Intensity moments of a component summed over its bounding box, a whole 16-pixel column chunk per
// row, instead of run by run. A marker's runs are short (one per row, 5-12 pixels), and summing each
// run on its own pays a horizontal reduction and an unpredictable loop per run; over the box the
// rows add up in vector registers and are reduced once per component.
//
// The box may also hold bright pixels that are not the component's (a neighbour reaching into it).
// The sums count every bright pixel of the box, and so does the returned count: when it equals the
// component's pixel count, the box held the component alone and the sums are exactly its moments.
// Otherwise the caller sums the component's runs instead.
//
// Row moments by running sums: with A += row sum, B += A, C += B over the n rows, after the last row
// B = Σ w·u and C = Σ w·u(u+1)/2 where u = n - (row index) counts the rows from the bottom, so Σ w·y
// and Σ w·y² come from B and C without a multiply per row.

#include <cstddef>
#include <cstdint>

namespace glint::blobs {

// Exact integer weight sums (w = value - threshold + 1 for the bright pixels) in pixel coordinates,
// added modulo 2^64 (every true sum is non-negative), and the brightest value.
struct Moments {
  uint64_t w = 0, wx = 0, wy = 0, wxx = 0, wyy = 0, wxy = 0;
  int peak = 0;
};

inline constexpr int kMaxBoxWidth = 64;    // pixels; wider components are summed by runs
inline constexpr int kMaxBoxHeight = 128;  // rows; keeps every vector lane below 2^32

// True if the box [x_min, x_max] × [y_min, y_max] (inclusive) of an 8-bit frame of `width` ×
// `height` with `stride` bytes per row can be summed by BoxMoments8: small enough, and its 16-byte
// loads stay inside the frame's memory (which ends with the last row's last pixel).
bool BoxFits8(int x_min, int x_max, int y_min, int y_max, int width, int height, std::ptrdiff_t stride);

// Sums the bright pixels (>= threshold >= 1) of the box into *m and returns how many there are.
// Requires BoxFits8.
int BoxMoments8(const uint8_t* data,
                std::ptrdiff_t stride,
                int x_min,
                int x_max,
                int y_min,
                int y_max,
                uint8_t threshold,
                Moments* m);

}  // namespace glint::blobs
