// The wind in the closed loop: without drag it changes nothing (bit for bit), it is logged
// only when configured, with drag it pushes the team downwind, and the same seed gives the
// same run while another seed gives another realisation.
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

/// The short Section V run in a 6 m/s wind along +x with light turbulence and a gust.
Scenario windy(std::uint64_t seed) {
  Scenario s = load_shipped_scenario("test-short.yaml");
  s.environment.wind.enabled = true;
  s.environment.wind.mean = {"6", "0", "0"};
  TurbulenceSpec t;
  t.wind_speed_6m = kWindSpeed6mLight;
  t.altitude = 10.0;
  s.environment.wind.turbulence = t;
  GustSpec g;
  g.time = 0.1;
  g.amplitude = 3.0;
  g.duration = 0.3;
  s.environment.wind.gusts.push_back(g);
  s.disturbance_seed = seed;
  return s;
}

TEST(SimulateWind, WithoutDragTheWindIsLoggedButChangesNothing) {
  // GIVEN the short Section V run in still air, and the same in turbulent wind with no drag
  Scenario calm = load_shipped_scenario("test-short.yaml");
  Scenario wind = windy(1);
  ASSERT_FALSE(finalize_scenario(wind));
  ASSERT_FALSE(wind.model.has_drag());
  MemorySink a, b;
  // WHEN both run
  const Summary sa = simulate(calm, &a, {});
  const Summary sb = simulate(wind, &b, {});
  // THEN the windy run has three more columns, the wind at the payload
  ASSERT_EQ(b.rows().front().size(), a.rows().front().size() + 3);
  EXPECT_FALSE(sa.wind);
  ASSERT_TRUE(sb.wind);
  const int wx = b.col("wind_x");
  EXPECT_EQ(wx, static_cast<int>(a.rows().front().size()));
  // AND every other column is bit for bit the still-air one
  ASSERT_EQ(a.rows().size(), b.rows().size());
  for (std::size_t r = 0; r < a.rows().size(); ++r)
    for (std::size_t c = 0; c < a.rows()[r].size(); ++c)
      ASSERT_EQ(a.rows()[r][c], b.rows()[r][c]) << "row " << r << " column " << c;
  // AND the logged wind is the mean plus turbulence (light: sigma_u ~ 1 m/s) plus the gust
  double mean = 0.0;
  for (const auto& row : b.rows()) mean += row[wx];
  mean /= static_cast<double>(b.rows().size());
  EXPECT_GT(mean, 3.0);
  EXPECT_LT(mean, 10.0);
  EXPECT_NEAR(sb.wind->mean.x(), 6.0, 4.0);
  EXPECT_GT(sb.wind->max_speed, sb.wind->mean_speed);
  EXPECT_EQ(sb.wind->window_clamped, 0);
}

TEST(SimulateWind, WithDragTheWindPushesTheTeamDownwind) {
  // GIVEN the short run in still air and in a 6 m/s wind along +x acting on the payload's drag
  Scenario calm = load_shipped_scenario("test-short.yaml");
  Scenario wind = windy(2);
  wind.environment.wind.turbulence.reset();
  wind.environment.wind.gusts.clear();
  wind.model.payload.drag_area = Vec3(0.4, 0.4, 0.4);
  MemorySink a, b;
  // WHEN both run
  simulate(calm, &a, {});
  const Summary sb = simulate(wind, &b, {});
  ASSERT_FALSE(sb.numerical_failure) << *sb.numerical_failure;
  // THEN the payload ends further downwind than in still air (the controller needs time to
  // reject a ~9 N push)
  const int x = a.col("xL");
  EXPECT_GT(b.rows().back()[x] - a.rows().back()[x], 1e-3);
  // AND the wind column is the mean exactly (no turbulence, no gust)
  for (const auto& row : b.rows()) ASSERT_EQ(row[b.col("wind_x")], 6.0);
}

