// `cotrans run [SCENARIO] [--out DIR]`: the closed loop, its trajectory and its verdict.
//
// Output goes to a fresh temporary folder beside DIR that is renamed onto DIR at the end, so
// DIR is never half-written; a run stopped by a crossed constraint or a numerical failure
// still leaves complete, valid files up to that time.
#include <cstdio>
#include <filesystem>
#include <string>

#include <fmt/format.h>

#include "commands.h"
#include "cotrans/control/simulator_bridge.h"
#include "cotrans/feasibility.h"
#include "cotrans/simulate.h"
#include "io/csv.h"
#include "io/plot.h"
#include "io/progress.h"
#include "io/run_folder.h"
#include "io/scenario_yaml.h"
#include "io/signal_cleanup.h"

namespace cotrans::cli {

const char* builtin_scenario_name();
const char* builtin_scenario_yaml();

namespace {
namespace fs = std::filesystem;

class CsvSink final : public TrajectorySink {
 public:
  explicit CsvSink(const std::string& path) : path_(path) {}
  void begin(const std::vector<std::string>& columns) override {
    writer_.emplace(path_, columns);
  }
  void row(const double* values, int) override { writer_->row(values); }
  bool commit(std::string* error) {
    if (!writer_) return true;
    if (!writer_->commit()) {
      *error = writer_->error();
      return false;
    }
    return true;
  }
  bool ok() const { return !writer_ || writer_->ok(); }

