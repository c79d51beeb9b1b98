#include "retrace/common/output_path.hpp"

#include "retrace/common/binary_io.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <optional>
#include <random>
#include <utility>

namespace retrace {
namespace fs = std::filesystem;

namespace {

constexpr const char* kTempTag = ".retrace-tmp-";
constexpr const char* kAsideTag = ".retrace-old-";

std::string random_hex8() {
  static thread_local std::mt19937 rng{std::random_device{}()};
  char buf[9];
  std::snprintf(buf, sizeof buf, "%08x", static_cast<unsigned>(rng()));
  return buf;
}

fs::path tagged_sibling(const fs::path& target, const char* tag) {
  std::string name = ".";  // appended, not "." + name: GCC 12 warns wrongly (-Wrestrict)
  name.append(target.filename().string())
      .append(tag)
      .append(std::to_string(::getpid()))
      .append("-")
      .append(random_hex8());
  return (target.has_parent_path() ? target.parent_path() : fs::path(".")) / name;
}

/// A name made by tagged_sibling: the target's name, the writer's pid, whether set aside.
struct Tagged {
  std::string target;
  long pid = 0;
  bool aside = false;
};

std::optional<Tagged> parse_tagged(const std::string& name) {
  if (name.size() < 3 || name[0] != '.') return std::nullopt;
  const size_t t = name.rfind(kTempTag), a = name.rfind(kAsideTag);
  const bool aside = a != std::string::npos && (t == std::string::npos || a > t);
  const size_t at = aside ? a : t;
  if (at == std::string::npos || at < 2) return std::nullopt;
  const std::string rest = name.substr(at + std::strlen(aside ? kAsideTag : kTempTag));
  const size_t dash = rest.find('-');
  if (dash == std::string::npos || dash == 0 || dash > 10 || rest.size() != dash + 9)
    return std::nullopt;
  long pid = 0;
  for (size_t i = 0; i < dash; ++i) {
    if (rest[i] < '0' || rest[i] > '9') return std::nullopt;
    pid = pid * 10 + (rest[i] - '0');
  }
  for (size_t i = dash + 1; i < rest.size(); ++i)
    if (!std::isxdigit(static_cast<unsigned char>(rest[i]))) return std::nullopt;
  if (pid <= 0 || pid > INT_MAX) return std::nullopt;
  return Tagged{name.substr(1, at - 1), pid, aside};
}

bool process_running(long pid) {
  if (pid == ::getpid()) return true;
  if (::kill(static_cast<pid_t>(pid), 0) == 0) return true;
  return errno == EPERM;  // someone else's process: alive
}

const char* type_name(mode_t m) {
  if (S_ISREG(m)) return "a regular file";
  if (S_ISDIR(m)) return "a folder";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISFIFO(m)) return "a FIFO (named pipe)";
  if (S_ISSOCK(m)) return "a socket";
  return "a special file";
}

struct FileId {
  dev_t dev;
  ino_t ino;
  bool operator==(const FileId& o) const { return dev == o.dev && ino == o.ino; }
};

std::optional<FileId> file_id(const fs::path& p) {
  struct stat st;
  if (::stat(p.c_str(), &st) != 0) return std::nullopt;
  return FileId{st.st_dev, st.st_ino};
}

/// The existing ones of `p`'s proper ancestors (p absolute).
std::vector<FileId> ancestors(fs::path p) {
  std::vector<FileId> out;
  while (p.has_parent_path() && p.parent_path() != p) {
    p = p.parent_path();
    if (const auto id = file_id(p)) out.push_back(*id);
  }
  return out;
}

bool contains(const std::vector<FileId>& ids, const FileId& id) {
  return std::find(ids.begin(), ids.end(), id) != ids.end();
}

/// `given` made absolute, "out/" as "out", symbolic links resolved (a dangling one refused).
fs::path resolve(const fs::path& given, const std::string& what, bool& was_link) {
  if (given.empty()) throw InputError(what + ": no path given");
  fs::path p = fs::absolute(given).lexically_normal();
  if (!p.has_filename()) p = p.parent_path();
  if (p == p.root_path())
    throw InputError(what + " " + given.string() + " is the root folder; name a folder in it");
  struct stat st;
  was_link = ::lstat(p.c_str(), &st) == 0 && S_ISLNK(st.st_mode);
  std::error_code ec;
  if (was_link) {
    const fs::path target = fs::canonical(p, ec);
    if (ec)
      throw InputError(what + " " + given.string() + " is a symbolic link to " +
                       fs::read_symlink(p, ec).string() + ", which does not exist");
    return target;
  }
  const fs::path out = fs::weakly_canonical(p, ec);
  return ec ? p : out;
}

/// Throws unless the nearest existing ancestor of `dir` is a folder that we can create in.
void check_parent(const fs::path& dir, const std::string& what, const std::string& shown) {
  std::error_code ec;
  fs::path existing = dir;
  while (!fs::exists(existing, ec) && existing.has_parent_path() &&
         existing.parent_path() != existing)
    existing = existing.parent_path();
  if (!fs::is_directory(existing, ec))
    throw InputError("cannot create " + what + " " + shown + ": " + existing.string() +
                     " is not a folder");
  // A real probe file: permission bits alone do not tell (root, read-only mounts).
  const fs::path probe = tagged_sibling(existing / "write-probe", kTempTag);
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0)
    throw InputError(what + " " + shown + " cannot be written: " + existing.string() + ": " +
                     std::strerror(errno));
  ::close(fd);
  fs::remove(probe, ec);
}

