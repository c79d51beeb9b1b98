#pragma once
// Bag of binary words: a vocabulary tree built by hierarchical k-majority clustering of binary
// descriptors (k branches, L levels), TF-IDF weighting and L1 scoring (Galvez-Lopez & Tardos's
// scheme, our own implementation).
#include "retrace/features/descriptor.hpp"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace retrace {

using WordId = uint32_t;
using NodeId = uint32_t;

/// Sparse, L1-normalised word histogram, sorted by word id.
struct BowVector {
  std::vector<std::pair<WordId, float>> entries;
  bool empty() const { return entries.empty(); }
};

/// L1 similarity in [0, 1]: 1 - 0.5 * |a - b|_1 for L1-normalised vectors.
double bow_score(const BowVector& a, const BowVector& b);

struct VocabularyParams {
  int branching = 10;   ///< k
  int depth = 5;        ///< L
  int iterations = 10;  ///< k-majority iterations per node
  uint64_t seed = 1;
};

class Vocabulary {
 public:
  Vocabulary() = default;

  /// Trains from per-image descriptor sets (the image count drives the IDF weights).
  static Vocabulary train(const std::vector<std::vector<Descriptor>>& images,
                          const VocabularyParams& p, DescriptorType type = DescriptorType::Brief);

  /// Weighted word vector of a set of descriptors (L1-normalised).
  BowVector transform(const std::vector<Descriptor>& descriptors) const;
  WordId word(const Descriptor& d) const;

  /// Versioned binary file: magic, version, descriptor type and size, tree, checksum.
  void save(const std::filesystem::path& file) const;
  static Vocabulary load(const std::filesystem::path& file);  ///< throws InputError on bad files

  size_t size() const { return words_.size(); }
  size_t nodes() const { return nodes_.size(); }
  int branching() const { return k_; }
  int depth() const { return L_; }
  DescriptorType descriptor_type() const { return type_; }
  /// Throws InputError when the vocabulary is of other descriptors than `computed` (a frontend's),
  /// naming both; `who` begins the message ("teach", "repeat").
  void check_descriptor_type(DescriptorType computed, const std::string& who) const;
  bool empty() const { return words_.empty(); }
  uint64_t checksum() const { return checksum_; }

 private:
  struct Node {
    Descriptor descriptor{};
    uint32_t first_child = 0;  ///< children are contiguous; 0 = leaf (the root is never a child)
    uint16_t child_count = 0;
    uint16_t level = 0;
    float weight = 0;  ///< IDF, leaves only
    int32_t word = -1;
  };
  /// Leaf node of `d`: the nearest child at every level.
  uint32_t descend(const Descriptor& d) const;
  void cluster(std::vector<const Descriptor*>& items, uint32_t node, int level,
               uint64_t& rng_state);
  void finalize_words();
  /// Throws InputError unless the loaded tree is one every descent can walk safely.
  void check_tree(const std::string& file) const;
  uint64_t compute_checksum() const;

  int k_ = 10, L_ = 5, iterations_ = 10;
  DescriptorType type_ = DescriptorType::Brief;
  std::vector<Node> nodes_;
  std::vector<NodeId> words_;  ///< word id -> node
  uint64_t checksum_ = 0;
};

}  // namespace retrace