 private:
  std::string path_;
  std::optional<io::CsvWriter> writer_;
};

// "told m_L 2 kg (plant 2.33)": one told quantity against the plant's, when they differ.
std::string told_line(const char* name, const Eigen::MatrixXd& told, const Eigen::MatrixXd& plant,
                      const char* unit) {
  if (told == plant) return {};
  auto list = [](const Eigen::MatrixXd& x) {
    std::string s;
    for (Eigen::Index k = 0; k < x.size(); ++k) s += fmt::format("{}{:.4g}", k ? " " : "", x.data()[k]);
    return x.size() > 1 ? "[" + s + "]" : s;
  };
  return fmt::format("{} {} {} (plant {})", name, list(told), unit, list(plant));
}

// What the controller is told of the team (controller.known), where it is not the plant's.
void print_told(const Scenario& sc) {
  if (sc.known.empty()) return;
  const ControllerModel told = known_parameters(sc.model, sc.known), plant = known_parameters(sc.model);
  std::string line;
  for (const std::string& part :
       {told_line("m_L", Eigen::MatrixXd::Constant(1, 1, told.m_L), Eigen::MatrixXd::Constant(1, 1, plant.m_L), "kg"),
        told_line("m_i", told.m_i, plant.m_i, "kg"), told_line("l_i", told.l_i, plant.l_i, "m"),
        told_line("F_Mi", told.F_Mi, plant.F_Mi, "N"), told_line("r_i", told.r_i, plant.r_i, "m")})
    if (!part.empty()) line += (line.empty() ? "" : "; ") + part;
  std::printf("  told (controller.known): %s\n",
              line.empty() ? "the plant's own masses, lengths, thrust limits and attachments" : line.c_str());
}

// What was assumed: the feasibility verdict, the step and rates, the gains' origin.
void print_assumptions(const Scenario& sc, const Feasibility& feas) {
  if (feas.feasible) {
    std::printf("  feasibility: feasible (");
    for (std::size_t k = 0; k < feas.checks.size(); ++k)
      std::printf("%s%s margin %.2f", k ? ", " : "", feas.checks[k].name.c_str(),
                  feas.checks[k].margin);
    std::printf(")\n");
  } else {
    std::printf("  feasibility: INFEASIBLE: %s\n", feas.reason()->c_str());
  }
  std::printf("  integrator %s, dt %g s; control %g Hz (%s)\n",
              sc.integrator.kind == IntegratorKind::kRk4 ? "rk4" : "dopri5", sc.integrator.dt,
              sc.simulation.control_rate,
              sc.simulation.mode == ControlMode::kZoh ? "zoh" : "continuous");
  if (sc.controller.variant == ControllerVariant::kCorrected) {
    std::string keys;
    for (const std::string& k : sc.controller.derived) keys += (keys.empty() ? "" : ", ") + k;
    std::printf("  gains: derived from the team: %s; every other gain given (file or the "
                "variant's fixed default)\n",
                keys.empty() ? "none" : keys.c_str());
  }
  print_told(sc);
}

void print_summary(const Summary& s, const Scenario& sc, const std::string& dir) {
  std::printf("cotrans run: %s (%d quadrotors, controller %s)\n", sc.name.c_str(),
              sc.model.num_uavs(),
              sc.controller.variant == ControllerVariant::kPrinted ? "printed" : "corrected");
  print_assumptions(sc, check_feasibility(sc));
  std::printf("  simulated %.3f s of %.3f s in %.2f s wall (%.0fx real time)\n",
              s.simulated_time, sc.duration, s.wall_time,
              s.wall_time > 0 ? s.simulated_time / s.wall_time : 0.0);
  if (s.constraints_held) {
    std::printf("  constraints (11)-(13): HELD at every integration step\n");
  } else {
    const auto& v = *s.first_violation;
    std::string who;
    for (std::size_t k = 0; k < v.indices.size(); ++k)
      who += (k ? "," : " ") + std::to_string(v.indices[k]);
    std::printf("  constraints (11)-(13): VIOLATED first at t = %.4f s (%s%s)\n", v.time,
                family_name(v.family), who.c_str());
  }
  auto fam = [](const char* n, const FamilyStats& f) {
    std::printf("    %-10s worst d/Omega = %.3f at t = %.3f s  %s\n", n, f.worst_ratio,
                f.worst_time, f.held ? "held" : "CROSSED");
  };
  fam("payload", s.payload);
  fam("uav", s.uav);
  fam("separation", s.separation);
  auto tail = [](const TailStats& t) {
    return t.last_10s_max ? fmt::format("{:.4f}", *t.last_10s_max) : std::string("n/a");
  };
  std::printf("  last-10-s max: d_eL %s m, d_ei %s m, |d_eij| %s m, attitude errors %s / %s rad\n",
              tail(s.d_eL).c_str(), tail(s.d_ei).c_str(), tail(s.d_eij_abs).c_str(),
              tail(s.payload_attitude_error).c_str(), tail(s.uav_attitude_error).c_str());
  // The line above is the controller's (measured) view; with sensing on the true state's
  // errors differ, and they are what the constraints are judged on.
  std::printf("  last-10-s max (true state): d_eL %s m, d_ei %s m, |d_eij| %s m\n",
              tail(s.true_d_eL).c_str(), tail(s.true_d_ei).c_str(),
              tail(s.true_d_eij_abs).c_str());
  if (s.barrier_clipped_samples > 0)
    std::printf("  funnel projection (C13): measured errors projected at %ld control samples "
                "(%ld projections), first at t = %.3f s\n",
                s.barrier_clipped_samples, s.barrier_clipped_projections,
                s.barrier_clipped_first_time.value_or(0.0));
  std::printf("  thrust: max commanded %.2f N, max applied %.2f N, saturated %.3f s; "
              "min tension %.3f N; slack events %ld; deadlocks %ld\n",
              s.max_commanded_thrust, s.max_applied_thrust, s.time_saturated, s.min_tension,
              s.slack_events, s.deadlock_events);
  if (s.numerical_failure)
    std::printf("  NUMERICAL FAILURE at t = %.6f s: %s\n", s.numerical_failure_time,
                s.numerical_failure->c_str());
  if (!dir.empty()) std::printf("  output: %s\n", dir.c_str());
}
}  // namespace

int cmd_plot(const std::string& dir) {
  std::error_code ec;
  if (!fs::exists(fs::path(dir) / "trajectory.csv", ec)) {
    std::fprintf(stderr, "cotrans plot: %s/trajectory.csv not found: give the output folder of "
                 "`cotrans run`\n", dir.c_str());
    return kExitBadInput;
  }
  std::string msg;
  const bool ok = io::run_plot_script(dir, &msg);
  std::fprintf(ok ? stdout : stderr, "%s%s", msg.c_str(),
               msg.empty() || msg.back() == '\n' ? "" : "\n");
  return ok ? kExitOk : kExitBadInput;
}

int cmd_run(const RunOptions& opt) {
  // 1. The scenario: checked whole before anything is written.
  Scenario sc;
  std::optional<io::LoadError> err;
  if (opt.scenario.empty()) {
    err = io::load_scenario_string(builtin_scenario_yaml(),
                                   std::string(builtin_scenario_name()) + ".yaml", sc);
    sc.source = std::string("(built in) scenarios/") + builtin_scenario_name() + ".yaml";
  } else {
    err = io::load_scenario_file(opt.scenario, sc);
  }
  if (err) {
    std::fprintf(stderr, "%s\n", err->to_string().c_str());
    return kExitBadInput;
  }
  return run_scenario(sc, opt, {});
}

int run_scenario(const Scenario& sc, const RunOptions& opt, const std::vector<ExtraFile>& extra) {
  for (const auto& w : sc.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  if (auto why = preflight(sc)) {
    const std::string file = opt.scenario.empty() ? sc.source : opt.scenario;
    std::fprintf(stderr,
                 "%s: error: cannot start: %s\n  fix: change the initial state, the reference "
                 "or the constraints so that the team starts inside every constraint "
                 "(docs/scenario.md)\n",
                 file.c_str(), why->c_str());
    return kExitBadInput;
  }

  // 2. The output folder.
  const fs::path dir = opt.out.empty() ? fs::path("out") / sc.name : fs::path(opt.out);
  std::string werr;
  std::optional<io::RemoveOnSignal> tmp_on_signal;  // SIGINT/SIGTERM: no .DIR.tmp-PID left
  const std::optional<std::string> tmp_name =
      io::make_run_temp_folder(dir.string(), opt.force, &werr, &tmp_on_signal);
  if (!tmp_name) {
    std::fprintf(stderr, "cotrans run: %s\n", werr.c_str());
    return kExitBadInput;
  }
  const fs::path tmp(*tmp_name);

  // 3. The simulation.
  CsvSink csv((tmp / "trajectory.csv").string());
  SimulateOptions so;
  io::Progress bar(sc.duration, opt.quiet ? io::ProgressMode::kQuiet : io::ProgressMode::kAuto);
  so.progress = [&bar](double t, double) { bar.update(t); };
  so.progress_interval = 0.05;
  const Summary sum = simulate(sc, opt.summary_only ? nullptr : &csv, so);
  bar.finish(sum.simulated_time);

  // 4. The files, then the folder moves into place. Derived files (MAT log, HTML report,
  // figures) are optional: a missing tool is said, never fatal.
  std::error_code ec;
  if (!opt.summary_only && !csv.commit(&werr)) {
    std::fprintf(stderr, "cotrans run: writing trajectory.csv: %s\n", werr.c_str());
    fs::remove_all(tmp, ec);
    return kExitNumericalFailure;
  }
  std::vector<std::string> notes;
  io::RunFilesOptions files;
  files.summary_only = opt.summary_only;
  files.figures = !opt.no_figures;
  if (!io::write_run_files(tmp.string(), sum, sc, files, &notes, &werr)) {
    std::fprintf(stderr, "cotrans run: %s\n", werr.c_str());
    fs::remove_all(tmp, ec);
    return kExitNumericalFailure;
  }
  for (const ExtraFile& f : extra) {
    if (!io::write_file_atomic((tmp / f.name).string(), f.contents, &werr)) {
      std::fprintf(stderr, "cotrans run: writing %s: %s\n", f.name.c_str(), werr.c_str());
      fs::remove_all(tmp, ec);
      return kExitNumericalFailure;
    }
  }
  if (!io::move_run_folder(tmp.string(), dir.string(), &werr)) {
    std::fprintf(stderr, "cotrans run: %s\n", werr.c_str());
    return kExitNumericalFailure;
  }
  tmp_on_signal->release();
  if (!opt.quiet) print_summary(sum, sc, dir.string());
  // Failures are said on stderr whatever --quiet says (the summary above is stdout).
  if (sum.numerical_failure)
    std::fprintf(stderr,
                 "cotrans run: numerical failure at t = %.6f s: %s (output up to then: %s)\n",
                 sum.numerical_failure_time, sum.numerical_failure->c_str(), dir.string().c_str());
  if (!sum.constraints_held && opt.strict)
    std::fprintf(stderr, "cotrans run: a constraint was crossed at t = %.4f s (--strict)\n",
                 sum.first_violation->time);
  for (const auto& n : notes) std::fprintf(stderr, "note: %s\n", n.c_str());
  if (sum.numerical_failure) return kExitNumericalFailure;
  if (!sum.constraints_held && opt.strict) return kExitConstraintStrict;
  return kExitOk;
}

}  // namespace cotrans::cli
