#include "retrace/repeat/distance_transform.hpp"

#include <algorithm>

namespace retrace {

namespace {

/// One row of a chamfer pass: first the three neighbours in the row done before (`prev`, no
/// dependency between cells, so the loop vectorises), then the neighbour before in this row
/// (`step` -1 or +1), which depends on the cell just finished. The minimum of the same sums in
/// another order is the same float, so the result equals the textbook cell-by-cell loop.
void chamfer_row(float* row, const float* prev, int n, int step, float d1, float d2) {
  if (prev) {
    row[0] = std::min(row[0], prev[0] + d1);
    if (n > 1) {
      row[0] = std::min(row[0], prev[1] + d2);
      row[n - 1] = std::min({row[n - 1], prev[n - 1] + d1, prev[n - 2] + d2});
    }
    for (int x = 1; x + 1 < n; ++x)
      row[x] = std::min({row[x], prev[x] + d1, prev[x - 1] + d2, prev[x + 1] + d2});
  }
  if (step > 0)
    for (int x = 1; x < n; ++x) row[x] = std::min(row[x], row[x - 1] + d1);
  else
    for (int x = n - 2; x >= 0; --x) row[x] = std::min(row[x], row[x + 1] + d1);
}

}  // namespace

void distance_transform(std::vector<float>& dist, int n, float resolution, float none) {
  const float inf = 1e6f, d1 = 1.0f, d2 = 1.41421356f;
  for (auto& d : dist) d = d == 0 ? 0.0f : inf;
  auto row = [&](int y) { return dist.data() + static_cast<size_t>(y) * n; };
  for (int y = 0; y < n; ++y) chamfer_row(row(y), y > 0 ? row(y - 1) : nullptr, n, +1, d1, d2);
  for (int y = n - 1; y >= 0; --y)
    chamfer_row(row(y), y + 1 < n ? row(y + 1) : nullptr, n, -1, d1, d2);
  for (auto& d : dist) d = d >= inf ? none : d * resolution;
}

}  // namespace retrace
