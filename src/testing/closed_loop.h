#pragma once
// Helpers for the closed-loop tests (not part of the library): a shipped scenario loaded by
// name, a trajectory sink that keeps every row in memory, and the constraint ratios of one
// logged row. Header-only; any number of translation units may include it.
#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cotrans/simulate.h"
#include "io/scenario_yaml.h"

namespace cotrans::testing {

/// scenarios/NAME of the source tree (e.g. "paper-printed.yaml"); a load error fails the test.
inline Scenario load_shipped_scenario(const std::string& name) {
  Scenario s;
  auto err = io::load_scenario_file(std::string(COTRANS_SOURCE_DIR) + "/scenarios/" + name, s);
  EXPECT_FALSE(err) << (err ? err->to_string() : "");
  return s;
}

/// Keeps every row in memory, addressable by column name.
class MemorySink final : public TrajectorySink {
 public:
  void begin(const std::vector<std::string>& columns) override { columns_ = columns; }
  void row(const double* v, int n) override {
    ASSERT_EQ(n, static_cast<int>(columns_.size()));
    rows_.emplace_back(v, v + n);
  }
  int col(const std::string& name) const {
    for (std::size_t k = 0; k < columns_.size(); ++k)
      if (columns_[k] == name) return static_cast<int>(k);
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
  const std::vector<std::vector<double>>& rows() const { return rows_; }

 private:
  std::vector<std::string> columns_;
  std::vector<std::vector<double>> rows_;
};

/// Largest constraint ratio per family in one logged row: error over bound for the payload
/// (11) and the UAVs (12), and for the separations the larger of d / Omega_H and
/// -d / Omega_W (13); each is below 1 while its constraints hold.
struct RowRatios {
  double payload = 0.0, uav = 0.0, separation = 0.0;
  double max() const { return std::max({payload, uav, separation}); }
};
inline RowRatios row_ratios(const MemorySink& s, const std::vector<double>& r, int N) {
  RowRatios out{r[s.col("deL")] / r[s.col("OmegaL")], 0.0, 0.0};
  for (int i = 1; i <= N; ++i)
    out.uav = std::max(out.uav, r[s.col("de" + std::to_string(i))] /
                                    r[s.col("Omega" + std::to_string(i))]);
  for (int i = 1; i <= N; ++i)
    for (int j = i + 1; j <= N; ++j) {
      const std::string p = std::to_string(i) + "_" + std::to_string(j);
      const double d = r[s.col("de" + p)];
      out.separation = std::max(out.separation, std::max(d / r[s.col("OmegaH" + p)],
                                                         -d / r[s.col("OmegaW" + p)]));
    }
  return out;
}

}  // namespace cotrans::testing