TEST(SimulateWind, SameSeedSameRunOtherSeedOtherRealisation) {
  // GIVEN the windy short run with drag on payload and vehicles, under seeds 5, 5 and 6
  auto make = [](std::uint64_t seed) {
    Scenario s = windy(seed);
    s.model.payload.drag_area = Vec3(0.4, 0.4, 0.4);
    for (auto& q : s.model.quadrotors) {
      q.drag_area = Vec3(0.03, 0.03, 0.06);
      q.rotor_drag = 0.3;
    }
    return s;
  };
  MemorySink a, b, c;
  simulate(make(5), &a, {});
  simulate(make(5), &b, {});
  simulate(make(6), &c, {});
  // THEN the same seed gives the same rows bit for bit
  ASSERT_EQ(a.rows(), b.rows());
  // AND another seed another wind, and so another flight
  const int wy = a.col("wind_y"), x = a.col("xL");
  double dw = 0.0, dx = 0.0;
  for (std::size_t r = 0; r < a.rows().size() && r < c.rows().size(); ++r) {
    dw = std::max(dw, std::abs(a.rows()[r][wy] - c.rows()[r][wy]));
    dx = std::max(dx, std::abs(a.rows()[r][x] - c.rows()[r][x]));
  }
  EXPECT_GT(dw, 0.1);
  EXPECT_GT(dx, 0.0);
}

TEST(SimulateWind, ContinuousModeHoldsTheWindOverThePeriod) {
  // GIVEN the windy run with payload drag in continuous control mode
  Scenario s = windy(3);
  s.model.payload.drag_area = Vec3(0.4, 0.4, 0.4);
  s.simulation.mode = ControlMode::kContinuous;
  s.duration = 0.2;
  MemorySink sink;
  // WHEN it runs THEN it completes with finite wind columns
  const Summary sum = simulate(s, &sink, {});
  ASSERT_FALSE(sum.numerical_failure) << *sum.numerical_failure;
  EXPECT_TRUE(sum.completed);
  for (const auto& row : sink.rows()) ASSERT_TRUE(std::isfinite(row[sink.col("wind_z")]));
}

TEST(SimulateWind, AVehicleTumblingInAStrongWindEndsInACrossingNotANonFiniteState) {
  // GIVEN scenarios/paper-windy.yaml in an 8.6 m/s mean wind (member 46 of
  //       sweeps/paper-disturbed.yaml: its wind, turbulence and disturbance seed), where
  //       vehicle 4 loses its attitude with its cable slack in the first 3 s
  //       (docs/paper-notes.md, C10, "The gradient under a delay")
  Scenario with_C10 = testing::load_shipped_scenario("paper-windy.yaml");
  with_C10.environment.wind.mean = {"-1.864874332371069", "8.410121053273667", "0"};
  ASSERT_TRUE(with_C10.environment.wind.turbulence.has_value());
  with_C10.environment.wind.turbulence->wind_speed_6m = 0.44739816553598466;
  with_C10.disturbance_seed = 7025376946128050;
  with_C10.duration = 6.0;
  ASSERT_FALSE(finalize_scenario(with_C10));
  // AND the same with C6's gradient law for the inertia estimates in place of C10's
  Scenario with_C6 = with_C10;
  with_C6.controller.corrections.composite_inertia_adaptation = false;
  // WHEN both are flown
  const Summary with = simulate(with_C10, nullptr, {});
  const Summary without = simulate(with_C6, nullptr, {});
  // THEN with C10 the lost flight is reported as a crossing of a funnel, with every state
  //      finite ...
  EXPECT_FALSE(with.numerical_failure.has_value()) << *with.numerical_failure;
  EXPECT_FALSE(with.constraints_held);
  // ... AND C6's gradient carried the estimate, and the attitude loop's gain, until the
  //     state was non-finite (at 2.4 s): C10's law is what keeps it finite
  ASSERT_TRUE(without.numerical_failure.has_value());
  EXPECT_NE(without.numerical_failure->find("non-finite"), std::string::npos)
      << *without.numerical_failure;
}

}  // namespace
}  // namespace cotrans
