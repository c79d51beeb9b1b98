#include "retrace/io/images.hpp"

#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>

namespace retrace {

std::vector<std::filesystem::path> list_images(const std::vector<std::filesystem::path>& inputs) {
  namespace fs = std::filesystem;
  auto is_image = [](const fs::path& p) {
    auto e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), ::tolower);
    return e == ".png" || e == ".jpg" || e == ".jpeg" || e == ".bmp";
  };
  auto numeric_less = [](const fs::path& a, const fs::path& b) {
    const auto sa = a.stem().string(), sb = b.stem().string();
    const bool na = !sa.empty() && std::all_of(sa.begin(), sa.end(), ::isdigit);
    const bool nb = !sb.empty() && std::all_of(sb.begin(), sb.end(), ::isdigit);
    if (na && nb && sa.size() < 18 && sb.size() < 18) return std::stoll(sa) < std::stoll(sb);
    return a.filename() < b.filename();
  };
  std::vector<fs::path> out;
  for (const auto& in : inputs) {
    std::error_code ec;  // a path the file system refuses (too long, ...) is reported below
    if (fs::is_directory(in, ec)) {
      std::vector<fs::path> dir;
      for (const auto& e : fs::directory_iterator(in))
        if (e.is_regular_file() && is_image(e.path())) dir.push_back(e.path());
      std::sort(dir.begin(), dir.end(), numeric_less);
      out.insert(out.end(), dir.begin(), dir.end());
    } else if (fs::is_regular_file(in, ec)) {
      out.push_back(in);
    } else {
      throw InputError("no such image or folder: " + in.string());
    }
  }
  if (out.empty()) throw InputError("no images found in the given inputs");
  return out;
}

void write_image(const std::filesystem::path& file, const cv::Mat& image) {
  std::vector<uint8_t> bytes;
  bool ok = false;
  try {
    ok = !image.empty() && cv::imencode(file.extension().string(), image, bytes);
  } catch (const cv::Exception& e) {
    throw InputError("cannot encode image " + file.string() + ": " + e.what());
  }
  if (!ok) throw InputError("cannot encode image " + file.string());
  write_file(file, bytes);
}

}  // namespace retrace
