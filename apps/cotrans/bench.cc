// `cotrans bench [--json] [--quick] [--sizes N,...]`: a fixed, documented set of speed
// measurements (docs/benchmarks.md), without Google Benchmark:
//
//  1. Per-step costs, for every team size N of the sweep (teams from the formation
//     generator, src/perf/fixture.h, the same set-up as the Google Benchmark suite):
//       plant_derivative  one plant_derivative(), rigid cables, every cable taut
//       rk4_step          one RK4 step of the hybrid integrator (dt of the scenario, 1 ms)
//       reference_sample  one ReferenceGenerator::sample() (the scenario's formation)
//       controller_step   one controller_step() (the scenario's variant and gains)
//       control_period    one zero-order-hold control period of the closed loop
//     Each is timed in `kBatches` batches of equal size on the thread's CPU clock (so other
//     processes on a shared machine inflate it less than wall time); the median batch is
//     reported per operation, and the minimum beside it.
//  2. Whole flights through simulate() with no trajectory (what `run --summary-only` does),
//     set-up included: the built-in scenario, scenarios/paper-windy.yaml (every disturbance
//     of the world the scenario format has, when the file is found: ./scenarios or the
//     installed share/cotrans/scenarios) and the generated teams; simulated seconds per
//     wall second and per CPU second of the thread, and CPU time per control period (a run
//     that crosses a constraint stops there: `completed`).
//  3. A replay as `cotrans replay` does it: 5 s of the N = 4 team's hover inputs, one input
//     row per RK4 step of 1e-4 s (50 000 steps), every state row written as CSV to a real
//     file in the temporary directory (removed afterwards).
//
// Prints a table, or with --json one JSON document with the machine (CPU model, cores,
// compiler, build flags, load average), the method and every figure.
#include <sys/utsname.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "cotrans/version.h"
#include "io/csv.h"
#include "io/replay.h"
#include "io/scenario_yaml.h"
#include "perf/fixture.h"

namespace cotrans::cli {

const char* builtin_scenario_name();
const char* builtin_scenario_yaml();

namespace {

using nlohmann::json;
constexpr int kBatches = 5;

using bench::thread_cpu_seconds;

struct StepStat {
  std::string name;
  int N = 0;
  double median_ns = 0.0, min_ns = 0.0;
  long ops = 0;  ///< operations per batch
};

// Times op() in kBatches batches of n operations, n chosen so that one batch takes about
// budget / kBatches of CPU time.
StepStat time_step(const std::string& name, int N, double budget, const std::function<void()>& op) {
  long n = 1;
  for (;;) {  // calibration: double n until a batch is long enough to time
    const double t0 = thread_cpu_seconds();
    for (long k = 0; k < n; ++k) op();
    const double dt = thread_cpu_seconds() - t0;
    if (dt >= budget / kBatches / 8 || n >= (1L << 30)) {
      const double per_op = std::max(dt / static_cast<double>(n), 1e-10);
      n = std::max<long>(1, static_cast<long>(budget / kBatches / per_op));
      break;
    }
    n *= 2;
  }
  std::vector<double> per_op;
  for (int b = 0; b < kBatches; ++b) {
    const double t0 = thread_cpu_seconds();
    for (long k = 0; k < n; ++k) op();
    per_op.push_back((thread_cpu_seconds() - t0) / static_cast<double>(n) * 1e9);
  }
  std::sort(per_op.begin(), per_op.end());
  return {name, N, per_op[kBatches / 2], per_op.front(), n};
}

struct FlightStat {
  std::string scenario;
  int N = 0;
  double duration = 0.0;
  bench::FlightTiming timing;
};

std::string read_first(const char* path, const char* key) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) {
        std::string v = line.substr(colon + 1);
        v.erase(0, v.find_first_not_of(" \t"));
        return v;
      }
    }
  }
  return "unknown";
}

