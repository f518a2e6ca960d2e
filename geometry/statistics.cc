#include "geometry/statistics.h"

#include <algorithm>
#include <cstddef>

#include "core/error.h"

namespace glint::geometry {

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  const auto k = static_cast<std::ptrdiff_t>(q * static_cast<double>(values.size() - 1) + 0.5);
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

double Median(std::vector<double> values) {
  GLINT_CHECK(!values.empty());
  const auto k = static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

}  // namespace glint::geometry
