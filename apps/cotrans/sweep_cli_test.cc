// `cotrans sweep` end to end, on real processes and files: the rows do not depend on the
// number of threads nor on interruptions (SIGINT, SIGKILL) followed by --resume; bad sweep
// files exit 2 naming file, key and line with nothing flown; refusals are rows; --member K
// replays member K as `cotrans run` does, with the verdict of its row.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/temp_dir.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using cotrans::testing::slurp;

const std::string kShort = std::string(COTRANS_SOURCE_DIR) + "/scenarios/test-short.yaml";

struct Result {
  int status = -1;
  std::string out, err;
};

// members.csv without its header and wall_time column, rows sorted by member.
std::vector<std::string> sorted_rows(const fs::path& csv) {
  std::istringstream in(slurp(csv));
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::pair<long, std::string>> rows;
  while (std::getline(in, line)) rows.emplace_back(std::stol(line), line.substr(0, line.rfind(',')));
  std::sort(rows.begin(), rows.end());
  std::vector<std::string> out;
  for (auto& r : rows) out.push_back(std::move(r.second));
  return out;
}

long count_lines(const fs::path& p) {
  const std::string s = slurp(p);
  return static_cast<long>(std::count(s.begin(), s.end(), '\n'));
}

class SweepCli : public cotrans::testing::TempDirTest {
 protected:
  Result run(const std::string& args) const {
    const fs::path out = dir_ / ".stdout", err = dir_ / ".stderr";
    const std::string cmd = fmt::format("cd '{}' && '{}' {} > '{}' 2> '{}'", dir_.string(), COTRANS_CLI, args,
                                        out.string(), err.string());
    const int rc = std::system(cmd.c_str());
    Result r;
    r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }
  // Starts `cotrans sweep FILE --out OUT --jobs 2 [extra]` in the test folder; returns its pid.
  pid_t start(const std::string& file, const std::string& out, const std::string& extra = "") const {
    const std::string cmd = fmt::format("cd '{}' && exec '{}' sweep {} --out {} --jobs 2 --quiet {} > /dev/null 2>&1",
                                        dir_.string(), COTRANS_CLI, file, out, extra);
    pid_t pid = 0;
    const char* argv[] = {"/bin/sh", "-c", cmd.c_str(), nullptr};
    EXPECT_EQ(posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char* const*>(argv), environ), 0);
    return pid;
  }
  // Waits until OUT/members.csv has more than `rows` rows (or the process ended), then signals it.
  int interrupt(pid_t pid, const fs::path& csv, long rows, int sig) const {
    int status = 0;
    for (int i = 0; i < 3000; ++i) {
      if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      if (count_lines(csv) > rows + 1) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    kill(pid, sig);
    waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1;
  }
  std::string sweep(long count, const std::string& extra_factors = "", double duration = 0.2) const {
    const std::string text = fmt::format(
        "base: {}\ncount: {}\nseed: 11\nset: {{duration: {}}}\nfactors:\n"
        "  payload.mass: {{uniform: [1.6, 2.4]}}\n"
        "  quadrotors[*].inertia: {{scale: {{loguniform: [0.1, 10]}}}}\n{}",
        kShort, count, duration, extra_factors);
    write("s.yaml", text);
    return "s.yaml";
  }
};

TEST_F(SweepCli, GivenOneAndTwoThreads_WhenTheSameSweepRuns_ThenTheRowsAreIdentical) {
  const std::string f = sweep(12);
  const Result a = run("sweep " + f + " --out a --jobs 1");
  const Result b = run("sweep " + f + " --out b --jobs 2");
  ASSERT_EQ(a.status, 0) << a.err;
  ASSERT_EQ(b.status, 0) << b.err;
  const auto ra = sorted_rows(dir_ / "a/members.csv"), rb = sorted_rows(dir_ / "b/members.csv");
  ASSERT_EQ(ra.size(), 12u);
  EXPECT_EQ(ra, rb);
  const auto s = nlohmann::json::parse(slurp(dir_ / "b/summary.json"));
  EXPECT_EQ(s["complete"], true);
  EXPECT_EQ(s["counts"]["done"], 12);
  EXPECT_EQ(s["jobs"], 2);
  EXPECT_EQ(s["schema"], "cotrans.sweep/1");
}

