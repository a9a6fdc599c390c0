// End-to-end tests of the cotrans binary (COTRANS_CLI) on real files in a temporary folder:
// exit statuses, messages naming file, key and line, nothing written on bad input, and the
// replay round trip on the shipped hover example.
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <utility>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "io/csv.h"
#include "testing/temp_dir.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kSource = COTRANS_SOURCE_DIR;

struct Result {
  int status = -1;
  std::string out, err;
};

using cotrans::testing::slurp;

class Cli : public cotrans::testing::TempDirTest {
 protected:
  // Runs `cotrans ARGS` with stdout and stderr captured to files.
  Result run(const std::string& args) const {
    const fs::path out = dir_ / ".stdout", err = dir_ / ".stderr";
    const std::string cmd = fmt::format("cd '{}' && '{}' {} > '{}' 2> '{}'", dir_.string(), COTRANS_CLI,
                                        args, out.string(), err.string());
    const int rc = std::system(cmd.c_str());
    Result r;
    r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    fs::remove(out);
    fs::remove(err);
    return r;
  }
  // (entries() sees only the test's own files: run() removes the captured streams.)
};

const std::string kHover = kSource + "/scenarios/example-hover.yaml";
const std::string kHoverInputs = kSource + "/scenarios/example-hover-inputs.csv";
const std::string kPaper = kSource + "/scenarios/paper-printed.yaml";

// Input rows for a team of 4: t, then F, taux, tauy, tauz per vehicle.
std::string input_csv(const std::vector<double>& times, double thrust, double torque = 0.0) {
  std::string s = "t";
  for (int i = 1; i <= 4; ++i) s += fmt::format(",F{0},taux{0},tauy{0},tauz{0}", i);
  s += "\n";
  for (double t : times) {
    s += fmt::format("{}", t);
    for (int i = 0; i < 4; ++i) s += fmt::format(",{},{},0,0", thrust, torque);
    s += "\n";
  }
  return s;
}

TEST_F(Cli, VersionAndHelp) {
  // GIVEN the binary WHEN asked for its version THEN it prints the version and the commit.
  Result r = run("--version");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.out, HasSubstr("cotrans 0."));
  EXPECT_THAT(r.out, HasSubstr("commit"));
  // WHEN asked for help THEN the subcommands are listed.
  r = run("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.out, HasSubstr("replay"));
  EXPECT_THAT(r.out, HasSubstr("check"));
  // WHEN given an unknown option THEN exit 2.
  EXPECT_EQ(run("replay --frobnicate").status, 2);
  EXPECT_EQ(run("").status, 2);
}

TEST_F(Cli, CheckPaperScenarioWarnsAboutTheTriangleInequality) {
  // GIVEN Section V's scenario WHEN checked THEN it is valid (exit 0) with one warning that
  // names the triangle inequality of the payload's inertia.
  const Result r = run("check '" + kPaper + "'");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("warning"));
  EXPECT_THAT(r.err, HasSubstr("payload.inertia"));
  EXPECT_THAT(r.err, HasSubstr("triangle inequality"));
  EXPECT_THAT(r.out, HasSubstr("ok"));
  EXPECT_EQ(entries(), 0);
}

TEST_F(Cli, CheckJsonPrintsTheResolvedScenario) {
  // GIVEN the hover example WHEN checked with --json THEN the resolved scenario is printed,
  // and that output is itself a valid scenario file.
  const Result r = run("check --json '" + kHover + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("\"controller\""));
  EXPECT_THAT(r.out, HasSubstr("\"K_2i\""));
  const fs::path dumped = write("resolved.json", r.out);
  const Result again = run("check --json '" + dumped.string() + "'");
  EXPECT_EQ(again.status, 0) << again.err;
  EXPECT_EQ(again.out, r.out);
}

struct BadFile {
  const char* name;
  std::string text;
  std::string key;
  std::string line;  // expected ":LINE:" in the message, "" to skip
};

