#pragma once
// Indices grouped by bucket with a counting sort: the grid cells of keypoints, corners and
// matches (frontend spread, grid filter, window matching) without a list per cell.
#include <cstdint>
#include <vector>

namespace retrace {

/// Indices 0 .. bucket_of.size() - 1 grouped by their bucket: bucket b holds
/// order[start[b]] .. order[start[b + 1] - 1], in ascending index (the sort is stable).
struct Buckets {
  std::vector<uint32_t> start;  ///< n_buckets + 1 offsets into `order`
  std::vector<uint32_t> order;
};

/// `bucket_of[i]` must be below `n_buckets`.
inline Buckets bucket_by(const std::vector<uint32_t>& bucket_of, size_t n_buckets) {
  Buckets b;
  b.start.assign(n_buckets + 1, 0);
  for (const uint32_t k : bucket_of) ++b.start[k + 1];
  for (size_t k = 1; k < b.start.size(); ++k) b.start[k] += b.start[k - 1];
  b.order.resize(bucket_of.size());
  std::vector<uint32_t> fill(b.start.begin(), b.start.end() - 1);
  for (uint32_t i = 0; i < bucket_of.size(); ++i) b.order[fill[bucket_of[i]]++] = i;
  return b;
}

}  // namespace retrace
