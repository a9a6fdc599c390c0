// `cotrans sweep SWEEP.yaml [--out DIR] [--jobs J] [--resume] [--member K]`: every member of
// a sweep (docs/sweep.md) on a pool of threads, one row per member streamed to
// DIR/members.csv as members finish, then DIR/summary.json and DIR/sweep.html.
//
// Durability (io::MembersFile, src/io/sweep_folder.h): rows are appended with one write each
// and the file is fsynced every kSyncRows rows or kSyncSeconds, so a killed sweep loses at most the members in flight and
// those since the last sync; --resume keeps every complete row (a torn last line is cut
// off) and flies only the missing members. SIGINT / SIGTERM: no new member starts, the
// members in flight finish and are written, then summary.json ("complete": false) and the
// page; a second signal ends the process at once (default action).
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "io/atomic_file.h"
#include "io/scenario_json.h"
#include "io/sweep_file.h"
#include "io/sweep_folder.h"
#include "io/sweep_members.h"
#include "io/sweep_report.h"

namespace cotrans::cli {

const char* builtin_scenario_name();
const char* builtin_scenario_yaml();

namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kExitInterrupted = 130;

std::atomic<bool> g_stop{false};  // lock-free: safe to set from a signal handler
extern "C" void on_signal(int) { g_stop.store(true); }

io::BuiltinScenarios builtins() {
  return [](const std::string& name) -> std::optional<std::string> {
    if (name == builtin_scenario_name() || name == "paper") return std::string(builtin_scenario_yaml());
    return std::nullopt;
  };
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Counts {
  long done = 0, held = 0, crossed = 0, failed = 0, other = 0;
};

// The progress line on a terminal: members done, verdict counts, rate, ETA.
void draw_progress(const Counts& c, long todo, long total, double wall, bool final_draw) {
  const int width = 24;
  const long all_done = total - todo + c.done;
  const int filled = total > 0 ? static_cast<int>(width * all_done / total) : width;
  const double rate = wall > 0 ? c.done / wall : 0.0;
  const double eta = rate > 0 ? (todo - c.done) / rate : 0.0;
  std::printf("\r[%s%s] %ld/%ld  held %ld  crossed %ld  failed %ld%s  %.2f/s  ETA %d:%02d%s",
              std::string(static_cast<std::size_t>(filled), '#').c_str(),
              std::string(static_cast<std::size_t>(width - filled), '.').c_str(), all_done, total, c.held,
              c.crossed, c.failed, c.other ? fmt::format("  other {}", c.other).c_str() : "", rate,
              static_cast<int>(eta) / 60, static_cast<int>(eta) % 60, final_draw ? "\n" : "   ");
  std::fflush(stdout);
}

// --member K: the member's resolved scenario, flown exactly as `cotrans run` flies a file.
int run_one_member(const io::SweepPlan& plan, const SweepOptions& opt) {
  const long k = *opt.member;
  if (k < 0 || k >= plan.count) {
    std::fprintf(stderr, "cotrans sweep: --member %ld: %s has members 0 to %ld\n", k, plan.file.c_str(), plan.count - 1);
    return kExitBadInput;
  }
  const io::MemberDraw draw = io::draw_member(plan, k);
  Scenario sc;
  if (auto why = io::member_scenario(plan, draw, sc)) {
    std::fprintf(stderr, "cotrans sweep: member %ld of %s is infeasible: %s\n", k, plan.file.c_str(), why->c_str());
    return kExitBadInput;
  }
  RunOptions run;
  run.out = opt.out.empty() ? (fs::path("out") / "sweeps" / plan.name / fmt::format("member-{}", k)).string() : opt.out;
  run.force = opt.force;
  run.quiet = opt.quiet;
  run.no_figures = opt.no_figures;
  const std::string yaml = fmt::format("# Member {} of the sweep {} (seed {}), resolved: `cotrans run` flies it.\n{}\n", k,
                                       plan.file, plan.seed, io::scenario_to_json(sc).dump(2));
  return run_scenario(sc, run, {{"scenario.yaml", yaml}});
}

void print_result(const nlohmann::ordered_json& s, const fs::path& dir) {
  const auto& c = s["counts"];
  const auto& ok = s["success"];
  std::printf("cotrans sweep: %s, %ld of %ld members: held %ld, crossed %ld, failed %ld, refused %ld, infeasible %ld\n",
              s["sweep"]["name"].get<std::string>().c_str(), c["done"].get<long>(), c["members"].get<long>(),
              c["held"].get<long>(), c["crossed"].get<long>(), c["failed"].get<long>(), c["refused"].get<long>(),
              c["infeasible"].get<long>());
  if (ok["n"].get<long>() > 0)
    std::printf("  success %.1f %% (95 %% Wilson interval %.1f-%.1f %%, infeasible excluded)\n",
                100 * ok["rate"].get<double>(), 100 * ok["ci95"][0].get<double>(), 100 * ok["ci95"][1].get<double>());
  std::printf("  %.1f members/s on %d threads; output: %s\n", s["members_per_second"].get<double>(), s["jobs"].get<int>(),
              dir.string().c_str());
}

// SIGINT / SIGTERM set g_stop while the members fly (a second signal: default action).
class StopOnSignal {
 public:
  StopOnSignal() {
    g_stop.store(false);
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sa.sa_flags = SA_RESETHAND;  // a second signal: default action
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  void restore() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

// Flies the members `todo` on `jobs` threads, each row written to `rows` as it arrives; the
// progress bar (when `bar`) redrawn at most 10 times a second.
Counts fly_members(const io::SweepPlan& plan, const std::vector<long>& todo, int jobs,
                   io::MembersFile& rows, bool bar, bool& write_failed, Clock::time_point t0) {
  std::mutex mu;
  std::condition_variable cv;
  Counts counts;
  bool finished = false;
  std::thread runner([&] {
    io::run_members(plan, todo, jobs, [&](const io::MemberRow& row) {
      const std::string line = io::format_member_row(plan, row);
      std::lock_guard<std::mutex> lock(mu);
      write_failed = !rows.write(line) || write_failed;
      ++counts.done;
      switch (row.verdict) {
        case sweep::Verdict::kHeld: ++counts.held; break;
        case sweep::Verdict::kCrossed: ++counts.crossed; break;
        case sweep::Verdict::kFailed: ++counts.failed; break;
        default: ++counts.other; break;
      }
      cv.notify_one();
    }, &g_stop);
    std::lock_guard<std::mutex> lock(mu);
    finished = true;
    cv.notify_one();
  });
  {
    std::unique_lock<std::mutex> lock(mu);
    double last_draw = 0.0;
    while (!finished) {
      cv.wait_for(lock, std::chrono::milliseconds(100));
      if (bar && seconds_since(t0) - last_draw >= 0.1) {  // at most 10 lines per second
        last_draw = seconds_since(t0);
        draw_progress(counts, static_cast<long>(todo.size()), plan.count, last_draw, false);
      }
    }
  }
  runner.join();
  return counts;
}

// After the members: summary.json, the page and the exit status.
int finish_sweep(const io::SweepPlan& plan, const SweepOptions& opt, const fs::path& dir,
                 io::SweepRunInfo& info, long already_done, const Counts& counts, bool write_failed) {
  nlohmann::ordered_json summary;
  info.members_run = counts.done;
  info.complete = already_done + counts.done == plan.count;
  const auto summary_error = io::write_sweep_summary(plan, dir, info, &summary);
  if (summary_error) std::fprintf(stderr, "cotrans sweep: %s\n", summary_error->c_str());
  if (summary_error || write_failed) {
    if (write_failed) std::fprintf(stderr, "cotrans sweep: writing members.csv failed (disk full?)\n");
    return kExitNumericalFailure;
  }
  const auto page = io::write_sweep_report(dir);
  if (!opt.quiet) print_result(summary, dir);
  if (page) std::fprintf(stderr, "note: sweep.html not written: %s\n", page->c_str());
  if (!info.complete) {
    std::fprintf(stderr, "cotrans sweep: interrupted with %ld of %ld members done; `cotrans sweep %s --resume%s` "
                 "flies the rest\n", already_done + counts.done, plan.count, opt.file.c_str(),
                 opt.out.empty() ? "" : (" --out " + opt.out).c_str());
    return kExitInterrupted;
  }
  return kExitOk;
}

}  // namespace

int cmd_sweep(const SweepOptions& opt) {
  io::SweepPlan plan;
  if (auto err = io::load_sweep_file(opt.file, builtins(), plan)) {
    std::fprintf(stderr, "%s\n", err->to_string().c_str());
    return kExitBadInput;
  }
  if (opt.member) return run_one_member(plan, opt);

  const fs::path dir = opt.out.empty() ? fs::path("out") / "sweeps" / plan.name : fs::path(opt.out);
  io::SweepFolder folder;
  const auto mode = opt.resume ? io::FolderMode::kResume : opt.force ? io::FolderMode::kReplace : io::FolderMode::kFresh;
  if (auto err = io::prepare_sweep_folder(plan, dir, mode, &folder)) {
    std::fprintf(stderr, "cotrans sweep: %s\n", err->c_str());
    return kExitBadInput;
  }
  const std::set<long>& done = folder.done;
  const int jobs = opt.jobs > 0 ? opt.jobs : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  io::SweepRunInfo info{opt.command_line, dir.string(), 0.0, 0, jobs, false};
  io::MembersFile rows;
  std::string error;
  if (!rows.open(dir / "members.csv", folder.keep_bytes, io::members_csv_header(plan), &error)) {
    std::fprintf(stderr, "cotrans sweep: %s\n", error.c_str());
    return kExitBadInput;
  }
  if (done.empty()) {  // "complete": false until the end
    nlohmann::ordered_json summary;
    if (auto err = io::write_sweep_summary(plan, dir, info, &summary)) std::fprintf(stderr, "cotrans sweep: %s\n", err->c_str());
  }

  std::vector<long> todo;
  for (long k = 0; k < plan.count; ++k)
    if (!done.count(k)) todo.push_back(k);
  StopOnSignal signals;
  const bool bar = !opt.quiet && ::isatty(STDOUT_FILENO);
  bool write_failed = false;
  const auto t0 = Clock::now();
  const Counts counts = fly_members(plan, todo, jobs, rows, bar, write_failed, t0);
  rows.sync();
  signals.restore();
  if (bar) draw_progress(counts, static_cast<long>(todo.size()), plan.count, seconds_since(t0), true);
  info.wall_time = seconds_since(t0);
  return finish_sweep(plan, opt, dir, info, static_cast<long>(done.size()), counts, write_failed);
}

}  // namespace cotrans::cli
