// Closed-loop checks of the simulation layer: the verdict is honest (it agrees with the
// logged signals), it does not hinge on numerics, and bad starts are refused.
#include "cotrans/simulate.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "testing/closed_loop.h"

namespace cotrans {
namespace {

using testing::MemorySink;
using testing::RowRatios;
using testing::load_shipped_scenario;
using testing::row_ratios;

TEST(Simulate, PrintedVerdictAgreesWithTheLoggedSignals) {
  // GIVEN Section V flown by the printed law
  Scenario s = load_shipped_scenario("paper-printed.yaml");
  ASSERT_FALSE(preflight(s));
  MemorySink sink;
  // WHEN it runs
  const Summary sum = simulate(s, &sink, {});
  ASSERT_FALSE(sum.numerical_failure) << *sum.numerical_failure;
  ASSERT_GT(sink.rows().size(), 2u);
  const int N = s.model.num_uavs();
  // THEN every logged sample before the first violation is inside every bound, the summary's
  // worst ratios (taken at every integration step) are at least those of the samples, and a
  // reported crossing is visible in the last logged row.
  const double t_stop = sum.first_violation ? sum.first_violation->time : 1e300;
  RowRatios worst{0, 0, 0};
  for (const auto& r : sink.rows()) {
    const RowRatios q = row_ratios(sink, r, N);
    worst = {std::max(worst.payload, q.payload), std::max(worst.uav, q.uav),
             std::max(worst.separation, q.separation)};
    if (r[0] < t_stop) {
      EXPECT_LT(q.payload, 1.0) << "t = " << r[0];
      EXPECT_LT(q.uav, 1.0) << "t = " << r[0];
      EXPECT_LT(q.separation, 1.0) << "t = " << r[0];
    }
  }
  EXPECT_GE(sum.payload.worst_ratio, worst.payload - 1e-12);
  EXPECT_GE(sum.uav.worst_ratio, worst.uav - 1e-12);
  EXPECT_GE(sum.separation.worst_ratio, worst.separation - 1e-12);
  EXPECT_EQ(sum.constraints_held, !sum.first_violation.has_value());
  EXPECT_EQ(sum.constraints_held, sum.payload.held && sum.uav.held && sum.separation.held);
  if (sum.first_violation) {
    EXPECT_GE(row_ratios(sink, sink.rows().back(), N).max(), 1.0);
    EXPECT_LE(sum.first_violation->time, sum.simulated_time + 1e-12);
    EXPECT_FALSE(sum.completed);
  } else {
    EXPECT_TRUE(sum.completed);
    EXPECT_NEAR(sum.simulated_time, s.duration, 1e-9);
  }
}

TEST(Simulate, PrintedVerdictDoesNotHingeOnNumerics) {
  // GIVEN Section V with the printed law at 1 kHz / RK4 1 ms, and at 2 kHz / 0.5 ms
  Scenario a = load_shipped_scenario("paper-printed.yaml");
  Scenario b = a;
  b.simulation.control_rate = 2 * a.simulation.control_rate;
  b.simulation.output_rate = a.simulation.output_rate;
  b.integrator.dt = a.integrator.dt / 2;
  // WHEN both run
  const Summary sa = simulate(a, nullptr, {});
  const Summary sb = simulate(b, nullptr, {});
  // THEN the verdict is the same, a first violation moves by < 1 % and every worst ratio by
  // < 0.01.
  ASSERT_EQ(sa.constraints_held, sb.constraints_held);
  if (sa.first_violation) {
    ASSERT_TRUE(sb.first_violation);
    EXPECT_EQ(sa.first_violation->family, sb.first_violation->family);
    EXPECT_LT(std::abs(sa.first_violation->time - sb.first_violation->time),
              0.01 * sa.first_violation->time);
  }
  // Worst ratios are compared up to the common end time of the two runs.
  EXPECT_LT(std::abs(std::min(sa.payload.worst_ratio, 1.0) - std::min(sb.payload.worst_ratio, 1.0)), 0.01);
  EXPECT_LT(std::abs(std::min(sa.uav.worst_ratio, 1.0) - std::min(sb.uav.worst_ratio, 1.0)), 0.01);
  EXPECT_LT(std::abs(std::min(sa.separation.worst_ratio, 1.0) -
                     std::min(sb.separation.worst_ratio, 1.0)), 0.01);
}

TEST(Simulate, FunnelClosingTooFastIsReportedWithItsTime) {
  // GIVEN a payload funnel that shrinks to 1 mm within about 0.1 s
  Scenario s = load_shipped_scenario("paper-printed.yaml");
  s.constraints.payload = BoundSpec{7.8, 0.001, 30.0};
  ASSERT_FALSE(preflight(s));
  // WHEN it runs THEN the crossing is reported, with a time inside the run, as the payload's
  const Summary sum = simulate(s, nullptr, {});
  ASSERT_TRUE(sum.first_violation);
  EXPECT_FALSE(sum.constraints_held);
  EXPECT_EQ(sum.first_violation->family, ConstraintFamily::kPayload);
  EXPECT_GT(sum.first_violation->time, 0.0);
  EXPECT_LT(sum.first_violation->time, 0.5);
  EXPECT_GE(sum.payload.worst_ratio, 1.0);
}

TEST(Simulate, PreflightRefusesCollinearAttachments) {
  // GIVEN attachment points on one line (rank P < 6, Assumption 4)
  Scenario s = load_shipped_scenario("paper-printed.yaml");
  for (int i = 0; i < s.model.num_uavs(); ++i)
    s.model.quadrotors[i].attachment = Vec3(0.1 * i, 0.0, 0.0);
  // WHEN checked THEN refused, naming Assumption 4
  const auto why = preflight(s);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("Assumption 4"), std::string::npos) << *why;
}

TEST(Simulate, PreflightRefusesAStartOutsideAConstraint) {
  // GIVEN a payload funnel narrower than the initial error (6.1 m)
  Scenario s = load_shipped_scenario("paper-printed.yaml");
  s.constraints.payload.start = 1.0;
  // WHEN checked THEN refused, naming (11)
  const auto why = preflight(s);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("(11)"), std::string::npos) << *why;
}

TEST(Simulate, PreflightRefusesAnAttitudeOutsideAssumption5) {
  // GIVEN a UAV pitched beyond pi/2 (built in code: the file loader refuses it itself)
  Scenario s = load_shipped_scenario("paper-printed.yaml");
  s.initial.uav_euler[1] = Vec3(0.0, 1.7, 0.0);
  // WHEN checked THEN refused, naming Assumption 5
  const auto why = preflight(s);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("Assumption 5"), std::string::npos) << *why;
}

}  // namespace
}  // namespace cotrans
