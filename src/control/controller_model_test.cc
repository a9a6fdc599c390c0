// Tests of the controller as model + data (include/cotrans/control/controller_model.h):
// validation naming the field, sizes checked, no allocation in a step, and the same flight
// as simulate() when the caller owns the loop.
#include "cotrans/control/controller_model.h"

#include <cmath>
#include <string>
#include <utility>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cotrans/control/simulator_bridge.h"
#include "cotrans/filter_clock.h"
#include "cotrans/integrate.h"
#include "cotrans/plant.h"
#include "testing/alloc_guard.h"  // defines the counting allocator: this file only
#include "testing/closed_loop.h"

namespace cotrans {
namespace {

using ::testing::HasSubstr;

TEST(Controller, RefusesBadParametersNamingTheField) {
  // GIVEN the paper's team
  const Scenario s = testing::load_shipped_scenario("paper.yaml");
  const ControllerModel known = known_parameters(s.model);
  const int N = known.num_uavs;
  struct Case {
    const char* name;
    ControllerParams params;
    double rate;
    std::string key;
  };
  ControllerParams negative = default_params(ControllerVariant::kCorrected, N);
  negative.K_1L = -1.0;
  ControllerParams short_vector = default_params(ControllerVariant::kCorrected, N);
  short_vector.K_2i = {1.0, 2.0};
  for (const Case& c : {Case{"negative gain", negative, 1000.0, "params.K_1L"},
                        Case{"vector of 2 for 4 vehicles", short_vector, 1000.0, "params.K_2i"},
                        Case{"ControllerParams{}", ControllerParams{}, 1000.0, "params.K_1L"},
                        Case{"zero rate", default_params(ControllerVariant::kPrinted, N), 0.0,
                             "control_rate"}}) {
    // WHEN a controller is made from them THEN nothing, and a status naming the field
    Status st;
    EXPECT_FALSE(Controller::create(c.params, known, c.rate, &st)) << c.name;
    EXPECT_EQ(st.code, StatusCode::kInvalidArgument) << c.name;
    EXPECT_EQ(st.key, c.key) << c.name << ": " << st.to_string();
    EXPECT_FALSE(st.message.empty());
  }
  // AND a team that knows the wrong number of masses is named too
  ControllerModel bad = known;
  bad.m_i.resize(2);
  Status st;
  EXPECT_FALSE(Controller::with_defaults(ControllerVariant::kCorrected, bad, 1000.0, &st));
  EXPECT_EQ(st.key, "known.m_i");
  EXPECT_EQ(st.code, StatusCode::kSizeMismatch);
}

TEST(Controller, DataIsSizedForTheVariantAndStepsCheckTheirInputs) {
  // GIVEN both variants for the paper's team
  const Scenario s = testing::load_shipped_scenario("paper.yaml");
  const ControllerModel known = known_parameters(s.model);
  const int N = known.num_uavs;
  for (ControllerVariant v : {ControllerVariant::kPrinted, ControllerVariant::kCorrected}) {
    const auto c = Controller::with_defaults(v, known, 1000.0);
    ASSERT_TRUE(c);
    EXPECT_TRUE(c->IsValid(nullptr));
    // THEN the data's estimates and output follow the variant's layout
    ControllerData d(*c);
    EXPECT_EQ(d.estimates.size(), v == ControllerVariant::kPrinted ? est::size(N)
                                                                   : est::size_corrected(N));
    EXPECT_EQ(d.output.estimate_dot.size(), d.estimates.size());
    // AND a measurement or reference for another team is refused, the data unchanged
    const Eigen::VectorXd before = d.estimates;
    Status st = controller_step(*c, d, 0.0, Measurement(N - 1), ReferenceSample(N));
    EXPECT_EQ(st.code, StatusCode::kSizeMismatch);
    EXPECT_EQ(st.key, "measurement.p_i");
    st = controller_step(*c, d, 0.0, Measurement(N), ReferenceSample(N + 1));
    EXPECT_EQ(st.key, "reference.p_di");
    EXPECT_EQ(d.estimates, before);
    EXPECT_EQ(d.steps, 0);
    // AND a step back in time is refused
    d.t = 1.0;
    st = controller_step(*c, d, 0.5, Measurement(N), ReferenceSample(N));
    EXPECT_EQ(st.code, StatusCode::kFailedPrecondition);
    EXPECT_EQ(st.key, "t");
  }
}

// simulate()'s zero-order-hold loop, written by a caller with the public API: the plant's
// integrator, the formation filter's clock and the controller as model + data.
struct OwnLoop {
  explicit OwnLoop(Scenario scenario)
      : s(std::move(scenario)), known(known_parameters(s.model)),
        controller(*Controller::create(s.controller, known, s.simulation.control_rate)),
        gen(*ReferenceGenerator::create(s.reference, formation_geometry(s.model), s.constraints,
                                        nullptr)),
        data(controller), clock(gen), plant(s.model, s.integrator), x(make_initial_state(s.model, s.initial)),
        meas(s.model.num_uavs()), input(s.model.num_uavs()), ref(gen.make_sample()) {
    PlantWorkspace pws(s.model);
    resolve_cable_impulses(s.model, x, pws);
    measure(s.model, x, meas);
    EXPECT_TRUE(data.reset(controller, meas).ok());
    EXPECT_TRUE(clock.start(0.0, nullptr));
  }
  // One control period from t_k = k Tc.
  Status step(long k) {
    const double Tc = 1.0 / s.simulation.control_rate;
    const double t = static_cast<double>(k) * Tc;
    x.t = t;
    if (!gen.sample(t, ref, nullptr, clock.state_at(t)))
      return {StatusCode::kNumericalFailure, "reference", "domain fault"};
    measure(s.model, x, meas);
    if (Status st = controller_step(controller, data, t, meas, ref); !st.ok()) return st;
    input.thrust = data.output.F;
    input.torque = data.output.tau;
    plant.evaluate(x, input);
    const double t_next = static_cast<double>(k + 1) * Tc;
    if (!plant.advance(x, input, t_next) || !clock.advance(t_next, nullptr))
      return {StatusCode::kNumericalFailure, "plant", plant.error()};
    return Status::Ok();
  }
  Scenario s;
  ControllerModel known;
  Controller controller;
  ReferenceGenerator gen;
  ControllerData data;
  FilterClock clock;
  Integrator plant;
  State x;
  Measurement meas;
  PlantInput input;
  ReferenceSample ref;
};

TEST(Controller, OwnLoopFliesExactlyAsSimulate) {
  // GIVEN the short paper scenario (corrected design, filtered balanced formation)
  const Scenario s = testing::load_shipped_scenario("test-short.yaml");
  testing::MemorySink sink;
  const Summary sum = simulate(s, &sink, {});
  ASSERT_TRUE(sum.completed);
  // WHEN the same flight is flown in a loop of our own
  OwnLoop loop(s);
  const long every = std::lround(s.simulation.control_rate / s.simulation.output_rate);
  const auto names = estimate_names(s.controller, s.model.num_uavs());
  std::size_t row = 0;
  for (long k = 0; row < sink.rows().size(); ++k) {
    const Eigen::VectorXd est_k = loop.data.estimates;  // the estimates used at t_k
    const Eigen::VectorXd x_k = loop.x.x;
    if (k % every == 0) {
      // THEN at every logged instant the state and the estimates are bit for bit simulate()'s
      const auto& r = sink.rows()[row++];
      ASSERT_EQ(r[0], static_cast<double>(k) * (1.0 / s.simulation.control_rate));
      EXPECT_EQ(r[sink.col("xL")], x_k[0]);
      EXPECT_EQ(r[sink.col("zL")], x_k[2]);
      for (int j = 0; j < est_k.size(); ++j) ASSERT_EQ(r[sink.col(names[j])], est_k[j]) << names[j];
    }
    if (row == sink.rows().size()) break;
    ASSERT_TRUE(loop.step(k).ok());
  }
  EXPECT_GT(loop.data.steps, 0);
}

TEST(Controller, ALawRefusalCarriesItsKindNotOnlyItsText) {
  // GIVEN the paper's team in its own loop, both variants (the corrected one without C13's
  //       projection of a measured error onto the funnel), one good step
  for (ControllerVariant v : {ControllerVariant::kPrinted, ControllerVariant::kCorrected}) {
    Scenario sc = testing::load_shipped_scenario("paper.yaml");
    sc.controller = default_params(v, sc.model.num_uavs());
    sc.controller.corrections.funnel_projection = false;  // C13 would hold it at the edge
    OwnLoop loop(sc);
    ASSERT_TRUE(loop.step(0).ok());
    // WHEN the payload is measured farther from its reference than the funnel Omega_L
    const double t = 1.0 / sc.simulation.control_rate;
    ASSERT_TRUE(loop.gen.sample(t, loop.ref, nullptr, loop.clock.state_at(t)));
    measure(sc.model, loop.x, loop.meas);
    loop.meas.p_L = loop.ref.p_dL.col(0) + Vec3(loop.ref.Omega_dHL(0) + 1.0, 0.0, 0.0);
    const Status st = controller_step(loop.controller, loop.data, t, loop.meas, loop.ref);
    // THEN the status says "outside a constraint", from the law's own classification
    EXPECT_EQ(st.code, StatusCode::kOutsideConstraint) << st.to_string();
    EXPECT_EQ(loop.data.output.failure_code, StatusCode::kOutsideConstraint);
    EXPECT_THAT(st.message, HasSubstr("(11)"));
  }
}

TEST(Controller, StepAllocatesNothing) {
  // GIVEN a running loop of the paper's team
  ASSERT_TRUE(testing::allocation_counter_works());
  OwnLoop loop(testing::load_shipped_scenario("test-short.yaml"));
  ASSERT_TRUE(loop.step(0).ok());
  const double t = 1.0 / loop.s.simulation.control_rate;
  loop.x.t = t;
  ASSERT_TRUE(loop.gen.sample(t, loop.ref, nullptr, loop.clock.state_at(t)));
  measure(loop.s.model, loop.x, loop.meas);
  // WHEN the controller steps THEN no heap allocation
  Status st;
  EXPECT_EQ(testing::count_allocations(
                [&] { st = controller_step(loop.controller, loop.data, t, loop.meas, loop.ref); }),
            0);
  EXPECT_TRUE(st.ok()) << st.to_string();
}

}  // namespace
}  // namespace cotrans
