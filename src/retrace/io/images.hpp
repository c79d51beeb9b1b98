#pragma once
#include <filesystem>
#include <vector>

namespace retrace {
/// Image files named by `inputs`: files as given, folders expanded to their .png/.jpg/.jpeg/.bmp
/// files in name order (numeric names in numeric order). Throws InputError when nothing is found.
std::vector<std::filesystem::path> list_images(const std::vector<std::filesystem::path>& inputs);
}  // namespace retrace
