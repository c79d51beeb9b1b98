#pragma once
// Saving a map where nobody is asked first (a robot's teach/stop): neither the drive nor what was
// at the path may be lost. The choices are the caller's; these say what is safe.
#include <filesystem>
#include <string>

namespace retrace {

/// Empty when a map may be written at `path` in place of what is there: nothing, an empty file,
/// or a Retrace map or route network outside a recording (check_replaceable_file's rule for an
/// output map). Otherwise why not, naming the path.
std::string why_not_replaceable_by_a_map(const std::filesystem::path& path);

/// The first of `NAME-1.EXT`, `NAME-2.EXT` ... beside `path` that does not exist; beside the
/// recording instead when `path` lies inside one.
std::filesystem::path free_map_name(const std::filesystem::path& path);

/// Keeps the map at `path` under `path.~N~` (the first free N, as `cp --backup=numbered` names
/// them) by a hard link, or a copy where links are not possible, so that `path` can then be
/// replaced atomically and holds a map at every moment. Returns the name kept. Throws InputError.
std::filesystem::path keep_previous_map(const std::filesystem::path& path);

}  // namespace retrace
