#pragma once
// DIR/sweep.html: the self-contained, offline page of a sweep, made from DIR/summary.json and
// DIR/members.csv (docs/sweep.md, "Outputs").
#include <filesystem>
#include <optional>
#include <string>

namespace cotrans::io {

/// Reads dir/summary.json and dir/members.csv and writes dir/sweep.html atomically. Returns
/// the reason when nothing was written.
std::optional<std::string> write_sweep_report(const std::filesystem::path& dir);

}  // namespace cotrans::io
