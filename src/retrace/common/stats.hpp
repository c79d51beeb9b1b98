#pragma once
// Order statistics of samples (timings, errors, counts), one convention everywhere. Standard
// library only and valid C++17, so that the ROS units can include it too.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

namespace retrace::stats {

/// The q-quantile, q in [0, 1], interpolated linearly between the closest ranks (numpy's
/// default, "type 7"): q = 0 is the minimum, q = 1 the maximum; `if_empty` when there are no
/// values. Throws std::invalid_argument for q outside [0, 1] or NaN. Values must not be NaN.
inline double quantile(std::vector<double> values, double q,
                       double if_empty = std::numeric_limits<double>::quiet_NaN()) {
  if (!(q >= 0.0 && q <= 1.0)) throw std::invalid_argument("quantile: q must be in [0, 1]");
  if (values.empty()) return if_empty;
  const double h = q * static_cast<double>(values.size() - 1);
  const size_t lo = std::min(values.size() - 1, static_cast<size_t>(std::floor(h)));
  const auto lo_it = values.begin() + static_cast<std::ptrdiff_t>(lo);
  std::nth_element(values.begin(), lo_it, values.end());
  const double frac = h - static_cast<double>(lo);
  if (frac <= 0.0 || lo + 1 == values.size()) return *lo_it;
  const double above = *std::min_element(lo_it + 1, values.end());  // the next rank
  return *lo_it + frac * (above - *lo_it);
}

/// The median: quantile 0.5, so the mean of the two middle values for an even count.
inline double median(std::vector<double> values,
                     double if_empty = std::numeric_limits<double>::quiet_NaN()) {
  return quantile(std::move(values), 0.5, if_empty);
}

}  // namespace retrace::stats
