#pragma once
// A fixed-size histogram of durations (seconds) for latency statistics that never grow with the
// length of a run: logarithmic bins from 1 µs to 10 s, 200 bins per decade (a bin spans 1.2 %), plus
// an underflow and an overflow bin. Quantiles are read at the geometric centre of their bin, so a
// reported median or p99 is within 0.6 % of the true order statistic (or clamped to [1 µs, 10 s]).

#include <array>
#include <cstdint>

namespace glint::live {

class LatencyHistogram {
 public:
  static constexpr double kMin = 1e-6;  // s
  static constexpr int kDecades = 7;    // up to 10 s
  static constexpr int kPerDecade = 200;
  static constexpr int kBins = kDecades * kPerDecade + 2;  // + underflow, overflow

  // Adds one duration in seconds; NaN and negative values count as underflow.
  void Add(double seconds);
  // Adds every sample of `other`.
  void Merge(const LatencyHistogram& other);
  void Clear();

  int64_t count() const { return count_; }
  double max() const { return max_; }  // s, largest added (exact); 0 when empty
  double mean() const { return count_ ? sum_ / static_cast<double>(count_) : 0.0; }
  // The q-quantile (0 <= q <= 1) in seconds; 0 when empty.
  double Quantile(double q) const;

 private:
  std::array<int64_t, kBins> bins_{};
  int64_t count_ = 0;
  double sum_ = 0.0;
  double max_ = 0.0;
};

}  // namespace glint::live
