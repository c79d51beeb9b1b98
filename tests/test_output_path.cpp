// Output safety (common/output_path.hpp): checks before work, temporary siblings, commit by
// rename, and the clean-up of what killed processes left.
#include "retrace/common/binary_io.hpp"
#include "retrace/common/input_file.hpp"
#include "retrace/common/output_path.hpp"
#include "retrace/map/map_file.hpp"
#include "support/scratch.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <fstream>

using namespace retrace;
namespace fs = std::filesystem;

namespace {

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream(p, std::ios::binary) << s;
}

/// Names in `dir` (hidden ones included), sorted.
std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

template <class F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an InputError: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no error thrown";
  return {};
}

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

const std::string kMapHead("RTMAP\0\0\0", 8);  // how a Retrace map file starts

constexpr const char* kDead = "999999999";  // beyond any pid_max: never a running process

}  // namespace

TEST(OutputPath, TemporarySiblingIsDotNamedWithThePid) {
  const fs::path t = temporary_sibling("/some/dir/run");
  EXPECT_EQ(t.parent_path(), fs::path("/some/dir"));
  const std::string name = t.filename().string();
  const std::string prefix = ".run.retrace-tmp-" + std::to_string(::getpid()) + "-";
  ASSERT_EQ(name.size(), prefix.size() + 8) << t;
  EXPECT_EQ(name.substr(0, prefix.size()), prefix) << t;
  EXPECT_TRUE(std::all_of(name.begin() + static_cast<std::ptrdiff_t>(prefix.size()), name.end(),
                          [](char c) { return std::isdigit(c) || (c >= 'a' && c <= 'f'); }))
      << t;
  EXPECT_NE(temporary_sibling("/some/dir/run"), t);
}

TEST(OutputPath, FolderIsReplacedAsAWholeOnlyOnCommit) {
  const test::ScratchDir dir("output_replace");
  fs::create_directories(dir / "out" / "right");
  write_text(dir / "out" / "old.txt", "old");
  write_text(dir / "out" / "right" / "000000.png", "old image");
  write_text(dir / "out" / kRetraceOutputMarker, "written by retrace\n");
  {
    PendingOutput out(dir / "out", OutputKind::Folder, "output folder", {}, true);
    ASSERT_TRUE(fs::is_directory(out.temp()));
    EXPECT_TRUE(fs::is_empty(out.temp()));
    EXPECT_EQ(out.temp().parent_path(), fs::canonical(dir.path()));
    write_text(out.temp() / "new.txt", "new");
    EXPECT_EQ(read_text(dir / "out" / "old.txt"), "old") << "untouched until the commit";
    out.commit();
  }
  EXPECT_EQ(entries(dir), std::vector<std::string>{"out"}) << "no temporary, no old copy";
  EXPECT_EQ(entries(dir / "out"), (std::vector<std::string>{kRetraceOutputMarker, "new.txt"}))
      << "old files gone, the new folder marked as Retrace's";
}

TEST(OutputPath, NonEmptyFolderIsRefusedWithoutForceAnEmptyOneIsNot) {
  const test::ScratchDir dir("output_nonempty");
  fs::create_directories(dir / "full");
  write_text(dir / "full" / "frames.csv", "x");
  const std::string msg = input_error(
      [&] { PendingOutput out(dir / "full", OutputKind::Folder, "output run directory"); });
  EXPECT_TRUE(has(msg, (dir / "full").string()) && has(msg, "not empty") && has(msg, "--force"))
      << msg;
  EXPECT_EQ(entries(dir), std::vector<std::string>{"full"});
  fs::create_directories(dir / "empty");
  PendingOutput out(dir / "empty", OutputKind::Folder, "output folder");
  write_text(out.temp() / "a", "a");
  out.commit();
  EXPECT_EQ(read_text(dir / "empty" / "a"), "a");
}

TEST(OutputPath, UncommittedOutputLeavesNothingNotEvenItsParentFolders) {
  const test::ScratchDir dir("output_abort");
  {
    PendingOutput out(dir / "new" / "deeper" / "run", OutputKind::Folder, "output folder");
    fs::create_directories(out.temp() / "left");
    write_text(out.temp() / "left" / "000000.png", "partial");
  }  // as when the work throws
  EXPECT_TRUE(entries(dir).empty());
  write_text(dir / "map.rmap", kMapHead + "old map");
  {
    PendingOutput out(dir / "map.rmap", OutputKind::MapFile, "output map");
    write_text(out.temp(), "half a map");
  }
  EXPECT_EQ(entries(dir), std::vector<std::string>{"map.rmap"});
  EXPECT_EQ(read_text(dir / "map.rmap"), kMapHead + "old map");
}

