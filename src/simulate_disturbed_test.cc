// Closed-loop tests of the disturbed world: model mismatch (controller.known), sensing in
// the loop (true and measured columns, transparency when ideal, reproducibility from the
// seed, the summary's true-state errors beside the measured ones, C13's projections counted),
// failures (a broken cable, a thrust loss), and every disturbance at once (finite,
// deterministic, no allocation per control period, the wind reaching a plant behind
// actuators).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "cotrans/simulate.h"
#include "testing/alloc_guard.h"  // this executable's only inclusion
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
  // THEN the logged deL is the true payload's distance from its reference, not the measured
  //      one (0.5 m apart along x) -- checked at the row where the two distances differ
  //      most -- and the summary's payload ratio follows the true deL
  auto error_of = [&](const std::vector<double>& row, const char* x, const char* y,
                      const char* z) {
    return Vec3(row[sink.col(x)] - row[sink.col("xdL")], row[sink.col(y)] - row[sink.col("ydL")],
                row[sink.col(z)] - row[sink.col("zdL")]).norm();
  };
  const auto& last = sink.rows().back();
  EXPECT_NEAR(last[sink.col("xL_meas")] - last[sink.col("xL")], 0.5, 1e-12);
  double widest = 0.0;
  for (const auto& row : sink.rows()) {
    const double true_d = error_of(row, "xL", "yL", "zL");
    const double measured_d = error_of(row, "xL_meas", "yL_meas", "zL_meas");
    EXPECT_NEAR(row[sink.col("deL")], true_d, 1e-12);
    widest = std::max(widest, std::abs(measured_d - true_d));
  }
  EXPECT_GT(widest, 0.1);  // the two distances do differ, so the check above can tell them apart
  EXPECT_GT(error_of(last, "xL", "yL", "zL"), 0.1);  // the bias did steer the true payload away
  EXPECT_GE(sum.payload.worst_ratio, last[sink.col("deL")] / last[sink.col("OmegaL")]);
}

void expect_same_tail(const TailStats& a, const TailStats& b, const char* what) {
  EXPECT_NEAR(a.final_value, b.final_value, 1e-12) << what;
  EXPECT_NEAR(a.max, b.max, 1e-12) << what;
  ASSERT_EQ(a.last_10s_max.has_value(), b.last_10s_max.has_value()) << what;
  if (a.last_10s_max) {
    EXPECT_NEAR(*a.last_10s_max, *b.last_10s_max, 1e-12) << what;
  }
}

TEST(TrueStateErrors, WithoutSensingTheyAreTheMeasuredOnes) {
  // GIVEN flights without a sensing block: the printed law (ZOH and continuous) and the
  // corrected one, whose formation leans (C14: the reference is re-sampled at every control
  // instant), over more than 10 s so that the tail is a part of the flight
  Scenario printed = short_run();
  Scenario continuous = printed;
  continuous.simulation.mode = ControlMode::kContinuous;
  Scenario corrected = load_shipped_scenario("paper.yaml");
  corrected.duration = 12.0;
  for (const Scenario* s : {&printed, &continuous, &corrected}) {
    SCOPED_TRACE(s == &printed ? "printed" : s == &continuous ? "continuous" : "corrected");
    ASSERT_FALSE(s->sensing.enabled());
    // WHEN simulated
    const Summary sum = simulate(*s, nullptr);
    ASSERT_FALSE(sum.numerical_failure) << *sum.numerical_failure;
    ASSERT_TRUE(sum.completed);
    // THEN the true-state tracking errors equal the controller's to 1e-12
    expect_same_tail(sum.true_d_eL, sum.d_eL, "d_eL");
    expect_same_tail(sum.true_d_ei, sum.d_ei, "d_ei");
    expect_same_tail(sum.true_d_eij_abs, sum.d_eij_abs, "d_eij_abs");
    EXPECT_GT(sum.true_d_eL.max, 0.0);
    EXPECT_GT(sum.true_d_eij_abs.max, 0.0);
  }
}

