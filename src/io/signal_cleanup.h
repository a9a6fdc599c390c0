#pragma once
// Temporary output removed when the process is stopped by SIGINT, SIGTERM or SIGHUP: a
// registered file is unlinked, a registered folder emptied (two levels deep) and removed,
// then the signal's default action runs (the exit status still says which signal). The
// handler uses only async-signal-safe system calls (no allocation), so it may interrupt
// anything. SIGKILL cannot be caught: its leftovers are the documented exception. Only a
// signal whose disposition is the default is taken over: a host's own handler (an embedding
// Python's SIGINT, say) or an ignored signal is left as it is.
#include <string>

namespace cotrans::io {

class RemoveOnSignal {
 public:
  /// Registers `path` (absolute or relative to the working directory at this call) until
  /// destruction or release(). At most 32 paths are registered at a time; more are ignored.
  explicit RemoveOnSignal(const std::string& path);
  ~RemoveOnSignal();
  RemoveOnSignal(const RemoveOnSignal&) = delete;
  RemoveOnSignal& operator=(const RemoveOnSignal&) = delete;

  /// Unregisters now (the path has been renamed into place or removed).
  void release();

 private:
  int slot_ = -1;
};

}  // namespace cotrans::io
