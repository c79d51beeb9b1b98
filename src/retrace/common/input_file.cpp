#include "retrace/common/input_file.hpp"

#include <yaml-cpp/exceptions.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

namespace retrace {
namespace fs = std::filesystem;

namespace {

/// "1572864 bytes (1.5 MiB)": exact, and readable.
std::string bytes_text(uintmax_t n) {
  char buf[64];
  if (n >= (uintmax_t{1} << 20))
    std::snprintf(buf, sizeof buf, "%ju bytes (%.1f MiB)", n, static_cast<double>(n) / (1 << 20));
  else if (n >= (uintmax_t{1} << 10))
    std::snprintf(buf, sizeof buf, "%ju bytes (%.1f KiB)", n, static_cast<double>(n) / (1 << 10));
  else
    std::snprintf(buf, sizeof buf, "%ju bytes", n);
  return buf;
}

}  // namespace

uintmax_t check_input_file(const fs::path& file, const std::string& what, uintmax_t max_bytes) {
  std::error_code ec;
  const fs::file_status st = fs::status(file, ec);
  if (ec && ec.value() == ELOOP)
    throw InputError(what + " " + file.string() + ": a loop of symbolic links");
  if (ec || !fs::exists(st)) {
    if (fs::is_symlink(fs::symlink_status(file, ec)))
      throw InputError(what + " " + file.string() + ": a symbolic link to nothing");
    throw InputError("missing " + what + " " + file.string());
  }
  if (fs::is_directory(st))
    throw InputError(what + " " + file.string() + " is a folder, not a file");
  if (!fs::is_regular_file(st))
    throw InputError(what + " " + file.string() +
                     " is not a regular file (device, FIFO or socket)");
  const uintmax_t size = fs::file_size(file, ec);
  if (ec) throw InputError("cannot read " + what + " " + file.string() + ": " + ec.message());
  if (size > max_bytes)
    throw InputError(what + " " + file.string() + " is " + bytes_text(size) +
                     ", beyond the limit of " + bytes_text(max_bytes) + " for this file");
  return size;
}

std::string read_text_file(const fs::path& file, const std::string& what, size_t max_bytes) {
  const uintmax_t size = check_input_file(file, what, max_bytes);
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw InputError("cannot read " + what + " " + file.string() + ": " + std::strerror(errno));
  std::string text;
  text.resize(static_cast<size_t>(size));
  in.read(text.data(), static_cast<std::streamsize>(size));
  text.resize(static_cast<size_t>(in.gcount()));
  // A file that grew since: read no more than the cap.
  if (in && in.peek() != std::char_traits<char>::eof())
    throw InputError(what + " " + file.string() + " grew beyond the limit of " +
                     bytes_text(max_bytes) + " while being read");
  if (in.bad()) throw InputError("cannot read " + what + " " + file.string() + ": read error");
  return text;
}

namespace {

uint32_t be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}
uint16_t be16(const uint8_t* p) {
  return static_cast<uint16_t>((p[0] << 8) | p[1]);
}
int32_t le32(const uint8_t* p) {
  return static_cast<int32_t>(uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) |
                              (uint32_t{p[3]} << 24));
}

/// JPEG: the first start-of-frame marker's height and width, walking the segments.
std::optional<cv::Size> jpeg_size(std::ifstream& in) {
  in.seekg(2);
  for (int segments = 0; segments < 10000; ++segments) {
    uint8_t m[4];
    if (!in.read(reinterpret_cast<char*>(m), 2)) return std::nullopt;
    if (m[0] != 0xFF) return std::nullopt;
    while (m[1] == 0xFF)  // fill bytes
      if (!in.read(reinterpret_cast<char*>(m + 1), 1)) return std::nullopt;
    const uint8_t marker = m[1];
    if (marker == 0xD8 || (marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) continue;
    if (marker == 0xD9 || marker == 0xDA) return std::nullopt;  // end, or scan before a frame
    if (!in.read(reinterpret_cast<char*>(m), 2)) return std::nullopt;
    const uint16_t len = be16(m);
    if (len < 2) return std::nullopt;
    const bool sof =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (sof) {
      uint8_t f[5];
      if (len < 7 || !in.read(reinterpret_cast<char*>(f), 5)) return std::nullopt;
      return cv::Size(be16(f + 3), be16(f + 1));
    }
    in.seekg(len - 2, std::ios::cur);
  }
  return std::nullopt;
}

}  // namespace

