#include "retrace/common/binary_io.hpp"

#include "retrace/common/output_path.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <fstream>
#include <random>
#include <system_error>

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
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw InputError(
        what + " " + file.string() +
        (std::filesystem::exists(file, ec) ? " is not a regular file" : " does not exist"));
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

namespace {

std::filesystem::path parent_of(const std::filesystem::path& file) {
  return file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
}

void write_all(int fd, const uint8_t* data, size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw std::system_error(errno, std::generic_category());
    data += n;
    size -= static_cast<size_t>(n);
  }
}

/// The file that writing `file` replaces: `file`, or the file a symbolic link points to. Throws
/// InputError for a folder, a device, a FIFO, a socket or a dangling link.
std::filesystem::path replaced_file(const std::filesystem::path& file) {
  struct stat st;
  if (::lstat(file.c_str(), &st) != 0) return file;
  std::filesystem::path target = file;
  if (S_ISLNK(st.st_mode)) {
    std::error_code ec;
    target = std::filesystem::canonical(file, ec);
    if (ec)
      throw InputError("cannot write " + file.string() + ": a symbolic link to " +
                       std::filesystem::read_symlink(file, ec).string() + ", which does not exist");
    if (::stat(target.c_str(), &st) != 0) return target;
  }
  if (S_ISDIR(st.st_mode)) throw InputError("cannot write " + file.string() + ": it is a folder");
  if (!S_ISREG(st.st_mode))
    throw InputError("cannot write " + file.string() +
                     ": it is not a regular file (a device, FIFO or socket is never replaced)");
  return target;
}

void write_to_fd(int fd, const std::filesystem::path& tmp, const std::filesystem::path& file,
                 const uint8_t* data, size_t size, bool sync) {
  std::error_code ec;
  try {
    write_all(fd, data, size);
    if (sync && ::fsync(fd) != 0) throw std::system_error(errno, std::generic_category());
  } catch (const std::system_error& e) {
    ::close(fd);
    std::filesystem::remove(tmp, ec);
    throw InputError("failed writing " + file.string() + ": " + e.code().message());
  }
  if (::close(fd) != 0) {
    const int err = errno;
    std::filesystem::remove(tmp, ec);
    throw InputError("failed writing " + file.string() + ": " + std::strerror(err));
  }
}

void atomic_write_bytes(const std::filesystem::path& given, const uint8_t* data, size_t size) {
  const auto file = replaced_file(given);
  const auto dir = parent_of(file);
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    std::filesystem::create_directories(dir, ec);
    if (ec) throw InputError("cannot create folder " + dir.string() + ": " + ec.message());
  }
  remove_stale_temporaries(dir);
  remove_legacy_temporaries(file);
  const auto tmp = temporary_sibling(file);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError("cannot write " + given.string() + ": " + std::strerror(errno));
  write_to_fd(fd, tmp, given, data, size, true);
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw InputError("cannot replace " + given.string() + ": " + ec.message());
  }
  fsync_dir(dir);  // the rename itself survives a power cut only once the folder is synced
}

}  // namespace

void atomic_write(const std::filesystem::path& file, const std::vector<uint8_t>& bytes) {
  atomic_write_bytes(file, bytes.data(), bytes.size());
}

void atomic_write(const std::filesystem::path& file, const std::string& text) {
  atomic_write_bytes(file, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

void write_file(const std::filesystem::path& file, const uint8_t* data, size_t size) {
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError("cannot write " + file.string() + ": " + std::strerror(errno));
  write_to_fd(fd, file, file, data, size, false);
}

void check_writable_dir(const std::filesystem::path& dir_in, const std::string& what) {
  namespace fs = std::filesystem;
  const fs::path dir = dir_in.empty() ? fs::path(".") : dir_in;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(what + " " + dir.string() + " exists and is not a folder");
  // Nothing is created here: the nearest existing ancestor must be a folder we can write into.
  fs::path existing = dir;
  while (!fs::exists(existing, ec) && existing.has_parent_path() &&
         existing.parent_path() != existing)
    existing = existing.parent_path();
  if (!fs::exists(existing, ec)) existing = ".";
  if (!fs::is_directory(existing, ec))
    throw InputError("cannot create " + what + " " + dir.string() + ": " + existing.string() +
                     " is not a folder");
  // A real probe file: permission bits alone do not tell (root, read-only mounts).
  std::random_device rd;
  const fs::path probe = existing / (".write-probe.tmp" + std::to_string(rd()));
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0)
    throw InputError(what + " " + dir.string() + " is not writable (" + existing.string() +
                     "): " + std::strerror(errno));
  ::close(fd);
  fs::remove(probe, ec);
}

void check_writable(const std::filesystem::path& file, const std::string& what) {
  std::error_code ec;
  if (file.empty() || !file.has_filename()) throw InputError(what + ": no file name given");
  if (std::filesystem::is_directory(file, ec))
    throw InputError(what + " " + file.string() + " is a folder, not a file");
  if (std::filesystem::exists(file, ec) && !std::filesystem::is_regular_file(file, ec))
    throw InputError(what + " " + file.string() +
                     " is not a regular file (a device, FIFO or socket is never replaced)");
  check_writable_dir(parent_of(file), what);
}

}  // namespace retrace