/// Everything written into `p` (a file, or a folder with all inside it) reaches the disk.
void flush_to_disk(const fs::path& p, bool folder) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC | (folder ? O_DIRECTORY : 0));
  if (fd < 0) return;
  const int rc = folder ? ::syncfs(fd) : ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) throw InputError("cannot flush " + p.string() + " to disk: " + std::strerror(err));
}

/// The marker of a committed folder output: one line naming what wrote it.
void write_marker(const fs::path& file, const std::string& what) {
  const std::string line = "written by retrace as its " + what + "\n";
  write_file(file, reinterpret_cast<const uint8_t*>(line.data()), line.size());
}

bool is_regular(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

/// A protected folder's description ("your home folder" ...), empty when `dir` is none.
std::string protected_folder(const fs::path& dir) {
  const std::optional<FileId> id = file_id(dir);
  if (!id) return "";
  if (const char* home = std::getenv("HOME"); home && *home && file_id(home) == id)
    return "your home folder";
  std::error_code ec;
  const fs::path cwd = fs::current_path(ec);
  if (!ec && file_id(cwd) == id) return "the current folder";
  if (!ec && contains(ancestors(cwd), *id)) return "a folder that holds the current folder";
  if (fs::exists(fs::symlink_status(dir / ".git", ec))) return "a Git repository (it holds .git)";
  return "";
}

/// The first of `dir`'s entries by name (empty when it has none), to name one in a message.
std::string first_entry(const fs::path& dir) {
  std::error_code ec;
  std::string first;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec))
    if (const std::string name = it->path().filename().string(); first.empty() || name < first)
      first = name;
  return first;
}

std::mutex& names_mutex() {
  static std::mutex m;
  return m;
}
std::vector<std::pair<std::string, std::string>>& temp_names() {  // temporary, shown name
  static std::vector<std::pair<std::string, std::string>> v;
  return v;
}

}  // namespace

fs::path temporary_sibling(const fs::path& target) {
  return tagged_sibling(target, kTempTag);
}

void fsync_dir(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;  // best effort: some file systems do not allow it
  ::fsync(fd);
  ::close(fd);
}

void remove_stale_temporaries(const fs::path& dir) {
  std::error_code ec;
  std::vector<std::pair<fs::path, Tagged>> stale;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec))
    if (const auto t = parse_tagged(it->path().filename().string()); t && !process_running(t->pid))
      stale.emplace_back(it->path(), *t);
  for (const auto& [path, t] : stale) {
    std::error_code e;
    if (t.aside) {
      // Renamed aside by a replacement that was killed before the new output arrived.
      const fs::path target = dir / t.target;
      if (!fs::exists(fs::symlink_status(target, e))) {
        fs::rename(path, target, e);
        if (!e) continue;
      }
    }
    fs::remove_all(path, e);
  }
}