TEST(OutputPath, FileIsReplacedOnCommitAndNeedsSomethingWritten) {
  const test::ScratchDir dir("output_file");
  write_text(dir / "map.rmap", kMapHead + "old");
  PendingOutput out(dir / "map.rmap", OutputKind::MapFile, "output map");
  EXPECT_FALSE(fs::exists(out.temp())) << "a file temporary is not created";
  EXPECT_TRUE(has(input_error([&] { out.commit(); }), "nothing was written"));
  atomic_write(out.temp(), std::string("new"));
  EXPECT_EQ(read_text(dir / "map.rmap"), kMapHead + "old");
  out.commit();
  EXPECT_EQ(read_text(dir / "map.rmap"), "new");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"map.rmap"});
}

TEST(OutputPath, DevicesFifosAndWrongKindsAreRefusedNamingThePath) {
  const test::ScratchDir dir("output_special");
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0644), 0);
  fs::create_symlink("/dev/null", dir / "null");
  fs::create_symlink(dir / "missing", dir / "dangling");
  write_text(dir / "plain", "x");
  fs::create_directories(dir / "folder");
  const auto refused = [&](const char* name, OutputKind kind, const char* expected) {
    const std::string msg =
        input_error([&] { PendingOutput out(dir / name, kind, "output map", {}, true); });
    EXPECT_TRUE(has(msg, (dir / name).string()) && has(msg, expected)) << msg;
  };
  refused("fifo", OutputKind::MapFile, "FIFO");
  refused("fifo", OutputKind::Folder, "FIFO");
  refused("null", OutputKind::MapFile, "character device");
  refused("null", OutputKind::MapFile, "symbolic link to /dev/null");
  refused("null", OutputKind::Folder, "character device");
  refused("dangling", OutputKind::MapFile, "does not exist");
  refused("plain", OutputKind::Folder, "not a folder");
  refused("folder", OutputKind::MapFile, "a folder, not a file");
  refused("plain/map.rmap", OutputKind::MapFile, "is not a folder");
  EXPECT_TRUE(fs::is_fifo(dir / "fifo"));
  EXPECT_TRUE(fs::is_symlink(dir / "null") && fs::is_character_file("/dev/null"));
  EXPECT_EQ(entries(dir),
            (std::vector<std::string>{"dangling", "fifo", "folder", "null", "plain"}));
  EXPECT_TRUE(has(input_error([&] { check_output("/", OutputKind::Folder, "output folder"); }),
                  "root folder"));
}

TEST(OutputPath, ASymbolicLinkToAFolderReplacesItsTarget) {
  const test::ScratchDir dir("output_link");
  fs::create_directories(dir / "real");
  write_text(dir / "real" / "old", "old");
  write_text(dir / "real" / "report.json", "{}");  // a folder Retrace wrote before the marker
  fs::create_symlink("real", dir / "link");
  PendingOutput out(dir / "link", OutputKind::Folder, "output folder", {}, true);
  write_text(out.temp() / "new", "new");
  out.commit();
  EXPECT_TRUE(fs::is_symlink(dir / "link"));
  EXPECT_EQ(entries(dir / "real"), (std::vector<std::string>{kRetraceOutputMarker, "new"}));
}

