// How the closed loop (src/simulate.cc) reports what it cannot run: a scenario built in code
// that preflight() would refuse, and a step-size collapse that is not at a bound.
#include <algorithm>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cotrans/simulate.h"
#include "testing/closed_loop.h"

namespace cotrans {
namespace {

using ::testing::HasSubstr;
using testing::load_shipped_scenario;
using testing::MemorySink;

TEST(SimulateFailures, BadControllerParametersAreRefusedAndDoNotRun) {
  // GIVEN Section V built in code with a negative K_1L (the file loader would refuse it)
  Scenario s = load_shipped_scenario("paper-printed.yaml");
  s.controller.K_1L = -1.0;
  // WHEN checked THEN preflight refuses, naming the parameter
  const auto why = preflight(s);
  ASSERT_TRUE(why);
  EXPECT_THAT(*why, HasSubstr("K_1L must be finite and > 0"));
  // AND WHEN run anyway THEN it does not run: a numerical failure at t = 0 with the same
  // message, no step taken, nothing sent to the sink
  MemorySink sink;
  const Summary sum = simulate(s, &sink, {});
  ASSERT_TRUE(sum.numerical_failure);
  EXPECT_THAT(*sum.numerical_failure, HasSubstr("cannot start"));
  EXPECT_THAT(*sum.numerical_failure, HasSubstr(*why));
  EXPECT_TRUE(sum.refused);
  EXPECT_EQ(sum.numerical_failure_time, 0.0);
  EXPECT_EQ(sum.control_steps, 0);
  EXPECT_EQ(sum.integration_steps, 0);
  EXPECT_FALSE(sum.completed);
  EXPECT_TRUE(sink.rows().empty());
}

TEST(SimulateFailures, UnsizedPerVehicleGainsAreRefused) {
  // GIVEN a scenario whose controller is a default-constructed ControllerParams (no gain
  // set, every per-vehicle vector empty: a code-built scenario that skipped default_params)
  Scenario s = load_shipped_scenario("paper-printed.yaml");
  s.controller = ControllerParams{};
  // WHEN checked and run THEN both name the first unsized vector, and nothing runs
  const auto why = preflight(s);
  ASSERT_TRUE(why);
  EXPECT_THAT(*why, HasSubstr("K_1L is not set"));
  const Summary sum = simulate(s, nullptr, {});
  ASSERT_TRUE(sum.numerical_failure);
  EXPECT_THAT(*sum.numerical_failure, HasSubstr(*why));
  EXPECT_EQ(sum.control_steps, 0);
}

TEST(SimulateFailures, RankDeficientAllocationDoesNotRun) {
  // GIVEN attachment points on one line (rank P < 6, Assumption 4), built in code
  Scenario s = load_shipped_scenario("paper-printed.yaml");
  for (int i = 0; i < s.model.num_uavs(); ++i)
    s.model.quadrotors[i].attachment = Vec3(0.1 * i, 0.0, 0.0);
  // WHEN run without preflight THEN it does not start, naming Assumption 4
  const Summary sum = simulate(s, nullptr, {});
  ASSERT_TRUE(sum.numerical_failure);
  EXPECT_THAT(*sum.numerical_failure, HasSubstr("Assumption 4"));
  EXPECT_EQ(sum.integration_steps, 0);
}

TEST(SimulateFailures, StepCollapseAwayFromTheBoundsStaysANumericalFailure) {
  // GIVEN Section V continuous with dopri5 whose smallest allowed step (1e-4 s) is far above
  // what its tolerance (rtol 1e-13) needs where the printed law is discontinuous (UAV 2's
  // desired pitch (87) jumps by pi at t = 0.1485 s), far from every bound
  Scenario s = load_shipped_scenario("paper-printed.yaml");
  s.simulation.mode = ControlMode::kContinuous;
  s.integrator.kind = IntegratorKind::kDopri5;
  s.integrator.rtol = 1e-13;
  s.integrator.atol = 1e-15;
  s.integrator.min_dt = 1e-4;
  ASSERT_FALSE(preflight(s));
  // WHEN it runs
  const Summary sum = simulate(s, nullptr, {});
  // THEN the collapse is a numerical failure (not a crossing: no bound is near), well before
  // RK4's crossing at 0.756 s (measured at 0.148513 s), with every constraint held
  ASSERT_TRUE(sum.numerical_failure);
  EXPECT_THAT(*sum.numerical_failure, HasSubstr("below min_dt"));
  EXPECT_FALSE(sum.first_violation);
  EXPECT_TRUE(sum.constraints_held);
  EXPECT_LT(std::max({sum.payload.worst_ratio, sum.uav.worst_ratio, sum.separation.worst_ratio}),
            1.0 - 1e-6);
  EXPECT_LT(sum.numerical_failure_time, 0.75);
  RecordProperty("failure_time", std::to_string(sum.numerical_failure_time));
}

}  // namespace
}  // namespace cotrans
