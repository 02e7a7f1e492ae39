#pragma once
// The median of a sample, for the robust statistics of several stages (Procrustes' residual
// scale, the model fit's trimming, the scan's orientation). Private to the core's sources.

#include <algorithm>
#include <cstddef>
#include <vector>

namespace mimic::detail {

/// The middle value, or the mean of the two middle values of an even count. @pre not empty
inline double median(std::vector<double> values) {
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  if (values.size() % 2 == 1) return *mid;
  const double upper = *mid;
  const double lower = *std::max_element(values.begin(), mid);
  return 0.5 * (lower + upper);
}

}  // namespace mimic::detail
