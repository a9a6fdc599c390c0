// `cotrans bench --quick --json`: it runs, exits 0, and prints one valid JSON
// document with the machine, every per-step measurement for every size, the flights and the
// scaling exponents. Timing values are not checked (they depend on the machine), only their
// presence and sign.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/temp_dir.h"

namespace {

using nlohmann::json;

class BenchCli : public cotrans::testing::TempDirTest {
 protected:
  int run(const std::string& args, std::string* out) const {
    const auto path = dir_ / "stdout";
    // From the source tree, whose scenarios/ holds paper-windy.yaml (the disturbed flight).
    const std::string cmd = fmt::format("cd '{}' && '{}' {} > '{}' 2> /dev/null", COTRANS_SOURCE_DIR,
                                        COTRANS_CLI, args, path.string());
    const int rc = std::system(cmd.c_str());
    *out = cotrans::testing::slurp(path);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
};

TEST_F(BenchCli, QuickJsonHasTheDocumentedKeys) {
  // GIVEN the quick benchmark (short budgets, N = 3, 4, 8)
  std::string out;
  // WHEN it runs with --json
  ASSERT_EQ(run("bench --quick --json", &out), 0);
  // THEN stdout is one JSON document
  const json j = json::parse(out, nullptr, /*allow_exceptions=*/false);
  ASSERT_FALSE(j.is_discarded()) << out;
  // AND it names the machine and the build
  for (const char* k : {"schema_version", "version", "commit", "quick", "machine", "method",
                        "sizes", "steps", "flights", "scaling_exponent", "total_wall_s"})
    EXPECT_TRUE(j.contains(k)) << k;
  const json& m = j.at("machine");
  for (const char* k : {"cpu_model", "logical_cores", "compiler", "build", "load_average"})
    EXPECT_TRUE(m.contains(k)) << k;
  EXPECT_TRUE(m.at("build").contains("build_type"));
  EXPECT_TRUE(j.at("quick").get<bool>());
  // AND every per-step measurement is there for every size, positive
  const std::set<std::string> names = {"plant_derivative", "rk4_step", "reference_sample",
                                       "controller_step", "control_period"};
  std::set<std::pair<std::string, int>> seen;
  for (const json& s : j.at("steps")) {
    EXPECT_GT(s.at("median_ns").get<double>(), 0.0) << s.dump();
    EXPECT_GT(s.at("per_second").get<double>(), 0.0) << s.dump();
    seen.emplace(s.at("name").get<std::string>(), s.at("N").get<int>());
  }
  for (int N : j.at("sizes").get<std::vector<int>>())
    for (const auto& n : names) EXPECT_TRUE(seen.count({n, N})) << n << " N = " << N;
  EXPECT_EQ(j.at("sizes").get<std::vector<int>>(), (std::vector<int>{3, 4, 8}));
  // AND the built-in scenario, paper-windy and one flight per size were flown, each with its
  // CPU time per control period
  ASSERT_EQ(j.at("flights").size(), 2 + j.at("sizes").size());
  EXPECT_EQ(j.at("flights").at(1).at("scenario"), "paper-windy");
  for (const json& f : j.at("flights")) {
    for (const char* k : {"scenario", "N", "simulated_s", "wall_s", "cpu_s", "real_time_factor",
                          "cpu_real_time_factor", "completed", "constraints_held"})
      EXPECT_TRUE(f.contains(k)) << k << " in " << f.dump();
    EXPECT_GT(f.at("simulated_s").get<double>(), 0.0);
    EXPECT_GT(f.at("cpu_s").get<double>(), 0.0);
    EXPECT_GT(f.at("cpu_per_control_period_us").get<double>(), 0.0);
  }
  // AND the replay ran to its end, one RK4 step of 1e-4 s per input row, its CSV removed
  ASSERT_EQ(j.at("replays").size(), 1u);
  const json& r = j.at("replays").at(0);
  EXPECT_TRUE(r.at("completed").get<bool>()) << r.dump();
  EXPECT_NEAR(r.at("simulated_s").get<double>(), 0.05, 1e-12);
  EXPECT_EQ(r.at("integration_steps").get<long>(), 500);
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::temp_directory_path()))
    EXPECT_EQ(e.path().filename().string().rfind("cotrans-bench-replay-", 0), std::string::npos)
        << e.path();
  for (const auto& n : names) EXPECT_TRUE(j.at("scaling_exponent").contains(n)) << n;
}

TEST_F(BenchCli, RejectsATeamTooSmall) {
  // GIVEN a size below the N >= 3 of the model
  std::string out;
  // WHEN it is asked for, THEN the command refuses it as bad input
  EXPECT_EQ(run("bench --quick --sizes 2", &out), 2);
}

}  // namespace
