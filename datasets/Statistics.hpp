#pragma once
/// Small summaries of samples: the mean and the median (the upper middle value for an even count).

#include <algorithm>
#include <limits>
#include <numeric>
#include <vector>

namespace keyshape {

/// The mean of `values`; NaN when there are none.
template <class T>
double Mean(const std::vector<T>& values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  return std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
}

/// The median of `values` (taken by value: it is partly sorted); NaN when there are none.
template <class T>
double Median(std::vector<T> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2), values.end());
  return static_cast<double>(values[values.size() / 2]);
}

}  // namespace keyshape
