#pragma once
// Fuzzing entry points of the file readers, shared by the libFuzzer targets and the regression
// test that replays the inputs kept in tests/fuzz_regressions. Each accepts any bytes: a clear
// InputError is the expected outcome of bad input; anything else (a crash, another exception
// type, a sanitizer report) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace retrace::fuzz {

/// The fuzz targets by name: map, vocabulary, scenario, run_dir.
std::vector<std::string> targets();

/// Runs target `name` on one input. Throws only for bugs (never InputError).
void run(const std::string& name, const uint8_t* data, size_t size);

}  // namespace retrace::fuzz
