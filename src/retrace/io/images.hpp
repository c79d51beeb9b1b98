#pragma once
#include <opencv2/core.hpp>

#include <filesystem>
#include <vector>

namespace retrace {
/// Image files named by `inputs`: files as given, folders expanded to their .png/.jpg/.jpeg/.bmp
/// files in name order (numeric names in numeric order). Throws InputError when nothing is found.
std::vector<std::filesystem::path> list_images(const std::vector<std::filesystem::path>& inputs);
/// Encodes `image` by the file's extension and writes it with every write checked (write_file in
/// common/binary_io.hpp): a full disk is an InputError naming the file, never a short image.
void write_image(const std::filesystem::path& file, const cv::Mat& image);
}  // namespace retrace