TEST_F(SweepCli, GivenASweepInterruptedBySigintThenKilled_WhenResumed_ThenTheRowsAreThoseOfOneRun) {
  const std::string f = sweep(200, "", 0.1);
  ASSERT_EQ(run("sweep " + f + " --out ref --jobs 2 --quiet").status, 0);
  // WHEN SIGINT arrives after a few rows: a clean stop with the rows so far
  const int first = interrupt(start(f, "cut"), dir_ / "cut/members.csv", 10, SIGINT);
  ASSERT_EQ(first, 130) << "the sweep ended before the signal (too fast?)";
  const auto partial = nlohmann::json::parse(slurp(dir_ / "cut/summary.json"));
  EXPECT_EQ(partial["complete"], false);
  const long kept = partial["counts"]["done"];
  EXPECT_GT(kept, 0);
  EXPECT_LT(kept, 200);
  // AND a resumed run killed outright (SIGKILL, maybe mid-row)
  const int second = interrupt(start(f, "cut", "--resume"), dir_ / "cut/members.csv", kept + 30, SIGKILL);
  if (second != 128 + SIGKILL) GTEST_LOG_(INFO) << "the resumed sweep ended before SIGKILL";
  // THEN a last --resume completes it, with exactly the rows of the uninterrupted run
  const Result last = run("sweep " + f + " --out cut --resume --jobs 2 --quiet");
  ASSERT_EQ(last.status, 0) << last.err;
  EXPECT_EQ(sorted_rows(dir_ / "cut/members.csv"), sorted_rows(dir_ / "ref/members.csv"));
  EXPECT_EQ(nlohmann::json::parse(slurp(dir_ / "cut/summary.json"))["complete"], true);
}

TEST_F(SweepCli, GivenBadSweepFiles_WhenRun_ThenExit2NamingFileKeyAndLineAndNothingFlown) {
  struct Case {
    std::string body, expect;
  };
  const std::vector<Case> cases = {
      {fmt::format("base: {}\ncount: 3\nfactors:\n  payload.colour: {{uniform: [1, 2]}}\n", kShort),
       "bad.yaml:4:3: error: payload.colour"},
      {fmt::format("base: {}\ncount: 3\nfactors:\n  payload.mass: {{loguniform: [0, 2]}}\n", kShort),
       "bad.yaml:4:"},
      {fmt::format("base: {}\ncount: 0\nfactors:\n  payload.mass: {{uniform: [1, 2]}}\n", kShort),
       "bad.yaml:2:8: error: count"},
      {"base: nowhere.yaml\ncount: 2\nfactors:\n  payload.mass: {uniform: [1, 2]}\n", "nowhere.yaml"},
  };
  for (const Case& c : cases) {
    write("bad.yaml", c.body);
    const Result r = run("sweep bad.yaml --out o");
    EXPECT_EQ(r.status, 2) << c.body;
    EXPECT_THAT(r.err, HasSubstr(c.expect)) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "o")) << c.body;
  }
}

TEST_F(SweepCli, GivenRefusedMembers_WhenRun_ThenTheyAreRowsAndTheSweepCompletes) {
  const std::string f = sweep(2, "  initial.offset[0]: {grid: [0, 30]}\n");
  const Result r = run("sweep " + f + " --out o --jobs 2");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto s = nlohmann::json::parse(slurp(dir_ / "o/summary.json"));
  EXPECT_EQ(s["counts"]["done"], 4);
  EXPECT_EQ(s["counts"]["refused"], 2);
  const std::string csv = slurp(dir_ / "o/members.csv");
  EXPECT_THAT(csv, HasSubstr(",refused,"));
  // AND the folder is not overwritten by another run without --resume / --force
  EXPECT_EQ(run("sweep " + f + " --out o").status, 2);
  // AND --resume of a different sweep file is refused
  sweep(3);
  EXPECT_EQ(run("sweep s.yaml --out o --resume").status, 2);
}

TEST_F(SweepCli, GivenAMember_WhenReplayed_ThenItIsACotransRunWithTheVerdictOfItsRow) {
  const std::string f = sweep(4, "", 1.0);  // 1 s: the printed law crosses at ~0.76 s for some
  ASSERT_EQ(run("sweep " + f + " --out o --jobs 2").status, 0);
  const auto rows = sorted_rows(dir_ / "o/members.csv");
  for (long k : {0L, 3L}) {
    const Result r = run(fmt::format("sweep {} --member {} --out m{} --no-figures", f, k, k));
    ASSERT_EQ(r.status, 0) << r.err;
    const fs::path m = dir_ / fmt::format("m{}", k);
    EXPECT_TRUE(fs::exists(m / "trajectory.csv"));
    EXPECT_TRUE(fs::exists(m / "scenario.yaml"));
    const auto s = nlohmann::json::parse(slurp(m / "summary.json"));
    const bool held = rows[static_cast<std::size_t>(k)].find(fmt::format("{},true,", k)) == 0;
    EXPECT_EQ(s["constraints_held"].get<bool>(), held) << rows[static_cast<std::size_t>(k)];
    // AND its scenario.yaml flown by `cotrans run` gives the same verdict
    ASSERT_EQ(run(fmt::format("run m{}/scenario.yaml --out r{} --summary-only --quiet", k, k)).status, 0);
    const auto again = nlohmann::json::parse(slurp(dir_ / fmt::format("r{}/summary.json", k)));
    EXPECT_EQ(again["constraints_held"], s["constraints_held"]);
  }
  EXPECT_EQ(run("sweep " + f + " --member 4 --out x").status, 2);  // members 0..3
}

}  // namespace