json machine_info() {
  json m;
  m["cpu_model"] = read_first("/proc/cpuinfo", "model name");
  m["logical_cores"] = std::thread::hardware_concurrency();
  utsname u{};
  m["kernel"] = uname(&u) == 0 ? fmt::format("{} {}", u.sysname, u.release) : "unknown";
#if defined(__clang__)
  m["compiler"] = fmt::format("clang {}", __clang_version__);
#elif defined(__GNUC__)
  m["compiler"] = fmt::format("gcc {}", __VERSION__);
#else
  m["compiler"] = "unknown";
#endif
  json b;
#if defined(__OPTIMIZE__)
  b["optimized"] = true;
#else
  b["optimized"] = false;
#endif
#if defined(NDEBUG)
  b["ndebug"] = true;
#else
  b["ndebug"] = false;
#endif
#if defined(__AVX2__)
  b["avx2"] = true;  // e.g. -march=native (COTRANS_NATIVE) on an AVX2 machine
#else
  b["avx2"] = false;
#endif
#if defined(__FAST_MATH__)
  b["fast_math"] = true;
#else
  b["fast_math"] = false;
#endif
#if defined(__SANITIZE_ADDRESS__)
  b["sanitizers"] = true;
#else
  b["sanitizers"] = false;
#endif
  b["build_type"] = b["optimized"].get<bool>() && b["ndebug"].get<bool>() ? "Release" : "Debug";
  m["build"] = b;
  std::ifstream la("/proc/loadavg");
  double l1 = -1, l5 = -1, l15 = -1;
  la >> l1 >> l5 >> l15;
  m["load_average"] = {l1, l5, l15};
  return m;
}

// Least-squares slope of log(cost) over log(N): cost ~ N^exponent.
double fit_exponent(const std::vector<std::pair<int, double>>& pts) {
  if (pts.size() < 2) return std::nan("");
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& [N, c] : pts) {
    const double x = std::log(static_cast<double>(N)), y = std::log(c);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double n = static_cast<double>(pts.size());
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

// Section 3 of the header: `cotrans replay` of `duration` seconds at step dt, the inputs
// being the team's hover thrusts with one row per step, the CSV written to `path`.
bench::FlightTiming time_replay(const bench::Team& team, double duration, double dt,
                                const std::string& path) {
  const Model& model = team.scenario.model;
  const int N = model.num_uavs();
  io::CsvTable table;
  table.source = "(cotrans bench: hover inputs)";
  table.columns.push_back("t");
  for (const std::string& c : io::replay_input_columns(model)) table.columns.push_back(c);
  const long rows = std::lround(duration / dt) + 1;
  table.values.reserve(static_cast<std::size_t>(rows) * table.columns.size());
  for (long k = 0; k < rows; ++k) {
    table.values.push_back(static_cast<double>(k) * dt);
    for (int i = 0; i < N; ++i) {
      table.values.push_back(team.hover.thrust[i]);
      for (int a = 0; a < 3; ++a) table.values.push_back(team.hover.torque(a, i));
    }
    table.lines.push_back(static_cast<int>(k) + 2);
  }
  io::ReplayInputLayout layout;
  if (const auto e = io::check_replay_inputs(model, table, layout))
    throw std::runtime_error("replay inputs: " + e->to_string());
  IntegratorSettings settings = team.scenario.integrator;
  settings.kind = IntegratorKind::kRk4;
  settings.dt = dt;
  const double c0 = thread_cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  io::CsvWriter writer(path, io::replay_columns(N));
  const io::ReplayResult r = io::run_replay(team.scenario, settings, table, layout,
                                            [&](const double* row) { writer.row(row); });
  const bool written = writer.commit();
  const auto t1 = std::chrono::steady_clock::now();
  bench::FlightTiming f;
  f.cpu = thread_cpu_seconds() - c0;
  f.wall = std::chrono::duration<double>(t1 - t0).count();
  f.simulated = r.ok ? duration : r.failure_time;
  f.integration_steps = r.stats.steps;
  f.completed = r.ok && written;
  f.constraints_held = f.completed;
  f.numerical_failure = !r.ok;
  std::error_code ec;
  std::filesystem::remove(path, ec);
  if (!written) throw std::runtime_error("replay: " + path + ": " + writer.error());
  return f;
}

json nan_to_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// A shipped scenario: ./scenarios (the repository root), else the installed ones beside the
// executable (<bin>/../share/cotrans/scenarios); empty when neither has it.
std::string shipped_scenario(const std::string& name) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  for (const fs::path& d : {fs::path("scenarios"), exe.parent_path().parent_path() / "share" / "cotrans" / "scenarios"})
    if (fs::exists(d / name, ec)) return (d / name).string();
  return "";
}