TEST(TrueStateErrors, WithSensingNoiseTheyAreTheTrueStatesNotTheMeasured) {
  // GIVEN the hover team with noisy position sensing, a row at every control instant
  Scenario s = load_shipped_scenario("example-hover.yaml");
  s.duration = 12.0;
  s.sensing.payload.position.sigma = 0.02;
  s.sensing.vehicles.position.sigma = 0.02;
  s.simulation.output_rate = s.simulation.control_rate;
  // WHEN simulated
  MemorySink sink;
  const Summary sum = simulate(s, &sink);
  ASSERT_FALSE(sum.numerical_failure) << *sum.numerical_failure;
  ASSERT_TRUE(sum.completed && sum.constraints_held);
  // THEN the true-state statistics are those of the true-state constraint columns the run is
  // judged on (deL, dei, dei_j: the plant state against the reference), over every control
  // instant and over the last 10 s
  const int N = 4;
  TailStats L, ui, pair;
  const double tail_start = s.duration - 10.0;
  for (const auto& r : sink.rows()) {
    double d_i = 0.0, d_ij = 0.0;
    for (int i = 1; i <= N; ++i) {
      d_i = std::max(d_i, r[sink.col("de" + std::to_string(i))]);
      for (int j = i + 1; j <= N; ++j)
        d_ij = std::max(d_ij, std::abs(r[sink.col(fmt::format("de{}_{}", i, j))]));
    }
    const double v[3] = {r[sink.col("deL")], d_i, d_ij};
    TailStats* t[3] = {&L, &ui, &pair};
    for (int k = 0; k < 3; ++k) {
      t[k]->final_value = v[k];
      t[k]->max = std::max(t[k]->max, v[k]);
      if (r[0] >= tail_start) t[k]->last_10s_max = std::max(t[k]->last_10s_max.value_or(0.0), v[k]);
    }
    // (and the monitor, which judged each of these states, saw at least these ratios)
    EXPECT_LE(r[sink.col("deL")] / r[sink.col("OmegaL")], sum.payload.worst_ratio + 1e-12);
  }
  ASSERT_EQ(sink.rows().size(), static_cast<std::size_t>(std::lround(s.duration * s.simulation.control_rate)) + 1);
  expect_same_tail(sum.true_d_eL, L, "d_eL");
  expect_same_tail(sum.true_d_ei, ui, "d_ei");
  expect_same_tail(sum.true_d_eij_abs, pair, "d_eij_abs");
  // AND the measured ones, noisy, are not these (2 cm of noise on every position)
  ASSERT_TRUE(sum.d_eL.last_10s_max && sum.true_d_eL.last_10s_max);
  EXPECT_GT(std::abs(*sum.d_eL.last_10s_max - *sum.true_d_eL.last_10s_max), 1e-3);
  EXPECT_GT(std::abs(*sum.d_ei.last_10s_max - *sum.true_d_ei.last_10s_max), 1e-3);
  EXPECT_GT(std::abs(*sum.d_eij_abs.last_10s_max - *sum.true_d_eij_abs.last_10s_max), 1e-3);
}

