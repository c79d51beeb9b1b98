#include "retrace/common/binary_io.hpp"

#include <fstream>
#include <random>

namespace retrace {

uint64_t checksum64(const uint8_t* data, size_t size) {
  uint64_t h = 1469598103934665603ULL;
  size_t i = 0;
  for (; i + 8 <= size; i += 8) {
    uint64_t w;
    std::memcpy(&w, data + i, 8);
    h = (h ^ w) * 1099511628211ULL;
    h ^= h >> 29;
  }
  for (; i < size; ++i) h = (h ^ data[i]) * 1099511628211ULL;
  return h;
}

std::vector<uint8_t> read_checked_file(const std::filesystem::path& file, const std::string& what) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError("cannot open " + what + " " + file.string());
  in.seekg(0, std::ios::end);
  const auto size = static_cast<size_t>(in.tellg());
  in.seekg(0);
  if (size < 16) throw InputError(what + " " + file.string() + " is too short to be valid");
  std::vector<uint8_t> buf(size);
  in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(size));
  if (!in) throw InputError("cannot read " + what + " " + file.string());
  uint64_t stored;
  std::memcpy(&stored, buf.data() + size - 8, 8);
  if (stored != checksum64(buf.data(), size - 8))
    throw InputError(what + " " + file.string() + " is corrupt (checksum mismatch)");
  buf.resize(size - 8);
  return buf;
}

void atomic_write(const std::filesystem::path& file, const std::vector<uint8_t>& bytes) {
  const auto dir = file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(dir)) std::filesystem::create_directories(dir);
  std::random_device rd;
  std::string name = ".";
  name.append(file.filename().string()).append(".tmp").append(std::to_string(rd()));
  const auto tmp = dir / name;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError("cannot write " + tmp.string());
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::filesystem::remove(tmp);
      throw InputError("failed writing " + file.string() + " (disk full?)");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::filesystem::remove(tmp);
    throw InputError("cannot replace " + file.string() + ": " + ec.message());
  }
}

}  // namespace retrace