// The per-step measurements, in the order of the table's columns.
const std::vector<std::string> kStepNames = {"plant_derivative", "rk4_step", "reference_sample",
                                             "controller_step", "control_period"};

// Every figure of one `cotrans bench`.
struct BenchResults {
  std::vector<int> sizes;
  double budget = 0.0;  // CPU seconds per per-step figure
  std::vector<StepStat> steps;
  std::vector<FlightStat> flights;
  std::vector<FlightStat> replays;
  std::vector<std::string> notes;
  json scaling = json::object();  // step name -> exponent p of median_ns ~ N^p (null: n/a)
  double total_wall = 0.0;
};

// Section 1 of the header: the five per-step costs of one team.
void time_steps(const bench::Team& team, int N, double budget, std::vector<StepStat>& steps) {
  const Model& model = team.scenario.model;
  {
    PlantWorkspace ws(model);
    PlantOutput out(N);
    steps.push_back(time_step("plant_derivative", N, budget, [&] {
      plant_derivative(model, team.state0, team.hover, ws, out);
    }));
  }
  {
    IntegratorSettings s = team.scenario.integrator;
    s.kind = IntegratorKind::kRk4;
    Integrator integ(model, s);
    State st = team.state0;
    long k = 0;
    steps.push_back(time_step("rk4_step", N, budget, [&] {
      if (++k % 1000 == 0) st = team.state0;  // stay near the reference
      integ.advance(st, team.hover, st.t + s.dt);
    }));
  }
  {
    ReferenceSample ref = team.gen->make_sample();
    const double* xf = bench::filter_state_or_null(team);
    long k = 0;
    steps.push_back(time_step("reference_sample", N, budget, [&] {
      team.gen->sample(1e-3 * static_cast<double>(k++ % 40000), ref, nullptr, xf);
    }));
  }
  {
    bench::ControlFixture c(team, team.scenario.controller.variant, bench::perturbed(team.state0, 1));
    steps.push_back(time_step("controller_step", N, budget, [&] { c.step(); }));
  }
  {
    bench::ClosedLoop loop(team);
    steps.push_back(time_step("control_period", N, budget, [&] { loop.period(); }));
  }
}

// Section 2 of the header: the built-in scenario, paper-windy (when found) and the teams.
// False (the message printed) when a scenario does not load.
bool time_flights(const BenchOptions& opt, double team_flight, BenchResults& r) {
  {
    Scenario sc;
    if (auto err = io::load_scenario_string(builtin_scenario_yaml(),
                                            std::string(builtin_scenario_name()) + ".yaml", sc)) {
      std::fprintf(stderr, "cotrans bench: built-in scenario: %s\n", err->to_string().c_str());
      return false;
    }
    if (opt.quick) sc.duration = std::min(sc.duration, 1.0);
    r.flights.push_back({builtin_scenario_name(), sc.model.num_uavs(), sc.duration, bench::time_flight(sc)});
  }
  if (const std::string windy = shipped_scenario("paper-windy.yaml"); !windy.empty()) {
    Scenario sc;
    if (auto err = io::load_scenario_file(windy, sc)) {
      std::fprintf(stderr, "cotrans bench: %s\n", err->to_string().c_str());
      return false;
    }
    if (opt.quick) sc.duration = std::min(sc.duration, 1.0);
    r.flights.push_back({"paper-windy", sc.model.num_uavs(), sc.duration, bench::time_flight(sc)});
  } else if (!opt.json) {
    std::fprintf(stderr, "cotrans bench: scenarios/paper-windy.yaml not found: its flight is skipped\n");
  }
  for (int N : r.sizes) {
    if (!opt.json) std::fprintf(stderr, "cotrans bench: flight N = %d ...\n", N);
    const bench::Team team = bench::make_team(N, bench::FormationKind::kBalanced, team_flight);
    r.flights.push_back({fmt::format("team-{}", N), N, team_flight, bench::time_flight(team.scenario)});
  }
  return true;
}

