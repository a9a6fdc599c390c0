// `cotrans check` through the binary (COTRANS_CLI): an error is printed once, as exactly two
// newline-terminated lines ("FILE:LINE:COL: error: ..." and "  fix: ..."), so that nothing
// printed after it can run into its "fix:" line; the warnings of a valid file each end their
// line too.
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "testing/temp_dir.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::StartsWith;

const std::string kSource = COTRANS_SOURCE_DIR;

struct Result {
  int status = -1;
  std::string out, err;
};

class Check : public cotrans::testing::TempDirTest {
 protected:
  Result run(const std::string& args) const {
    const fs::path out = dir_ / ".stdout", err = dir_ / ".stderr";
    const std::string cmd = fmt::format("cd '{}' && '{}' {} > '{}' 2> '{}'", dir_.string(),
                                        COTRANS_CLI, args, out.string(), err.string());
    const int rc = std::system(cmd.c_str());
    Result r;
    r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    r.out = cotrans::testing::slurp(out);
    r.err = cotrans::testing::slurp(err);
    return r;
  }
};

long count(const std::string& text, const std::string& needle) {
  long n = 0;
  for (auto p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) ++n;
  return n;
}

TEST_F(Check, AnErrorAtTheControllerKeyIsPrintedOnceWithItsFixLineEnded) {
  // GIVEN scenarios/paper.yaml (which also draws a warning) with an inconsistent corrected
  // parameter pair, so that the error is located at the `controller:` line itself (the case
  // seen as "...see docs/scenario.md<FILE>:57:1: error: ..."), under its absolute path
  std::string text = cotrans::testing::slurp(kSource + "/scenarios/paper.yaml");
  const auto p = text.find("  variant: corrected");
  ASSERT_NE(p, std::string::npos);
  text.insert(p, "  rho_JL_max: 0.001\n");
  const fs::path file = write("paper.yaml", text);
  const int controller_line =
      1 + static_cast<int>(std::count(text.begin(), text.begin() + text.find("controller:"), '\n'));
  // WHEN checked
  const Result r = run(fmt::format("check '{}'", file.string()));
  // THEN exit 2, nothing on stdout, and on stderr exactly one error of two ended lines: the
  // location and message, then the fix, with the next output (none) on a new line
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.out, "");
  EXPECT_THAT(r.err, StartsWith(fmt::format("{}:{}:", file.string(), controller_line)));
  EXPECT_EQ(count(r.err, "error:"), 1) << r.err;
  EXPECT_EQ(count(r.err, file.string()), 1) << r.err;
  EXPECT_EQ(count(r.err, "\n  fix: "), 1) << r.err;
  EXPECT_EQ(count(r.err, "\n"), 2) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.back(), '\n');
  EXPECT_THAT(r.err, HasSubstr("see docs/scenario.md\n"));
  EXPECT_THAT(r.err, HasSubstr("rho_JL_min must be below rho_JL_max"));
}

TEST_F(Check, TwoChecksInARowPrintTheirErrorsOnSeparateLines) {
  // GIVEN two defective files, checked one after the other into the same stream
  std::string text = cotrans::testing::slurp(kSource + "/scenarios/paper.yaml");
  const auto p = text.find("  variant: corrected");
  ASSERT_NE(p, std::string::npos);
  const fs::path a = write("a.yaml", std::string(text).insert(p, "  K_1L: -1\n"));
  const fs::path b = write("b.yaml", std::string(text).insert(p, "  K_2L: -1\n"));
  const std::string cmd = fmt::format("cd '{0}' && '{1}' check '{2}' 2> both.txt; '{1}' check "
                                      "'{3}' 2>> both.txt",
                                      dir_.string(), COTRANS_CLI, a.string(), b.string());
  ASSERT_NE(std::system(cmd.c_str()), -1);
  // WHEN both are printed THEN each error starts a line of its own (no "fix:" line runs into
  // the next file's name) and each appears once
  const std::string both = cotrans::testing::slurp(dir_ / "both.txt");
  EXPECT_EQ(count(both, "error:"), 2) << both;
  EXPECT_EQ(count(both, "\n"), 4) << both;
  EXPECT_THAT(both, HasSubstr(fmt::format("see docs/scenario.md\n{}:", b.string())));
}

TEST_F(Check, WarningsOfAValidFileEachEndTheirLine) {
  // GIVEN Section V's file (one warning: the payload inertia's triangle inequality)
  // WHEN checked THEN the warning is one ended line on stderr and the verdict is on stdout
  const Result r = run(fmt::format("check '{}/scenarios/paper-printed.yaml'", kSource));
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(count(r.err, "warning:"), 1) << r.err;
  EXPECT_EQ(count(r.err, "\n"), 1) << r.err;
  EXPECT_THAT(r.out, HasSubstr(": ok: 4 quadrotors"));
}

}  // namespace
