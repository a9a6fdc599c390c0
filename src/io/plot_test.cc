// Tests of the plotting helper: finding plot.py, running it, and the messages when it cannot.
#include "io/plot.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "testing/temp_dir.h"

namespace cotrans::io {
namespace {

namespace fs = std::filesystem;

class Plot : public testing::TempDirTest {
 protected:
  // A small run folder: three UAVs hovering around a payload, with every column family.
  void make_run() {
    std::vector<std::string> cols = {"t",   "xL",  "yL",  "zL",  "phiL",   "thetaL",      "psiL",
                                     "xdL", "ydL", "zdL", "deL", "OmegaL", "delta_hat_1L"};
    for (int i = 1; i <= 3; ++i)
      for (const char* c : {"x", "y", "z", "phi", "theta", "psi", "T", "xd", "yd", "zd", "F",
                            "Fsat", "taux", "tauy", "tauz", "Td", "de", "Omega", "rho_hat_m"})
        cols.push_back(fmt::format("{}{}", c, i));
    for (int i = 1; i <= 3; ++i)
      for (int j = i + 1; j <= 3; ++j)
        for (const char* c : {"de", "OmegaH", "OmegaW"})
          cols.push_back(fmt::format("{}{}_{}", c, i, j));
    std::ofstream csv(dir_ / "trajectory.csv");
    for (std::size_t k = 0; k < cols.size(); ++k) csv << (k ? "," : "") << cols[k];
    csv << "\n";
    for (int r = 0; r < 60; ++r) {
      const double t = 0.05 * r;
      for (std::size_t k = 0; k < cols.size(); ++k) {
        const std::string& c = cols[k];
        double v = 0.1 * std::sin(t + static_cast<double>(k));
        if (c == "t")
          v = t;
        else if (c.rfind("Omega", 0) == 0)
          v = 1.0;
        else if (c.size() == 2 && (c[0] == 'x' || c[0] == 'y'))
          v = (c[1] - '2') * 1.0 + v;  // spread UAVs
        else if (c.size() == 2 && c[0] == 'z')
          v = -2.5 + v;
        csv << (k ? "," : "") << v;
      }
      csv << "\n";
    }
    std::ofstream(dir_ / "summary.json")
        << R"({"scenario_name": "plot-test", "provenance": {"scenario": {"payload": {"shape": {"box": [0.6, 0.4, 0.2]}},
           "quadrotors": [{"attachment": [0.3, 0, 0], "max_thrust": 30}, {"attachment": [-0.2, 0.2, 0], "max_thrust": 30},
                          {"attachment": [-0.2, -0.2, 0], "max_thrust": 30}],
           "obstacles": [{"center": [2, 0], "radius": 0.3, "z": [-4, 0]}]}}})";
  }
};

TEST_F(Plot, ScriptIsFoundInTheSourceTree) {
  // GIVEN a build-tree binary WHEN the script is looked up THEN scripts/plot.py is found.
  const std::string s = find_plot_script();
  ASSERT_FALSE(s.empty());
  EXPECT_TRUE(fs::is_regular_file(s));
  EXPECT_EQ(fs::path(s).filename(), "plot.py");
}

TEST_F(Plot, DrawsEveryFigureOfARun) {
  if (find_python().empty()) GTEST_SKIP() << "no python3";
  // GIVEN a run folder WHEN the script runs (PNG only, to stay quick)
  make_run();
  std::string msg;
  PlotOptions opt;
  opt.formats = {"png"};
  const bool ok = run_plot_script(dir_.string(), opt, &msg);
  if (!ok && msg.find("python3-matplotlib") != std::string::npos) GTEST_SKIP() << msg;
  ASSERT_TRUE(ok) << msg;
  // THEN the paper's Figures 4-10 and the extra ones are written and listed
  for (const char* f :
       {"fig04_initial_configuration", "fig05_trajectories", "fig06_tracking_errors",
        "fig07_separation_errors", "fig08_attitudes", "fig09_thrusts", "fig10_torques",
        "fig11_tensions", "fig12_adaptive_estimates", "fig13_normalised_margins"}) {
    const fs::path p = dir_ / "figures" / (std::string(f) + ".png");
    EXPECT_TRUE(fs::is_regular_file(p)) << p;
    if (fs::is_regular_file(p)) {
      EXPECT_GT(fs::file_size(p), 10000u) << p;
    }
    EXPECT_NE(msg.find(f), std::string::npos) << msg;
  }
  EXPECT_FALSE(fs::exists(dir_ / "figures" / "fig06_tracking_errors.pdf"));
}

TEST_F(Plot, MissingLogIsReportedByName) {
  if (find_python().empty()) GTEST_SKIP() << "no python3";
  // GIVEN an empty folder WHEN plotted THEN false, and the message names trajectory.csv.
  std::string msg;
  EXPECT_FALSE(run_plot_script(dir_.string(), &msg));
  EXPECT_NE(msg.find("trajectory.csv"), std::string::npos) << msg;
}

TEST_F(Plot, MissingMatplotlibIsSaidClearly) {
  if (find_python().empty()) GTEST_SKIP() << "no python3";
  // GIVEN a Python whose matplotlib cannot be imported (a stand-in package first on the path)
  make_run();
  fs::create_directories(dir_ / "fake" / "matplotlib");
  std::ofstream(dir_ / "fake" / "matplotlib" / "__init__.py")
      << "raise ModuleNotFoundError(\"No module named 'matplotlib'\", name='matplotlib')\n";
  const char* old = std::getenv("PYTHONPATH");
  const std::string saved = old ? old : "";
  ::setenv("PYTHONPATH", (dir_ / "fake").c_str(), 1);
  std::string msg;
  const bool ok = run_plot_script(dir_.string(), &msg);
  if (old)
    ::setenv("PYTHONPATH", saved.c_str(), 1);
  else
    ::unsetenv("PYTHONPATH");
  // WHEN plotted THEN false, naming the module and the Debian package to install
  EXPECT_FALSE(ok);
  EXPECT_NE(msg.find("matplotlib"), std::string::npos) << msg;
  EXPECT_NE(msg.find("python3-matplotlib"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(dir_ / "figures"));
}

TEST_F(Plot, MissingScriptOrPythonIsSaidClearly) {
  // GIVEN a script path that does not exist WHEN plotted THEN false, naming plot.py and the path.
  PlotOptions opt;
  opt.script = (dir_ / "nowhere" / "plot.py").string();
  std::string msg;
  EXPECT_FALSE(run_plot_script(dir_.string(), opt, &msg));
  EXPECT_NE(msg.find("plot.py was not found"), std::string::npos) << msg;
  EXPECT_NE(msg.find("nowhere"), std::string::npos) << msg;
  // GIVEN an interpreter that cannot start WHEN plotted THEN false with the reason.
  opt = {};
  opt.python = (dir_ / "no-python").string();
  EXPECT_FALSE(run_plot_script(dir_.string(), opt, &msg));
  EXPECT_NE(msg.find("no-python"), std::string::npos) << msg;
}

}  // namespace
}  // namespace cotrans::io
