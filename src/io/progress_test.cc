#include "io/progress.h"

#include <cstdio>
#include <set>
#include <string>

#include <gtest/gtest.h>

namespace cotrans::io {
namespace {

// A FILE* that collects what is written, and a fake wall clock driven by the test.
struct Capture {
  char* buf = nullptr;
  std::size_t size = 0;
  std::FILE* f = open_memstream(&buf, &size);
  ~Capture() {
    if (f) std::fclose(f);
    std::free(buf);
  }
  std::string text() {
    std::fflush(f);
    return std::string(buf, size);
  }
};

// Simulates a run of t_end seconds reported every dt_sim, with `wall_per_sim` wall seconds
// per simulated second.
std::string run(ProgressMode mode, double t_end, double dt_sim, double wall_per_sim) {
  Capture cap;
  double wall = 100.0;
  {
    Progress p(t_end, mode, cap.f, [&] { return wall; });
    for (double t = 0; t <= t_end + 1e-9; t += dt_sim) {
      wall = 100.0 + t * wall_per_sim;
      p.update(t);
    }
    p.finish(t_end);
  }
  return cap.text();
}

TEST(Progress, QuietWritesNothing) {
  // GIVEN quiet mode WHEN a slow run reports progress THEN nothing is written.
  EXPECT_EQ(run(ProgressMode::kQuiet, 40, 0.5, 1.0), "");
}

TEST(Progress, FastRunsPrintNoProgress) {
  // GIVEN a run far faster than real time (40 s in 0.04 s) WHEN it reports THEN neither mode
  // prints anything: progress is for long runs.
  EXPECT_EQ(run(ProgressMode::kPlain, 40, 0.5, 0.001), "");
  EXPECT_EQ(run(ProgressMode::kTerminal, 40, 0.5, 0.001), "");
}

TEST(Progress, PlainLinesAtDecilesWithoutCarriageReturns) {
  // GIVEN a plain stream and a run at 1x real time WHEN it reports every 0.5 s THEN one line
  // per 10 % (nine, 10..90 %) plus a final "(done)" line, with no "\r" or escape codes.
  const std::string out = run(ProgressMode::kPlain, 40, 0.5, 1.0);
  EXPECT_EQ(out.find('\r'), std::string::npos);
  EXPECT_EQ(out.find('\x1b'), std::string::npos);
  int lines = 0;
  for (char c : out) lines += c == '\n';
  EXPECT_EQ(lines, 10) << out;
  EXPECT_NE(out.find("progress:  10%"), std::string::npos) << out;
  EXPECT_NE(out.find("progress:  90%"), std::string::npos) << out;
  EXPECT_NE(out.find("progress: 100%  40.00 / 40.00 s  1.00x real time  ETA 0:00  (done)"),
            std::string::npos)
      << out;
}

TEST(Progress, PlainLinesAreRateLimited) {
  // GIVEN a run of 40 s at 10x real time (4 s wall) WHEN it reports THEN lines are at least
  // 1 s of wall time apart: at most 4 progress lines plus the final one.
  const std::string out = run(ProgressMode::kPlain, 40, 0.5, 0.1);
  int lines = 0;
  for (char c : out) lines += c == '\n';
  EXPECT_GE(lines, 2);
  EXPECT_LE(lines, 5) << out;
}

TEST(Progress, TerminalBarRedrawsInPlace) {
  // GIVEN a terminal and a run at 2x real time WHEN it reports THEN the bar is redrawn with
  // "\r" and cleared with ESC[K, shows time, real-time factor and ETA, and ends with a newline.
  const std::string out = run(ProgressMode::kTerminal, 40, 0.5, 0.5);
  EXPECT_NE(out.find('\r'), std::string::npos);
  EXPECT_NE(out.find("\x1b[K"), std::string::npos);
  EXPECT_NE(out.find("2.00x real time"), std::string::npos) << out;
  EXPECT_NE(out.find("ETA"), std::string::npos);
  // The last redraw is a full bar at the end time; every redraw has the same bar width.
  const std::string last = out.substr(out.rfind('\r') + 1);
  EXPECT_EQ(last.rfind("[#", 0), 0u) << last;
  EXPECT_EQ(last.find('.'), last.find("40.00") + 2) << last;  // no '.' in the bar itself
  EXPECT_NE(last.find("]  40.00 / 40.00 s"), std::string::npos) << last;
  std::set<std::size_t> widths;
  for (std::size_t at = out.find('\r'); at != std::string::npos; at = out.find('\r', at + 1))
    widths.insert(out.find(']', at) - at);
  EXPECT_EQ(widths.size(), 1u) << "bar widths differ";
  EXPECT_EQ(out.back(), '\n');
}

TEST(Progress, StatusComputesRealTimeFactorAndEta) {
  // GIVEN 20 of 40 simulated seconds done in 10 s of wall time WHEN formatted THEN the rate is
  // 2x real time and the remaining 20 s take 10 s more.
  EXPECT_EQ(Progress::status(20, 40, 10), "20.00 / 40.00 s  2.00x real time  ETA 0:10");
  // Fast runs print the factor as an integer; an hour-long ETA has hours.
  EXPECT_EQ(Progress::status(20, 40, 0.01), "20.00 / 40.00 s  2000x real time  ETA 0:00");
  EXPECT_EQ(Progress::status(1, 7201, 1), "1.00 / 7201.00 s  1.00x real time  ETA 2:00:00");
  EXPECT_EQ(Progress::status(0, 40, 0), "0.00 / 40.00 s  ETA --:--");
}

TEST(Progress, AutoIsPlainOnAFile) {
  // GIVEN a regular file (not a terminal) WHEN the mode is automatic THEN it is plain.
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  Progress p(10, ProgressMode::kAuto, f);
  EXPECT_EQ(p.mode(), ProgressMode::kPlain);
  p.finish(10);
  std::fclose(f);
}

}  // namespace
}  // namespace cotrans::io
