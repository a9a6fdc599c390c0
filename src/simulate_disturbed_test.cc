// Closed-loop tests of the disturbed world: model mismatch (controller.known), sensing in
// the loop (true and measured columns, transparency when ideal, reproducibility from the
// seed), and failures (a broken cable, a thrust loss).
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

// Mean of column c over the rows with t >= t0.
double tail_mean(const MemorySink& s, const std::string& c, double t0) {
  double sum = 0.0;
  int n = 0;
  for (const auto& r : s.rows())
    if (r[0] >= t0) { sum += r[s.col(c)]; ++n; }
  return sum / n;
}

TEST(Mismatch, WrongPayloadMassGivesAnOffsetOfTheExpectedSign) {
  // GIVEN the hover team, its controller told the true payload mass (2 kg), 25% less, or
  // 25% more
  auto offset = [](std::optional<double> told) {
    Scenario s = load_shipped_scenario("example-hover.yaml");
    s.duration = 4.0;
    s.known.payload_mass = told;
    EXPECT_FALSE(finalize_scenario(s));
    MemorySink sink;
    const Summary sum = simulate(s, &sink);
    EXPECT_FALSE(sum.numerical_failure);
    // the payload's vertical error z_L - z_dL over the last second (z points down)
    return tail_mean(sink, "zL", 3.0) - tail_mean(sink, "zdL", 3.0);
  };
  // WHEN each flies
  const double truthful = offset(std::nullopt), light = offset(1.5), heavy = offset(2.5);
  // THEN a controller that believes the payload lighter supports it too little: it hangs
  // lower (larger z); believed heavier, it is lifted (smaller z); the truthful one in between
  EXPECT_GT(light, truthful);
  EXPECT_LT(heavy, truthful);
  EXPECT_GT(light - heavy, 1e-3);
}

TEST(Mismatch, DefaultKnownModelIsThePlantsOwn) {
  const Scenario s = load_shipped_scenario("paper.yaml");
  const ControllerModel a = known_parameters(s.model), b = known_parameters(s.model, s.known);
  EXPECT_EQ(a.m_L, b.m_L);
  EXPECT_EQ(a.m_i, b.m_i);
  EXPECT_EQ(a.l_i, b.l_i);
  EXPECT_EQ(a.F_Mi, b.F_Mi);
  EXPECT_EQ(a.r_i, b.r_i);
}

// Section V (printed law), 0.5 s, at 100 rows/s.
Scenario short_run() { return load_shipped_scenario("test-short.yaml"); }

TEST(SensingInTheLoop, IdealSensorIsTransparentAndLogsMeasuredColumns) {
  // GIVEN the same flight with no sensing, and with a sensor that samples every control
  // instant without delay or noise (sensing on, nothing to add)
  Scenario plain = short_run(), ideal = short_run();
  ideal.sensing.rate = ideal.simulation.control_rate;
  ASSERT_TRUE(ideal.sensing.enabled());
  MemorySink a, b;
  simulate(plain, &a);
  simulate(ideal, &b);
  // THEN the true columns are bit-identical, and the measured ones are appended, equal to
  // the true state
  ASSERT_EQ(a.rows().size(), b.rows().size());
  const std::vector<std::string> meas = measured_columns(4);
  ASSERT_EQ(b.rows()[0].size(), a.rows()[0].size() + meas.size());
  for (std::size_t k = 0; k < a.rows().size(); ++k) {
    for (std::size_t c = 0; c < a.rows()[k].size(); ++c) ASSERT_EQ(a.rows()[k][c], b.rows()[k][c]);
    for (const char* q : {"xL", "thetaL", "vzL", "wyL", "x3", "psi2", "vy4", "wz1"})
      ASSERT_EQ(b.rows()[k][b.col(std::string(q) + "_meas")], b.rows()[k][b.col(q)]) << q;
  }
}

