// `cotrans run --summary-only` runs the same simulation as a full run and writes
// only summary.json: the summary must equal the full run's, except the fields that measure
// the process itself (wall time and the real-time factor derived from it).
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/temp_dir.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kSource = COTRANS_SOURCE_DIR;

class SummaryOnly : public cotrans::testing::TempDirTest {
 protected:
  int run(const std::string& args) const {
    const std::string cmd = fmt::format("cd '{}' && '{}' {} > /dev/null 2>&1", dir_.string(),
                                        COTRANS_CLI, args);
    const int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  static json load(const fs::path& p) { return json::parse(cotrans::testing::slurp(p)); }
  // The fields that legitimately differ between two runs of the same simulation.
  static json without_process_fields(json j) {
    j.erase("wall_time");
    j.erase("real_time_factor");
    return j;
  }
  std::vector<std::string> listing(const fs::path& d) const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(d)) names.push_back(e.path().filename().string());
    return names;
  }
};

TEST_F(SummaryOnly, SummaryEqualsTheFullRunsExceptWallTime) {
  // GIVEN the short test scenario (Section V with the printed law, 0.5 s)
  const std::string scenario = kSource + "/scenarios/test-short.yaml";
  // WHEN it is run once in full (figures skipped: matplotlib is slow and irrelevant here) and
  // once with --summary-only
  ASSERT_EQ(run(fmt::format("run '{}' --out full --quiet --no-figures", scenario)), 0);
  ASSERT_EQ(run(fmt::format("run '{}' --out lean --quiet --summary-only", scenario)), 0);
  // THEN the lean folder holds summary.json alone
  EXPECT_EQ(listing(dir_ / "lean"), std::vector<std::string>{"summary.json"});
  EXPECT_TRUE(fs::exists(dir_ / "full" / "trajectory.csv"));
  // AND both summaries agree on every field but the process's own wall time
  const json full = load(dir_ / "full" / "summary.json");
  const json lean = load(dir_ / "lean" / "summary.json");
  ASSERT_TRUE(full.contains("wall_time") && lean.contains("wall_time"));
  ASSERT_TRUE(full.contains("constraints_held") && full.contains("provenance"));
  const json a = without_process_fields(full), b = without_process_fields(lean);
  EXPECT_EQ(a, b) << "diff (full -> lean): " << json::diff(a, b).dump(2);
  // AND the comparison is not vacuous: the run did simulate something
  EXPECT_GT(lean.at("simulated_time").get<double>(), 0.0);
  EXPECT_GT(lean.at("steps").at("control").get<long>(), 0);
}

TEST_F(SummaryOnly, TheComparisonSeesADifferentSimulation) {
  // GIVEN the same scenario run with --summary-only twice, once with a shorter duration
  const std::string scenario = kSource + "/scenarios/test-short.yaml";
  std::string text = cotrans::testing::slurp(scenario);
  const auto at = text.find("duration: 0.5");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, std::string("duration: 0.5").size(), "duration: 0.4");
  const fs::path shorter = write("test-shorter.yaml", text);
  // WHEN both run
  ASSERT_EQ(run(fmt::format("run '{}' --out a --quiet --summary-only", scenario)), 0);
  ASSERT_EQ(run(fmt::format("run '{}' --out b --quiet --summary-only", shorter.string())), 0);
  // THEN the summaries, wall time aside, differ (the check of the test above can fail)
  EXPECT_NE(without_process_fields(load(dir_ / "a" / "summary.json")),
            without_process_fields(load(dir_ / "b" / "summary.json")));
}

}  // namespace
