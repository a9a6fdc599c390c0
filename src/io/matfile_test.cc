// Tests of trajectory.mat: written by cotrans, read back independently with libmatio.
#include "io/matfile.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <fmt/format.h>
#include <gtest/gtest.h>

#ifdef COTRANS_HAVE_MATIO
#include <matio.h>
#endif

#include "testing/temp_dir.h"

namespace cotrans::io {
namespace {

namespace fs = std::filesystem;

class MatFile : public testing::TempDirTest {};

// A table shaped like trajectory.csv: time, a payload column, a pair column, an estimate.
CsvTable sample_table(int rows) {
  CsvTable t;
  t.columns = {"t", "xL", "de1_2", "rho_hat_m1"};
  for (int r = 0; r < rows; ++r) {
    const double tt = 0.01 * r;
    t.values.insert(t.values.end(), {tt, std::sin(tt) + 1e-13 * r, -std::exp(-tt), 1.0 / (1 + r)});
    t.lines.push_back(r + 2);
  }
  return t;
}

#ifdef COTRANS_HAVE_MATIO
// Reads every variable of a MAT file with libmatio: name -> (dims, values).
struct MatVar {
  std::size_t rows = 0, cols = 0;
  std::vector<double> data;
};
std::map<std::string, MatVar> read_back(const fs::path& path, std::vector<std::string>* order) {
  std::map<std::string, MatVar> out;
  mat_t* mat = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  EXPECT_NE(mat, nullptr);
  if (!mat) return out;
  EXPECT_EQ(Mat_GetVersion(mat), MAT_FT_MAT5);
  while (matvar_t* info = Mat_VarReadNextInfo(mat)) {
    matvar_t* v = Mat_VarRead(mat, info->name);
    EXPECT_NE(v, nullptr);
    if (v) {
      EXPECT_EQ(v->class_type, MAT_C_DOUBLE);
      EXPECT_EQ(v->rank, 2);
      MatVar m;
      m.rows = v->dims[0];
      m.cols = v->dims[1];
      const double* d = static_cast<const double*>(v->data);
      m.data.assign(d, d + m.rows * m.cols);
      out[v->name] = m;
      if (order) order->push_back(v->name);
      Mat_VarFree(v);
    }
    Mat_VarFree(info);
  }
  Mat_Close(mat);
  return out;
}
#endif

TEST_F(MatFile, EveryColumnReadsBackExactlyUnderItsCsvName) {
#ifndef COTRANS_HAVE_MATIO
  GTEST_SKIP() << "built without libmatio";
#else
  // GIVEN a trajectory-like table of 1001 rows
  const CsvTable t = sample_table(1001);
  // WHEN it is written as trajectory.mat and read back with libmatio
  const fs::path p = dir_ / "trajectory.mat";
  std::string msg;
  ASSERT_TRUE(write_mat_file(p.string(), t, &msg)) << msg;
  EXPECT_EQ(msg, "");  // no column needed renaming
  std::vector<std::string> order;
  const auto vars = read_back(p, &order);
  // THEN there is one rows x 1 double variable per column, in CSV order, bit-identical
  ASSERT_EQ(order, t.columns);
  for (int c = 0; c < t.num_columns(); ++c) {
    const MatVar& v = vars.at(t.columns[c]);
    ASSERT_EQ(v.rows, 1001u);
    ASSERT_EQ(v.cols, 1u);
    for (int r = 0; r < t.num_rows(); ++r)
      ASSERT_EQ(v.data[r], t.at(r, c)) << t.columns[c] << " row " << r;
  }
  // AND no temporary file is left beside it
  int entries = 0;
  for (auto& e : fs::directory_iterator(dir_)) entries += e.is_regular_file();
  EXPECT_EQ(entries, 1);
#endif
}

TEST_F(MatFile, FromCsvMatchesTheCsvAndIsSmallerThanIt) {
#ifndef COTRANS_HAVE_MATIO
  GTEST_SKIP() << "built without libmatio";
#else
  // GIVEN a CSV file as `cotrans run` writes it
  const fs::path csv = dir_ / "trajectory.csv";
  {
    std::ofstream out(csv);
    out << "t,xL,T1\n";
    for (int r = 0; r < 500; ++r)
      out << fmt::format("{},{},{}\n", 0.01 * r, r == 3 ? "nan" : "0.5", r % 7 == 0 ? 0.0 : 9.81);
  }
  // WHEN converted
  const fs::path mat = dir_ / "trajectory.mat";
  std::string msg;
  ASSERT_TRUE(write_mat_file_from_csv(csv.string(), mat.string(), &msg)) << msg;
  // THEN the variables hold the CSV's numbers, and compression makes the file smaller
  const auto vars = read_back(mat, nullptr);
  ASSERT_EQ(vars.size(), 3u);
  EXPECT_DOUBLE_EQ(vars.at("t").data[499], 4.99);
  EXPECT_EQ(vars.at("T1").data[7], 0.0);
  EXPECT_EQ(vars.at("T1").data[8], 9.81);
  EXPECT_TRUE(std::isnan(vars.at("xL").data[3]));  // a failed run's NaN stays NaN
  EXPECT_EQ(vars.at("xL").data[4], 0.5);
  EXPECT_LT(fs::file_size(mat), fs::file_size(csv));
#endif
}

TEST_F(MatFile, InvalidNamesBecomeMatlabIdentifiers) {
  // GIVEN column names MATLAB cannot use WHEN sanitised THEN they are valid identifiers, and
  // valid ones are unchanged.
  EXPECT_EQ(mat_variable_name("de1_2"), "de1_2");
  EXPECT_EQ(mat_variable_name("rho_hat_JL"), "rho_hat_JL");
  EXPECT_EQ(mat_variable_name("1x"), "x1x");
  EXPECT_EQ(mat_variable_name("F sat-1"), "F_sat_1");
  EXPECT_EQ(mat_variable_name(""), "x");
  EXPECT_EQ(mat_variable_name(std::string(80, 'a')).size(), 63u);
#ifdef COTRANS_HAVE_MATIO
  // AND a table with such names is written with the renaming reported, names kept unique
  CsvTable t;
  t.columns = {"a-b", "a_b", "2"};
  t.values = {1, 2, 3};
  t.lines = {2};
  std::string msg;
  ASSERT_TRUE(write_mat_file((dir_ / "x.mat").string(), t, &msg)) << msg;
  EXPECT_NE(msg.find("a-b -> a_b"), std::string::npos) << msg;
  const auto vars = read_back(dir_ / "x.mat", nullptr);
  EXPECT_EQ(vars.size(), 3u);
  EXPECT_EQ(vars.at("a_b").data[0], 1.0);  // the first one keeps the name
  EXPECT_EQ(vars.at("a_b_2").data[0], 2.0);
  EXPECT_EQ(vars.at("x2").data[0], 3.0);
#endif
}

TEST_F(MatFile, FailuresAreReportedNotThrown) {
  // GIVEN a missing CSV and an unwritable target WHEN converting THEN false with a reason.
  std::string msg;
  EXPECT_FALSE(
      write_mat_file_from_csv((dir_ / "none.csv").string(), (dir_ / "a.mat").string(), &msg));
  EXPECT_NE(msg.find("none.csv"), std::string::npos) << msg;
  EXPECT_FALSE(write_mat_file((dir_ / "no" / "such" / "a.mat").string(), sample_table(3), &msg));
  EXPECT_FALSE(msg.empty());
  EXPECT_FALSE(fs::exists(dir_ / "a.mat"));
}

}  // namespace
}  // namespace cotrans::io