TEST(OutputPath, AnOutputThatIsInsideOrHoldsAnInputIsRefused) {
  const test::ScratchDir dir("output_inputs");
  fs::create_directories(dir / "run" / "left");
  write_text(dir / "run" / "frames.csv", "frames");
  write_text(dir / "vocab.rvoc", "words");
  fs::create_hard_link(dir / "vocab.rvoc", dir / "hardlink.rvoc");
  fs::create_directory_symlink("run", dir / "runlink");
  const std::vector<InputPath> inputs{{dir / "run", "input run directory"},
                                      {dir / "vocab.rvoc", "input vocabulary"},
                                      {"", "unused"},
                                      {dir / "missing", "input config"}};
  const auto refused = [&](const fs::path& out, OutputKind kind, const char* expected) {
    const std::string msg =
        input_error([&] { PendingOutput p(out, kind, "output", inputs, true); });
    EXPECT_TRUE(has(msg, out.string()) && has(msg, expected)) << msg;
  };
  refused(dir / "run", OutputKind::Folder, "is the input run directory");
  refused(dir / "runlink", OutputKind::Folder, "is the input run directory");
  refused(dir / "run" / "repeat", OutputKind::Folder, "lies inside the input run directory");
  refused(dir / "runlink" / "left" / "x", OutputKind::Folder, "lies inside the input run");
  refused(dir / "run" / "map.rmap", OutputKind::MapFile, "lies inside the input run directory");
  refused(dir / "vocab.rvoc", OutputKind::MapFile, "is the input vocabulary");
  refused(dir / "hardlink.rvoc", OutputKind::MapFile, "is the input vocabulary");
  refused(dir, OutputKind::Folder, "would be replaced");
  EXPECT_EQ(read_text(dir / "run" / "frames.csv"), "frames");
  // Beside the inputs is fine.
  PendingOutput ok(dir / "repeat", OutputKind::Folder, "output", inputs);
}

TEST(OutputPath, StaleTemporariesOfDeadProcessesAreRemovedAndSetAsideOutputsPutBack) {
  const test::ScratchDir dir("output_stale");
  const std::string live = std::to_string(::getpid());
  const std::string dead = kDead;
  fs::create_directories(dir / (".run.retrace-tmp-" + dead + "-0000beef") / "left");
  write_text(dir / (".map.rmap.retrace-tmp-" + dead + "-00000001"), "half");
  // A replacement killed between its two renames: the old one set aside, its name empty.
  fs::create_directories(dir / (".gone.retrace-old-" + dead + "-00000002"));
  write_text(dir / (".gone.retrace-old-" + dead + "-00000002") / "frames.csv", "old run");
  // ... or killed after the second rename: the new one in place, the old one still aside.
  fs::create_directories(dir / "kept");
  fs::create_directories(dir / (".kept.retrace-old-" + dead + "-00000003"));
  // Not stale: a running process's, and names that are not ours.
  fs::create_directories(dir / (".busy.retrace-tmp-" + live + "-00000004"));
  write_text(dir / ".x.retrace-tmp-12", "not ours");
  write_text(dir / ".x.retrace-tmp-12-nothex!!", "not ours");
  write_text(dir / ".bashrc", "not ours");
  PendingOutput out(dir / "new", OutputKind::Folder, "output folder");
  out.commit();
  EXPECT_EQ(entries(dir),
            (std::vector<std::string>{".bashrc", ".busy.retrace-tmp-" + live + "-00000004",
                                      ".x.retrace-tmp-12", ".x.retrace-tmp-12-nothex!!", "gone",
                                      "kept", "new"}));
  EXPECT_EQ(read_text(dir / "gone" / "frames.csv"), "old run");
}

TEST(OutputPath, MessagesNameTheOutputNotItsTemporary) {
  const test::ScratchDir dir("output_names");
  PendingOutput out(dir / "run", OutputKind::Folder, "output run directory");
  const std::string msg = "cannot write image " + (out.temp() / "left" / "000007.png").string();
  EXPECT_EQ(name_outputs_in(msg), "cannot write image " + (dir / "run/left/000007.png").string());
  EXPECT_EQ(name_outputs_in("unrelated"), "unrelated");
}