// Sections 1 to 3 of the header. Exit status: kExitOk, or the failure's (message printed).
int measure(const BenchOptions& opt, BenchResults& r) {
  const double team_flight = opt.quick ? 0.1 : 10.0;  // simulated seconds per team flight
  const auto wall0 = std::chrono::steady_clock::now();
  try {
    for (int N : r.sizes) {
      if (!opt.json) std::fprintf(stderr, "cotrans bench: N = %d ...\n", N);
      const bench::Team team = bench::make_team(N);
      if (team.payload.rfind("box", 0) != 0)
        r.notes.push_back(fmt::format("N = {}: payload {} (cotrans init's payload for N > 8)", N,
                                      team.payload));
      time_steps(team, N, r.budget, r.steps);
    }
    if (!time_flights(opt, team_flight, r)) return kExitBadInput;
    if (!opt.json) std::fprintf(stderr, "cotrans bench: replay ...\n");
    const bench::Team team = bench::make_team(4);
    const double duration = opt.quick ? 0.05 : 5.0;
    const std::string path =
        (std::filesystem::temp_directory_path() /
         fmt::format("cotrans-bench-replay-{}.csv", static_cast<long>(::getpid())))
            .string();
    r.replays.push_back({"replay-team-4", 4, duration, time_replay(team, duration, 1e-4, path)});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cotrans bench: %s\n", e.what());
    return kExitNumericalFailure;
  }
  r.total_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  // Scaling: cost ~ N^p per measurement, fitted over the sizes measured.
  for (const auto& n : kStepNames) {
    std::vector<std::pair<int, double>> pts;
    for (const auto& s : r.steps)
      if (s.name == n) pts.emplace_back(s.N, s.median_ns);
    r.scaling[n] = nan_to_null(fit_exponent(pts));
  }
  return kExitOk;
}

double cpu_per_control_period_us(const bench::FlightTiming& t) {
  return t.control_steps > 0 ? 1e6 * t.cpu / static_cast<double>(t.control_steps) : 0.0;
}

json flight_json(const FlightStat& f) {
  return json{{"scenario", f.scenario},
              {"N", f.N},
              {"duration_s", f.duration},
              {"simulated_s", f.timing.simulated},
              {"wall_s", f.timing.wall},
              {"cpu_s", f.timing.cpu},
              {"real_time_factor", f.timing.real_time_factor()},
              {"cpu_real_time_factor", f.timing.cpu_real_time_factor()},
              {"completed", f.timing.completed},
              {"constraints_held", f.timing.constraints_held},
              {"numerical_failure", f.timing.numerical_failure},
              {"control_steps", f.timing.control_steps},
              {"cpu_per_control_period_us", cpu_per_control_period_us(f.timing)},
              {"integration_steps", f.timing.integration_steps}};
}

void print_json(const BenchOptions& opt, const BenchResults& r) {
  json j;
  j["schema_version"] = 1;
  j["tool"] = "cotrans bench";
  j["version"] = kVersion;
  j["commit"] = kGitCommit;
  j["quick"] = opt.quick;
  j["machine"] = machine_info();
  j["method"] = {
      {"steps", fmt::format("thread CPU time, median (and minimum) of {} equal batches of "
                            "about {} s each, per operation [ns]",
                            kBatches, r.budget / kBatches)},
      {"flights", "wall time of one simulate() call with no trajectory sink (set-up "
                  "included); real_time_factor = simulated_s / wall_s"},
      {"scaling", "least-squares exponent p of median_ns ~ N^p over the sizes measured"}};
  j["sizes"] = r.sizes;
  json js = json::array();
  for (const auto& s : r.steps)
    js.push_back({{"name", s.name}, {"N", s.N}, {"median_ns", s.median_ns},
                  {"min_ns", s.min_ns}, {"per_second", 1e9 / s.median_ns},
                  {"ops_per_batch", s.ops}});
  j["steps"] = js;
  json jf = json::array();
  for (const auto& f : r.flights) jf.push_back(flight_json(f));
  j["flights"] = jf;
  json jr = json::array();
  for (const auto& f : r.replays) jr.push_back(flight_json(f));
  j["replays"] = jr;
  j["scaling_exponent"] = r.scaling;
  j["notes"] = r.notes;
  j["total_wall_s"] = r.total_wall;
  std::printf("%s\n", j.dump(2).c_str());
}

