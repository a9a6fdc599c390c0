#include "io/run_folder.h"

#include <unistd.h>

#include <filesystem>

#include <fmt/format.h>

#include "io/atomic_file.h"
#include "io/matfile.h"
#include "io/plot.h"
#include "io/report.h"
#include "io/summary_json.h"

namespace cotrans::io {
namespace fs = std::filesystem;

std::optional<std::string> make_run_temp_folder(const std::string& dir_name, bool force,
                                                std::string* error,
                                                std::optional<RemoveOnSignal>* on_signal) {
  const fs::path dir(dir_name);
  std::error_code ec;
  if (fs::exists(dir, ec) && !force) {
    *error = fmt::format("output folder {} exists; pass --force to replace it or --out to "
                         "choose another", dir.string());
    return std::nullopt;
  }
  const fs::path parent = dir.has_parent_path() ? dir.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  const fs::path tmp = parent / fmt::format(".{}.tmp-{}", dir.filename().string(), ::getpid());
  if (on_signal) on_signal->emplace(tmp.string());  // armed before the folder exists
  fs::remove_all(tmp, ec);
  if (!fs::create_directory(tmp, ec)) {
    *error = fmt::format("cannot create {}: {}", tmp.string(), ec.message());
    return std::nullopt;
  }
  return tmp.string();
}

bool write_run_files(const std::string& tmp_name, const Summary& summary,
                     const Scenario& scenario, const RunFilesOptions& options,
                     std::vector<std::string>* notes, std::string* error) {
  const fs::path tmp(tmp_name);
  const auto j = summary_to_json(summary, scenario);
  if (!write_file_atomic((tmp / "summary.json").string(), j.dump(2) + "\n", error)) {
    *error = "writing summary.json: " + *error;
    return false;
  }
  if (options.summary_only) return true;
  std::string msg;
  if (!write_mat_file_from_csv((tmp / "trajectory.csv").string(),
                               (tmp / "trajectory.mat").string(), &msg))
    notes->push_back("trajectory.mat not written: " + msg);
  msg.clear();
  if (!write_report(tmp.string(), {}, &msg)) notes->push_back("report.html not written: " + msg);
  msg.clear();
  if (options.figures && !run_plot_script(tmp.string(), &msg))
    notes->push_back("figures not drawn: " + msg);
  return true;
}

bool move_run_folder(const std::string& tmp, const std::string& dir, std::string* error) {
  std::error_code ec;
  if (fs::exists(dir, ec)) fs::remove_all(dir, ec);
  fs::rename(tmp, dir, ec);
  if (ec) {
    *error = fmt::format("cannot move output to {}: {}", dir, ec.message());
    return false;
  }
  return true;
}

}  // namespace cotrans::io
