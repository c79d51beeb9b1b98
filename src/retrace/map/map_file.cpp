#include "retrace/map/map_file.hpp"

#include "retrace/common/config.hpp"
#include "retrace/common/output_path.hpp"

namespace retrace {
namespace fs = std::filesystem;

std::string why_not_replaceable_by_a_map(const fs::path& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) return {};
  if (!fs::is_regular_file(st)) return "map " + path.string() + " is not a regular file";
  try {
    check_replaceable_file(fs::canonical(path), OutputKind::MapFile, "map", path.string());
  } catch (const InputError& e) {
    return e.what();
  }
  return {};
}

fs::path free_map_name(const fs::path& path) {
  const fs::path absolute = fs::absolute(path).lexically_normal();
  const fs::path recording = enclosing_recording(absolute.parent_path());
  const fs::path dir = recording.empty() ? absolute.parent_path() : recording.parent_path();
  const std::string stem = absolute.stem().string(), ext = absolute.extension().string();
  std::error_code ec;
  for (int n = 1;; ++n) {
    const fs::path candidate = dir / (stem + "-" + std::to_string(n) + ext);
    if (!fs::exists(fs::symlink_status(candidate, ec))) return candidate;
  }
}

fs::path keep_previous_map(const fs::path& path) {
  std::error_code ec;
  // The file itself, not a symbolic link to it: the new map replaces what the link points to.
  const fs::path file = fs::canonical(path, ec);
  if (ec) throw InputError("cannot keep the previous map " + path.string() + ": " + ec.message());
  for (int n = 1;; ++n) {
    fs::path kept = path;
    kept += ".~" + std::to_string(n) + "~";
    if (fs::exists(fs::symlink_status(kept, ec))) continue;
    fs::create_hard_link(file, kept, ec);
    if (ec) {
      ec.clear();
      fs::copy_file(file, kept, ec);
    }
    if (ec) {
      std::error_code ignored;
      fs::remove(kept, ignored);  // a partial copy is no map
      throw InputError("cannot keep the previous map " + path.string() + " as " + kept.string() +
                       ": " + ec.message());
    }
    fsync_dir(kept.parent_path());
    return kept;
  }
}

}  // namespace retrace
