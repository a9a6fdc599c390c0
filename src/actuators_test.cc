// Tests of the actuators in the closed loop: the logged applied thrust follows the lag's
// exact solution (time constant), the rate limit, the computation delay, and the unlagged
// limit reproduces the ideal actuators.
#include "cotrans/actuators.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cotrans/simulate.h"
#include "testing/closed_loop.h"

namespace cotrans {
namespace {

using testing::MemorySink;
using testing::load_shipped_scenario;

// Section V (corrected design), 0.5 s, one row per control instant.
Scenario short_run() {
  Scenario s = load_shipped_scenario("paper.yaml");
  s.duration = 0.5;
  s.simulation.output_rate = s.simulation.control_rate;
  return s;
}

TEST(Actuators, AppliedThrustIsTheFirstOrderLagOfTheCommand) {
  // GIVEN a thrust lag of 30 ms on every vehicle
  Scenario s = short_run();
  s.actuators.thrust_time_constant = {0.03};
  ASSERT_FALSE(finalize_scenario(s));
  MemorySink sink;
  // WHEN Section V is flown
  const Summary sum = simulate(s, &sink);
  ASSERT_FALSE(sum.numerical_failure) << *sum.numerical_failure;
  // THEN over each control period the applied thrust moves from its value towards the held
  // command as the lag's exact solution F(t + Tc) = F_c + (F(t) - F_c) exp(-Tc / tau)
  // (RK4 with the plant: to 1e-8 N; the lag itself moves the thrust by up to ~1 N), while unsaturated
  const double Tc = 1.0 / s.simulation.control_rate, decay = std::exp(-Tc / 0.03);
  const auto& rows = sink.rows();
  ASSERT_GT(rows.size(), 400u);
  int checked = 0;
  for (int i = 1; i <= 4; ++i) {
    const int F = sink.col("F" + std::to_string(i)), Fs = sink.col("Fsat" + std::to_string(i));
    for (std::size_t k = 0; k + 1 < rows.size(); ++k) {
      const double Fc = rows[k][F];
      // (the logged thrust is the lag state saturated to [0, F_M]: compare inside)
      if (Fc <= 0.0 || Fc >= 75.0 || rows[k][Fs] <= 0.0 || rows[k][Fs] >= 75.0) continue;
      const double expected = Fc + (rows[k][Fs] - Fc) * decay;
      if (expected <= 0.0 || expected >= 75.0) continue;
      ASSERT_NEAR(rows[k + 1][Fs], expected, 1e-8) << "vehicle " << i << " row " << k;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  // and the lag shows: the applied thrust differs from the command
  double gap = 0.0;
  for (const auto& r : rows) gap = std::max(gap, std::abs(r[sink.col("F1")] - r[sink.col("Fsat1")]));
  EXPECT_GT(gap, 0.1);
}

TEST(Actuators, RateLimitBoundsTheThrustSlope) {
  // GIVEN a fast lag (5 ms) with a rate limit of 80 N/s (the corrected design's commands
  // move at up to ~110 N/s in the first half second of Section V)
  Scenario s = short_run();
  s.actuators.thrust_time_constant = {0.005};
  s.actuators.thrust_rate_limit = {80.0};
  ASSERT_FALSE(finalize_scenario(s));
  MemorySink sink;
  const Summary sum = simulate(s, &sink);
  ASSERT_FALSE(sum.numerical_failure) << *sum.numerical_failure;
  // THEN no applied thrust moves faster than 80 N/s, and the limit is reached
  const double Tc = 1.0 / s.simulation.control_rate;
  double fastest = 0.0;
  for (int i = 1; i <= 4; ++i) {
    const int Fs = sink.col("Fsat" + std::to_string(i));
    for (std::size_t k = 0; k + 1 < sink.rows().size(); ++k)
      fastest = std::max(fastest, std::abs(sink.rows()[k + 1][Fs] - sink.rows()[k][Fs]) / Tc);
  }
  EXPECT_LE(fastest, 80.0 * (1 + 1e-9));
  EXPECT_GT(fastest, 79.5);
}

TEST(Actuators, ComputationDelayAppliesTheCommandLater) {
  // GIVEN a computation delay of 3 control periods and no lag
  Scenario s = short_run();
  s.actuators.computation_delay = 0.003;
  ASSERT_FALSE(finalize_scenario(s));
  MemorySink sink;
  const Summary sum = simulate(s, &sink);
  ASSERT_FALSE(sum.numerical_failure) << *sum.numerical_failure;
  // THEN the applied thrust at instant k is the (saturated) command of instant k - 3
  const auto& r = sink.rows();
  for (std::size_t k = 3; k < r.size(); ++k) {
    const double c = std::clamp(r[k - 3][sink.col("F2")], 0.0, 75.0);
    ASSERT_EQ(r[k][sink.col("Fsat2")], c) << k;
  }
  // and before the first command arrives the first one is applied
  EXPECT_EQ(r[1][sink.col("Fsat2")], std::clamp(r[0][sink.col("F2")], 0.0, 75.0));
}

TEST(Actuators, UnlaggedLimitReproducesIdealActuators) {
  // GIVEN the ideal actuators and a lag of 10 us (a hundredth of the control period)
  Scenario ideal = short_run(), fast = short_run();
  fast.actuators.thrust_time_constant = {1e-5};
  fast.actuators.torque_time_constant = {1e-5};
  fast.integrator.dt = 1e-6;  // resolves the 10 us lag with RK4
  ideal.integrator.dt = 1e-6;
  fast.duration = ideal.duration = 0.05;
  ASSERT_FALSE(finalize_scenario(fast));
  ASSERT_FALSE(finalize_scenario(ideal));
  MemorySink a, b;
  simulate(ideal, &a);
  simulate(fast, &b);
  // THEN the flights agree to the lag's effect (the thrust lags by ~10 us each period)
  ASSERT_EQ(a.rows().size(), b.rows().size());
  double worst = 0.0;
  for (std::size_t k = 0; k < a.rows().size(); ++k)
    for (const char* c : {"xL", "zL", "z1", "phi3"})
      worst = std::max(worst, std::abs(a.rows()[k][a.col(c)] - b.rows()[k][b.col(c)]));
  EXPECT_LT(worst, 5e-5);  // a 30 ms lag moves these by centimetres
}

}  // namespace
}  // namespace cotrans
