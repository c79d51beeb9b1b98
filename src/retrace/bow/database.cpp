#include "retrace/bow/database.hpp"

#include <algorithm>

namespace retrace {

EntryId BowDatabase::add(BowVector v) {
  const EntryId id = static_cast<EntryId>(vectors_.size());
  for (const auto& [w, x] : v.entries) {
    if (w >= inverted_.size()) inverted_.resize(size_t{w} + 1);
    inverted_[w].emplace_back(id, x);
  }
  vectors_.push_back(std::move(v));
  return id;
}

void BowDatabase::clear() {
  inverted_.clear();
  vectors_.clear();
}

namespace {

/// The id range [lo, hi] a query may return; empty (lo > hi) when nothing qualifies.
std::pair<EntryId, EntryId> query_range(const QueryOptions& opt, size_t entries) {
  const EntryId newest = static_cast<EntryId>(entries - 1);
  const EntryId lo = opt.min_id.value_or(0);
  EntryId hi = std::min(opt.max_id.value_or(newest), newest);
  if (opt.exclude_recent > 0) {
    if (opt.exclude_recent > newest) return {1, 0};
    hi = std::min<EntryId>(hi, newest - static_cast<EntryId>(opt.exclude_recent));
  }
  return {lo, hi};
}

}  // namespace

std::vector<QueryResult> BowDatabase::query(const BowVector& q, const QueryOptions& opt) const {
  std::vector<QueryResult> out;
  if (vectors_.empty() || q.empty()) return out;
  const auto [lo, hi] = query_range(opt, vectors_.size());
  if (lo > hi) return out;
  // One accumulator per thread, sized to the window: concurrent queries never share it and a
  // small window never clears a buffer the size of the database.
  thread_local std::vector<float> acc;
  acc.assign(size_t{hi} - lo + 1, 0.f);
  const auto before_lo = [](const Posting& p, EntryId id) { return p.first < id; };
  // L1 score = sum over common words of min(q_w, v_w) (both L1-normalised).
  for (const auto& [w, x] : q.entries) {
    if (w >= inverted_.size()) continue;
    const auto& posting = inverted_[w];
    auto it =
        lo == 0 ? posting.begin() : std::lower_bound(posting.begin(), posting.end(), lo, before_lo);
    for (; it != posting.end() && it->first <= hi; ++it)
      acc[it->first - lo] += std::min(x, it->second);
  }
  for (EntryId e = lo; e <= hi; ++e) {
    const float s = acc[e - lo];
    if (s <= 0) continue;
    if (opt.accept && !opt.accept(e)) continue;
    out.push_back({e, s});
  }
  const size_t n = std::min(opt.max_results, out.size());
  std::partial_sort(out.begin(), out.begin() + n, out.end(),
                    [](const QueryResult& a, const QueryResult& b) {
                      return a.score != b.score ? a.score > b.score : a.entry < b.entry;
                    });
  out.resize(n);
  return out;
}

}  // namespace retrace
