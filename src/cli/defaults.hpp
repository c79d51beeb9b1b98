#pragma once
#include <CLI/CLI.hpp>

#include <filesystem>
#include <string>

namespace retrace::cli {
/// The vocabulary used when none is given: $RETRACE_VOCAB, else the one shipped in data/vocab.
std::filesystem::path default_vocabulary();
/// A seed: decimal digits that fit in 64 bits (CLI11 alone wraps -1 and saturates overflows).
CLI::Validator seed_validator();
/// A whole number in [lo, hi]: "must be a whole number in [16, 4096], not '320.5'" (CLI11's
/// Range reads the text as a double and would call 320.5 out of range).
CLI::Validator int_range(long long lo, long long hi);
}  // namespace retrace::cli
