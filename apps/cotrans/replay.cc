// `cotrans replay SCENARIO --inputs IN.csv --out STATES.csv`: open-loop replay of recorded
// inputs (zero-order hold), for checking the physics. Everything is validated before any
// output exists; the states go to a temporary file renamed into place at the end, also after
// a numerical failure (the rows before it form a complete, valid CSV; exit status 1).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <utility>

#include <fmt/format.h>

#include "commands.h"
#include "io/csv.h"
#include "io/progress.h"
#include "io/replay.h"
#include "io/scenario_yaml.h"

namespace cotrans::cli {

namespace {
namespace fs = std::filesystem;

// The same file as `other` (an existing file reached by another path counts too).
bool same_file(const fs::path& a, const fs::path& other) {
  std::error_code ec, ec_a, ec_b;
  if (fs::equivalent(a, other, ec) && !ec) return true;
  const fs::path ca = fs::weakly_canonical(a, ec_a), cb = fs::weakly_canonical(other, ec_b);
  return !ec_a && !ec_b && ca == cb;
}

// --out checked before any work: not empty, not a folder, not one of the inputs.
bool check_out(const ReplayOptions& o) {
  const char* fix = "  fix: give --out the path of a new CSV file, e.g. --out states.csv\n";
  if (o.out.empty()) {
    fmt::print(stderr, "cotrans replay: error: --out is empty\n{}", fix);
    return false;
  }
  std::error_code ec;
  const fs::path out_path(o.out);
  if (fs::is_directory(out_path, ec)) {
    fmt::print(stderr, "{}: error: is a directory; --out takes the path of the CSV file to write\n{}",
               o.out, fix);
    return false;
  }
  for (const auto& [what, path] : {std::pair{"the --inputs file", o.inputs},
                                   std::pair{"the scenario file", o.scenario}})
    if (same_file(out_path, path)) {
      fmt::print(stderr, "{}: error: --out is {} ({}); it would be overwritten\n{}", o.out, what,
                 path, fix);
      return false;
    }
  return true;
}

// Everything the replay reads, validated: the scenario (its warnings printed), the integrator
// settings (the scenario's, with the flags' overrides) and the input table.
struct ReplayInputs {
  Scenario scenario;
  IntegratorSettings settings;
  io::CsvTable table;
  io::ReplayInputLayout layout;
};

bool load_inputs(const ReplayOptions& options, ReplayInputs& in) {
  Scenario& s = in.scenario;
  if (const auto e = io::load_scenario_file(options.scenario, s)) {
    fmt::print(stderr, "{}\n", e->to_string());
    return false;
  }
  for (const std::string& w : s.warnings) fmt::print(stderr, "{}: warning: {}\n", options.scenario, w);
  IntegratorSettings& settings = in.settings;
  settings = s.integrator;
  if (options.integrator)
    settings.kind = *options.integrator == "dopri5" ? IntegratorKind::kDopri5 : IntegratorKind::kRk4;
  if (options.dt) settings.dt = *options.dt;
  if (options.rtol) settings.rtol = *options.rtol;
  if (options.atol) settings.atol = *options.atol;
  if (const std::string e = validate(settings); !e.empty()) {
    fmt::print(stderr,
               "{}: error: integrator settings (scenario and flags): {}\n"
               "  fix: change simulation.dt/rtol/atol in the scenario or the --dt/--rtol/--atol "
               "flags\n",
               options.scenario, e);
    return false;
  }
  if (const auto e = io::read_csv(options.inputs, in.table)) {
    fmt::print(stderr, "{}\n", e->to_string());
    return false;
  }
  if (const auto e = io::check_replay_inputs(s.model, in.table, in.layout)) {
    fmt::print(stderr, "{}\n", e->to_string());
    return false;
  }
  return true;
}

// The folder of --out, created when missing.
bool make_out_folder(const ReplayOptions& options) {
  std::error_code ec;
  const fs::path out_path(options.out);
  if (out_path.has_parent_path() && !fs::exists(out_path.parent_path(), ec)) {
    fs::create_directories(out_path.parent_path(), ec);
    if (ec) {
      fmt::print(stderr, "{}: error: cannot create the folder: {}\n  fix: check the path of --out\n",
                 out_path.parent_path().string(), ec.message());
      return false;
    }
  }
  return true;
}

// The outcome on the terminal and as the exit status.
int report_replay(const ReplayOptions& options, const IntegratorSettings& settings,
                  const io::ReplayResult& r, double t_end, double wall) {
  if (!r.ok) {
    fmt::print(stderr,
               "{}: error: numerical failure after t = {} s: {}\n"
               "  {} rows up to t = {} s written to {}\n"
               "  fix: check the inputs after that time, or try a smaller --dt or --integrator "
               "dopri5\n",
               options.scenario, r.failure_time, r.error, r.rows, r.failure_time, options.out);
    return kExitNumericalFailure;
  }
  if (!options.quiet)
    fmt::print("replay: {} rows, t = 0 .. {} s, {} {} steps ({} rejected), {} slack / {} taut "
               "events, {:.3f} s wall -> {}\n",
               r.rows, t_end, r.stats.steps,
               settings.kind == IntegratorKind::kRk4 ? "rk4" : "dopri5", r.stats.rejected,
               r.stats.slack_events, r.stats.taut_events, wall, options.out);
  return kExitOk;
}

}  // namespace

int cmd_replay(const ReplayOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  if (!check_out(options)) return kExitBadInput;
  ReplayInputs in;
  if (!load_inputs(options, in) || !make_out_folder(options)) return kExitBadInput;
  const Scenario& s = in.scenario;
  const IntegratorSettings& settings = in.settings;
  io::CsvWriter writer(options.out, io::replay_columns(s.model.num_uavs()));
  if (!writer.ok()) {
    fmt::print(stderr, "{}: error: {}\n  fix: check that the folder of --out is writable\n",
               options.out, writer.error());
    return kExitBadInput;
  }

  // The work up front: RK4 takes t_end / dt steps (dopri5 adapts, dt is its first step).
  const double t_end = in.table.at(in.table.num_rows() - 1, in.layout.t);
  if (!options.quiet && settings.kind == IntegratorKind::kRk4)
    fmt::print("replay: t = 0 .. {} s, about {:.3g} rk4 steps of {} s\n", t_end,
               t_end / settings.dt, settings.dt);
  std::fflush(stdout);
  io::Progress bar(t_end, options.quiet ? io::ProgressMode::kQuiet : io::ProgressMode::kAuto);
  const io::ReplayResult r = io::run_replay(s, settings, in.table, in.layout, [&](const double* row) {
    writer.row(row);
    bar.update(row[0]);
  });
  bar.finish(r.failure_time);
  if (!writer.commit()) {
    fmt::print(stderr, "{}: error: {}\n", options.out, writer.error());
    return kExitNumericalFailure;
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return report_replay(options, settings, r, t_end, wall);
}

}  // namespace cotrans::cli
