// Tests of the sweep page writer: the inlined data (summary verbatim, members.csv column by
// column, sorted by member), CSV quoting, bad input, and the built page being self-contained.
// The page itself is tested in a real browser by report/test/sweep_browser_test.mjs.
#include "io/sweep_report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <regex>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/sweep_fixture.h"
#include "testing/temp_dir.h"

namespace cotrans::io {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using testing::slurp;
using testing::write_file;

constexpr const char* kOpen = R"(<script id="cotrans-data" type="application/json">)";

// The JSON inlined in a page, with 1e999 (+inf, which JavaScript reads as Infinity but
// nlohmann refuses) read as the string "inf"; *infinities counts them.
json inlined(const std::string& html, int* infinities = nullptr) {
  const auto a = html.find(kOpen);
  if (a == std::string::npos) return json();
  const auto from = a + std::string(kOpen).size();
  std::string text = html.substr(from, html.find("</script>", from) - from);
  int n = 0;
  for (std::size_t at = 0; (at = text.find("1e999", at)) != std::string::npos; ++n)
    text.replace(at, 5, "\"inf\"");
  if (infinities) *infinities = n;
  return json::parse(text);
}

class SweepReport : public testing::TempDirTest {
 protected:
  // A stand-in template: the data block and nothing else.
  fs::path stand_in() const {
    return write(".tpl.html", fmt::format("<html>{}__COTRANS_SWEEP_DATA__</script></html>", kOpen));
  }
  std::optional<std::string> run() const { return write_sweep_report(dir_, stand_in()); }
};

TEST_F(SweepReport, EmbedsTheSummaryVerbatimAndEveryMemberSortedByMember) {
  // GIVEN a sweep folder of 300 members (rows written out of member order)
  const auto summary = testing::write_sweep_fixture(dir_, 300);
  // WHEN the page is written
  ASSERT_EQ(run(), std::nullopt);
  int infinities = 0;
  const json d = inlined(slurp(dir_ / "sweep.html"), &infinities);
  // THEN the summary is the file's, every member is there once in member order, numbers are
  // columns, text columns decode to the CSV's cells
  EXPECT_EQ(d["format"], "cotrans-sweep-data");
  EXPECT_EQ(d["summary"], json::parse(summary.dump()));
  const json& m = d["members"];
  ASSERT_EQ(m["rows"], 300);
  EXPECT_EQ(m["columns"][0], "member");
  EXPECT_EQ(m["columns"].back(), "wall_time");
  ASSERT_EQ(m["numeric"]["member"].size(), 300u);
  for (int k = 0; k < 300; ++k) EXPECT_EQ(m["numeric"]["member"][k], k);
  const json& verdict = m["text"]["verdict"];
  int failed = 0;
  for (int k = 0; k < 300; ++k) {
    const auto want = testing::fixture_member(k, 7);
    EXPECT_EQ(verdict["values"][verdict["codes"][k].get<int>()], want.verdict) << "member " << k;
    EXPECT_NEAR(m["numeric"]["payload.mass"][k].get<double>(), want.mass, 1e-5 * want.mass);
    EXPECT_EQ(m["numeric"]["team.N"][k], want.N);
    failed += want.verdict == "failed";
    if (!want.payload) {
      EXPECT_TRUE(m["numeric"]["worst_ratio_payload"][k].is_null()) << "empty cell -> null";
    }
  }
  // A numerical failure's +inf ratio is kept (as 1e999), one per failed member.
  EXPECT_GT(failed, 0);
  EXPECT_EQ(infinities, failed);
  EXPECT_TRUE(m["text"].contains("held"));
  EXPECT_TRUE(m["text"].contains("reason"));
  EXPECT_FALSE(m["numeric"].contains("reason"));
  EXPECT_EQ(m["partial_last_line"], false);
}

TEST_F(SweepReport, QuotedCellsKeepCommasQuotesAndNewlines) {
  // GIVEN a CSV whose reason cells hold commas, doubled quotes and a newline, with CRLF ends
  CsvCells c;
  const std::string text =
      "member,held,verdict,reason\r\n"
      "1,false,failed,\"a, b \"\"c\"\"\nd\"\r\n"
      "0,true,held,\r\n";
  // WHEN split
  ASSERT_EQ(parse_csv_cells(text, "m.csv", c), std::nullopt);
  // THEN two rows of four cells, the quoted one exact, lines counted from the header
  ASSERT_EQ(c.rows.size(), 2u);
  EXPECT_EQ(c.rows[0][3], "a, b \"c\"\nd");
  EXPECT_EQ(c.rows[1][3], "");
  EXPECT_EQ(c.lines[0], 2);
  EXPECT_EQ(c.lines[1], 4);
}

TEST_F(SweepReport, InlinedTextCannotCloseItsScriptElement) {
  // GIVEN a member whose reason holds markup
  testing::write_sweep_fixture(dir_, 5);
  std::string csv = slurp(dir_ / "members.csv");
  csv += "99,false,failed,1.7,1,4,,,,,,,,,,,,,\"</script><!--<script>x\",0.1\n";
  write_file(dir_ / "members.csv", csv);
  // WHEN the page is written
  ASSERT_EQ(run(), std::nullopt);
  const std::string html = slurp(dir_ / "sweep.html");
  const auto from = html.find(kOpen) + std::string(kOpen).size();
  const std::string data = html.substr(from, html.rfind("</script>") - from);
  // THEN the data holds no '<' and reads back to the same text
  EXPECT_EQ(data.find('<'), std::string::npos);
  const json d = inlined(html);
  const json& reason = d["members"]["text"]["reason"];
  EXPECT_EQ(reason["values"][reason["codes"].back().get<int>()], "</script><!--<script>x");
}

TEST_F(SweepReport, AnInterruptedSweepIsShownWithWhatExists) {
  // GIVEN a sweep stopped after 40 of 100 members, killed while writing a 41st row
  testing::write_sweep_fixture(dir_, 100, 7, 40);
  write_file(dir_ / "members.csv", slurp(dir_ / "members.csv") + "40,true,he");
  // WHEN the page is written THEN it holds the 40 members and says the last line was cut
  ASSERT_EQ(run(), std::nullopt);
  const json d = inlined(slurp(dir_ / "sweep.html"));
  EXPECT_EQ(d["members"]["rows"], 40);
  EXPECT_EQ(d["members"]["partial_last_line"], true);
  EXPECT_EQ(d["summary"]["complete"], false);
}

struct BadCase {
  const char* what;
  std::function<void(const fs::path&)> spoil;
  std::vector<std::string> message;  // every piece must be in the error
};

TEST_F(SweepReport, BadOrMissingInputIsAClearErrorAndWritesNothing) {
  const std::vector<BadCase> cases = {
      {"no summary.json", [](const fs::path& d) { fs::remove(d / "summary.json"); },
       {"summary.json", "cannot be read", "--out folder"}},
      {"summary.json not JSON", [](const fs::path& d) { write_file(d / "summary.json", "{\"schema\": "); },
       {"summary.json", "not valid JSON"}},
      {"a run's summary", [](const fs::path& d) { write_file(d / "summary.json", R"({"constraints_held": true})"); },
       {"summary.json", "'schema'", "missing", "cotrans.sweep/1"}},
      {"no members.csv", [](const fs::path& d) { fs::remove(d / "members.csv"); },
       {"members.csv", "cannot be read"}},
      {"empty members.csv", [](const fs::path& d) { write_file(d / "members.csv", ""); },
       {"members.csv:1", "no header"}},
      {"a short row", [](const fs::path& d) {
         write_file(d / "members.csv", "member,held,verdict\n0,true,held\n1,false\n2,true,held\n");
       }, {"members.csv:3", "2 fields", "header has 3"}},
      {"no verdict column", [](const fs::path& d) { write_file(d / "members.csv", "member,held\n0,true\n"); },
       {"members.csv:1", "'verdict'"}},
      {"member not an index", [](const fs::path& d) {
         write_file(d / "members.csv", "member,held,verdict\n0,true,held\n1.5,true,held\n");
       }, {"members.csv:3", "'member'", "'1.5'"}},
  };
  for (const auto& c : cases) {
    // GIVEN a good folder spoilt in one way, and a sweep.html from before
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    testing::write_sweep_fixture(dir_, 20);
    write_file(dir_ / "sweep.html", "old");
    c.spoil(dir_);
    // WHEN the page is written THEN an error names the file, line and fix, and the old page
    // is left as it was
    const auto err = run();
    ASSERT_TRUE(err.has_value()) << c.what;
    for (const auto& piece : c.message) EXPECT_NE(err->find(piece), std::string::npos) << c.what << ": " << *err;
    EXPECT_EQ(err->rfind("sweep.html not written: ", 0), 0u) << *err;
    EXPECT_EQ(slurp(dir_ / "sweep.html"), "old") << c.what;
  }
}

TEST_F(SweepReport, ATemplateWithoutItsMarkerIsAnError) {
  testing::write_sweep_fixture(dir_, 5);
  const auto tpl = write("bad.html", "<html></html>");
  const auto err = write_sweep_report(dir_, tpl);
  ASSERT_TRUE(err.has_value());
  EXPECT_NE(err->find("__COTRANS_SWEEP_DATA__"), std::string::npos) << *err;
  EXPECT_FALSE(fs::exists(dir_ / "sweep.html"));
  EXPECT_TRUE(write_sweep_report(dir_, dir_ / "none.html").has_value());
}

TEST_F(SweepReport, TheBuiltPageIsSelfContained) {
  // GIVEN the page template built by CMake (skipped when node/npm were missing)
  std::string tpl;
  for (const auto& c : sweep_template_candidates())
    if (fs::is_regular_file(c)) {
      tpl = c;
      break;
    }
  if (tpl.empty()) GTEST_SKIP() << "sweep-template.html not built (node/npm missing)";
  testing::write_sweep_fixture(dir_, 300);
  // WHEN the page is written through the default lookup
  ASSERT_EQ(write_sweep_report(dir_), std::nullopt);
  const std::string html = slurp(dir_ / "sweep.html");
  // THEN it is pure ASCII, carries the data, and loads nothing: no external script, style,
  // image, frame or font; every http(s) text in it is an XML namespace name, not a fetch
  EXPECT_TRUE(std::all_of(html.begin(), html.end(), [](char ch) { return static_cast<unsigned char>(ch) < 128; }));
  EXPECT_EQ(inlined(html)["members"]["rows"], 300);
  for (const char* re : {R"(<script[^>]*\ssrc\s*=)", R"(<link[^>]*href\s*=\s*"(?!data:))",
                         R"(<(img|iframe|embed|object)\b)", R"(@import)", R"(url\(\s*['"]?https?:)"}) {
    EXPECT_FALSE(std::regex_search(html, std::regex(re, std::regex::icase))) << re;
  }
  const std::regex url(R"(https?://[^\s"'<>)\\]+)");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), url); it != std::sregex_iterator(); ++it)
    EXPECT_EQ(it->str().rfind("http://www.w3.org/", 0), 0u) << it->str();
}

}  // namespace
}  // namespace cotrans::io