void remove_legacy_temporaries(const fs::path& file) {
  std::string prefix = ".";  // appended, not "." + name: GCC 12 warns wrongly (-Wrestrict)
  prefix.append(file.filename().string()).append(".tmp");
  const fs::path dir = file.has_parent_path() ? file.parent_path() : fs::path(".");
  std::error_code ec;
  std::vector<fs::path> stale;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() > prefix.size() && name.compare(0, prefix.size(), prefix) == 0 &&
        std::all_of(name.begin() + static_cast<std::ptrdiff_t>(prefix.size()), name.end(),
                    [](char ch) { return ch >= '0' && ch <= '9'; }))
      stale.push_back(it->path());
  }
  for (const auto& p : stale) fs::remove(p, ec);
}

void mark_as_retrace_output(const fs::path& dir, const std::string& what) {
  if (!is_regular(dir / kRetraceOutputMarker)) write_marker(dir / kRetraceOutputMarker, what);
}

void check_replaceable(const fs::path& dir, OutputKind kind, const std::string& what,
                       const std::string& shown) {
  const std::string refused = what + " " + shown + " exists and --force will not replace it: ";
  const std::string yourself = "; remove it yourself or write elsewhere";
  if (const std::string p = protected_folder(dir); !p.empty())
    throw InputError(refused + "it is " + p + yourself);
  const bool recording = is_regular(dir / "calibration.json") && is_regular(dir / "frames.csv");
  if (recording && kind != OutputKind::RunDirectory)
    throw InputError(refused +
                     "it holds a recording (calibration.json, frames.csv), which only another "
                     "recording replaces (sim record, import, bag import)" +
                     yourself);
  if (recording || is_regular(dir / kRetraceOutputMarker)) return;
  for (const char* name : {"report.json", "bench.json", "results.json", "scale.json",
                           "summary.json", "map.rmap", "log.txt"})
    if (is_regular(dir / name)) return;  // written by a version before the marker
  throw InputError(refused + "no Retrace command wrote it (it has no " + kRetraceOutputMarker +
                   "; it holds " + first_entry(dir) + ")" + yourself);
}

fs::path enclosing_recording(const fs::path& p) {
  for (fs::path q = p;; q = q.parent_path()) {
    if (is_regular(q / "calibration.json") && is_regular(q / "frames.csv")) return q;
    if (!q.has_parent_path() || q.parent_path() == q) return {};
  }
}

void check_replaceable_file(const fs::path& file, OutputKind kind, const std::string& what,
                            const std::string& shown) {
  const std::string refused = what + " " + shown + " exists and will not be replaced: ";
  const std::string yourself = "; remove it yourself or write elsewhere";
  if (const fs::path rec = enclosing_recording(file.parent_path()); !rec.empty())
    throw InputError(refused + "it is part of the recording " + rec.string() +
                     ", which only another recording replaces, as a whole" + yourself);
  std::string head(8, '\0');
  std::FILE* f = std::fopen(file.c_str(), "rb");
  if (!f) throw InputError("cannot read " + what + " " + shown + ": " + std::strerror(errno));
  head.resize(std::fread(head.data(), 1, head.size(), f));
  std::fclose(f);
  if (head.empty()) return;  // holds nothing
  auto starts = [&](std::string_view sig) { return head.compare(0, sig.size(), sig) == 0; };
  struct Type {
    const char* name;
    std::vector<std::string_view> signatures;
  };
  const Type type = [&]() -> Type {
    switch (kind) {
      case OutputKind::MapFile:
        return {"a Retrace map",
                {std::string_view("RTMAP\0\0\0", 8), std::string_view("RTNET\0\0\0", 8)}};
      case OutputKind::VocabularyFile:
        return {"a Retrace vocabulary", {std::string_view("RTVOCAB\0", 8)}};
      case OutputKind::ImageFile:
        return {"a PNG image", {std::string_view("\x89PNG\r\n\x1a\n", 8)}};
      case OutputKind::BagFile:
        return {"a ROS bag", {std::string_view("#ROSBAG ")}};
      default:
        return {"a file", {}};
    }
  }();
  if (std::any_of(type.signatures.begin(), type.signatures.end(), starts)) return;
  throw InputError(refused + "it is not " + type.name + ", so no Retrace command wrote it" +
                   yourself);
}

