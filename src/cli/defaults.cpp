#include "cli/defaults.hpp"

#include "retrace/common/config.hpp"

#include <unistd.h>

#include <charconv>
#include <cstdint>

namespace retrace::cli {

std::filesystem::path default_vocabulary() {
  if (const char* env = std::getenv("RETRACE_VOCAB")) return env;
  namespace fs = std::filesystem;
  // Installed next to the executable's source tree: build/retrace -> ../data/vocab.
  std::vector<fs::path> candidates{fs::path(RETRACE_SOURCE_DIR) / "data/vocab/default.rvoc"};
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n > 0) {
    buf[n] = 0;
    candidates.push_back(fs::path(buf).parent_path().parent_path() / "data/vocab/default.rvoc");
  }
  for (const auto& c : candidates)
    if (fs::exists(c)) return c;
  throw InputError(
      "no vocabulary found: pass --vocab FILE or set RETRACE_VOCAB (see docs/vocabulary.md)");
}

CLI::Validator seed_validator() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        uint64_t v = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
        if (s.empty() || s[0] == '-' || s[0] == '+' || ec != std::errc() ||
            end != s.data() + s.size())
          return "seed must be an integer in [0, 18446744073709551615], not '" + s + "'";
        return {};
      },
      "UINT64");
}

CLI::Validator int_range(long long lo, long long hi) {
  return CLI::Validator(
      [lo, hi](std::string& s) -> std::string {
        long long v = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
        const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
        if (s.empty() || ec == std::errc::invalid_argument || end != s.data() + s.size())
          return "must be a whole number in " + range + ", not '" + s + "'";
        if (ec != std::errc() || v < lo || v > hi) return "must be in " + range + ", not " + s;
        return {};
      },
      "INT in [" + std::to_string(lo) + " - " + std::to_string(hi) + "]");
}

}  // namespace retrace::cli
