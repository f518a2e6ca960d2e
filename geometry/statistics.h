#pragma once
// Robust statistics of samples: the median and nearest-rank quantiles, used for rejection thresholds,
// frame periods and robust scale estimates.

#include <vector>

namespace glint::geometry {

// The sample at index round(q (n - 1)) of the sorted values
// (nearest rank; q in [0, 1]); 0 for no samples. O(n) (std::nth_element on the copy).
double Quantile(std::vector<double> values, double q);

// The median as the sample of index n / 2 of the sorted values (for an even count the upper of the two
// middle samples, so that the result is always one of the samples). GLINT_CHECK: at least one sample.
double Median(std::vector<double> values);

}  // namespace glint::geometry
