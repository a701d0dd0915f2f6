#pragma once
// Summary statistics the command-line tools print.

#include <algorithm>
#include <cstddef>
#include <vector>

namespace kinect_vo {

/// The p-th percentile (0..100) of `values`, linearly interpolated between the two nearest ranks; 0 when empty.
inline double percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double pos = p / 100.0 * (values.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(pos);
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (values[hi] - values[lo]) * (pos - lo);
}

}  // namespace kinect_vo