TEST_F(Cli, BadScenariosExit2WithOneMessageAndWriteNothing) {
  const std::string base = slurp(kHover);
  auto edit = [&](const std::string& from, const std::string& to) {
    std::string s = base;
    const auto p = s.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    s.replace(p, from.size(), to);
    return s;
  };
  auto line_of = [](const std::string& text, const std::string& needle) {
    const auto p = text.find(needle);
    return fmt::format(":{}:", 1 + std::count(text.begin(), text.begin() + p, '\n'));
  };
  std::vector<BadFile> cases = {
      {"missing_key", edit("  mass: 2.0\n", ""), "payload", ""},
      {"mistyped_key", edit("  max_thrust: 40", "  max_trust: 40"), "quadrotor_defaults.max_trust", ""},
      {"wrong_type", edit("  mass: 2.0", "  mass: [2.0]"), "payload.mass", ""},
      {"non_positive_mass", edit("  mass: 2.0", "  mass: 0"), "payload.mass", ""},
      {"non_pd_inertia", edit("inertia: [0.1, 0.1, 0.15]", "inertia: [0.1, 0.1, 0]"), "payload.inertia", ""},
      {"too_few", "", "quadrotors", ""},
      {"non_finite", edit("gravity: 9.81", "gravity: .nan"), "gravity", ""},
      {"syntax", edit("  position: [0, 0, 0]", "  position: [0, 0, 0"), "", ""},
      {"attitude", edit("  euler: [0, 0, 0]\n\nquadrotors", "  euler: [1.7, 0, 0]\n\nquadrotors"),
       "quadrotor", ""},
  };
  // Two vehicles: drop two entries.
  {
    std::string s = base;
    for (const char* e : {"  - attachment: [-0.5, 0, 0]\n", "  - attachment: [0, -0.5, 0]\n"})
      s.erase(s.find(e), std::strlen(e));
    cases[5].text = s;
  }
  for (auto& c : cases)
    if (c.key == "payload.mass") c.line = line_of(c.text, "  mass: ");
  for (const BadFile& c : cases) {
    // GIVEN a scenario file with one defect
    const fs::path file = write(std::string(c.name) + ".yaml", c.text);
    const fs::path inputs = write("in.csv", slurp(kHoverInputs));
    const fs::path out = dir_ / "states.csv";
    for (const std::string& cmd :
         {fmt::format("check '{}'", file.string()),
          fmt::format("replay '{}' --inputs '{}' --out '{}'", file.string(), inputs.string(),
                      out.string())}) {
      // WHEN checked or replayed
      const Result r = run(cmd);
      // THEN exit 2, one error message naming the file and the key, and nothing written.
      EXPECT_EQ(r.status, 2) << c.name << ": " << r.err;
      EXPECT_THAT(r.err, HasSubstr(file.string())) << c.name;
      EXPECT_THAT(r.err, HasSubstr(c.key)) << c.name;
      EXPECT_THAT(r.err, HasSubstr("error")) << c.name;
      EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 2) << c.name << ": " << r.err;
      if (!c.line.empty()) {
        EXPECT_THAT(r.err, HasSubstr(c.line)) << c.name;
      }
      EXPECT_FALSE(fs::exists(out)) << c.name;
      EXPECT_EQ(r.out, "") << c.name;
    }
    fs::remove(file);
    fs::remove(inputs);
    EXPECT_EQ(entries(), 0) << c.name;
  }
}

