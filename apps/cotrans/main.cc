// cotrans command-line tool: parses the command line and dispatches to the subcommands of
// commands.h. Exit status 2 on a command-line error, as for any other bad input.
#include <cmath>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "commands.h"
#include "cotrans/version.h"
#include "text.h"

namespace {

// A finite number > 0. CLI::PositiveNumber would echo its range with DBL_MAX written out in
// 309 digits for --rtol inf.
const CLI::Validator kFinitePositive(
    [](std::string& text) -> std::string {
      double v = 0.0;
      try {
        std::size_t used = 0;
        v = std::stod(text, &used);
        if (used != text.size()) throw std::invalid_argument(text);
      } catch (const std::exception&) {
        return fmt::format("'{}' is not a number", cotrans::clip_echo(text));
      }
      if (!(std::isfinite(v) && v > 0.0))
        return fmt::format("must be a finite number > 0 (got {})", cotrans::clip_echo(text));
      return {};
    },
    "NUMBER > 0");

}  // namespace

int main(int argc, char** argv) {
  using namespace cotrans::cli;
  CLI::App app{
      "cotrans: N >= 3 quadrotors carrying one cable-suspended rigid payload, flown by the\n"
      "adaptive universal-barrier-function controller (as printed in the paper, and corrected).\n"
      "Exit status: 0 ok, 1 numerical failure, 2 bad input, 3 constraint crossed (run --strict).",
      "cotrans"};
  app.set_version_flag("--version",
                       fmt::format("cotrans {} (commit {})", cotrans::kVersion, cotrans::kGitCommit));
  app.require_subcommand(1);

  RunOptions run;
  CLI::App* run_cmd = app.add_subcommand("run", "Fly a scenario in closed loop and write the results");
  run_cmd->add_option("scenario", run.scenario, "Scenario file (default: the built-in paper scenario)");
  run_cmd->add_option("--out", run.out, "Output folder (default: out/<scenario name>)");
  run_cmd->add_flag("--force", run.force, "Replace an existing output folder");
  run_cmd->add_flag("--strict", run.strict, "Exit with status 3 when a constraint is crossed");
  run_cmd->add_flag("--quiet", run.quiet, "Print nothing but errors");
  run_cmd->add_flag("--summary-only", run.summary_only, "Write only summary.json");
  run_cmd->add_flag("--no-figures", run.no_figures, "Skip the matplotlib figures");

  CheckOptions check;
  CLI::App* check_cmd =
      app.add_subcommand("check", "Validate a scenario file without running it (exit 2 on error)");
  check_cmd->add_option("scenario", check.scenario, "Scenario file")->required();
  check_cmd->add_flag("--json", check.json,
                      "Print the resolved scenario, every default filled in, as JSON");

  ReplayOptions replay;
  CLI::App* replay_cmd = app.add_subcommand(
      "replay", "Apply recorded inputs (zero-order hold) open loop and write the states");
  replay_cmd->add_option("scenario", replay.scenario, "Scenario file")->required();
  replay_cmd->add_option("--inputs", replay.inputs, "Input CSV: t,F1,taux1,tauy1,tauz1,F2,... "
                                                    "(rotor-level: t,w11,w12,w13,w14,w21,...)")
      ->required();
  replay_cmd->add_option("--out", replay.out, "Output CSV of states (written atomically)")->required();
  replay_cmd->add_option("--integrator", replay.integrator, "rk4 or dopri5 (default: the scenario's)")
      ->check(CLI::IsMember({"rk4", "dopri5"}));
  replay_cmd->add_option("--dt", replay.dt, "RK4 step / dopri5 initial step [s]")
      ->check(kFinitePositive);
  replay_cmd->add_option("--rtol", replay.rtol, "dopri5 relative tolerance")->check(kFinitePositive);
  replay_cmd->add_option("--atol", replay.atol, "dopri5 absolute tolerance")->check(kFinitePositive);
  replay_cmd->add_flag("--quiet", replay.quiet, "Print nothing but errors");

  InitOptions init;
  CLI::App* init_cmd = app.add_subcommand(
      "init", "Write a ready, commented scenario for a team of N quadrotors (stdout by default)");
  init_cmd->add_option("N", init.num_uavs, "Number of quadrotors (>= 3)")->required()
      ->check(CLI::Range(3, 1000));
  init_cmd->add_option("--out", init.out, "Scenario file to write (default: stdout)");
  init_cmd->add_flag("--force", init.force, "Replace an existing --out file");
  init_cmd->add_option("--shape", init.shape, "Payload shape: box or prism (regular N-gon)")
      ->check(CLI::IsMember({"box", "prism"}));
  init_cmd->add_option("--spread", init.spread, "formation.spread (default 0.5)")
      ->check(CLI::NonNegativeNumber);

  std::string plot_dir;
  CLI::App* plot_cmd = app.add_subcommand("plot", "Redraw the figures of a finished run (matplotlib)");
  plot_cmd->add_option("DIR", plot_dir, "Output folder of `cotrans run`")->required();

  SweepOptions sweep;
  CLI::App* sweep_cmd = app.add_subcommand(
      "sweep", "Fly every member of a sweep file (Monte-Carlo or grid) on all cores");
  sweep_cmd->add_option("SWEEP", sweep.file, "Sweep file (docs/sweep.md)")->required();
  sweep_cmd->add_option("--out", sweep.out, "Output folder (default: out/sweeps/<sweep name>)");
  sweep_cmd->add_option("--jobs,-j", sweep.jobs, "Threads (default: every core)")->check(CLI::Range(1, 4096));
  sweep_cmd->add_flag("--resume", sweep.resume, "Keep the rows in DIR/members.csv, fly only the missing members");
  sweep_cmd->add_flag("--force", sweep.force, "Replace an existing output folder");
  sweep_cmd->add_flag("--quiet", sweep.quiet, "Print nothing but errors");
  sweep_cmd->add_option("--member", sweep.member,
                        "Write member K's resolved scenario and fly it as `cotrans run` does")
      ->check(CLI::NonNegativeNumber);
  sweep_cmd->add_flag("--no-figures", sweep.no_figures, "With --member: skip the matplotlib figures");

  BenchOptions bench;
  CLI::App* bench_cmd = app.add_subcommand(
      "bench", "Measure the speed of the plant, references, controller and whole flights");
  bench_cmd->add_flag("--json", bench.json, "Print JSON (with the machine) instead of a table");
  bench_cmd->add_flag("--quick", bench.quick, "Short budgets, N = 3, 4, 8 (a smoke test)");
  bench_cmd->add_flag("--sweep", bench.sweep,
                      "Only sweep throughput: members/s on 1 and 2 threads, cost vs run --summary-only");
  bench_cmd->add_option("--sizes", bench.sizes, "Team sizes N (default 3,4,8,16,32,64)")
      ->delimiter(',')->check(CLI::Range(3, 1000));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitBadInput;
  }
  if (*run_cmd) return cmd_run(run);
  if (*plot_cmd) return cmd_plot(plot_dir);
  if (*check_cmd) return cmd_check(check);
  if (*replay_cmd) return cmd_replay(replay);
  if (*init_cmd) return cmd_init(init);
  if (*bench_cmd) return bench.sweep ? cmd_bench_sweep(bench) : cmd_bench(bench);
  if (*sweep_cmd) {
    for (int i = 0; i < argc; ++i) sweep.command_line += (i ? " " : "") + std::string(i ? argv[i] : "cotrans");
    return cmd_sweep(sweep);
  }
  return kExitBadInput;
}
