#pragma once
// The subcommands of the cotrans tool; main.cc parses the command line (CLI11) into these
// option structs and calls the command. Each command prints its own messages and returns the
// process exit status.
#include <optional>
#include <string>
#include <vector>

#include "cotrans/scenario.h"

namespace cotrans::cli {

/// Exit statuses shared by every subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitNumericalFailure = 1;  ///< time and signal reported; output valid so far
inline constexpr int kExitBadInput = 2;          ///< nothing written
inline constexpr int kExitConstraintStrict = 3;  ///< `run --strict`: a constraint was crossed

/// `cotrans run [SCENARIO] [--out DIR] [--force] [--strict] [--quiet] [--summary-only]`
struct RunOptions {
  std::string scenario;       ///< empty: the built-in paper scenario
  std::string out;            ///< empty: out/<scenario name>
  bool force = false;         ///< replace an existing output folder
  bool strict = false;        ///< exit 3 when a constraint is crossed
  bool quiet = false;         ///< no progress or summary on the terminal
  bool summary_only = false;  ///< write only summary.json
  bool no_figures = false;    ///< skip the matplotlib figures (report, CSV and MAT still written)
};
int cmd_run(const RunOptions& options);  // apps/cotrans/run.cc

/// A file written into the run's output folder beside summary.json.
struct ExtraFile {
  std::string name;
  std::string contents;
};
/// `cotrans run` after loading: preflight, the output folder, the flight, the files (and
/// `extra` ones). `cotrans sweep --member` calls it with the member's scenario.
int run_scenario(const Scenario& scenario, const RunOptions& options, const std::vector<ExtraFile>& extra);

/// `cotrans plot DIR`: redraws DIR/figures from DIR/trajectory.csv (exit 2: bad folder or
/// matplotlib missing, with the reason).
int cmd_plot(const std::string& dir);  // apps/cotrans/run.cc

/// `cotrans check SCENARIO [--json]`
struct CheckOptions {
  std::string scenario;
  bool json = false;  ///< print the resolved scenario (every default filled in) as JSON
};
int cmd_check(const CheckOptions& options);  // apps/cotrans/check.cc

/// `cotrans replay SCENARIO --inputs IN.csv --out STATES.csv [--integrator rk4|dopri5]
///  [--dt S] [--rtol R] [--atol A] [--quiet]`
struct ReplayOptions {
  std::string scenario;
  std::string inputs;
  std::string out;
  std::optional<std::string> integrator;  ///< overrides simulation.integrator
  std::optional<double> dt, rtol, atol;   ///< override simulation.dt / rtol / atol
  bool quiet = false;
};
int cmd_replay(const ReplayOptions& options);  // apps/cotrans/replay.cc

/// `cotrans init N [--out FILE] [--force] [--shape box|prism] [--spread S]`
struct InitOptions {
  int num_uavs = 4;                 ///< N >= 3
  std::string out;                  ///< empty: write the scenario to stdout
  bool force = false;               ///< replace an existing --out file
  std::string shape = "box";        ///< payload shape: box or prism (regular N-gon)
  std::optional<double> spread;     ///< formation.spread (default: FormationSpec's)
};
int cmd_init(const InitOptions& options);  // apps/cotrans/init.cc

/// `cotrans sweep SWEEP.yaml [--out DIR] [--jobs J] [--resume] [--force] [--member K]
///  [--quiet]` (docs/sweep.md). Exit 0: every member has a row; 2: bad sweep file or folder
/// (nothing flown); 130: interrupted (rows so far kept, summary.json "complete": false).
/// --member K: status of `cotrans run` for member K's scenario.
struct SweepOptions {
  std::string file;
  std::string out;                ///< empty: out/sweeps/<sweep name> (--member: <that>/member-K)
  int jobs = 0;                   ///< 0: every core
  bool resume = false;            ///< keep DIR/members.csv's rows, fly only missing members
  bool force = false;             ///< replace an existing output folder
  bool quiet = false;             ///< no progress bar, no summary
  bool no_figures = false;        ///< --member: as `cotrans run --no-figures`
  std::optional<long> member;     ///< write and run this member alone
  std::string command_line;       ///< the command, for summary.json
};
int cmd_sweep(const SweepOptions& options);  // apps/cotrans/sweep.cc

/// `cotrans bench [--json] [--quick] [--sizes N,...]`: speed measurements (docs/benchmarks.md)
struct BenchOptions {
  bool json = false;       ///< print one JSON document instead of the table
  bool quick = false;      ///< short budgets and N = 3, 4, 8 (a smoke test, not figures)
  std::vector<int> sizes;  ///< team sizes; empty: 3, 4, 8, 16, 32, 64 (--quick: 3, 4, 8)
  bool sweep = false;      ///< only the sweep throughput (apps/cotrans/bench_sweep.cc)
};
int cmd_bench(const BenchOptions& options);  // apps/cotrans/bench.cc
int cmd_bench_sweep(const BenchOptions& options);  // apps/cotrans/bench_sweep.cc

}  // namespace cotrans::cli
