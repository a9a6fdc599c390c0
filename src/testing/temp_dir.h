#pragma once
// A fresh, empty folder per test, and whole-file read and write, for the tests of the file
// layers and of the cotrans binary (not part of the library). Header-only.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

namespace cotrans::testing {

/// The whole contents of the file at p ("" when it cannot be read).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Replaces the file at p by text.
inline void write_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

/// Fixture base: dir_ is <temp>/cotrans-<suite>-<pid>-<test>, created empty before each test
/// and removed after it (also when the test fails).
class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = fmt::format("cotrans-{}-{}-{}", info->test_suite_name(),
                                   static_cast<long>(::getpid()), info->name());
    std::replace(name.begin(), name.end(), '/', '_');  // parameterised names hold '/'
    dir_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  /// Writes text to dir_/name and returns that path.
  std::filesystem::path write(const std::string& name, const std::string& text) const {
    const std::filesystem::path p = dir_ / name;
    write_file(p, text);
    return p;
  }
  /// How many files and folders dir_ holds.
  int entries() const {
    return static_cast<int>(std::distance(std::filesystem::directory_iterator(dir_),
                                          std::filesystem::directory_iterator()));
  }

  std::filesystem::path dir_;
};

}  // namespace cotrans::testing