void print_step_table(const BenchResults& r) {
  std::printf("\nper-step cost [ns, thread CPU time, median of %d batches]\n", kBatches);
  std::printf("%5s %12s %12s %12s %12s %12s %12s\n", "N", "plant_deriv", "rk4_step",
              "reference", "controller", "period", "period x RT");
  for (int N : r.sizes) {
    auto get = [&](const std::string& n) {
      for (const auto& s : r.steps)
        if (s.N == N && s.name == n) return s.median_ns;
      return std::nan("");
    };
    const double period = get("control_period");
    std::printf("%5d %12.0f %12.0f %12.0f %12.0f %12.0f %12.1f\n", N, get("plant_derivative"),
                get("rk4_step"), get("reference_sample"), get("controller_step"), period,
                1e6 / period);  // 1 ms control period / its cost
  }
  std::printf("%5s", "N^p");
  for (const auto& n : kStepNames) {
    const json& p = r.scaling[n];
    std::printf(" %12s", p.is_null() ? "n/a" : fmt::format("{:.2f}", p.get<double>()).c_str());
  }
}

void print_table(const BenchOptions& opt, const BenchResults& r) {
  const json m = machine_info();
  std::printf("cotrans bench%s: %s, %u logical cores, %s, %s build; load average %.2f\n",
              opt.quick ? " --quick" : "", m["cpu_model"].get<std::string>().c_str(),
              m["logical_cores"].get<unsigned>(), m["compiler"].get<std::string>().c_str(),
              m["build"]["build_type"].get<std::string>().c_str(),
              m["load_average"][0].get<double>());
  print_step_table(r);
  std::printf("\n\nwhole flights (simulate(), no trajectory; set-up included; x real time by "
              "wall and by the thread's CPU time)\n");
  std::printf("%-14s %4s %10s %10s %10s %10s %9s %9s %10s  %s\n", "scenario", "N", "asked [s]",
              "flown [s]", "wall [s]", "cpu [s]", "x RT wall", "x RT cpu", "us/period", "result");
  for (const auto& f : r.flights)
    std::printf("%-14s %4d %10.2f %10.3f %10.3f %10.3f %9.1f %9.1f %10.2f  %s\n", f.scenario.c_str(),
                f.N, f.duration, f.timing.simulated, f.timing.wall, f.timing.cpu,
                f.timing.real_time_factor(), f.timing.cpu_real_time_factor(),
                cpu_per_control_period_us(f.timing),
                f.timing.completed ? (f.timing.constraints_held ? "completed, held"
                                                                : "completed, crossed")
                   : f.timing.numerical_failure ? "stopped: numerical failure"
                                                : "stopped: a constraint was crossed");
  std::printf("\nreplay (io::run_replay as `cotrans replay`: hover inputs, one row per 1e-4 s "
              "RK4 step, CSV written)\n");
  for (const auto& f : r.replays)
    std::printf("%-14s %4d %10.2f %10.3f %10.3f %10.3f %9.1f %9.1f  %ld steps, %s\n",
                f.scenario.c_str(), f.N, f.duration, f.timing.simulated, f.timing.wall,
                f.timing.cpu, f.timing.real_time_factor(), f.timing.cpu_real_time_factor(),
                f.timing.integration_steps,
                f.timing.completed ? "completed" : "stopped: numerical failure");
  for (const auto& n : r.notes) std::printf("note: %s\n", n.c_str());
  std::printf("(the machine may be shared: re-run when it is quiet; %.1f s in total)\n",
              r.total_wall);
}

}  // namespace

int cmd_bench(const BenchOptions& opt) {
  BenchResults r;
  r.budget = opt.quick ? 0.01 : 0.25;
  r.sizes = opt.sizes;
  if (r.sizes.empty()) r.sizes = opt.quick ? std::vector<int>{3, 4, 8} : bench::team_sizes();
  for (int N : r.sizes) {
    if (N < 3) {
      std::fprintf(stderr, "cotrans bench: --sizes: every N must be >= 3 (got %d)\n", N);
      return kExitBadInput;
    }
  }
  if (const int status = measure(opt, r); status != kExitOk) return status;
  if (opt.json) print_json(opt, r);
  else print_table(opt, r);
  return kExitOk;
}

}  // namespace cotrans::cli