TEST_F(Cli, ReplayRefusesAnOutputThatIsOneOfItsInputsOrEmpty) {
  // GIVEN a scenario and an inputs file in the folder
  const fs::path scenario = write("hover.yaml", slurp(kHover));
  const fs::path inputs = write("in.csv", slurp(kHoverInputs));
  for (const std::string& out : {inputs.string(), scenario.string(), std::string("./in.csv"),
                                 std::string("")}) {
    // WHEN --out names the inputs, the scenario (by any path) or nothing
    const Result r = run(fmt::format("replay '{}' --inputs '{}' --out '{}'", scenario.string(),
                                     inputs.string(), out));
    // THEN exit 2 before any work, with a fix line, and both files untouched
    EXPECT_EQ(r.status, 2) << out << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr("fix:")) << out;
    EXPECT_EQ(r.out, "") << out;
    EXPECT_EQ(slurp(inputs), slurp(kHoverInputs));
    EXPECT_EQ(slurp(scenario), slurp(kHover));
    EXPECT_EQ(entries(), 2) << out;
  }
}

TEST_F(Cli, IntegratorFlagsAreCheckedInTheUsersTerms) {
  const fs::path out = dir_ / "states.csv";
  // GIVEN an infinite tolerance WHEN replayed THEN exit 2, a short message, no DBL_MAX digits
  Result r = run(fmt::format("replay '{}' --inputs '{}' --out '{}' --rtol inf", kHover,
                             kHoverInputs, out.string()));
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("finite"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("17976931348623157")));
  EXPECT_LT(r.err.size(), 400u) << r.err;
  // GIVEN a step of 1e-300 s THEN exit 2 naming dt, never the internal min_dt
  r = run(fmt::format("replay '{}' --inputs '{}' --out '{}' --dt 1e-300", kHover, kHoverInputs,
                      out.string()));
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("dt = 1e-300"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("min_dt")));
  EXPECT_THAT(r.err, HasSubstr("fix:"));
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(Cli, ScenarioWithTwoDocumentsOrVehiclesAtOnePointIsRefusedWithItsLine) {
  const std::string base = slurp(kHover);
  // GIVEN a scenario followed by a second YAML document WHEN checked THEN exit 2 naming its line
  const int n = 1 + static_cast<int>(std::count(base.begin(), base.end(), '\n'));
  Result r = run("check '" + write("two.yaml", base + "---\nduration: 1\n").string() + "'");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr(fmt::format("two.yaml:{}:", n)));
  // GIVEN two vehicles at one point WHEN run with --quiet THEN exit 2 on stderr naming both
  std::string same = base;
  same.replace(same.find("[0, -0.5, 0]"), 12, "[-0.5, 0, 0]");
  r = run("run '" + write("same.yaml", same).string() + "' --quiet --out o");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("quadrotors["));
  EXPECT_THAT(r.err, HasSubstr("0 m apart"));
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

// Starts `cotrans ARGS` in dir, waits until a file whose name contains `marker` appears
// and, if `printed` is given, until stdout holds it (at most ~60 s), sends SIGTERM and
// returns the exit status the shell saw (143 = SIGTERM) and what the command printed.
std::pair<int, std::string> terminate_when(const fs::path& dir, const std::string& args,
                                           const std::string& marker,
                                           const std::string& printed = "") {
  const std::string ready =
      fmt::format("ls -aR | grep -q -- '{}'", marker) +
      (printed.empty() ? std::string() : fmt::format(" && grep -q -- '{}' .stdout", printed));
  const std::string cmd = fmt::format(
      "cd '{}' && {{ '{}' {} > .stdout 2>/dev/null & p=$!; i=0; "
      "while [ $i -lt 1200 ] && ! {{ {}; }}; do sleep 0.05; i=$((i+1)); done; "
      "kill -TERM $p; wait $p; echo $? > .status; }}",
      dir.string(), COTRANS_CLI, args, ready);
  (void)std::system(cmd.c_str());
  const std::string status = slurp(dir / ".status"), out = slurp(dir / ".stdout");
  fs::remove(dir / ".status");
  fs::remove(dir / ".stdout");
  return {status.empty() ? -1 : std::stoi(status), out};
}

