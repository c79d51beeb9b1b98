#pragma once
// Inverted index over BoW vectors (and the direct index per entry) for place recognition.
#include "retrace/bow/vocabulary.hpp"

#include <functional>
#include <optional>

namespace retrace {

using EntryId = uint32_t;

struct QueryResult {
  EntryId entry;
  double score;
};

struct QueryOptions {
  size_t max_results = 5;
  /// Only entries with id in [min_id, max_id] (a window), when set.
  std::optional<EntryId> min_id, max_id;
  /// Ignore the newest `exclude_recent` entries (loop detection during teach).
  size_t exclude_recent = 0;
  /// Optional extra filter.
  std::function<bool(EntryId)> accept;
};

class BowDatabase {
 public:
  explicit BowDatabase(const Vocabulary* voc = nullptr) : voc_(voc) {}
  EntryId add(BowVector v, FeatureVector fv = {});
  std::vector<QueryResult> query(const BowVector& q, const QueryOptions& opt = {}) const;
  size_t size() const { return vectors_.size(); }
  const BowVector& vector(EntryId e) const { return vectors_.at(e); }
  const FeatureVector& features(EntryId e) const { return direct_.at(e); }
  void clear();

 private:
  const Vocabulary* voc_;
  std::vector<std::vector<std::pair<EntryId, float>>> inverted_;
  std::vector<BowVector> vectors_;
  std::vector<FeatureVector> direct_;
  mutable std::vector<float> acc_;
};

}  // namespace retrace
