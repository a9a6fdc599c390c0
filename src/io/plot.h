#pragma once
// The figures of a finished run (the paper's Figures 4-10 and more, PNG and PDF in
// DIR/figures/) are drawn by scripts/plot.py with matplotlib. This finds the script and a
// Python 3, runs `python3 plot.py DIR`, and says clearly what is missing when it cannot.
//
// Script lookup, in order: $COTRANS_PLOT_SCRIPT; <executable>/../share/cotrans/scripts/plot.py
// (an installed tree); <executable>/share/cotrans/scripts/plot.py (the build tree, where
// CMake stages a copy); the install prefix configured at build time. Nothing in the source
// tree is looked at. Python: $COTRANS_PYTHON, else /usr/bin/python3 (Debian's,
// which python3-matplotlib serves), else python3 on PATH.
//
// plot.py's exit statuses: 0 figures written; 2 bad input (no trajectory.csv, ...);
// 3 matplotlib or numpy missing (the message names the Debian packages).
#include <string>
#include <vector>

namespace cotrans::io {

struct PlotOptions {
  std::string python;                ///< empty: find_python()
  std::string script;                ///< empty: find_plot_script()
  std::vector<std::string> formats;  ///< empty: png and pdf
};

/// Where plot.py is looked for, in search order (existing or not).
std::vector<std::string> plot_script_candidates();
/// The first existing candidate, or "".
std::string find_plot_script();
/// A python3 interpreter, or "".
std::string find_python();

/// Runs the plotting script on a run folder. Returns true when the figures were written;
/// *message gets the script's output (the list of figures) or the reason it failed: no
/// script, no Python, matplotlib missing, or the script's error.
bool run_plot_script(const std::string& dir, std::string* message);
bool run_plot_script(const std::string& dir, const PlotOptions& options, std::string* message);

}  // namespace cotrans::io
