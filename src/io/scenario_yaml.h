#pragma once
// YAML scenario files (format: docs/scenario.md) -> Scenario (include/cotrans/scenario.h).
//
// Every key is checked: unknown keys are errors with a "did you mean" suggestion, types and
// finiteness are checked as values are read, and finalize_scenario() then validates the
// values. The first problem found is returned as ONE LoadError naming the file, the key path
// (e.g. quadrotors[2].mass), the line and column, and how to fix it.
#include <optional>
#include <string>
#include <string_view>

#include "cotrans/scenario.h"

namespace cotrans::io {

struct LoadError {
  std::string file;     ///< the scenario file (or the name given for a string)
  int line = 0;         ///< 1-based; 0 when unknown
  int column = 0;       ///< 1-based; 0 when unknown
  std::string key;      ///< key path, e.g. "quadrotors[2].mass"; empty for file-level errors
  std::string message;  ///< what is wrong
  std::string fix;      ///< what to do

  /// "FILE:LINE:COL: error: KEY: MESSAGE\n  fix: FIX" (no trailing newline).
  std::string to_string() const;
};

/// Reads and validates a scenario file. On success `out` holds the finalized scenario with
/// name = file stem, source = path, and its warnings; on failure `out` is unspecified.
std::optional<LoadError> load_scenario_file(const std::string& path, Scenario& out);

/// Same for YAML text; `source_name` names it in messages and gives the scenario name (stem).
std::optional<LoadError> load_scenario_string(std::string_view yaml, const std::string& source_name,
                                              Scenario& out);

}  // namespace cotrans::io
