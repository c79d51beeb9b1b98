#include "fuzz/entries.hpp"

#include "retrace/bow/database.hpp"
#include "retrace/bow/vocabulary.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/io/run_dir.hpp"
#include "retrace/map/map.hpp"
#include "sim/scenario.hpp"

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace retrace::fuzz {
namespace {

namespace fs = std::filesystem;

/// A scratch folder per process (fuzzers may run several jobs at once), removed at exit.
struct ScratchFolder {
  ScratchFolder() : path(fs::temp_directory_path() / ("retrace-fuzz-" + std::to_string(getpid()))) {
    fs::create_directories(path);
  }
  ~ScratchFolder() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
  fs::path path;
};

const fs::path& scratch() {
  static const ScratchFolder dir;
  return dir.path;
}

void write_file(const fs::path& p, const uint8_t* data, size_t size) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

/// The input with its checksum appended: the checksum would otherwise reject nearly every input
/// before the parser sees it.
void write_sealed(const fs::path& p, const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  const uint64_t sum = checksum64(bytes.data(), bytes.size());
  bytes.resize(size + 8);
  std::memcpy(bytes.data() + size, &sum, 8);
  write_file(p, bytes.data(), bytes.size());
}

void map_target(const uint8_t* data, size_t size) {
  const fs::path p = scratch() / "in.rmap";
  write_sealed(p, data, size);
  const Map m = Map::load(p);
  (void)m.stats();
  for (const auto& k : m.keyframes())
    if (k.loop) (void)m.relative(k.id, k.loop->target);
}

void vocabulary_target(const uint8_t* data, size_t size) {
  const fs::path p = scratch() / "in.rvoc";
  write_sealed(p, data, size);
  const Vocabulary v = Vocabulary::load(p);
  // Every descent must stay inside the tree, and every word id inside the database.
  std::vector<Descriptor> ds{{0, 0, 0, 0}, {~0ULL, ~0ULL, ~0ULL, ~0ULL}, {0x5555, 0xAAAA, 1, 2}};
  BowDatabase db(&v);
  db.add(v.transform(ds));
  (void)db.query(v.transform(ds));
}

void scenario_target(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const sim::Scenario s = sim::parse_scenario(text, "fuzz input");
  (void)s.route_length();
  (void)s.start_pose();
}

/// Input: calibration.json, frames.csv and laser.csv separated by lines holding only "%%".
void run_dir_target(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const fs::path dir = scratch() / "run";
  fs::create_directories(dir);
  const char* names[] = {"calibration.json", "frames.csv", "laser.csv"};
  size_t at = 0;
  for (int i = 0; i < 3; ++i) {
    const size_t end = std::min(text.find("\n%%\n", at), text.size());
    const std::string part = at < text.size() ? text.substr(at, end - at) : std::string();
    write_file(dir / names[i], reinterpret_cast<const uint8_t*>(part.data()), part.size());
    at = end == text.size() ? end : end + 4;
  }
  const RunDir run(dir);
  for (size_t i = 0; i < run.frames().size() && i < 4; ++i)
    if (run.has_laser()) (void)run.laser(static_cast<int>(i));
}

}  // namespace

std::vector<std::string> targets() {
  return {"map", "vocabulary", "scenario", "run_dir"};
}

void run(const std::string& name, const uint8_t* data, size_t size) {
  try {
    if (name == "map")
      map_target(data, size);
    else if (name == "vocabulary")
      vocabulary_target(data, size);
    else if (name == "scenario")
      scenario_target(data, size);
    else if (name == "run_dir")
      run_dir_target(data, size);
    else
      throw std::invalid_argument("unknown fuzz target " + name);
  } catch (const InputError&) {
    // The expected answer to bad input.
  }
}

}  // namespace retrace::fuzz
