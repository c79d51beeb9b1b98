#include "retrace/common/config.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

namespace retrace {
namespace {

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
      diagonal = above;
    }
  }
  return row[b.size()];
}

/// Numbers in messages: whole numbers in full (100000, not 1e+05), others the shortest exact form.
std::string number(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e15)
    return std::to_string(static_cast<long long>(v));
  return shortest_decimal(v);
}

}  // namespace

std::string closest_key(const std::string& key, const std::vector<std::string>& known) {
  std::string best;
  size_t best_distance = std::max<size_t>(2, key.size() / 3) + 1;  // further is no typo
  bool best_is_prefix = false;
  for (const auto& k : known) {
    const size_t d = edit_distance(key, k);
    // On a tie, a key the typed one abbreviates wins (cluster_max_dist: cluster_max_distance).
    const bool prefix = k.compare(0, key.size(), key) == 0;
    if (d < best_distance || (d == best_distance && prefix && !best_is_prefix && !best.empty()))
      best_distance = d, best = k, best_is_prefix = prefix;
  }
  return best;
}

std::string shortest_decimal(double v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

void ConfigCheck::fail(const std::string& key, const std::string& what) const {
  throw InputError(context_ + ": '" + prefix_ + key + "' " + what);
}
void ConfigCheck::finite(const char* key, double v) const {
  if (!std::isfinite(v)) fail(key, "must be finite, not " + number(v));
}
void ConfigCheck::positive(const char* key, double v) const {
  finite(key, v);
  if (!(v > 0)) fail(key, "must be > 0, not " + number(v));
}
void ConfigCheck::non_negative(const char* key, double v) const {
  finite(key, v);
  if (!(v >= 0)) fail(key, "must be >= 0, not " + number(v));
}
void ConfigCheck::in_range(const char* key, double v, double lo, double hi) const {
  finite(key, v);
  if (!(v >= lo && v <= hi))
    fail(key, "must be in [" + number(lo) + ", " + number(hi) + "], not " + number(v));
}
void ConfigCheck::less(const char* low_key, double low, const char* high_key, double high) const {
  finite(low_key, low);
  finite(high_key, high);
  if (!(low < high))
    fail(low_key, std::string("(").append(number(low)).append(") must be below '") + prefix_ +
                      high_key + "' (" + number(high) + ")");
}
void ConfigCheck::one_of(const char* key, const std::string& v,
                         const std::vector<std::string>& allowed) const {
  if (std::find(allowed.begin(), allowed.end(), v) != allowed.end()) return;
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  fail(key, "must be one of " + list + ", not '" + v + "'");
}

}  // namespace retrace