TEST(OutputPath, AFullDiskIsSaidSoNamingTheFile) {
  // A filesystem_error of a full disk (a copy, a rename, a folder made) reaching main: the file
  // and "no space left", not the library's "filesystem error: ..." text.
  const fs::path file = "/data/out/map.rmap";
  const fs::filesystem_error one("cannot copy", file,
                                 std::make_error_code(std::errc::no_space_on_device));
  const std::string m1 = describe_exception(one);
  EXPECT_TRUE(has(m1, "no space left")) << m1;
  EXPECT_TRUE(has(m1, file.string())) << m1;
  EXPECT_FALSE(has(m1, "filesystem error")) << m1;
  const fs::filesystem_error two("cannot rename", "/data/out/.map.rmap.retrace-tmp-1-0", file,
                                 std::error_code(ENOSPC, std::system_category()));
  const std::string m2 = describe_exception(two);
  EXPECT_TRUE(has(m2, "no space left")) << m2;
  EXPECT_TRUE(has(m2, "-> " + file.string())) << m2;
  // Another error keeps its own text.
  const fs::filesystem_error denied("cannot open", file,
                                    std::make_error_code(std::errc::permission_denied));
  const std::string m3 = describe_exception(denied);
  EXPECT_FALSE(has(m3, "no space left")) << m3;
  EXPECT_TRUE(has(m3, file.string())) << m3;
  // A write that meets a full device (/dev/full: every write ENOSPC) is an InputError naming
  // the file, never a short file taken as written.
  if (fs::exists("/dev/full")) {
    const std::string bytes(4096, 'x');
    const std::string m4 = input_error([&] {
      write_file("/dev/full", reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    });
    EXPECT_TRUE(has(m4, "/dev/full")) << m4;
    EXPECT_TRUE(has(m4, "No space left")) << m4;
  }
}

namespace {

/// Runs `f` with the current folder set to `dir`, put back after.
template <class F>
void in_folder(const fs::path& dir, F&& f) {
  const fs::path before = fs::current_path();
  fs::current_path(dir);
  try {
    f();
  } catch (...) {
    fs::current_path(before);
    throw;
  }
  fs::current_path(before);
}

/// An output of `kind` written to `path` (a folder: the file `new` in it, forced; a file:
/// `content`): the refusal's message, or empty when it was written.
std::string replacement(const fs::path& path, OutputKind kind, const std::string& content = "new") {
  try {
    const bool file = is_file_output(kind);
    PendingOutput out(path, kind, "output", {}, !file);
    write_text(file ? out.temp() : out.temp() / "new", content);
    out.commit();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string forced_replacement(const fs::path& dir, OutputKind kind) {
  return replacement(dir, kind);
}

}  // namespace

TEST(OutputPath, ForceReplacesOnlyAFolderThatRetraceWrote) {
  const test::ScratchDir dir("output_force_foreign");
  // Someone's own files: refused, untouched, one of them named.
  fs::create_directories(dir / "notes" / "sub");
  write_text(dir / "notes" / "thesis.tex", "years of work");
  const std::string msg = forced_replacement(dir / "notes", OutputKind::Folder);
  EXPECT_TRUE(has(msg, (dir / "notes").string()) && has(msg, "no Retrace command wrote it") &&
              has(msg, "sub"))
      << msg;
  EXPECT_EQ(read_text(dir / "notes" / "thesis.tex"), "years of work");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"notes"}) << "no temporary left";

  // What a command commits carries the marker, so a second forced run replaces it.
  ASSERT_EQ(forced_replacement(dir / "run", OutputKind::Folder), "");
  EXPECT_TRUE(fs::is_regular_file(dir / "run" / kRetraceOutputMarker));
  write_text(dir / "run" / "stale", "from the first run");
  EXPECT_EQ(forced_replacement(dir / "run", OutputKind::Folder), "");
  EXPECT_FALSE(fs::exists(dir / "run" / "stale"));

  // A folder of an earlier version (no marker, a report) is still replaced.
  fs::create_directories(dir / "old");
  write_text(dir / "old" / "report.json", "{}");
  EXPECT_EQ(forced_replacement(dir / "old", OutputKind::Folder), "");
  EXPECT_EQ(read_text(dir / "old" / "new"), "new");
}

TEST(OutputPath, ARecordingIsReplacedOnlyByAnotherRecording) {
  const test::ScratchDir dir("output_force_recording");
  fs::create_directories(dir / "rec" / "left");
  write_text(dir / "rec" / "calibration.json", "{}");
  write_text(dir / "rec" / "frames.csv", "index\n");
  write_text(dir / "rec" / "left" / "000000.png", "image");
  const std::string msg = forced_replacement(dir / "rec", OutputKind::Folder);
  EXPECT_TRUE(has(msg, "holds a recording") && has(msg, "sim record")) << msg;
  EXPECT_EQ(read_text(dir / "rec" / "left" / "000000.png"), "image");
  EXPECT_EQ(forced_replacement(dir / "rec", OutputKind::RunDirectory), "");
  EXPECT_FALSE(fs::exists(dir / "rec" / "left"));
}

TEST(OutputPath, ForceNeverReplacesHomeTheCurrentFolderItsAncestorsOrAGitRepository) {
  const test::ScratchDir dir("output_force_protected");
  for (const char* name : {"home", "here", "repo"}) {
    fs::create_directories(dir / name / "inner");
    write_text(dir / name / "report.json", "{}");  // looks like Retrace's: still refused
  }
  fs::create_directories(dir / "repo" / ".git");
  write_text(dir / "here" / "inner" / "report.json", "{}");
  const char* home_before = std::getenv("HOME");
  const std::string saved = home_before ? home_before : "";
  ::setenv("HOME", (dir / "home").c_str(), 1);
  const std::string home = forced_replacement(dir / "home", OutputKind::Folder);
  if (home_before)
    ::setenv("HOME", saved.c_str(), 1);
  else
    ::unsetenv("HOME");
  EXPECT_TRUE(has(home, "your home folder")) << home;
  std::string here, above;
  in_folder(dir / "here" / "inner", [&] {
    here = forced_replacement(".", OutputKind::Folder);
    above = forced_replacement("..", OutputKind::Folder);
  });
  EXPECT_TRUE(has(here, "the current folder")) << here;
  EXPECT_TRUE(has(above, "holds the current folder")) << above;
  const std::string repo = forced_replacement(dir / "repo", OutputKind::Folder);
  EXPECT_TRUE(has(repo, "Git repository")) << repo;
  for (const char* name : {"home", "here", "repo"})
    EXPECT_TRUE(fs::is_directory(dir / name / "inner")) << name << " was touched";
}

TEST(OutputPath, AFileIsReplacedOnlyByAFileOfItsOwnTypeAndNeverInsideARecording) {
  const test::ScratchDir dir("output_file_types");
  // Someone's files, given as an output by mistake: refused, untouched, the type named.
  write_text(dir / "thesis.tex", "years of work");
  const std::string msg = replacement(dir / "thesis.tex", OutputKind::MapFile, kMapHead);
  EXPECT_TRUE(has(msg, (dir / "thesis.tex").string()) && has(msg, "not a Retrace map")) << msg;
  EXPECT_EQ(read_text(dir / "thesis.tex"), "years of work");
  for (const auto kind : {OutputKind::VocabularyFile, OutputKind::ImageFile, OutputKind::BagFile})
    EXPECT_FALSE(replacement(dir / "thesis.tex", kind, "new").empty());
  EXPECT_EQ(read_text(dir / "thesis.tex"), "years of work");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"thesis.tex"}) << "no temporary left";

  // Each type replaces a file of its own type, and a file that holds nothing.
  const std::vector<std::pair<OutputKind, std::string>> own{
      {OutputKind::MapFile, kMapHead},
      {OutputKind::MapFile, std::string("RTNET\0\0\0", 8)},  // a route network is a map too
      {OutputKind::VocabularyFile, std::string("RTVOCAB\0", 8)},
      {OutputKind::ImageFile, "\x89PNG\r\n\x1a\n"},
      {OutputKind::BagFile, "#ROSBAG V2.0\n"}};
  for (const auto& [kind, head] : own) {
    write_text(dir / "out", head + "old");
    EXPECT_EQ(replacement(dir / "out", kind, "new"), "") << head;
    EXPECT_EQ(read_text(dir / "out"), "new");
  }
  write_text(dir / "empty", "");
  EXPECT_EQ(replacement(dir / "empty", OutputKind::MapFile, "new"), "");
  // A map does not replace a vocabulary, nor the other way round.
  write_text(dir / "vocab", std::string("RTVOCAB\0", 8));
  EXPECT_TRUE(has(replacement(dir / "vocab", OutputKind::MapFile, "x"), "not a Retrace map"));
  write_text(dir / "map", kMapHead);
  EXPECT_TRUE(has(replacement(dir / "map", OutputKind::VocabularyFile, "x"), "vocabulary"));

  // A recording's files (its image, its frames) are never replaced one by one, even by a file
  // of their type; a new file beside them takes nothing away.
  fs::create_directories(dir / "rec" / "left");
  write_text(dir / "rec" / "calibration.json", "{}");
  write_text(dir / "rec" / "frames.csv", "index\n");
  write_text(dir / "rec" / "left" / "000000.png", "\x89PNG\r\n\x1a\nimage");
  for (const fs::path& f : {dir / "rec" / "left" / "000000.png", dir / "rec" / "frames.csv"}) {
    const std::string m = replacement(f, OutputKind::ImageFile, "new");
    EXPECT_TRUE(has(m, "part of the recording " + (dir / "rec").string())) << m;
  }
  EXPECT_EQ(read_text(dir / "rec" / "left" / "000000.png"), "\x89PNG\r\n\x1a\nimage");
  EXPECT_EQ(read_text(dir / "rec" / "frames.csv"), "index\n");
  EXPECT_EQ(replacement(dir / "rec" / "map.rmap", OutputKind::MapFile, "new"), "");

  // Judged again at the commit: a file put there during the work is left as it is.
  {
    PendingOutput out(dir / "late.rmap", OutputKind::MapFile, "output map");
    write_text(out.temp(), "new");
    write_text(dir / "late.rmap", "someone's file, written meanwhile");
    EXPECT_TRUE(has(input_error([&] { out.commit(); }), "not a Retrace map"));
  }
  EXPECT_EQ(read_text(dir / "late.rmap"), "someone's file, written meanwhile");
}

