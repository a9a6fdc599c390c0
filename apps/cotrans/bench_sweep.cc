// `cotrans bench --sweep [--quick] [--json]`: sweep throughput (docs/benchmarks.md, "Sweeps").
//
// For each shipped sweep (sweeps/paper-uncertainty.yaml, sweeps/teams.yaml), its first M
// members are flown
//   1. by io::run_members on 1 thread, then on 2 threads: members per wall second, and the
//      speed-up of 2 threads over 1 (the same members, so the same work);
//   2. one by one on this thread, each member twice: as the sweep flies it (run_member: draw,
//      resolve, load, preflight, simulate) and as `cotrans run --summary-only` flies its
//      resolved scenario file (load the text, preflight, simulate); thread CPU time of each,
//      and the ratio of the sums (the cost of being a sweep member).
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "cotrans/feasibility.h"
#include "cotrans/version.h"
#include "io/sweep_file.h"
#include "io/sweep_members.h"
#include "perf/fixture.h"

namespace cotrans::cli {

const char* builtin_scenario_name();
const char* builtin_scenario_yaml();

namespace {
using nlohmann::json;

// The shipped sweeps: ./sweeps (the repository root), else the installed ones beside the
// executable (<bin>/../share/cotrans/sweeps).
std::string sweeps_dir() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  for (const fs::path& p : {fs::path("sweeps"), exe.parent_path().parent_path() / "share" / "cotrans" / "sweeps"})
    if (fs::exists(p / "teams.yaml", ec)) return p.string();
  return "sweeps";
}

double wall_of(const std::function<void()>& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

json bench_one(const io::SweepPlan& plan, long members) {
  std::vector<long> ks;
  for (long k = 0; k < members && k < plan.count; ++k) ks.push_back(k);
  json j{{"sweep", plan.file}, {"members", ks.size()}};
  std::map<std::string, long> verdicts;
  for (int jobs : {1, 2}) {
    const double w = wall_of([&] {
      io::run_members(plan, ks, jobs, [&](const io::MemberRow& r) {
        if (jobs == 1) ++verdicts[sweep::verdict_name(r.verdict)];
      });
    });
    j[fmt::format("members_per_second_{}", jobs)] = static_cast<double>(ks.size()) / w;
  }
  j["speedup_2_over_1"] = j["members_per_second_2"].get<double>() / j["members_per_second_1"].get<double>();
  j["verdicts"] = verdicts;
  double as_member = 0.0, as_run = 0.0;
  for (long k : ks) {
    double c0 = bench::thread_cpu_seconds();
    io::run_member(plan, k);
    as_member += bench::thread_cpu_seconds() - c0;
    // `cotrans run --summary-only` of the member's resolved scenario file (which checks the
    // feasibility to print it, as the member does to decide whether to fly)
    nlohmann::ordered_json tree;
    const io::MemberDraw d = io::draw_member(plan, k);
    if (io::member_tree(plan, d, tree)) continue;
    const std::string text = tree.dump();
    c0 = bench::thread_cpu_seconds();
    Scenario sc;
    if (!io::load_scenario_string(text, "member.yaml", sc) && !preflight(sc)) {
      const Feasibility printed = check_feasibility(sc);  // what `cotrans run` prints
      simulate(sc, nullptr);
    }
    as_run += bench::thread_cpu_seconds() - c0;
  }
  j["cpu_per_member"] = as_member / static_cast<double>(ks.size());
  j["cpu_per_run_summary_only"] = as_run / static_cast<double>(ks.size());
  j["member_over_run"] = as_run > 0 ? as_member / as_run : 0.0;
  return j;
}

}  // namespace

int cmd_bench_sweep(const BenchOptions& opt) {
  const io::BuiltinScenarios builtins = [](const std::string& name) -> std::optional<std::string> {
    if (name == builtin_scenario_name() || name == "paper") return std::string(builtin_scenario_yaml());
    return std::nullopt;
  };
  json all = json::array();
  for (const auto& [name, members] : std::vector<std::pair<std::string, long>>{
           {"paper-uncertainty.yaml", opt.quick ? 2 : 16}, {"teams.yaml", opt.quick ? 2 : 24}}) {
    io::SweepPlan plan;
    const std::string path = sweeps_dir() + "/" + name;
    if (auto err = io::load_sweep_file(path, builtins, plan)) {
      std::fprintf(stderr, "%s\n", err->to_string().c_str());
      return kExitBadInput;
    }
    if (!opt.json) std::fprintf(stderr, "cotrans bench --sweep: %s, %ld members ...\n", name.c_str(), members);
    all.push_back(bench_one(plan, members));
  }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  double load = 0;
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf", &load) != 1) load = 0;
    std::fclose(f);
  }
  if (opt.json) {
    json j{{"version", kVersion}, {"git_commit", kGitCommit}, {"sweeps", all},
           {"peak_rss_mib", static_cast<double>(ru.ru_maxrss) / 1024.0}, {"load_average_1min", load}};
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("cotrans bench --sweep (first members of each shipped sweep; load average %.2f)\n", load);
  std::printf("%-34s %7s %11s %11s %8s %12s %12s %8s\n", "sweep", "members", "1 thr [/s]", "2 thr [/s]",
              "speedup", "member [s]", "run [s]", "ratio");
  for (const json& s : all)
    std::printf("%-34s %7ld %11.2f %11.2f %8.2f %12.4f %12.4f %8.3f\n", s["sweep"].get<std::string>().c_str(),
                s["members"].get<long>(), s["members_per_second_1"].get<double>(),
                s["members_per_second_2"].get<double>(), s["speedup_2_over_1"].get<double>(),
                s["cpu_per_member"].get<double>(), s["cpu_per_run_summary_only"].get<double>(),
                s["member_over_run"].get<double>());
  std::printf("(member / run: thread CPU seconds of a sweep member vs `cotrans run --summary-only` of its "
              "resolved scenario; peak RSS %.1f MiB)\n", static_cast<double>(ru.ru_maxrss) / 1024.0);
  return kExitOk;
}

}  // namespace cotrans::cli
