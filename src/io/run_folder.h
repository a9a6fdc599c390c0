#pragma once
// The output folder of one run (`cotrans run`, and Result.write of the Python package): it is
// filled in a fresh temporary folder beside the target and renamed onto it at the end, so
// the target is never half-written.
//
//   DIR/trajectory.csv   the log (written by the caller into the temporary folder)
//   DIR/summary.json     io::summary_to_json
//   DIR/trajectory.mat   from trajectory.csv (libmatio)      } unless summary only; each is
//   DIR/report.html      self-contained HTML report          } optional: a missing tool is a
//   DIR/figures/         scripts/plot.py (matplotlib)         } note, never an error
#include <optional>
#include <string>
#include <vector>

#include "cotrans/scenario.h"
#include "cotrans/simulate.h"
#include "io/signal_cleanup.h"

namespace cotrans::io {

/// Checks the target and creates the temporary folder "<parent>/.<name>.tmp-<pid>" beside it.
/// Returns the temporary folder, or nothing with the reason in *error (the target exists and
/// !force, or the folder cannot be created). With `on_signal`, the folder is registered for
/// removal on SIGINT/SIGTERM/SIGHUP before it is created (so a signal in between leaves
/// nothing behind); it stays registered while *on_signal lives.
std::optional<std::string> make_run_temp_folder(
    const std::string& dir, bool force, std::string* error,
    std::optional<RemoveOnSignal>* on_signal = nullptr);

struct RunFilesOptions {
  bool summary_only = false;  ///< summary.json only
  bool figures = true;        ///< run scripts/plot.py
};

/// Writes summary.json and the derived files into `tmp` (which holds trajectory.csv unless
/// summary_only). Returns false with *error when summary.json cannot be written; *notes gets
/// one line per optional file that was not written, with the reason.
bool write_run_files(const std::string& tmp, const Summary& summary, const Scenario& scenario,
                     const RunFilesOptions& options, std::vector<std::string>* notes,
                     std::string* error);

/// Replaces `dir` by `tmp`. Returns false with *error on failure.
bool move_run_folder(const std::string& tmp, const std::string& dir, std::string* error);

}  // namespace cotrans::io