std::optional<cv::Size> image_header_size(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  std::array<uint8_t, 26> h{};
  in.read(reinterpret_cast<char*>(h.data()), h.size());
  const auto got = static_cast<size_t>(in.gcount());
  in.clear();
  static const uint8_t png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (got >= 24 && std::memcmp(h.data(), png, 8) == 0 && std::memcmp(h.data() + 12, "IHDR", 4) == 0)
    return cv::Size(static_cast<int>(std::min<uint32_t>(be32(h.data() + 16), 1u << 30)),
                    static_cast<int>(std::min<uint32_t>(be32(h.data() + 20), 1u << 30)));
  if (got >= 26 && h[0] == 'B' && h[1] == 'M') {
    const int64_t w = le32(h.data() + 18), hh = le32(h.data() + 22);
    return cv::Size(static_cast<int>(std::clamp<int64_t>(w, -1, 1 << 30)),
                    static_cast<int>(std::min<int64_t>(std::abs(hh), 1 << 30)));
  }
  if (got >= 3 && h[0] == 0xFF && h[1] == 0xD8 && h[2] == 0xFF) return jpeg_size(in);
  return std::nullopt;
}

void check_image_dimensions(int64_t w, int64_t h, const std::string& what) {
  if (w < 1 || h < 1 || w > kMaxImageSide || h > kMaxImageSide || w * h > kMaxImagePixels)
    throw InputError(what + ": " + std::to_string(w) + "x" + std::to_string(h) +
                     " pixels; images must be at least 1x1, at most " +
                     std::to_string(kMaxImageSide) + " pixels a side and " +
                     std::to_string(kMaxImagePixels) + " pixels in all");
}

cv::Mat read_image(const fs::path& file, int flags, const std::optional<cv::Size>& expected,
                   const std::string& expected_what) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) {
    if (ec && ec.value() == ELOOP)
      throw InputError("cannot read image " + file.string() + ": a loop of symbolic links");
    throw InputError("cannot read image " + file.string() +
                     (fs::exists(file, ec) ? ": not a regular file" : ": no such file"));
  }
  const std::optional<cv::Size> size = image_header_size(file);
  if (!size)
    throw InputError("cannot read image " + file.string() +
                     ": not a PNG, JPEG or BMP file (or its header is cut short)");
  try {
    check_image_dimensions(size->width, size->height, "image " + file.string());
  } catch (const InputError& e) {
    throw ImageSizeError(e.what());
  }
  if (expected && *size != *expected)
    throw ImageSizeError("image " + file.string() + " is " + std::to_string(size->width) + "x" +
                         std::to_string(size->height) + ", " + expected_what + " is " +
                         std::to_string(expected->width) + "x" + std::to_string(expected->height));
  cv::Mat img;
  try {
    img = cv::imread(file.string(), flags);
  } catch (const cv::Exception& e) {
    throw InputError("cannot read image " + file.string() + ": " + e.err);
  }
  if (img.empty())
    throw InputError("cannot read image " + file.string() + ": its data is corrupt or cut short");
  if (img.size() != *size)
    throw InputError("image " + file.string() + ": decoded as " + std::to_string(img.cols) + "x" +
                     std::to_string(img.rows) + ", its header says " + std::to_string(size->width) +
                     "x" + std::to_string(size->height));
  return img;
}

std::string describe_exception(const std::exception& e) {
  if (const auto* f = dynamic_cast<const fs::filesystem_error*>(&e)) {
    std::string s = f->path1().string();
    if (!f->path2().empty()) s += " -> " + f->path2().string();
    const int code = f->code().value();
    return (s.empty() ? "" : s + ": ") +
           (code == ENOSPC ? "no space left on the device" : f->code().message());
  }
  if (const auto* c = dynamic_cast<const cv::Exception*>(&e)) return "OpenCV: " + c->err;
  if (const auto* y = dynamic_cast<const YAML::Exception*>(&e))
    return y->mark.is_null() ? y->msg : "line " + std::to_string(y->mark.line + 1) + ": " + y->msg;
  if (dynamic_cast<const nlohmann::json::exception*>(&e)) {
    std::string s = e.what();
    const size_t close = s.find("] ");
    return s.rfind("[json.exception", 0) == 0 && close != std::string::npos ? s.substr(close + 2)
                                                                            : s;
  }
  if (dynamic_cast<const std::bad_alloc*>(&e)) return "out of memory";
  return e.what();
}

}  // namespace retrace
