// Tests of the report writer: decimation, the inlined data, the template lookup. The page
// itself is tested in a real browser by report/test/report_browser_test.mjs.
#include "io/report.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/temp_dir.h"

namespace cotrans::io {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

using testing::slurp;
using testing::write_file;

class Report : public testing::TempDirTest {
 protected:
  // A run folder: trajectory.csv of `rows` rows at 100 Hz, and a summary.
  void make_run(int rows, const std::string& summary) {
    std::ofstream csv(dir_ / "trajectory.csv");
    csv << "t,xL,deL,OmegaL,extra\n";
    for (int r = 0; r < rows; ++r)
      csv << fmt::format("{},{},{},{},{}\n", 0.01 * r, std::sin(0.01 * r), 0.1, 7.8, r);
    if (!summary.empty()) write_file(dir_ / "summary.json", summary);
  }
};

TEST_F(Report, DisplayRowsKeepEndsAndStayUnderTheCap) {
  // GIVEN logs of many lengths WHEN decimated for display THEN the first and last rows are
  // kept, the stride is uniform, the count never exceeds the cap, and short logs are whole.
  for (std::size_t rows : {1u, 2u, 3u, 100u, 3999u, 4000u, 4001u, 4002u, 8000u, 100001u}) {
    for (std::size_t cap : {2u, 7u, 4000u}) {
      const auto s = display_rows(rows, cap);
      ASSERT_FALSE(s.empty());
      EXPECT_EQ(s.front(), 0u);
      EXPECT_EQ(s.back(), rows - 1);
      EXPECT_LE(s.size(), std::max<std::size_t>(cap, 1)) << rows << " rows, cap " << cap;
      if (rows <= cap) {
        EXPECT_EQ(s.size(), rows);
      }
      for (std::size_t k = 2; k + 1 < s.size(); ++k) EXPECT_EQ(s[k] - s[k - 1], s[1] - s[0]);
    }
  }
  // The paper's 40 s at 100 Hz (4001 rows) is shown at stride 2.
  EXPECT_EQ(display_rows(4001, 4000).size(), 2001u);
  EXPECT_TRUE(display_rows(0, 10).empty());
}

TEST_F(Report, DataHoldsEveryColumnAtTheShownRowsAndTheSummaryVerbatim) {
  // GIVEN a table of 10 rows and a summary
  CsvTable t;
  t.columns = {"t", "xL", "rho_hat_JL"};
  for (int r = 0; r < 10; ++r) {
    t.values.insert(t.values.end(), {0.01 * r, 1.0 / 3.0 + r, 1e-7 * r});
    t.lines.push_back(r + 2);
  }
  const std::string summary =
      R"({"constraints_held": true, "families": {"uav": {"worst_ratio": 0.123456789012345}}})";
  // WHEN the data is built with a cap of 4 samples
  const json j = json::parse(report_data_json(t, summary, 4));
  // THEN the columns are the header's, every series has the shown rows (0, 3, 6, 9) with six
  // significant digits, and the summary's numbers are exact
  EXPECT_EQ(j["format"], "cotrans-report-data");
  EXPECT_EQ(j["columns"], json({"t", "xL", "rho_hat_JL"}));
  EXPECT_EQ(j["decimation"]["stride"], 3);
  EXPECT_EQ(j["decimation"]["source_rows"], 10);
  EXPECT_EQ(j["decimation"]["shown_rows"], 4);
  ASSERT_EQ(j["series"]["xL"].size(), 4u);
  EXPECT_NEAR(j["series"]["xL"][1].get<double>(), 1.0 / 3.0 + 3, 1e-5);
  EXPECT_DOUBLE_EQ(j["series"]["t"][3].get<double>(), 0.09);
  EXPECT_DOUBLE_EQ(j["series"]["rho_hat_JL"][3].get<double>(), 9e-7);
  EXPECT_EQ(j["summary"]["constraints_held"], true);
  EXPECT_EQ(j["summary"]["families"]["uav"]["worst_ratio"].get<double>(), 0.123456789012345);
}

TEST_F(Report, InlinedDataCannotCloseItsScriptElement) {
  // GIVEN a summary whose strings hold markup (a scenario named "</script><!--x")
  CsvTable t;
  t.columns = {"t"};
  t.values = {0.0};
  t.lines = {2};
  const std::string summary = R"({"scenario_name": "</script><!--<script>x"})";
  // WHEN inlined
  const std::string text = report_data_json(t, summary, 100);
  // THEN no '<' is left in the text, and it still parses back to the same string
  EXPECT_EQ(text.find('<'), std::string::npos) << text;
  EXPECT_EQ(json::parse(text)["summary"]["scenario_name"], "</script><!--<script>x");
}

TEST_F(Report, BadOrMissingSummaryGivesNullAndAWarning) {
  // GIVEN an unparsable summary WHEN inlined THEN summary is null and a warning says why.
  CsvTable t;
  t.columns = {"t"};
  t.values = {0.0};
  t.lines = {2};
  std::string warning;
  EXPECT_TRUE(json::parse(report_data_json(t, "{not json", 10, &warning))["summary"].is_null());
  EXPECT_NE(warning.find("summary.json"), std::string::npos);
  EXPECT_TRUE(json::parse(report_data_json(t, "", 10))["summary"].is_null());
}

TEST_F(Report, WritesTheTemplateWithTheDataInPlaceOfItsMarker) {
  // GIVEN a run folder and a stand-in template
  make_run(50, R"({"constraints_held": false})");
  const fs::path tpl = dir_ / "tpl.html";
  write_file(tpl,
      "<html><script id=\"cotrans-data\" "
      "type=\"application/json\">__COTRANS_RUN_DATA__</script></html>");
  // WHEN the report is written
  std::string msg;
  ASSERT_TRUE(write_report(dir_.string(), {tpl.string(), 4000}, &msg)) << msg;
  // THEN report.html is the template with the marker replaced by the run's data
  const std::string html = slurp(dir_ / "report.html");
  EXPECT_EQ(html.find("__COTRANS_RUN_DATA__"), std::string::npos);
  const std::string head = "<html><script id=\"cotrans-data\" type=\"application/json\">";
  ASSERT_EQ(html.rfind(head, 0), 0u);
  const std::size_t end = html.find("</script>");
  const json j = json::parse(html.substr(head.size(), end - head.size()));
  EXPECT_EQ(j["summary"]["constraints_held"], false);
  EXPECT_EQ(j["series"]["extra"].size(), 50u);
  EXPECT_EQ(j["series"]["extra"][49], 49);
}

TEST_F(Report, NonFiniteLogValuesBecomeNull) {
  // GIVEN a log with nan and inf entries (a run that failed numerically)
  write_file(dir_ / "trajectory.csv", "t,xL\n0,1\n0.01,nan\n0.02,inf\n");
  const fs::path tpl = dir_ / "tpl.html";
  write_file(tpl, "__COTRANS_RUN_DATA__");
  // WHEN the report is written THEN they are JSON nulls (JSON has no NaN), the rest is kept
  std::string msg;
  ASSERT_TRUE(write_report(dir_.string(), {tpl.string(), 4000}, &msg)) << msg;
  const json j = json::parse(slurp(dir_ / "report.html"));
  EXPECT_EQ(j["series"]["xL"], json::parse("[1, null, null]"));
}

TEST_F(Report, MissingTemplateDisablesTheReportAndSaysSo) {
  // GIVEN a run folder and no template WHEN the report is written THEN it fails with a
  // message naming the template and where it was looked for, and writes nothing.
  make_run(5, "{}");
  std::string msg;
  EXPECT_FALSE(write_report(dir_.string(), {(dir_ / "absent.html").string(), 4000}, &msg));
  EXPECT_NE(msg.find("report template"), std::string::npos) << msg;
  EXPECT_NE(msg.find("absent.html"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(dir_ / "report.html"));
}

TEST_F(Report, TemplateWithoutExactlyOneMarkerIsRejected) {
  // GIVEN templates with no marker and with two WHEN used THEN both are refused.
  make_run(5, "{}");
  std::string msg;
  write_file(dir_ / "none.html", "<html></html>");
  EXPECT_FALSE(write_report(dir_.string(), {(dir_ / "none.html").string(), 4000}, &msg));
  write_file(dir_ / "two.html", "__COTRANS_RUN_DATA__ __COTRANS_RUN_DATA__");
  EXPECT_FALSE(write_report(dir_.string(), {(dir_ / "two.html").string(), 4000}, &msg));
  EXPECT_NE(msg.find("exactly one"), std::string::npos) << msg;
}

TEST_F(Report, MissingLogIsAnErrorMissingSummaryAWarning) {
  // GIVEN a folder without trajectory.csv WHEN written THEN false, naming the file.
  const fs::path tpl = dir_ / "tpl.html";
  write_file(tpl, "__COTRANS_RUN_DATA__");
  std::string msg;
  EXPECT_FALSE(write_report(dir_.string(), {tpl.string(), 4000}, &msg));
  EXPECT_NE(msg.find("trajectory.csv"), std::string::npos) << msg;
  // GIVEN a log but no summary.json WHEN written THEN the report is written, with a warning.
  make_run(5, "");
  EXPECT_TRUE(write_report(dir_.string(), {tpl.string(), 4000}, &msg));
  EXPECT_NE(msg.find("summary.json"), std::string::npos) << msg;
  EXPECT_TRUE(json::parse(slurp(dir_ / "report.html"))["summary"].is_null());
}

TEST_F(Report, TemplateLookupHonoursTheEnvironmentFirst) {
  // GIVEN $COTRANS_REPORT_TEMPLATE naming an existing file WHEN the template is looked up
  // THEN that file is the first candidate and is found.
  const fs::path tpl = dir_ / "env.html";
  write_file(tpl, "__COTRANS_RUN_DATA__");
  ::setenv("COTRANS_REPORT_TEMPLATE", tpl.c_str(), 1);
  const auto c = report_template_candidates();
  const std::string found = find_report_template();
  ::unsetenv("COTRANS_REPORT_TEMPLATE");
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c.front(), tpl.string());
  EXPECT_EQ(found, tpl.string());
  // AND the candidates include the install tree beside the executable.
  bool share = false;
  for (const auto& p : c)
    share |= p.find("share/cotrans/report-template.html") != std::string::npos;
  EXPECT_TRUE(share);
}

TEST_F(Report, BuiltTemplateWhenPresentHasOneMarkerAndNoExternalResources) {
  // GIVEN the template built by CMake (skipped when node/npm were absent at build time)
  const std::string path = find_report_template();
  if (path.empty()) GTEST_SKIP() << "report template not built (node/npm missing)";
  const std::string html = slurp(path);
  // THEN it holds exactly one data marker and links no script or style file (that it fetches
  // nothing at all is checked in a real browser, report/test/)
  const std::size_t at = html.find("__COTRANS_RUN_DATA__");
  ASSERT_NE(at, std::string::npos);
  EXPECT_EQ(html.find("__COTRANS_RUN_DATA__", at + 1), std::string::npos);
  for (const char* bad : {"<script src=", "<link rel=\"stylesheet\"", "@import url("})
    EXPECT_EQ(html.find(bad), std::string::npos) << bad;
}

}  // namespace
}  // namespace cotrans::io
