#pragma once
// Inverted index over BoW vectors for place recognition.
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

/// Entries get consecutive ids in the order they are added; every posting list is therefore
/// sorted by entry id, which lets a windowed query touch only the window's postings.
class BowDatabase {
 public:
  explicit BowDatabase(const Vocabulary* voc = nullptr) : voc_(voc) {}
  EntryId add(BowVector v);
  /// Best entries by L1 score, highest first (ties: lower id first). Costs what the window holds
  /// (plus a binary search per query word), not the whole database. Safe to call from several
  /// threads at once as long as nobody adds entries meanwhile.
  std::vector<QueryResult> query(const BowVector& q, const QueryOptions& opt = {}) const;
  size_t size() const { return vectors_.size(); }
  const BowVector& vector(EntryId e) const { return vectors_.at(e); }
  void clear();

 private:
  using Posting = std::pair<EntryId, float>;
  const Vocabulary* voc_;
  std::vector<std::vector<Posting>> inverted_;
  std::vector<BowVector> vectors_;
};

}  // namespace retrace