TEST_F(Cli, SigtermLeavesNoTemporaryFilesOrFolders) {
  // GIVEN a replay implying ~1e13 RK4 steps WHEN it is stopped by SIGTERM
  const fs::path in = write("in.csv", input_csv({0.0, 1e4}, 14.715));
  const auto [replay_status, replay_out] = terminate_when(
      dir_, fmt::format("replay '{}' --inputs in.csv --out states.csv --dt 1e-9", kHover),
      "states.csv.tmp", "rk4 steps");  // the file is opened just before the line is printed
  // THEN it had said the step count up front, died of the signal, and left only its input
  EXPECT_EQ(replay_status, 143);
  EXPECT_THAT(replay_out, HasSubstr("1e+13 rk4 steps"));
  EXPECT_EQ(entries(), 1);
  // GIVEN a long closed-loop run WHEN stopped by SIGTERM while its temporary folder exists
  std::string paper = slurp(kSource + "/scenarios/paper.yaml");
  const auto d = paper.find("\nduration:") + 1;
  ASSERT_NE(d, 0u);
  paper.replace(d, paper.find('\n', d) - d, "duration: 100000");
  write("long.yaml", paper);
  const auto [run_status, run_out] =
      terminate_when(dir_, "run long.yaml --out o --quiet --no-figures", ".o.tmp-");
  // THEN no .o.tmp-PID folder (nor o) is left
  EXPECT_EQ(run_status, 143);
  EXPECT_EQ(entries(), 2);  // in.csv and long.yaml
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

TEST_F(Cli, MissingScenarioFileExits2) {
  // GIVEN a path that does not exist WHEN checked THEN exit 2 naming the file.
  const Result r = run("check no-such-scenario.yaml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("no-such-scenario.yaml"));
  EXPECT_THAT(r.err, HasSubstr("no such file"));
}

TEST_F(Cli, RunPrintsTheTrueStateTailAndFunnelProjectionsOnlyWhenThereAreSome) {
  // GIVEN the hover example as shipped, and with a tight payload funnel and 6 cm of noise on
  // the payload's measured position (the corrected law projects it onto the funnel's edge)
  const std::string noisy = slurp(kHover) +
                            "\nconstraints:\n  payload: {start: 0.3, end: 0.15, rate: 2}\n"
                            "sensing:\n  payload: {position: 0.06}\n";
  // WHEN both are run
  const Result plain = run(fmt::format("run '{}' --summary-only --out a", kHover));
  const Result clipped =
      run(fmt::format("run '{}' --summary-only --out b", write("noisy.yaml", noisy).string()));
  // THEN both print the true state's last-10-s errors after the measured ones, and only the
  // noisy one the projections
  ASSERT_EQ(plain.status, 0) << plain.err;
  ASSERT_EQ(clipped.status, 0) << clipped.err;
  for (const Result* r : {&plain, &clipped}) {
    const auto measured = r->out.find("last-10-s max: d_eL");
    const auto truth = r->out.find("last-10-s max (true state): d_eL");
    ASSERT_NE(measured, std::string::npos) << r->out;
    ASSERT_NE(truth, std::string::npos) << r->out;
    EXPECT_LT(measured, truth);
  }
  EXPECT_THAT(plain.out, ::testing::Not(HasSubstr("funnel projection")));
  EXPECT_THAT(clipped.out, HasSubstr("funnel projection (C13): measured errors projected at "));
}

TEST_F(Cli, RunPrintsWhatTheControllerIsToldOnlyWhereItIsNotThePlants) {
  // GIVEN the hover example, and the same team whose controller is told a 2.4 kg payload
  const std::string told = slurp(kHover) + "\ncontroller: {known: {payload_mass: 2.4}}\n";
  // WHEN both are run
  const Result plain = run(fmt::format("run '{}' --summary-only --out a", kHover));
  const Result wrong = run(fmt::format("run '{}' --summary-only --out b", write("told.yaml", told).string()));
  ASSERT_EQ(plain.status, 0) << plain.err;
  ASSERT_EQ(wrong.status, 0) << wrong.err;
  // THEN only the second names the told mass against the plant's, and nothing else
  EXPECT_THAT(plain.out, ::testing::Not(HasSubstr("told (controller.known)")));
  EXPECT_THAT(wrong.out, HasSubstr("told (controller.known): m_L 2.4 kg (plant 2)\n"));
}

TEST_F(Cli, ReplayRoundTripOnTheHoverExample) {
  // GIVEN the shipped hover example and its inputs (hover until 1 s, then a step to 16 N)
  const fs::path out = dir_ / "sub" / "states.csv";
  const Result r =
      run(fmt::format("replay '{}' --inputs '{}' --out '{}'", kHover, kHoverInputs, out.string()));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");
  // THEN the output has the documented header and one row per input time
  cotrans::io::CsvTable in, states;
  ASSERT_FALSE(cotrans::io::read_csv(kHoverInputs, in));
  const auto e = cotrans::io::read_csv(out.string(), states);
  ASSERT_FALSE(e) << e->to_string();
  ASSERT_EQ(states.num_columns(), 13 + 13 * 4);
  EXPECT_EQ(states.columns[1], "xL");
  EXPECT_EQ(states.columns.back(), "T4");
  ASSERT_EQ(states.num_rows(), in.num_rows());
  for (int k = 0; k < in.num_rows(); ++k) EXPECT_EQ(states.at(k, 0), in.at(k, 0));
  // AND while the hover thrusts are held (t <= 1 s) every position stays put to 1e-6
  const int zL = states.find("zL"), z3 = states.find("z3"), T2 = states.find("T2");
  for (int k = 0; k < states.num_rows() && states.at(k, 0) <= 1.0; ++k) {
    for (const char* c : {"xL", "yL", "zL", "x1", "y1", "z1", "x2", "z2", "x3", "z3", "y4", "z4"})
      EXPECT_NEAR(states.at(k, states.find(c)), states.at(0, states.find(c)), 1e-6) << c;
    // (the row at 1 s already has the step input applied: its tension is the climb's)
    if (states.at(k, 0) < 1.0) {
      EXPECT_NEAR(states.at(k, T2), 2.0 * 9.81 / 4.0, 1e-6);
    }
  }
  // AND after the step the team climbs together at (4 * 16 - 6 g) / 6 (z points down).
  const int last = states.num_rows() - 1;
  const double a = (4 * 16.0 - 6 * 9.81) / 6.0, dt = states.at(last, 0) - 1.0;
  EXPECT_NEAR(states.at(last, zL) - states.at(0, zL), -0.5 * a * dt * dt, 1e-6);
  EXPECT_NEAR(states.at(last, z3) - states.at(0, z3), -0.5 * a * dt * dt, 1e-6);
  EXPECT_NEAR(states.at(last, T2), 2.0 * (9.81 + a) / 4.0, 1e-6);
  // AND only the output file was written (no temporary left beside it).
  EXPECT_EQ(std::distance(fs::directory_iterator(out.parent_path()), fs::directory_iterator()), 1);
}

TEST_F(Cli, ReplayLandsOnOffGridTimesAndHonoursIntegratorFlags) {
  // GIVEN zero thrust (free fall) at times off the RK4 grid, with dopri5 chosen by flag
  const std::vector<double> times = {0.0, 0.0007, 0.0123, 0.25, 0.3333};
  const fs::path in = write("in.csv", input_csv(times, 0.0));
  for (const char* flags : {"--dt 0.01", "--integrator dopri5 --rtol 1e-10 --atol 1e-12"}) {
    const fs::path out = dir_ / "states.csv";
    const Result r = run(fmt::format("replay '{}' --inputs '{}' --out '{}' {}", kHover, in.string(),
                                     out.string(), flags));
    ASSERT_EQ(r.status, 0) << r.err;
    cotrans::io::CsvTable s;
    ASSERT_FALSE(cotrans::io::read_csv(out.string(), s));
    ASSERT_EQ(s.num_rows(), 5);
    for (int k = 0; k < 5; ++k) {
      // THEN every row is at its input time, where every body has fallen g t^2 / 2.
      const double t = times[k];
      EXPECT_EQ(s.at(k, 0), t);
      EXPECT_NEAR(s.at(k, s.find("zL")), 0.5 * 9.81 * t * t, 1e-9) << flags;
      EXPECT_NEAR(s.at(k, s.find("z2")), -2.0 + 0.5 * 9.81 * t * t, 1e-9) << flags;
    }
    fs::remove(out);
  }
}

TEST_F(Cli, BadInputFilesExit2NamingLineAndColumn) {
  const fs::path out = dir_ / "states.csv";
  std::string good = input_csv({0.0, 0.1, 0.2}, 14.715);
  struct Case {
    const char* name;
    std::string text;
    std::string needle;  // must appear in the message
  };
  std::string decreasing = input_csv({0.0, 0.2, 0.1}, 14.715);
  std::string wrong_col = good;
  wrong_col.replace(wrong_col.find("tauy3"), 5, "tauy9");
  // Vehicle 4 without its thrust column.
  std::string missing_col = "t";
  for (int i = 1; i <= 4; ++i)
    missing_col += i < 4 ? fmt::format(",F{0},taux{0},tauy{0},tauz{0}", i) : ",taux4,tauy4,tauz4";
  missing_col += "\n0" + std::string(",14.715,0,0,0,14.715,0,0,0,14.715,0,0,0,0,0,0\n");
  std::string not_number = good;
  not_number.replace(not_number.rfind("14.715"), 6, "14.7x5");
  const std::vector<Case> cases = {
      {"decreasing", decreasing, "in.csv:4: error: column 't'"},
      {"wrong_column", wrong_col, "column 'tauy3'"},
      {"missing_column", missing_col, "column 'F4'"},
      {"not_a_number", not_number, "in.csv:4: error: column 'F4'"},
      {"not_from_zero", input_csv({0.1, 0.2}, 14.715), "in.csv:2: error: column 't'"},
  };
  for (const Case& c : cases) {
    // GIVEN a defective input file WHEN replayed
    const fs::path in = write("in.csv", c.text);
    const Result r = run(fmt::format("replay '{}' --inputs '{}' --out '{}'", kHover, in.string(),
                                     out.string()));
    // THEN exit 2 with a message naming the file, the line and the column; nothing written.
    EXPECT_EQ(r.status, 2) << c.name << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.needle)) << c.name;
    EXPECT_FALSE(fs::exists(out)) << c.name;
    fs::remove(in);
    EXPECT_EQ(entries(), 0) << c.name;
  }
  // GIVEN a missing input file THEN exit 2 naming it.
  const Result r = run(fmt::format("replay '{}' --inputs nope.csv --out '{}'", kHover, out.string()));
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("nope.csv"));
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(Cli, NumericalFailureExits1WithAValidCsvUpToIt) {
  // GIVEN a torque large enough to overflow the state within the second interval
  const std::string tail = input_csv({0.2, 0.3, 0.4}, 14.715, 1e306);
  const std::string text = input_csv({0.0, 0.1}, 14.715) + tail.substr(tail.find('\n') + 1);
  const fs::path in = write("in.csv", text);
  const fs::path out = dir_ / "states.csv";
  const Result r =
      run(fmt::format("replay '{}' --inputs '{}' --out '{}'", kHover, in.string(), out.string()));
  // THEN exit 1, the message gives the time, and the CSV holds the rows before the failure.
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("numerical failure"));
  EXPECT_THAT(r.err, HasSubstr("t = 0.2"));
  cotrans::io::CsvTable s;
  const auto e = cotrans::io::read_csv(out.string(), s);
  ASSERT_FALSE(e) << e->to_string();
  ASSERT_EQ(s.num_rows(), 3);
  EXPECT_EQ(s.at(2, 0), 0.2);
  EXPECT_EQ(entries(), 2);  // in.csv and states.csv, no temporary
}

}  // namespace
