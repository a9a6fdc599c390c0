// Closed-loop checks of the continuous control mode (simulation.mode: continuous): the
// controller inside every derivative evaluation, the estimates integrated with the plant.
// Cross-checks against the zero-order-hold loop: the same verdict at 1 kHz, and ZOH
// converging to continuous as the control rate grows.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cotrans/simulate.h"
#include "testing/closed_loop.h"

namespace cotrans {
namespace {

using testing::MemorySink;

Scenario load_paper_printed() { return testing::load_shipped_scenario("paper-printed.yaml"); }

Scenario with_mode(Scenario s, ControlMode mode, double control_rate, double dt) {
  s.simulation.mode = mode;
  s.simulation.control_rate = control_rate;
  s.integrator.dt = dt;
  return s;
}

/// Largest position difference [m] of payload and UAVs between two runs' rows with
/// t <= t_max (rows are at the same output times).
double position_gap(const MemorySink& a, const MemorySink& b, int N, double t_max) {
  std::vector<int> cols;
  for (const char* s : {"xL", "yL", "zL"}) cols.push_back(a.col(s));
  for (int i = 1; i <= N; ++i)
    for (const char* s : {"x", "y", "z"}) cols.push_back(a.col(s + std::to_string(i)));
  double gap = 0.0;
  const std::size_t n = std::min(a.rows().size(), b.rows().size());
  for (std::size_t k = 0; k < n; ++k) {
    if (a.rows()[k][0] > t_max) break;
    EXPECT_EQ(a.rows()[k][0], b.rows()[k][0]);
    for (int c : cols) gap = std::max(gap, std::abs(a.rows()[k][c] - b.rows()[k][c]));
  }
  return gap;
}

/// The largest constraint ratio of one logged row over all families (>= 1: crossed).
double max_row_ratio(const MemorySink& s, const std::vector<double>& r, int N) {
  return testing::row_ratios(s, r, N).max();
}

TEST(SimulateContinuous, PrintedVerdictMatchesZohAtOneKilohertz) {
  // GIVEN Section V with the printed law, flown with the controller inside every RK4 stage
  // (continuous, dt = 1 ms) and sampled at 1 kHz with zero-order hold (dt = 1 ms)
  const Scenario base = load_paper_printed();
  const Scenario c = with_mode(base, ControlMode::kContinuous, 1000.0, 1e-3);
  const Scenario z = with_mode(base, ControlMode::kZoh, 1000.0, 1e-3);
  ASSERT_FALSE(preflight(c));
  MemorySink sink;
  // WHEN both run
  const Summary sc = simulate(c, &sink, {});
  const Summary sz = simulate(z, nullptr, {});
  ASSERT_FALSE(sc.numerical_failure) << *sc.numerical_failure;
  ASSERT_FALSE(sz.numerical_failure) << *sz.numerical_failure;
  // THEN both give the same verdict: the same family and vehicle crossed first (UAV 3's
  // tracking constraint (12)), within 2 % of the same time (measured: 0.755773 s continuous,
  // 0.755673 s ZOH, 0.013 %)
  ASSERT_EQ(sc.constraints_held, sz.constraints_held);
  ASSERT_TRUE(sc.first_violation);
  ASSERT_TRUE(sz.first_violation);
  EXPECT_EQ(sc.first_violation->family, sz.first_violation->family);
  EXPECT_EQ(sc.first_violation->indices, sz.first_violation->indices);
  const double dt_rel =
      std::abs(sc.first_violation->time - sz.first_violation->time) / sz.first_violation->time;
  EXPECT_LT(dt_rel, 0.02);
  RecordProperty("first_violation_continuous", std::to_string(sc.first_violation->time));
  RecordProperty("first_violation_zoh_1kHz", std::to_string(sz.first_violation->time));
  // AND the controller ran at every stage: 3 new stages per RK4 step plus the end-of-step
  // evaluation (measured 3023 for 756 steps; the stages beyond the bound hold the last
  // input and do not count), against one evaluation per period in ZOH
  EXPECT_GT(sc.control_steps, 3 * sc.integration_steps);
  EXPECT_EQ(sz.control_steps, sz.integration_steps);
  // AND the verdict agrees with the logged rows: every row before the crossing is inside the
  // bounds, the last one (the end of the crossing step) is outside, and the estimates moved
  const int N = c.model.num_uavs();
  ASSERT_GT(sink.rows().size(), 10u);
  for (std::size_t k = 0; k + 1 < sink.rows().size(); ++k)
    EXPECT_LT(max_row_ratio(sink, sink.rows()[k], N), 1.0) << "t = " << sink.rows()[k][0];
  EXPECT_GE(max_row_ratio(sink, sink.rows().back(), N), 1.0);
  const int rho = sink.col("rho_hat_m3");
  EXPECT_NE(sink.rows().front()[rho], sink.rows()[sink.rows().size() - 2][rho]);
  EXPECT_NEAR(sink.rows()[1][0] - sink.rows()[0][0], 1.0 / c.simulation.output_rate, 1e-12);
}

TEST(SimulateContinuous, ZohConvergesToContinuousAsTheControlRateGrows) {
  // GIVEN Section V with the printed law, RK4 at dt = 0.25 ms throughout, flown continuous
  // and with ZOH at 1 kHz and 4 kHz
  const Scenario base = load_paper_printed();
  const int N = base.model.num_uavs();
  MemorySink sc, s1, s4;
  // WHEN the three run
  const Summary c = simulate(with_mode(base, ControlMode::kContinuous, 1000.0, 2.5e-4), &sc, {});
  const Summary z1 = simulate(with_mode(base, ControlMode::kZoh, 1000.0, 2.5e-4), &s1, {});
  const Summary z4 = simulate(with_mode(base, ControlMode::kZoh, 4000.0, 2.5e-4), &s4, {});
  ASSERT_TRUE(c.first_violation && z1.first_violation && z4.first_violation);
  // THEN the 4 kHz hold is closer to continuous than the 1 kHz hold, in the time of the first
  // violation (measured: 1.4e-5 s against 6.6e-5 s) and in the trajectory up to 0.75 s
  // (measured: 4.5e-3 m against 1.2e-2 m)
  const double tc = c.first_violation->time;
  const double e1 = std::abs(z1.first_violation->time - tc);
  const double e4 = std::abs(z4.first_violation->time - tc);
  EXPECT_LT(e4, e1);
  const double g1 = position_gap(s1, sc, N, 0.75), g4 = position_gap(s4, sc, N, 0.75);
  EXPECT_LT(g4, g1);
  // AND while the printed law is smooth (before UAV 2's desired pitch (87) jumps by pi at
  // t = 0.148 s, where u_i3 changes sign), the gap shrinks as the hold period: first order,
  // a factor of about 4 for a 4 times faster hold (measured 3.8e-6 m -> 9.5e-7 m; at least 3)
  const double h1 = position_gap(s1, sc, N, 0.1), h4 = position_gap(s4, sc, N, 0.1);
  EXPECT_GT(h1 / h4, 3.0) << h1 << " -> " << h4;
  RecordProperty("violation_time_gap_1kHz_4kHz", std::to_string(e1) + " " + std::to_string(e4));
  RecordProperty("position_gap_1kHz_4kHz", std::to_string(g1) + " " + std::to_string(g4));
  RecordProperty("position_gap_t0.1_1kHz_4kHz", std::to_string(h1) + " " + std::to_string(h4));
}

TEST(SimulateContinuous, Dopri5StepCollapseAtTheBarrierIsTheCrossing) {
  // GIVEN Section V continuous, once with dopri5 (rtol 1e-8) and once with RK4 at 0.25 ms
  const Scenario base = load_paper_printed();
  Scenario d = with_mode(base, ControlMode::kContinuous, 1000.0, 1e-3);
  d.integrator.kind = IntegratorKind::kDopri5;
  const Scenario r = with_mode(base, ControlMode::kContinuous, 1000.0, 2.5e-4);
  // WHEN both run
  MemorySink sink;
  const Summary sd = simulate(d, &sink, {});
  const Summary sr = simulate(r, nullptr, {});
  // THEN dopri5's step shrinks to nothing at UAV 3's bound, where the barrier of (15) and so
  // the law grow without limit, and that is reported as the crossing of (12) by UAV 3 (not a
  // numerical failure), at the last accepted state, within 1e-6 of the bound, at the time
  // RK4 crosses it (measured 0.7557433 s, d/Omega = 1 - 2.2e-10, and 0.7557394 s)
  EXPECT_FALSE(sd.numerical_failure) << *sd.numerical_failure;
  ASSERT_TRUE(sd.first_violation);
  EXPECT_FALSE(sd.constraints_held);
  EXPECT_EQ(sd.first_violation->family, ConstraintFamily::kUav);
  EXPECT_EQ(sd.first_violation->indices, std::vector<int>{3});
  EXPECT_TRUE(sd.first_violation->step_collapse);
  EXPECT_GE(sd.first_violation->ratio, 1.0 - 1e-6);
  EXPECT_FALSE(sd.uav.held);
  EXPECT_NEAR(sd.first_violation->time, sd.simulated_time, 1e-12);
  ASSERT_TRUE(sr.first_violation);
  EXPECT_FALSE(sr.first_violation->step_collapse);
  EXPECT_EQ(sr.first_violation->family, ConstraintFamily::kUav);
  EXPECT_EQ(sr.first_violation->indices, std::vector<int>{3});
  EXPECT_NEAR(sd.first_violation->time, sr.first_violation->time, 1e-4);
  // AND the trajectory ends with a row at that last accepted state
  ASSERT_FALSE(sink.rows().empty());
  EXPECT_NEAR(sink.rows().back()[0], sd.simulated_time, 1e-12);
  EXPECT_GE(testing::row_ratios(sink, sink.rows().back(), base.model.num_uavs()).uav,
            1.0 - 1e-6);
}

}  // namespace
}  // namespace cotrans