CheckedOutput check_output(const fs::path& path, OutputKind kind, const std::string& what,
                           const std::vector<InputPath>& inputs) {
  bool was_link = false;
  CheckedOutput r;
  r.path = resolve(path, what, was_link);
  const std::string shown =
      path.string() + (was_link ? " (a symbolic link to " + r.path.string() + ")" : "");
  remove_stale_temporaries(r.path.parent_path());
  if (is_file_output(kind)) remove_legacy_temporaries(r.path);
  struct stat st;
  if (::stat(r.path.c_str(), &st) == 0) {
    r.exists = true;
    if (is_file_output(kind) && !S_ISREG(st.st_mode))
      throw InputError(
          what + " " + shown + " is " + type_name(st.st_mode) +
          (S_ISDIR(st.st_mode) ? ", not a file" : ", not a regular file (refusing to replace it)"));
    if (!is_file_output(kind) && !S_ISDIR(st.st_mode))
      throw InputError(
          what + " " + shown + " is " + type_name(st.st_mode) +
          (S_ISREG(st.st_mode) ? ", not a folder" : ", not a folder (refusing to replace it)"));
    std::error_code ec;
    if (!is_file_output(kind)) r.empty_folder = fs::is_empty(r.path, ec) && !ec;
  } else if (errno != ENOENT && errno != ENOTDIR) {
    throw InputError("cannot check " + what + " " + shown + ": " + std::strerror(errno));
  }
  check_parent(r.path.parent_path(), what, shown);
  // Inputs: the output must not be one, lie in one, or (a folder to be replaced) hold one.
  const std::optional<FileId> out_id = r.exists ? file_id(r.path) : std::nullopt;
  const std::vector<FileId> out_ancestors = ancestors(r.path);
  for (const auto& in : inputs) {
    if (in.path.empty()) continue;
    struct stat is;
    if (::stat(in.path.c_str(), &is) != 0) continue;
    const FileId id{is.st_dev, is.st_ino};
    if (out_id && *out_id == id)
      throw InputError(what + " " + shown + " is the " + in.what + " " + in.path.string() +
                       "; write it elsewhere");
    if (S_ISDIR(is.st_mode) && contains(out_ancestors, id))
      throw InputError(what + " " + shown + " lies inside the " + in.what + " " + in.path.string() +
                       "; write it elsewhere");
    std::error_code ec;
    const fs::path canonical_in = fs::canonical(in.path, ec);
    if (out_id && !ec && contains(ancestors(canonical_in), *out_id))
      throw InputError("the " + in.what + " " + in.path.string() + " lies inside the " + what +
                       " " + shown + ", which would be replaced; write the output elsewhere");
  }
  if (r.exists && is_file_output(kind)) check_replaceable_file(r.path, kind, what, shown);
  return r;
}

PendingOutput::PendingOutput(const fs::path& path, OutputKind kind, std::string what,
                             const std::vector<InputPath>& inputs, bool force)
    : kind_(kind), what_(std::move(what)), force_(force) {
  const CheckedOutput c = check_output(path, kind, what_, inputs);
  final_ = c.path;
  shown_ = path.string();
  const bool folder = !is_file_output(kind);
  if (folder && c.exists && !c.empty_folder && !force)
    throw InputError(what_ + " " + shown_ +
                     " exists and is not empty; pass --force to replace it (the old contents "
                     "are removed only once the new output is complete)");
  if (folder && c.exists && !c.empty_folder) check_replaceable(final_, kind, what_, shown_);
  try {
    std::vector<fs::path> missing;
    std::error_code ec;
    for (fs::path q = final_.parent_path();
         !fs::exists(q, ec) && q.has_parent_path() && q.parent_path() != q; q = q.parent_path())
      missing.push_back(q);
    for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
      if (!fs::create_directory(*it, ec) && ec)
        throw InputError("cannot create folder " + it->string() + " for " + what_ + " " + shown_ +
                         ": " + ec.message());
      made_parents_.push_back(*it);
    }
    temp_ = temporary_sibling(final_);
    if (folder && !fs::create_directory(temp_, ec))
      throw InputError("cannot create " + what_ + " " + shown_ + " (" + temp_.string() +
                       "): " + ec.message());
  } catch (...) {
    for (auto it = made_parents_.rbegin(); it != made_parents_.rend(); ++it) {
      std::error_code ignored;
      fs::remove(*it, ignored);
    }
    throw;
  }
  std::lock_guard<std::mutex> lock(names_mutex());
  temp_names().emplace_back(
      temp_.string(),
      (fs::path(shown_).has_filename() ? fs::path(shown_) : fs::path(shown_).parent_path())
          .string());
}

