#pragma once
#include <filesystem>
#include <string>

namespace retrace::cli {
/// The vocabulary used when none is given: $RETRACE_VOCAB, else the one shipped in data/vocab.
std::filesystem::path default_vocabulary();
}  // namespace retrace::cli
