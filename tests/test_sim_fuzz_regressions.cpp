// Replays every input kept in tests/fuzz_regressions/TARGET/ (inputs that once crashed a reader,
// found by scripts/fuzz.sh or reported) through the fuzz entry points: each must now end in a
// clear InputError or load, never crash or throw anything else.
#include "fuzz/entries.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

namespace fs = std::filesystem;

TEST(FuzzRegressions, KeptInputsNoLongerCrashTheReaders) {
  const fs::path root = fs::path(RETRACE_SOURCE_DIR) / "tests" / "fuzz_regressions";
  int replayed = 0;
  for (const auto& target : retrace::fuzz::targets()) {
    if (!fs::is_directory(root / target)) continue;  // nothing kept for this reader yet
    for (const auto& e : fs::directory_iterator(root / target)) {
      if (!e.is_regular_file() || e.path().filename() == "README.md") continue;
      std::ifstream in(e.path(), std::ios::binary);
      const std::vector<uint8_t> bytes{std::istreambuf_iterator<char>(in), {}};
      EXPECT_NO_THROW(retrace::fuzz::run(target, bytes.data(), bytes.size())) << e.path();
      ++replayed;
    }
  }
  EXPECT_GT(replayed, 0) << "no kept inputs found under " << root;
}
