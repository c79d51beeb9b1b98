#pragma once
// Scratch folders for tests: in the temporary directory (ctest points TMPDIR at a folder of the
// build tree, see tests/CMakeLists.txt), named after the test's purpose and the process, so that
// tests running in parallel and two builds testing at once never share one.
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace retrace::test {

/// `retrace_NAME_PID` in the temporary directory (not created).
inline std::filesystem::path scratch_path(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("retrace_" + name + "_" + std::to_string(::getpid()));
}

/// A fresh, empty scratch folder, removed with everything in it when the object goes.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name) : path_(scratch_path(name)) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  operator const std::filesystem::path&() const { return path_; }
  std::filesystem::path operator/(const std::filesystem::path& p) const { return path_ / p; }
  std::string string() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace retrace::test