PendingOutput::~PendingOutput() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(temp_, ec);
  for (auto it = made_parents_.rbegin(); it != made_parents_.rend(); ++it)
    fs::remove(*it, ec);  // only when empty: something else may have been put there since
}

void PendingOutput::commit() {
  if (committed_) return;
  const std::string what = what_ + " " + shown_;
  struct stat st;
  if (::lstat(temp_.c_str(), &st) != 0) throw InputError(what + ": nothing was written");
  const bool folder = !is_file_output(kind_);
  if (folder) write_marker(temp_ / kRetraceOutputMarker, what_);
  flush_to_disk(temp_, folder);
  const fs::path dir = final_.parent_path();
  // What is there now (it may have changed during the work): judged as before the work.
  const bool exists = ::stat(final_.c_str(), &st) == 0;
  if (exists) {
    std::error_code ec;
    if (!(folder ? S_ISDIR(st.st_mode) : S_ISREG(st.st_mode)))
      throw InputError(what + " became " + type_name(st.st_mode) + " during the work; left as is");
    if (folder && !fs::is_empty(final_, ec)) {
      if (!force_)
        throw InputError(what + " was filled by someone else during the work; left as is");
      check_replaceable(final_, kind_, what_, shown_);  // it may have changed during the work
    }
    if (!folder) check_replaceable_file(final_, kind_, what_, shown_);
  }
  if (!folder) {
    if (::rename(temp_.c_str(), final_.c_str()) != 0)
      throw InputError("cannot write " + what + ": " + std::strerror(errno));
    committed_ = true;
  } else if (!exists) {
    int rc = ::renameat2(AT_FDCWD, temp_.c_str(), AT_FDCWD, final_.c_str(), RENAME_NOREPLACE);
    if (rc != 0 && (errno == EINVAL || errno == ENOSYS))
      rc = ::rename(temp_.c_str(), final_.c_str());
    if (rc != 0) throw InputError("cannot write " + what + ": " + std::strerror(errno));
    committed_ = true;
  } else if (::renameat2(AT_FDCWD, temp_.c_str(), AT_FDCWD, final_.c_str(), RENAME_EXCHANGE) == 0) {
    // Swapped in one step: the old output now sits at the temporary's name.
    committed_ = true;
    fsync_dir(dir);
    std::error_code ec;
    fs::remove_all(temp_, ec);
  } else if (errno == EINVAL || errno == ENOSYS || errno == ENOTSUP) {
    // No atomic swap here: the old aside, the new in, the old removed. A crash between the two
    // renames leaves the old at its aside name, which the next run puts back.
    const fs::path aside = tagged_sibling(final_, kAsideTag);
    if (::rename(final_.c_str(), aside.c_str()) != 0)
      throw InputError("cannot replace " + what + ": " + std::strerror(errno));
    if (::rename(temp_.c_str(), final_.c_str()) != 0) {
      const int err = errno;
      ::rename(aside.c_str(), final_.c_str());
      throw InputError("cannot replace " + what + ": " + std::strerror(err));
    }
    committed_ = true;
    fsync_dir(dir);
    std::error_code ec;
    fs::remove_all(aside, ec);
  } else {
    throw InputError("cannot replace " + what + ": " + std::strerror(errno));
  }
  fsync_dir(dir);
}

std::string name_outputs_in(std::string message) {
  std::vector<std::pair<std::string, std::string>> names;
  {
    std::lock_guard<std::mutex> lock(names_mutex());
    names = temp_names();
  }
  // Longest first, should one temporary's name hold another's.
  std::sort(names.begin(), names.end(),
            [](const auto& a, const auto& b) { return a.first.size() > b.first.size(); });
  for (const auto& [temp, shown] : names)
    for (size_t at = message.find(temp); at != std::string::npos;
         at = message.find(temp, at + shown.size()))
      message.replace(at, temp.size(), shown);
  return message;
}

}  // namespace retrace
