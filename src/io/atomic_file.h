#pragma once
// Atomic file output: everything goes to a temporary file beside the target, which is renamed
// onto the target by commit(). Readers never see a half-written file, and a file that is
// never committed (an error, an exception, a crash) leaves no target behind, and SIGINT,
// SIGTERM or SIGHUP remove the temporary file too (io/signal_cleanup.h).
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

#include "io/signal_cleanup.h"

namespace cotrans::io {

class AtomicFile {
 public:
  /// Opens the temporary file "<dir>/.<name>.tmp-<pid>-<n>". Check ok() / error().
  explicit AtomicFile(std::string path);
  ~AtomicFile();  ///< discards the temporary file unless committed
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_; }

  /// Appends bytes; returns false (and sets error()) on a write failure.
  bool write(std::string_view data);
  /// Flushes, syncs, closes and renames onto path(). Returns false on failure (the temporary
  /// file is then removed and nothing is written at path()).
  bool commit();
  /// Removes the temporary file; path() is left untouched.
  void discard();

 private:
  std::string path_, temp_, error_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
  std::optional<RemoveOnSignal> on_signal_;  ///< armed while the temporary file exists
};

/// Writes `contents` to `path` atomically. Returns false with a message in *error.
bool write_file_atomic(const std::string& path, std::string_view contents, std::string* error);

/// The whole file's bytes, or nothing when it cannot be opened.
std::optional<std::string> read_whole_file(const std::string& path);

}  // namespace cotrans::io