TEST(SensingInTheLoop, SameSeedSameFlightOtherSeedAnother) {
  // GIVEN noisy, delayed sensing
  auto fly = [](std::uint64_t seed) {
    Scenario s = short_run();
    s.sensing.payload.position.sigma = 0.02;
    s.sensing.vehicles.velocity.sigma = 0.05;
    s.sensing.delay = 0.0105;
    s.disturbance_seed = seed;
    MemorySink sink;
    simulate(s, &sink);
    return sink.rows();
  };
  // WHEN flown twice with one seed and once with another
  const auto a = fly(42), b = fly(42), c = fly(43);
  // THEN the first two are identical to the bit, the third differs
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(SensingInTheLoop, ConstraintsAreJudgedOnTheTrueState) {
  // GIVEN a large position bias on the payload measurement (the controller steers the true
  // payload 0.5 m away from the reference)
  Scenario s = load_shipped_scenario("example-hover.yaml");
  s.duration = 3.0;
  s.sensing.payload.position.bias = Vec3(0.5, 0.0, 0.0);
  MemorySink sink;
  const Summary sum = simulate(s, &sink);
  ASSERT_FALSE(sum.numerical_failure);
  // THEN the logged deL (true) and the summary's payload ratio follow the true offset
  const auto& last = sink.rows().back();
  EXPECT_NEAR(last[sink.col("xL_meas")] - last[sink.col("xL")], 0.5, 1e-12);
  EXPECT_GT(last[sink.col("deL")], 0.2);
  EXPECT_GE(sum.payload.worst_ratio, last[sink.col("deL")] / last[sink.col("OmegaL")]);
}

TEST(Events, BrokenCableStaysSlackAndIsRecorded) {
  // GIVEN the hover team whose cable 2 breaks at t = 1 s
  Scenario s = load_shipped_scenario("example-hover.yaml");
  s.duration = 2.0;
  s.events = {Event{Event::Kind::kCableBreak, 1.0, 1, 0.0}};
  ASSERT_FALSE(finalize_scenario(s));
  MemorySink sink;
  // WHEN it flies
  const Summary sum = simulate(s, &sink);
  ASSERT_FALSE(sum.numerical_failure) << *sum.numerical_failure;
  // THEN the summary records the break at the control instant t = 1 s
  ASSERT_EQ(sum.events.size(), 1u);
  EXPECT_EQ(sum.events[0].applied_time, 1.0);
  EXPECT_EQ(sum.events[0].event.kind, Event::Kind::kCableBreak);
  // and from then on cable 2 carries nothing and counts as slack, the others carry the load
  for (const auto& r : sink.rows()) {
    if (r[0] < 1.0) {
      EXPECT_GT(r[sink.col("T2")], 0.0);
      continue;
    }
    ASSERT_EQ(r[sink.col("T2")], 0.0) << r[0];
    ASSERT_GE(r[sink.col("slack_count")], 1.0) << r[0];
  }
  // and the freed vehicle's own bound (12) is no longer judged: the UAV family's worst
  // after the break is never vehicle 2
  if (sum.uav.worst_time > 1.0) {
    EXPECT_NE(sum.uav.worst_indices, std::vector<int>{2});
  }
}

TEST(Events, ThrustLossCapsTheAppliedThrust) {
  // GIVEN vehicle 1 losing 60% of its 40 N thrust limit at t = 0.5 s
  Scenario s = load_shipped_scenario("example-hover.yaml");
  s.duration = 1.5;
  s.events = {Event{Event::Kind::kThrustLoss, 0.5, 0, 0.6}};
  ASSERT_FALSE(finalize_scenario(s));
  MemorySink sink;
  const Summary sum = simulate(s, &sink);
  ASSERT_EQ(sum.events.size(), 1u);
  // THEN after it the applied thrust never exceeds 16 N
  for (const auto& r : sink.rows())
    if (r[0] >= 0.5) {
      ASSERT_LE(r[sink.col("Fsat1")], 16.0 + 1e-12) << r[0];
    }
}

}  // namespace
}  // namespace cotrans
