#pragma once
#include <vector>

namespace retrace {

/// In place: cells holding 0 are obstacles, any other value free; afterwards each cell holds the
/// distance (in units of `resolution`) to the nearest obstacle cell, `none` where there is none.
/// Two-pass chamfer (3-4 weights, 1 and sqrt 2), on an n x n grid stored row by row.
void distance_transform(std::vector<float>& cells, int n, float resolution, float none = 1e3f);

}  // namespace retrace
