#pragma once
// The output folder of a sweep (docs/sweep.md, "Outputs"): one implementation for
// `cotrans sweep` and for cotrans.sweep in Python (local threads or Dask), so both refuse,
// replace and resume a folder the same way and write members.csv and summary.json alike.
//
//   prepare_sweep_folder(plan, dir, mode)  -> SweepFolder: the rows to keep, the members done
//   MembersFile                            -> members.csv, appended row by row, fsynced in batches
//   write_sweep_summary(plan, dir, run)    -> summary.json from members.csv, written atomically
#include <chrono>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "io/sweep_members.h"

namespace cotrans::io {

enum class FolderMode {
  kFresh,    ///< a new folder; an existing non-empty one is refused
  kResume,   ///< keep the complete rows of this sweep's members.csv (if any), fly the rest
  kReplace,  ///< remove an existing folder and start again
};

/// How the caller spells the choices in a message: the CLI's flags by default.
struct FolderFlags {
  const char* resume = "--resume";
  const char* replace = "--force";
  const char* out = "--out";
};

struct SweepFolder {
  std::filesystem::path dir;
  std::size_t keep_bytes = 0;  ///< bytes of members.csv's complete rows to keep (0: a new file)
  std::set<long> done;         ///< the members those rows hold
};

/// Makes or checks `dir` for `plan`. Resuming keeps members.csv up to its last complete line
/// (a torn line from a killed run is cut) and only when the folder was written by the same
/// sweep: summary.json's fingerprint (sweep file and base scenario) and members.csv's
/// columns. The error, if any, names the folder and the choices in `flags`' spelling.
std::optional<std::string> prepare_sweep_folder(const SweepPlan& plan,
                                                const std::filesystem::path& dir, FolderMode mode,
                                                SweepFolder* out, const FolderFlags& flags = {});

/// members.csv opened for appending after `keep_bytes` (the header written when 0). Each
/// write() is one row; rows are fsynced every kSyncRows rows or kSyncSeconds, on sync() and
/// on destruction, so a killed sweep loses at most the rows of the last batch.
class MembersFile {
 public:
  static constexpr int kSyncRows = 32;
  static constexpr double kSyncSeconds = 2.0;

  MembersFile() = default;
  MembersFile(const MembersFile&) = delete;
  MembersFile& operator=(const MembersFile&) = delete;
  ~MembersFile();

  bool open(const std::filesystem::path& path, std::size_t keep_bytes, const std::string& header,
            std::string* error);
  bool write(const std::string& line);
  void sync();
  void close();

 private:
  int fd_ = -1;
  int unsynced_ = 0;
  std::chrono::steady_clock::time_point last_sync_ = std::chrono::steady_clock::now();
};

/// summary.json of `dir` from its members.csv and `run` (written atomically); the tree in
/// *summary. The error names the file.
std::optional<std::string> write_sweep_summary(const SweepPlan& plan,
                                               const std::filesystem::path& dir,
                                               const SweepRunInfo& run,
                                               nlohmann::ordered_json* summary = nullptr);

}  // namespace cotrans::io
