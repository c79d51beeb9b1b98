#pragma once
#include <CLI/CLI.hpp>

#include <filesystem>
#include <string>

namespace retrace::cli {
/// The vocabulary used when none is given: $RETRACE_VOCAB, else the one shipped in data/vocab.
std::filesystem::path default_vocabulary();
/// A seed: decimal digits that fit in 64 bits (CLI11 alone wraps -1 and saturates overflows).
CLI::Validator seed_validator();
}  // namespace retrace::cli
