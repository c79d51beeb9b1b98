#pragma once
// Output safety, one rule for every command that writes (docs/architecture.md, "Outputs"):
// - an output is checked before any work: a device, FIFO, socket or other non-regular file (or a
//   symbolic link to one) is refused, so is an output that is an input, lies inside an input
//   folder or holds an input, and an existing non-empty folder unless the caller forces;
// - it is written into a temporary sibling (`.NAME.retrace-tmp-PID-XXXXXXXX`) and moved into
//   place by a rename only when complete, a folder as a whole;
// - a failed command removes its temporary; what a killed one left is removed by the next run
//   that writes beside it (temporaries of processes no longer running).
#include "retrace/common/config.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace retrace {

/// What an output is. A file output says what it holds, since an existing file is replaced only
/// by a file of its own type (check_replaceable_file). A run directory is a folder holding a
/// recording (docs/run-directory.md): only an output that is itself one may replace a recording
/// with --force.
enum class OutputKind { MapFile, VocabularyFile, ImageFile, BagFile, Folder, RunDirectory };

inline bool is_file_output(OutputKind k) {
  return k != OutputKind::Folder && k != OutputKind::RunDirectory;
}

/// The file every folder output carries once committed: it marks a folder that --force may
/// replace (`kRetraceOutputMarker`, a line naming what wrote it).
inline constexpr const char* kRetraceOutputMarker = ".retrace-output";

/// Writes the marker into `dir`, a folder output written in place rather than through
/// PendingOutput (a resumed bench folder), unless it is there. Throws InputError.
void mark_as_retrace_output(const std::filesystem::path& dir, const std::string& what);

/// Throws InputError unless `force` may replace the existing non-empty folder `dir` (absolute,
/// links resolved) with an output of `kind`. Never replaced: the file system's root, the home
/// folder, the current folder or one of its ancestors, a folder holding a Git repository; a
/// recording (calibration.json and frames.csv), except by another run directory; a folder that
/// no Retrace command wrote (neither the marker nor one of the files Retrace writes at a
/// folder's top: report.json, bench.json, results.json, scale.json, summary.json, map.rmap,
/// log.txt).
/// `shown` and `what` name it in the message.
void check_replaceable(const std::filesystem::path& dir, OutputKind kind, const std::string& what,
                       const std::string& shown);

/// Throws InputError unless the existing regular file `file` (absolute, links resolved) may be
/// replaced by a file output of `kind`: it is empty, or it is a file of that type by its first
/// bytes (a map: a Retrace map or route network; a vocabulary: a Retrace vocabulary; an image: a
/// PNG; a bag: a ROS bag), and no folder holding it is a recording (calibration.json and
/// frames.csv), whose files are replaced only as a whole, by another recording.
/// `shown` and `what` name it in the message.
void check_replaceable_file(const std::filesystem::path& file, OutputKind kind,
                            const std::string& what, const std::string& shown);

/// The recording (a folder holding calibration.json and frames.csv) that `p` lies in, or is;
/// empty when none.
std::filesystem::path enclosing_recording(const std::filesystem::path& p);

/// An input that an output must not be, lie inside, or contain ("input run directory" ...).
struct InputPath {
  std::filesystem::path path;  ///< empty or missing: ignored
  std::string what;
};

/// A fresh temporary name beside `target`: `.NAME.retrace-tmp-PID-XXXXXXXX` (PID this process,
/// X random hex digits). Creates nothing.
std::filesystem::path temporary_sibling(const std::filesystem::path& target);

/// Flushes a folder's entries (a rename or a new file in it) to disk; best effort, never throws.
void fsync_dir(const std::filesystem::path& dir);

/// Removes from `dir` the temporaries of processes that no longer run; an output set aside while
/// being replaced (`.NAME.retrace-old-PID-...`) is put back when NAME is missing, else removed.
/// Never throws (best effort).
void remove_stale_temporaries(const std::filesystem::path& dir);

/// Removes `.NAME.tmpDIGITS` beside `file`: what a killed atomic write of NAME by an earlier
/// version left (of the same name only: such names are not ours alone).
void remove_legacy_temporaries(const std::filesystem::path& file);

/// What check_output found.
struct CheckedOutput {
  std::filesystem::path path;  ///< absolute, symbolic links resolved (where the output goes)
  bool exists = false;
  bool empty_folder = false;  ///< an existing folder without entries
};

/// Throws InputError (naming `what` and the path) unless `path` can be written as a `kind`:
/// nothing or the right kind exists there (a regular file or a folder, also behind a symbolic
/// link; an existing file as check_replaceable_file allows), its nearest existing ancestor is a
/// writable folder, and it is neither one of `inputs`, nor inside an input folder, nor (a folder)
/// holding an input. Does not judge a non-empty folder (see PendingOutput). Removes stale
/// temporaries beside it first; creates nothing.
CheckedOutput check_output(const std::filesystem::path& path, OutputKind kind,
                           const std::string& what, const std::vector<InputPath>& inputs = {});

/// One output being written: checked on construction (check_output, and an existing non-empty
/// folder refused unless `force` and check_replaceable allow it), written into temp(), moved into
/// place by commit(), a folder with the marker written into it. Destroyed
/// uncommitted (an exception, an early return), it removes the temporary and the parent folders
/// it made, leaving what was there before as it was.
class PendingOutput {
 public:
  PendingOutput(const std::filesystem::path& path, OutputKind kind, std::string what,
                const std::vector<InputPath>& inputs = {}, bool force = false);
  ~PendingOutput();
  PendingOutput(const PendingOutput&) = delete;
  PendingOutput& operator=(const PendingOutput&) = delete;

  /// Where to write: a file name (not created), or an empty folder (created).
  const std::filesystem::path& temp() const { return temp_; }
  /// Where the output goes (absolute, symbolic links resolved).
  const std::filesystem::path& path() const { return final_; }

  /// Flushes the temporary to disk and renames it into place. An existing folder is swapped
  /// with the new one atomically (renameat2 RENAME_EXCHANGE) and removed after; where the file
  /// system cannot swap, it is renamed aside first, and put back by the next run if a crash came
  /// in between. Throws InputError (the temporary is then removed by the destructor).
  void commit();

 private:
  std::filesystem::path final_, temp_;
  std::string shown_;  ///< the path as given, for messages
  OutputKind kind_;
  std::string what_;
  bool force_;
  bool committed_ = false;
  std::vector<std::filesystem::path> made_parents_;  ///< deepest last
};

/// `message` with every temporary of this process replaced by the output it stands for, so that
/// errors name the paths the user gave (the temporary is gone by the time they are printed).
std::string name_outputs_in(std::string message);

}  // namespace retrace
