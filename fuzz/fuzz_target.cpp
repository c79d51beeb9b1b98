// One libFuzzer binary per reader; RETRACE_FUZZ_TARGET names it (set by fuzz/CMakeLists.txt).
#include "fuzz/entries.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  retrace::fuzz::run(RETRACE_FUZZ_TARGET, data, size);
  return 0;
}