TEST(BarrierClipped, CountedWhenAMeasuredErrorReachesAFunnelsInnerEdge) {
  // GIVEN the hover team (corrected law, C13 on) in a tight payload funnel (0.3 m narrowing
  // to 0.15 m), without sensing errors and with 6 cm of noise on the payload position
  Scenario clean = load_shipped_scenario("example-hover.yaml");
  clean.duration = 2.0;
  clean.constraints.payload = {0.3, 0.15, 2.0};
  Scenario noisy = clean;
  noisy.sensing.payload.position.sigma = 0.06;
  // WHEN both fly
  const Summary a = simulate(clean, nullptr), b = simulate(noisy, nullptr);
  ASSERT_FALSE(a.numerical_failure) << *a.numerical_failure;
  ASSERT_FALSE(b.numerical_failure) << *b.numerical_failure;
  // THEN the clean flight never projected, and the noisy one did: at some control samples,
  // at least one projection each, the first at a sample inside the flight
  EXPECT_EQ(a.barrier_clipped_samples, 0);
  EXPECT_EQ(a.barrier_clipped_projections, 0);
  EXPECT_FALSE(a.barrier_clipped_first_time);
  EXPECT_GT(b.barrier_clipped_samples, 0);
  EXPECT_LE(b.barrier_clipped_samples, b.control_steps);
  EXPECT_GE(b.barrier_clipped_projections, b.barrier_clipped_samples);
  ASSERT_TRUE(b.barrier_clipped_first_time);
  EXPECT_GE(*b.barrier_clipped_first_time, 0.0);
  EXPECT_LE(*b.barrier_clipped_first_time, b.simulated_time);
  // AND the measured payload error did reach the inner edge, (1 - margin) of the funnel
  EXPECT_GE(b.d_eL.max, 0.95 * clean.constraints.payload.end);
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

// scenarios/test-disturbed.yaml: wind (mean, turbulence, gust), drag, sensing (noise, bias,
// bias walk, delay, hold), actuators (lag, rate limit, computation delay), controller.known,
// a thrust loss and a cable break, all at once, 3 s.
Scenario everything() {
  Scenario s = load_shipped_scenario("test-disturbed.yaml");
  EXPECT_TRUE(s.environment.wind.enabled && s.sensing.enabled() && s.actuators.lagged() &&
              s.actuators.computation_delay > 0.0 && !s.known.empty() && s.events.size() == 2);
  return s;
}

TEST(EveryDisturbance, FliesFiniteAndTheSameForASeed) {
  // GIVEN every disturbance on at once
  const Scenario s = everything();
  // WHEN flown twice
  MemorySink a, b;
  const Summary sa = simulate(s, &a);
  const Summary sb = simulate(s, &b);
  // THEN it flies its whole duration with finite rows...
  ASSERT_FALSE(sa.numerical_failure) << *sa.numerical_failure;
  EXPECT_TRUE(sa.completed);
  for (const auto& r : a.rows())
    for (double v : r) ASSERT_TRUE(std::isfinite(v)) << "t = " << r[0];
  // ... both failures happened, the wind blew and the controller saw a measurement that is
  // not the true state
  ASSERT_EQ(sa.events.size(), 2u);
  ASSERT_TRUE(sa.wind);
  EXPECT_GT(sa.wind->mean.x(), 1.0);
  const auto& last = a.rows().back();
  EXPECT_NE(last[a.col("xL_meas")], last[a.col("xL")]);
  // AND the two flights are byte-identical, row by row
  ASSERT_EQ(a.rows().size(), b.rows().size());
  for (std::size_t k = 0; k < a.rows().size(); ++k)
    ASSERT_EQ(std::memcmp(a.rows()[k].data(), b.rows()[k].data(), a.rows()[k].size() * sizeof(double)), 0)
        << "row " << k;
  EXPECT_EQ(sa.d_eL.max, sb.d_eL.max);
  // AND another seed gives another flight
  Scenario other = s;
  other.disturbance_seed = s.disturbance_seed + 1;
  MemorySink c;
  simulate(other, &c);
  EXPECT_NE(c.rows(), a.rows());
}

// Records the allocation count at every row: with a row per control period, the difference
// of two neighbours is one whole period of the loop (integration, reference, wind, events,
// sensing, controller, actuators, statistics, the row itself).
class AllocationSink final : public TrajectorySink {
 public:
  explicit AllocationSink(std::size_t rows) { counts_.reserve(rows); }
  void begin(const std::vector<std::string>&) override {}
  void row(const double*, int) override {
    if (counts_.size() < counts_.capacity()) counts_.push_back(testing::g_heap_allocations.load());
  }
  const std::vector<long>& counts() const { return counts_; }

 private:
  std::vector<long> counts_;
};

TEST(EveryDisturbance, AControlPeriodAllocatesNothing) {
  ASSERT_TRUE(testing::allocation_counter_works());
  // GIVEN every disturbance on, a row at every control period
  Scenario s = everything();
  s.simulation.output_rate = s.simulation.control_rate;
  const auto periods = static_cast<std::size_t>(std::lround(s.duration * s.simulation.control_rate));
  AllocationSink sink(periods + 1);
  // WHEN it flies
  const Summary sum = simulate(s, &sink);
  ASSERT_FALSE(sum.numerical_failure) << *sum.numerical_failure;
  // THEN no period after the first allocated, including those of the two failures
  ASSERT_EQ(sink.counts().size(), periods + 1);
  long allocated = 0;
  std::string where;  // the periods that allocated: "t = ... s: n"
  for (std::size_t k = 2; k < sink.counts().size(); ++k) {
    const long d = sink.counts()[k] - sink.counts()[k - 1];
    if (d != 0 && where.size() < 200)
      where += " t = " + std::to_string(static_cast<double>(k) / s.simulation.control_rate) + " s: " + std::to_string(d);
    allocated += d;
  }
  EXPECT_EQ(allocated, 0) << "periods ending at" << where;
}

// Mean of x_L over the last second of a steady wind towards +x, for the hover team.
double downwind_drift(bool with_actuators) {
  Scenario s = load_shipped_scenario("example-hover.yaml");
  s.duration = 4.0;
  s.environment.wind.enabled = true;
  s.environment.wind.mean = {"4", "0", "0"};
  s.model.payload.drag_area = Vec3(0.3, 0.3, 1.0);
  if (with_actuators) {
    s.actuators.thrust_time_constant = {0.002};
    s.actuators.torque_time_constant = {0.002};
  }
  EXPECT_FALSE(finalize_scenario(s));
  MemorySink sink;
  const Summary sum = simulate(s, &sink);
  EXPECT_FALSE(sum.numerical_failure);
  return tail_mean(sink, "xL", 3.0);
}

TEST(EveryDisturbance, TheWindReachesAPlantBehindActuators) {
  // GIVEN the hover team in a 4 m/s wind towards +x, its commands applied at once or
  // through a 2 ms lag
  const double direct = downwind_drift(false), lagged = downwind_drift(true);
  // THEN the payload is blown downwind either way, by nearly the same amount
  EXPECT_GT(direct, 0.01);
  EXPECT_GT(lagged, 0.01);
  EXPECT_NEAR(lagged, direct, 0.1 * direct);
}

}  // namespace
}  // namespace cotrans
