#include "retrace/bow/database.hpp"

#include <algorithm>

namespace retrace {

EntryId BowDatabase::add(BowVector v, FeatureVector fv) {
  const EntryId id = static_cast<EntryId>(vectors_.size());
  for (const auto& [w, x] : v.entries) {
    if (w >= inverted_.size()) inverted_.resize(size_t{w} + 1);
    inverted_[w].emplace_back(id, x);
  }
  vectors_.push_back(std::move(v));
  direct_.push_back(std::move(fv));
  return id;
}

void BowDatabase::clear() {
  inverted_.clear();
  vectors_.clear();
  direct_.clear();
}

std::vector<QueryResult> BowDatabase::query(const BowVector& q, const QueryOptions& opt) const {
  std::vector<QueryResult> out;
  if (vectors_.empty() || q.empty()) return out;
  acc_.assign(vectors_.size(), 0.f);
  // L1 score = sum over common words of min(q_w, v_w) (both L1-normalised).
  for (const auto& [w, x] : q.entries) {
    if (w >= inverted_.size()) continue;
    for (const auto& [e, y] : inverted_[w]) acc_[e] += std::min(x, y);
  }
  const EntryId newest = static_cast<EntryId>(vectors_.size() - 1);
  EntryId lo = opt.min_id.value_or(0), hi = opt.max_id.value_or(newest);
  if (opt.exclude_recent > 0) {
    if (opt.exclude_recent > newest) return out;
    hi = std::min<EntryId>(hi, newest - static_cast<EntryId>(opt.exclude_recent));
  }
  hi = std::min(hi, newest);
  for (EntryId e = lo; e <= hi && e <= newest; ++e) {
    if (acc_[e] <= 0) continue;
    if (opt.accept && !opt.accept(e)) continue;
    out.push_back({e, acc_[e]});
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
