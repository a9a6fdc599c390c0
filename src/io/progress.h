#pragma once
// Progress of a simulation on the terminal: simulated time, real-time factor, ETA.
//
//   - kTerminal (a tty): one line redrawn in place ("\r"), at most 10 times per wall second,
//     shown only once the run has taken 0.2 s of wall time (a fast run prints no bar):
//       [##########..........]  20.00 / 40.00 s  1234x real time  ETA 0:02
//   - kPlain (a pipe or a file): a plain line at each 10 % of simulated time, at most one
//     per second of wall time, so that CI logs show progress of long runs only;
//   - kQuiet: nothing.
// kAuto picks kTerminal when the stream is a terminal (isatty), else kPlain.
//
// Usage with simulate(): `Progress bar(duration); options.progress = [&](double t, double)
// { bar.update(t); }; ... bar.finish(t_end);`.
#include <cstdio>
#include <functional>
#include <string>

namespace cotrans::io {

enum class ProgressMode { kAuto, kTerminal, kPlain, kQuiet };

class Progress {
 public:
  /// Wall clock in seconds (monotonic); injectable for tests.
  using Clock = std::function<double()>;

  /// t_end: simulated end time [s]; out: the stream written to (stdout by default).
  explicit Progress(double t_end, ProgressMode mode = ProgressMode::kAuto, std::FILE* out = stdout,
                    Clock clock = {});
  ~Progress();  ///< finish() if it was not called
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// Reports simulated time t [s]; cheap when nothing is due (one clock read).
  void update(double t_sim);
  /// Ends the display: a terminal bar is completed and its line ended; in plain mode a last
  /// line is printed if any progress line was. Idempotent.
  void finish(double t_sim);

  ProgressMode mode() const { return mode_; }  ///< the resolved mode (never kAuto)

  /// One formatted status, e.g. "20.00 / 40.00 s  1234x real time  ETA 0:02" (for tests and
  /// for callers that print their own line).
  static std::string status(double t_sim, double t_end, double wall_elapsed);

 private:
  void draw(double t_sim, double wall, bool final_draw);
  double now() const;

  double t_end_;
  ProgressMode mode_;
  std::FILE* out_;
  Clock clock_;
  double wall_start_ = 0.0;
  double last_draw_ = -1.0;  ///< wall time of the last output, < 0 before any
  int next_decile_ = 1;      ///< plain mode: next 10 % boundary to report
  bool drawn_ = false;       ///< something was printed
  bool finished_ = false;
  int width_ = 80;  ///< terminal columns
};

}  // namespace cotrans::io
