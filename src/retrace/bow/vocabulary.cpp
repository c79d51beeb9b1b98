#include "retrace/bow/vocabulary.hpp"

#include "retrace/common/binary_io.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace retrace {
namespace {

constexpr char kMagic[8] = {'R', 'T', 'V', 'O', 'C', 'A', 'B', '\0'};
constexpr uint32_t kVersion = 1;

uint64_t splitmix(uint64_t& s) {
  uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// Bitwise majority of a set of descriptors: the binary "mean".
Descriptor majority(const std::vector<const Descriptor*>& items) {
  std::array<int, 256> ones{};
  for (const Descriptor* d : items)
    for (int w = 0; w < 4; ++w) {
      uint64_t x = (*d)[w];
      while (x) {
        ones[w * 64 + std::countr_zero(x)]++;
        x &= x - 1;
      }
    }
  Descriptor out{0, 0, 0, 0};
  const int half = static_cast<int>(items.size());
  for (int b = 0; b < 256; ++b)
    if (2 * ones[b] > half) out[b >> 6] |= uint64_t{1} << (b & 63);
  return out;
}

}  // namespace

double bow_score(const BowVector& a, const BowVector& b) {
  // For L1-normalised non-negative vectors: 1 - 0.5 |a - b|_1 = sum over common words of min.
  double s = 0;
  auto i = a.entries.begin(), j = b.entries.begin();
  while (i != a.entries.end() && j != b.entries.end()) {
    if (i->first < j->first)
      ++i;
    else if (j->first < i->first)
      ++j;
    else
      s += std::min(i->second, j->second), ++i, ++j;
  }
  return s;
}

Vocabulary Vocabulary::train(const std::vector<std::vector<Descriptor>>& images,
                             const VocabularyParams& p, DescriptorType type) {
  if (p.branching < 2 || p.depth < 1 || p.branching > 64)
    throw InputError("vocabulary: need 2 <= k <= 64, L >= 1");
  Vocabulary v;
  v.k_ = p.branching;
  v.L_ = p.depth;
  v.iterations_ = p.iterations;
  v.type_ = type;
  std::vector<const Descriptor*> all;
  for (const auto& img : images)
    for (const auto& d : img) all.push_back(&d);
  if (all.empty()) throw InputError("vocabulary: no descriptors to train on");
  v.nodes_.push_back(Node{});  // root
  uint64_t rng = p.seed;
  v.cluster(all, 0, 0, rng);
  v.finalize_words();
  // IDF: log(N / n_i), n_i = images containing word i (unseen words count as the rarest).
  std::vector<int> df(v.words_.size(), 0);
  for (const auto& img : images) {
    std::vector<WordId> ws;
    for (const auto& d : img) ws.push_back(v.word(d));
    std::sort(ws.begin(), ws.end());
    ws.erase(std::unique(ws.begin(), ws.end()), ws.end());
    for (WordId w : ws) df[w]++;
  }
  const double n = static_cast<double>(images.size());
  for (size_t w = 0; w < v.words_.size(); ++w)
    v.nodes_[v.words_[w]].weight = static_cast<float>(std::log(n / std::max(1, df[w])));
  v.checksum_ = v.compute_checksum();
  return v;
}

void Vocabulary::cluster(std::vector<const Descriptor*>& items, uint32_t node, int level,
                         uint64_t& rng) {
  nodes_[node].level = static_cast<uint16_t>(level);
  if (level >= L_ || items.empty()) return;
  const int k = k_;
  std::vector<Descriptor> centres;
  if (static_cast<int>(items.size()) <= k) {
    for (const Descriptor* d : items) centres.push_back(*d);
  } else {
    // k-means++ seeding with Hamming distances.
    centres.push_back(*items[splitmix(rng) % items.size()]);
    std::vector<double> dist(items.size(), std::numeric_limits<double>::max());
    while (static_cast<int>(centres.size()) < k) {
      double total = 0;
      for (size_t i = 0; i < items.size(); ++i) {
        const double h = hamming(*items[i], centres.back());
        dist[i] = std::min(dist[i], h * h);
        total += dist[i];
      }
      if (total <= 0) break;
      double r = (splitmix(rng) >> 11) * (1.0 / 9007199254740992.0) * total;
      size_t pick = 0;
      for (; pick + 1 < items.size(); ++pick) {
        r -= dist[pick];
        if (r <= 0) break;
      }
      centres.push_back(*items[pick]);
    }
    // k-majority iterations.
    std::vector<int> assign(items.size(), -1);
    for (int it = 0; it < iterations_; ++it) {
      bool changed = false;
      for (size_t i = 0; i < items.size(); ++i) {
        int best = 0, bd = 257;
        for (size_t c = 0; c < centres.size(); ++c) {
          const int h = hamming(*items[i], centres[c]);
          if (h < bd) bd = h, best = static_cast<int>(c);
        }
        if (assign[i] != best) assign[i] = best, changed = true;
      }
      if (!changed) break;
      std::vector<std::vector<const Descriptor*>> groups(centres.size());
      for (size_t i = 0; i < items.size(); ++i) groups[assign[i]].push_back(items[i]);
      for (size_t c = 0; c < centres.size(); ++c)
        if (!groups[c].empty()) centres[c] = majority(groups[c]);
    }
  }
  // Final assignment, dropping empty clusters.
  std::vector<std::vector<const Descriptor*>> groups(centres.size());
  for (const Descriptor* d : items) {
    int best = 0, bd = 257;
    for (size_t c = 0; c < centres.size(); ++c) {
      const int h = hamming(*d, centres[c]);
      if (h < bd) bd = h, best = static_cast<int>(c);
    }
    groups[best].push_back(d);
  }
  const uint32_t first = static_cast<uint32_t>(nodes_.size());
  uint16_t count = 0;
  std::vector<size_t> used;
  for (size_t c = 0; c < centres.size(); ++c) {
    if (groups[c].empty()) continue;
    Node n;
    n.descriptor = centres[c];
    nodes_.push_back(n);
    used.push_back(c);
    ++count;
  }
  nodes_[node].first_child = first;
  nodes_[node].child_count = count;
  for (uint16_t i = 0; i < count; ++i) cluster(groups[used[i]], first + i, level + 1, rng);
}

void Vocabulary::finalize_words() {
  words_.clear();
  for (size_t i = 0; i < nodes_.size(); ++i) {
    nodes_[i].word = -1;  // word ids come from the tree, never from a file
    if (nodes_[i].child_count == 0 && i != 0) {
      nodes_[i].word = static_cast<int32_t>(words_.size());
      words_.push_back(static_cast<NodeId>(i));
    }
  }
}

void Vocabulary::check_tree(const std::string& file) const {
  const auto fail = [&](const std::string& what) {
    throw InputError("vocabulary " + file + ": " + what);
  };
  if (k_ < 2 || k_ > 64) fail("branching factor k = " + std::to_string(k_) + " outside [2, 64]");
  if (L_ < 1 || L_ > 16) fail("depth L = " + std::to_string(L_) + " outside [1, 16]");
  if (nodes_.empty()) fail("no nodes");
  if (nodes_[0].child_count == 0) fail("the root has no children (no words)");
  // 64-bit arithmetic: a 32-bit first_child + child_count could wrap and pass the bounds check.
  const uint64_t count = nodes_.size();
  for (size_t i = 0; i < nodes_.size(); ++i) {
    const Node& n = nodes_[i];
    const std::string node = "node " + std::to_string(i);
    if (n.child_count > 0) {
      const uint64_t first = n.first_child, end = first + n.child_count;
      // Children after their parent: every descent ends, whatever the file says.
      if (first <= i || end > count) fail("corrupt tree (" + node + " has children out of range)");
      if (n.child_count > k_) fail("corrupt tree (" + node + " has more than k children)");
    } else if (!std::isfinite(n.weight) || n.weight < 0) {
      fail(node + ": weight must be finite and >= 0");
    }
  }
}

uint32_t Vocabulary::descend(const Descriptor& d) const {
  uint32_t n = 0;
  while (nodes_[n].child_count > 0) {
    const Node& node = nodes_[n];
    uint32_t best = node.first_child;
    int bd = 257;
    for (uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
      const int h = hamming(d, nodes_[c].descriptor);
      if (h < bd) bd = h, best = c;
    }
    n = best;
  }
  return n;
}

WordId Vocabulary::word(const Descriptor& d) const {
  return static_cast<WordId>(nodes_[descend(d)].word);
}

void Vocabulary::check_descriptor_type(DescriptorType computed, const std::string& who) const {
  if (type_ != computed)
    throw InputError(who + ": the vocabulary is of " + descriptor_name(type_) +
                     " descriptors, the frontend computes " + descriptor_name(computed) +
                     " (frontend.descriptor, or a vocabulary trained with --descriptor)");
}

BowVector Vocabulary::transform(const std::vector<Descriptor>& descriptors) const {
  BowVector v;
  if (empty()) return v;
  std::vector<std::pair<WordId, float>> raw;
  raw.reserve(descriptors.size());
  for (const Descriptor& d : descriptors) {
    const uint32_t n = descend(d);
    if (nodes_[n].weight > 0)
      raw.emplace_back(static_cast<WordId>(nodes_[n].word), nodes_[n].weight);
  }
  std::sort(raw.begin(), raw.end(), [](auto& a, auto& b) { return a.first < b.first; });
  double total = 0;
  for (const auto& [w, x] : raw) {
    if (!v.entries.empty() && v.entries.back().first == w)
      v.entries.back().second += x;
    else
      v.entries.emplace_back(w, x);
    total += x;
  }
  if (total > 0)
    for (auto& e : v.entries) e.second = static_cast<float>(e.second / total);
  return v;
}

uint64_t Vocabulary::compute_checksum() const {
  static_assert(sizeof(Node) == 48, "vocabulary node layout is part of the file format");
  return checksum64(reinterpret_cast<const uint8_t*>(nodes_.data()), nodes_.size() * sizeof(Node));
}

void Vocabulary::save(const std::filesystem::path& file) const {
  if (empty()) throw InputError("vocabulary: refusing to save an empty vocabulary");
  BinaryWriter w;
  w.put_bytes(kMagic, 8);
  w.put<uint32_t>(kVersion);
  w.put<uint8_t>(static_cast<uint8_t>(type_));
  w.put<uint8_t>(32);  // descriptor bytes
  w.put<uint16_t>(0);
  w.put<uint32_t>(static_cast<uint32_t>(k_));
  w.put<uint32_t>(static_cast<uint32_t>(L_));
  w.put_vector(nodes_);
  w.seal();
  atomic_write(file, w.buffer());
}

Vocabulary Vocabulary::load(const std::filesystem::path& file) {
  const auto bytes = read_checked_file(file, "vocabulary");
  BinaryReader r(bytes.data(), bytes.size(), "vocabulary " + file.string());
  char magic[8];
  r.get_bytes(magic, 8);
  if (std::memcmp(magic, kMagic, 8) != 0)
    throw InputError(file.string() + " is not a Retrace vocabulary");
  const auto version = r.get<uint32_t>();
  if (version != kVersion)
    throw InputError("vocabulary " + file.string() + " has version " + std::to_string(version) +
                     ", this build reads version " + std::to_string(kVersion));
  Vocabulary v;
  const auto type = r.get<uint8_t>();
  if (type > 1 || r.get<uint8_t>() != 32)
    throw InputError("vocabulary " + file.string() +
                     ": unsupported descriptor type or size (BRIEF or ORB, 32 bytes)");
  v.type_ = static_cast<DescriptorType>(type);
  r.get<uint16_t>();
  v.k_ = static_cast<int>(r.get<uint32_t>());
  v.L_ = static_cast<int>(r.get<uint32_t>());
  v.nodes_ = r.get_vector<Node>();
  v.check_tree(file.string());
  v.finalize_words();
  v.checksum_ = v.compute_checksum();
  return v;
}

}  // namespace retrace
