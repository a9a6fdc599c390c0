#include "io/progress.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <fmt/format.h>

namespace cotrans::io {

namespace {

constexpr double kTerminalDelay = 0.2;     // s of wall time before a bar appears
constexpr double kTerminalInterval = 0.1;  // s of wall time between redraws
constexpr double kPlainInterval = 1.0;     // s of wall time between plain lines

double steady_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::string clock_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long s = std::lround(seconds);
  if (s >= 3600) return fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60);
  return fmt::format("{}:{:02}", s / 60, s % 60);
}

}  // namespace

Progress::Progress(double t_end, ProgressMode mode, std::FILE* out, Clock clock)
    : t_end_(t_end), mode_(mode), out_(out), clock_(std::move(clock)) {
  if (mode_ == ProgressMode::kAuto)
    mode_ = (out_ && ::isatty(::fileno(out_))) ? ProgressMode::kTerminal : ProgressMode::kPlain;
  if (!out_) mode_ = ProgressMode::kQuiet;
  if (mode_ == ProgressMode::kTerminal && out_) {
    winsize ws{};
    if (::ioctl(::fileno(out_), TIOCGWINSZ, &ws) == 0 && ws.ws_col >= 40) width_ = ws.ws_col;
  }
  wall_start_ = now();
}

Progress::~Progress() {
  if (!finished_) finish(std::nan(""));
}

double Progress::now() const { return clock_ ? clock_() : steady_seconds(); }

std::string Progress::status(double t_sim, double t_end, double wall_elapsed) {
  std::string s = fmt::format("{:.2f} / {:.2f} s", t_sim, t_end);
  if (wall_elapsed > 0 && t_sim > 0) {
    const double rtf = t_sim / wall_elapsed;
    s += rtf >= 10 ? fmt::format("  {:.0f}x real time", rtf)
                   : fmt::format("  {:.2f}x real time", rtf);
    s += "  ETA ";
    s += clock_text(std::max(0.0, t_end - t_sim) / rtf);
  } else {
    s += "  ETA --:--";
  }
  return s;
}

void Progress::update(double t_sim) {
  if (mode_ == ProgressMode::kQuiet || finished_) return;
  const double wall = now();
  const double elapsed = wall - wall_start_;
  if (mode_ == ProgressMode::kTerminal) {
    if (elapsed < kTerminalDelay) return;
    if (last_draw_ >= 0 && wall - last_draw_ < kTerminalInterval) return;
    draw(t_sim, wall, false);
    return;
  }
  // Plain: at each 10 % of simulated time, at most once per kPlainInterval of wall time.
  if (t_end_ <= 0) return;
  const int decile = static_cast<int>(std::floor(10.0 * t_sim / t_end_ + 1e-9));
  if (decile < next_decile_ || decile >= 10) return;
  if (wall - (last_draw_ >= 0 ? last_draw_ : wall_start_) < kPlainInterval) return;
  next_decile_ = decile + 1;
  draw(t_sim, wall, false);
}

void Progress::finish(double t_sim) {
  if (finished_) return;
  finished_ = true;
  if (mode_ == ProgressMode::kQuiet || !drawn_) return;
  if (std::isnan(t_sim)) {  // destroyed without finish(): just end the line
    if (mode_ == ProgressMode::kTerminal) std::fputc('\n', out_);
    std::fflush(out_);
    return;
  }
  draw(t_sim, now(), true);
}

void Progress::draw(double t_sim, double wall, bool final_draw) {
  const double elapsed = wall - wall_start_;
  const std::string st = status(t_sim, t_end_, elapsed);
  if (mode_ == ProgressMode::kTerminal) {
    const double frac = t_end_ > 0 ? std::clamp(t_sim / t_end_, 0.0, 1.0) : 1.0;
    const int bar = std::clamp(width_ - 48, 10, 40);  // fixed per run; the status needs ~45
    const int full = static_cast<int>(std::lround(frac * bar));
    const std::string line =
        fmt::format("[{}{}]  {}", std::string(full, '#'), std::string(bar - full, '.'), st);
    // \r: back to column 0; \x1b[K: clear what is left of a longer previous line.
    std::fprintf(out_, "\r%s\x1b[K%s", line.c_str(), final_draw ? "\n" : "");
  } else {
    const int pct =
        t_end_ > 0 ? static_cast<int>(std::lround(100.0 * std::clamp(t_sim / t_end_, 0.0, 1.0)))
                   : 100;
    std::fprintf(out_, "progress: %3d%%  %s%s\n", pct, st.c_str(), final_draw ? "  (done)" : "");
  }
  std::fflush(out_);
  last_draw_ = wall;
  drawn_ = true;
}

}  // namespace cotrans::io
