// Tests of the CSV reader and writer and of atomic file output.
#include "io/csv.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <filesystem>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "io/atomic_file.h"
#include "io/did_you_mean.h"
#include "testing/temp_dir.h"

namespace cotrans::io {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// A fresh empty folder per test, removed afterwards.
class TempDir : public testing::TempDirTest {};
using testing::slurp;

TEST(CsvParse, ColumnsByNameCommentsAndSpaces) {
  // GIVEN a file with a comment, spaces, CRLF line ends and a blank line
  const std::string text = "# comment\r\n t , a,b\r\n0, 1.5 ,-2\r\n\r\n1e-3,+3,4\n";
  CsvTable t;
  // WHEN parsed THEN columns are found by name and every row is kept with its line.
  const auto e = parse_csv(text, "x.csv", t);
  ASSERT_FALSE(e) << e->to_string();
  ASSERT_EQ(t.num_columns(), 3);
  ASSERT_EQ(t.num_rows(), 2);
  EXPECT_EQ(t.find("b"), 2);
  EXPECT_EQ(t.find("c"), -1);
  EXPECT_EQ(t.header_line, 2);
  EXPECT_EQ(t.lines[1], 5);
  EXPECT_DOUBLE_EQ(t.at(0, 1), 1.5);
  EXPECT_DOUBLE_EQ(t.at(1, 0), 1e-3);
  EXPECT_DOUBLE_EQ(t.at(1, 1), 3.0);
}

TEST(CsvParse, ByteOrderMarkIsNotPartOfTheFirstName) {
  // GIVEN a spreadsheet export that starts with a UTF-8 BOM WHEN parsed
  CsvTable t;
  const auto e = parse_csv("\xEF\xBB\xBFt,a\n0,1\n", "bom.csv", t);
  // THEN the first column is "t"
  ASSERT_FALSE(e) << e->to_string();
  EXPECT_EQ(t.find("t"), 0);
}

TEST(CsvParse, ErrorsSayHowToFixThemAndCutLongEchoes) {
  // GIVEN a 10 000-character field WHEN parsed THEN the message is short and has a fix line
  CsvTable t;
  const auto e = parse_csv("t,a\n0," + std::string(10000, 'x') + "\n", "in.csv", t);
  ASSERT_TRUE(e);
  EXPECT_LT(e->to_string().size(), 400u);
  EXPECT_THAT(e->to_string(), HasSubstr("\n  fix: "));
}

TEST(CsvParse, NonFiniteOnlyWhenAllowed) {
  // GIVEN a NaN and an infinity WHEN parsed with allow_non_finite THEN they are kept.
  CsvTable t;
  ASSERT_FALSE(parse_csv("a,b\nnan,-inf\n", "x.csv", t, true));
  EXPECT_TRUE(std::isnan(t.at(0, 0)));
  EXPECT_EQ(t.at(0, 1), -std::numeric_limits<double>::infinity());
  // AND without it they are errors.
  EXPECT_TRUE(parse_csv("a,b\nnan,-inf\n", "x.csv", t));
}

struct CsvBad {
  const char* name;
  std::string text;
  int line;
  std::string column;
  std::string message;
};

class CsvBadInput : public ::testing::TestWithParam<CsvBad> {};

TEST_P(CsvBadInput, NamesFileLineAndColumn) {
  // GIVEN a defective file WHEN parsed THEN one error names the file, the line and the column.
  const CsvBad& c = GetParam();
  CsvTable t;
  const auto e = parse_csv(c.text, "in.csv", t);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->line, c.line);
  EXPECT_EQ(e->column, c.column);
  EXPECT_THAT(e->message, HasSubstr(c.message));
  EXPECT_THAT(e->to_string(), HasSubstr(c.line > 0 ? fmt::format("in.csv:{}:", c.line) : "in.csv:"));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CsvBadInput,
    ::testing::Values(CsvBad{"NotANumber", "t,a\n0,1\n1,x2\n", 3, "a", "not a number"},
                      CsvBad{"TrailingGarbage", "t,a\n0,1.5e\n", 2, "a", "not a number"},
                      CsvBad{"EmptyField", "t,a\n0,\n", 2, "a", "not a number"},
                      CsvBad{"NonFinite", "t,a\n0,nan\n", 2, "a", "not finite"},
                      CsvBad{"FieldCount", "t,a\n0,1,2\n", 2, "", "3 fields"},
                      CsvBad{"DuplicateColumn", "t,a,a\n", 1, "a", "twice"},
                      CsvBad{"EmptyColumnName", "t,,a\n", 1, "field 2", "empty column name"},
                      CsvBad{"Empty", "# nothing\n", 0, "", "empty"},
                      CsvBad{"CarriageReturnsOnly", "t,a\r0,1\r1,2\r", 1, "", "carriage return"},
                      CsvBad{"OneCarriageReturnAlone", "t,a\n0,1\r1,2\n", 2, "", "carriage return"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST_F(TempDir, WriterIsAtomicAndRoundTripsDoublesExactly) {
  // GIVEN random doubles over many magnitudes, written through a CsvWriter
  const fs::path path = dir_ / "out.csv";
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> mant(-1.0, 1.0);
  std::uniform_int_distribution<int> expo(-30, 30);
  std::vector<std::vector<double>> rows(200, std::vector<double>(3));
  for (auto& r : rows)
    for (double& v : r) v = std::ldexp(mant(rng), expo(rng));
  rows[0] = {0.0, -0.0, 0.1};
  {
    CsvWriter w(path.string(), {"t", "a", "b"});
    ASSERT_TRUE(w.ok()) << w.error();
    for (const auto& r : rows) w.row(r);
    // WHEN not yet committed THEN nothing exists at the target.
    EXPECT_FALSE(fs::exists(path));
    ASSERT_TRUE(w.commit()) << w.error();
  }
  // THEN after commit the file is there, alone (no temporary left), and reads back bit-exactly.
  EXPECT_EQ(entries(), 1);
  CsvTable t;
  const auto e = read_csv(path.string(), t);
  ASSERT_FALSE(e) << e->to_string();
  ASSERT_EQ(t.num_rows(), 200);
  for (int r = 0; r < 200; ++r)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(t.at(r, c), rows[r][c]);
  EXPECT_EQ(slurp(path).substr(0, 8), "t,a,b\n0,");
}

TEST_F(TempDir, UncommittedFileLeavesNothingBehind) {
  // GIVEN an existing target and a writer that is destroyed without commit
  const fs::path path = dir_ / "keep.csv";
  ASSERT_TRUE(write_file_atomic(path.string(), "old\n", nullptr));
  {
    AtomicFile f(path.string());
    ASSERT_TRUE(f.ok());
    f.write("new contents\n");
    EXPECT_TRUE(fs::exists(f.temp_path()));
  }
  // THEN the target keeps its old contents and no temporary file is left.
  EXPECT_EQ(slurp(path), "old\n");
  EXPECT_EQ(entries(), 1);
  // AND a committed replacement swaps the contents in one piece.
  ASSERT_TRUE(write_file_atomic(path.string(), "new\n", nullptr));
  EXPECT_EQ(slurp(path), "new\n");
  EXPECT_EQ(entries(), 1);
}

TEST_F(TempDir, UnwritableFolderIsReported) {
  // GIVEN a target in a folder that does not exist WHEN opened THEN the error says so.
  std::string error;
  EXPECT_FALSE(write_file_atomic((dir_ / "no" / "such" / "f.csv").string(), "x", &error));
  EXPECT_THAT(error, HasSubstr("cannot create"));
  EXPECT_EQ(entries(), 0);
}

TEST(DidYouMean, SuggestsCloseNamesOnly) {
  // GIVEN key names WHEN a near miss is looked up THEN it is suggested; a far one is not.
  const std::vector<std::string> keys = {"mass", "inertia", "max_thrust", "cable_length"};
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3);
  EXPECT_EQ(closest_match("mas", keys), "mass");
  EXPECT_EQ(closest_match("cable_lenght", keys), "cable_length");
  EXPECT_EQ(closest_match("MASS", keys), "mass");
  EXPECT_EQ(closest_match("velocity", keys), "");
  EXPECT_EQ(did_you_mean("velocity", keys), "");
}

}  // namespace
}  // namespace cotrans::io