TEST(MapFile, ASaveNobodyConfirmsKeepsWhatWasThereAndFindsTheDriveAFreeName) {
  const test::ScratchDir dir("map_file");
  // What a map may replace: nothing, an empty file, a map; not someone's file, not a recording's.
  EXPECT_EQ(why_not_replaceable_by_a_map(dir / "route.rmap"), "");
  write_text(dir / "empty.rmap", "");
  EXPECT_EQ(why_not_replaceable_by_a_map(dir / "empty.rmap"), "");
  write_text(dir / "route.rmap", kMapHead + "the first teach");
  EXPECT_EQ(why_not_replaceable_by_a_map(dir / "route.rmap"), "");
  write_text(dir / "params.yaml", "speed: 0.3\n");
  EXPECT_TRUE(has(why_not_replaceable_by_a_map(dir / "params.yaml"), "not a Retrace map"));
  fs::create_directories(dir / "rec");
  write_text(dir / "rec" / "calibration.json", "{}");
  write_text(dir / "rec" / "frames.csv", "index\n");
  write_text(dir / "rec" / "map.rmap", kMapHead);
  EXPECT_TRUE(has(why_not_replaceable_by_a_map(dir / "rec" / "map.rmap"), "recording"));
  // Free names: the first number not taken, beside the recording rather than in it.
  write_text(dir / "params-1.yaml", "taken");
  EXPECT_EQ(free_map_name(dir / "params.yaml"), dir / "params-2.yaml");
  EXPECT_EQ(free_map_name(dir / "rec" / "map.rmap"), dir / "map-1.rmap");
  // The previous map kept, numbered, and still there after the path is replaced.
  EXPECT_EQ(keep_previous_map(dir / "route.rmap"), fs::path(dir / "route.rmap.~1~"));
  atomic_write(dir / "route.rmap", kMapHead + "the second teach");
  EXPECT_EQ(keep_previous_map(dir / "route.rmap"), fs::path(dir / "route.rmap.~2~"));
  atomic_write(dir / "route.rmap", kMapHead + "the third teach");
  EXPECT_EQ(read_text(dir / "route.rmap.~1~"), kMapHead + "the first teach");
  EXPECT_EQ(read_text(dir / "route.rmap.~2~"), kMapHead + "the second teach");
  EXPECT_EQ(read_text(dir / "route.rmap"), kMapHead + "the third teach");
  // map_path a symbolic link to a dated map: the map kept is the file, not a second link to it.
  write_text(dir / "2024-05-01.rmap", kMapHead + "May");
  fs::create_symlink("2024-05-01.rmap", dir / "current.rmap");
  const fs::path kept = keep_previous_map(dir / "current.rmap");
  atomic_write(dir / "current.rmap", kMapHead + "June");  // follows the link, as Map::save does
  EXPECT_FALSE(fs::is_symlink(kept));
  EXPECT_EQ(read_text(kept), kMapHead + "May");
  EXPECT_EQ(read_text(dir / "2024-05-01.rmap"), kMapHead + "June");
}
