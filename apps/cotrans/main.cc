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

// The command line: one subcommand per function, each filling its options struct.
struct Commands {
  cotrans::cli::RunOptions run;
  cotrans::cli::CheckOptions check;
  cotrans::cli::ReplayOptions replay;
  cotrans::cli::InitOptions init;
  std::string plot_dir;
  cotrans::cli::SweepOptions sweep;
  cotrans::cli::BenchOptions bench;
  CLI::App* run_cmd = nullptr;
  CLI::App* check_cmd = nullptr;
  CLI::App* replay_cmd = nullptr;
  CLI::App* init_cmd = nullptr;
  CLI::App* plot_cmd = nullptr;
  CLI::App* sweep_cmd = nullptr;
  CLI::App* bench_cmd = nullptr;
};

void add_run(CLI::App& app, Commands& c) {
  c.run_cmd = app.add_subcommand("run", "Fly a scenario in closed loop and write the results");
  c.run_cmd->add_option("scenario", c.run.scenario, "Scenario file (default: the built-in paper scenario)");
  c.run_cmd->add_option("--out", c.run.out, "Output folder (default: out/<scenario name>)");
  c.run_cmd->add_flag("--force", c.run.force, "Replace an existing output folder");
  c.run_cmd->add_flag("--strict", c.run.strict, "Exit with status 3 when a constraint is crossed");
  c.run_cmd->add_flag("--quiet", c.run.quiet, "Print nothing but errors");
  c.run_cmd->add_flag("--summary-only", c.run.summary_only, "Write only summary.json");
  c.run_cmd->add_flag("--no-figures", c.run.no_figures, "Skip the matplotlib figures");
}

void add_check(CLI::App& app, Commands& c) {
  c.check_cmd =
      app.add_subcommand("check", "Validate a scenario file without running it (exit 2 on error)");
  c.check_cmd->add_option("scenario", c.check.scenario, "Scenario file")->required();
  c.check_cmd->add_flag("--json", c.check.json,
                      "Print the resolved scenario, every default filled in, as JSON");
}

void add_replay(CLI::App& app, Commands& c) {
  c.replay_cmd = app.add_subcommand(
      "replay", "Apply recorded inputs (zero-order hold) open loop and write the states");
  c.replay_cmd->add_option("scenario", c.replay.scenario, "Scenario file")->required();
  c.replay_cmd->add_option("--inputs", c.replay.inputs, "Input CSV: t,F1,taux1,tauy1,tauz1,F2,... "
                                                    "(rotor-level: t,w11,w12,w13,w14,w21,...)")
      ->required();
  c.replay_cmd->add_option("--out", c.replay.out, "Output CSV of states (written atomically)")->required();
  c.replay_cmd->add_option("--integrator", c.replay.integrator, "rk4 or dopri5 (default: the scenario's)")
      ->check(CLI::IsMember({"rk4", "dopri5"}));
  c.replay_cmd->add_option("--dt", c.replay.dt, "RK4 step / dopri5 initial step [s]")
      ->check(kFinitePositive);
  c.replay_cmd->add_option("--rtol", c.replay.rtol, "dopri5 relative tolerance")->check(kFinitePositive);
  c.replay_cmd->add_option("--atol", c.replay.atol, "dopri5 absolute tolerance")->check(kFinitePositive);
  c.replay_cmd->add_flag("--quiet", c.replay.quiet, "Print nothing but errors");
}

void add_init(CLI::App& app, Commands& c) {
  c.init_cmd = app.add_subcommand(
      "init", "Write a ready, commented scenario for a team of N quadrotors (stdout by default)");
  c.init_cmd->add_option("N", c.init.num_uavs, "Number of quadrotors (>= 3)")->required()
      ->check(CLI::Range(3, 1000));
  c.init_cmd->add_option("--out", c.init.out, "Scenario file to write (default: stdout)");
  c.init_cmd->add_flag("--force", c.init.force, "Replace an existing --out file");
  c.init_cmd->add_option("--shape", c.init.shape, "Payload shape: box or prism (regular N-gon)")
      ->check(CLI::IsMember({"box", "prism"}));
  c.init_cmd->add_option("--spread", c.init.spread, "formation.spread (default 0.5)")
      ->check(CLI::NonNegativeNumber);
}

void add_plot(CLI::App& app, Commands& c) {
  c.plot_cmd = app.add_subcommand("plot", "Redraw the figures of a finished run (matplotlib)");
  c.plot_cmd->add_option("DIR", c.plot_dir, "Output folder of `cotrans run`")->required();
}

void add_sweep(CLI::App& app, Commands& c) {
  c.sweep_cmd = app.add_subcommand(
      "sweep", "Fly every member of a sweep file (Monte-Carlo or grid) on all cores");
  c.sweep_cmd->add_option("SWEEP", c.sweep.file, "Sweep file (docs/sweep.md)")->required();
  c.sweep_cmd->add_option("--out", c.sweep.out, "Output folder (default: out/sweeps/<sweep name>)");
  c.sweep_cmd->add_option("--jobs,-j", c.sweep.jobs, "Threads (default: every core)")->check(CLI::Range(1, 4096));
  c.sweep_cmd->add_flag("--resume", c.sweep.resume, "Keep the rows in DIR/members.csv, fly only the missing members");
  c.sweep_cmd->add_flag("--force", c.sweep.force, "Replace an existing output folder");
  c.sweep_cmd->add_flag("--quiet", c.sweep.quiet, "Print nothing but errors");
  c.sweep_cmd->add_option("--member", c.sweep.member,
                        "Write member K's resolved scenario and fly it as `cotrans run` does")
      ->check(CLI::NonNegativeNumber);
  c.sweep_cmd->add_flag("--no-figures", c.sweep.no_figures, "With --member: skip the matplotlib figures");
}

void add_bench(CLI::App& app, Commands& c) {
  c.bench_cmd = app.add_subcommand(
      "bench", "Measure the speed of the plant, references, controller and whole flights");
  c.bench_cmd->add_flag("--json", c.bench.json, "Print JSON (with the machine) instead of a table");
  c.bench_cmd->add_flag("--quick", c.bench.quick, "Short budgets, N = 3, 4, 8 (a smoke test)");
  c.bench_cmd->add_flag("--sweep", c.bench.sweep,
                      "Only sweep throughput: members/s on 1 and 2 threads, cost vs run --summary-only");
  c.bench_cmd->add_option("--sizes", c.bench.sizes, "Team sizes N (default 3,4,8,16,32,64)")
      ->delimiter(',')->check(CLI::Range(3, 1000));
}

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

  Commands c;
  add_run(app, c);
  add_check(app, c);
  add_replay(app, c);
  add_init(app, c);
  add_plot(app, c);
  add_sweep(app, c);
  add_bench(app, c);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitBadInput;
  }
  if (*c.run_cmd) return cmd_run(c.run);
  if (*c.plot_cmd) return cmd_plot(c.plot_dir);
  if (*c.check_cmd) return cmd_check(c.check);
  if (*c.replay_cmd) return cmd_replay(c.replay);
  if (*c.init_cmd) return cmd_init(c.init);
  if (*c.bench_cmd) return c.bench.sweep ? cmd_bench_sweep(c.bench) : cmd_bench(c.bench);
  if (*c.sweep_cmd) {
    for (int i = 0; i < argc; ++i) c.sweep.command_line += (i ? " " : "") + std::string(i ? argv[i] : "cotrans");
    return cmd_sweep(c.sweep);
  }
  return kExitBadInput;
}
