// The feasibility and numerics checks (include/cotrans/feasibility.h): each check must be
// able to fail on the physics it names and pass on a flyable team.
#include "cotrans/feasibility.h"

#include <fstream>
#include <iterator>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cotrans/formation.h"
#include "cotrans/simulate.h"
#include "io/scenario_yaml.h"

namespace cotrans {
namespace {

using ::testing::HasSubstr;

Scenario team(const TeamSpec& spec) {
  std::string error;
  std::optional<Scenario> s = generate_scenario(spec, &error);
  EXPECT_TRUE(s.has_value()) << error;
  return s ? std::move(*s) : Scenario{};
}

const FeasibilityCheck* find(const Feasibility& f, const std::string& name) {
  for (const FeasibilityCheck& c : f.checks)
    if (c.name == name) return &c;
  return nullptr;
}

TEST(Feasibility, TheGeneratorsTeamIsFeasible) {
  // GIVEN `cotrans init 4`'s team (75 N vehicles of 1 kg, a 2 kg payload)
  // WHEN checked
  // THEN every check passes with a positive margin and there is no reason.
  const Feasibility f = check_feasibility(team(TeamSpec{}));
  EXPECT_TRUE(f.feasible) << f.reason().value_or("");
  EXPECT_FALSE(f.reason());
  ASSERT_EQ(f.checks.size(), 5u);  // thrust, formation_thrust, payload_funnel, uav_funnel,
                                   // attitude_delay
  for (const FeasibilityCheck& c : f.checks) EXPECT_GT(c.margin, 0.0) << c.name << ": " << c.detail;
}

TEST(Feasibility, TooLittleThrustIsInfeasible) {
  // GIVEN the same team whose vehicles lift only 1.1 x their share of the weight
  // WHEN checked
  // THEN the thrust check fails and names the thrust-to-weight ratio.
  TeamSpec spec;
  const double share = (spec.uav_mass + spec.payload_mass / spec.num_uavs) * 9.81;
  spec.max_thrust = 1.1 * share;
  Scenario s = team(spec);
  const Feasibility f = check_feasibility(s);
  EXPECT_FALSE(f.feasible);
  ASSERT_NE(find(f, "thrust"), nullptr);
  EXPECT_FALSE(find(f, "thrust")->ok);
  EXPECT_THAT(*f.reason(), HasSubstr("thrust-to-weight 1.1"));
  EXPECT_EQ(feasibility(s), f.reason());
}

TEST(Feasibility, AFunnelClosingFasterThanTheTeamCanAccelerateIsInfeasible) {
  // GIVEN a team 2 m off its reference with a payload funnel 2.5 m wide at t = 0 that
  //       closes at 5 1/s (0.2 m within 0.6 s: 2 m in 0.6 s needs > 11 m/s^2)
  // WHEN checked, and again with Section V's rate 0.4 1/s
  // THEN the fast funnel fails the payload_funnel check, the slow one passes.
  TeamSpec spec;
  spec.initial_offset = Vec3(2.0, 0.0, 0.0);
  Scenario s = team(spec);
  s.constraints.payload = {2.5, 0.2, 5.0};
  s.constraints.uav = {2.5, 0.2, 5.0};
  const Feasibility fast = check_feasibility(s);
  ASSERT_NE(find(fast, "payload_funnel"), nullptr);
  EXPECT_FALSE(find(fast, "payload_funnel")->ok);
  EXPECT_THAT(find(fast, "payload_funnel")->detail, HasSubstr("closes faster"));
  s.constraints.payload.rate = 0.4;
  s.constraints.uav.rate = 0.4;
  EXPECT_TRUE(find(check_feasibility(s), "payload_funnel")->ok);
}

TEST(Feasibility, AnInitialErrorOutsideItsFunnelIsInfeasible) {
  // GIVEN a team 1.5 m off its reference with 1 m wide funnels
  // WHEN checked
  // THEN payload_funnel fails saying the error is already outside.
  TeamSpec spec;
  spec.initial_offset = Vec3(0.0, 1.5, 0.0);
  Scenario s = team(spec);
  s.constraints.payload = {1.0, 0.2, 0.4};
  const Feasibility f = check_feasibility(s);
  EXPECT_FALSE(f.feasible);
  EXPECT_THAT(*f.reason(), HasSubstr("already outside"));
}

// scenarios/paper-windy.yaml for `duration` seconds with the vehicles' inertia estimates
// starting at rho_hat_Ji0 and the sensing `delay` seconds late.
Scenario windy(double rho_hat_Ji0, double delay, double duration) {
  std::ifstream in(std::string(COTRANS_SOURCE_DIR) + "/scenarios/paper-windy.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto replace = [&text](const std::string& from, const std::string& to) {
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
  };
  replace("\nduration: 40", fmt::format("\nduration: {}", duration));
  replace("\n  K_2L: 12", fmt::format("\n  rho_hat_Ji0: {}\n  K_2L: 12", rho_hat_Ji0));
  replace("\n  delay: 0.010", fmt::format("\n  delay: {}", delay));
  Scenario s;
  const auto e = io::load_scenario_string(text, "windy.yaml", s);
  EXPECT_FALSE(e) << e->to_string();
  return s;
}

TEST(Feasibility, AnAttitudeLoopTooFastForTheSensingDelayIsInfeasibleAndLosesItsFunnels) {
  // GIVEN paper-windy whose inertia estimates start at 0.3 kg m^2, 4.8 x the vehicles'
  //       smallest moment (attitude rate gain k = 12 + 24 x 4.8 = 127.2 1/s at the start,
  //       K_3i + K_4i = 36 1/s settled), its sensing 10 ms or 40 ms late (plus half a 1 ms
  //       control period)
  const Scenario prompt = windy(0.3, 0.010, 2.0), late = windy(0.3, 0.040, 2.0);
  // WHEN checked
  const Feasibility f_late = check_feasibility(late), f_prompt = check_feasibility(prompt);
  // THEN 40 ms is infeasible (k tau = 127.2 x 0.0405 = 5.2 > 2), naming the vehicle and a
  //      delay that passes (2 / k - 0.5 ms = 15.2 ms); 10 ms passes with margin
  //      1 - 127.2 x 0.0105 / 2
  EXPECT_FALSE(f_late.feasible);
  ASSERT_TRUE(f_late.reason());
  EXPECT_THAT(*f_late.reason(), HasSubstr("attitude_delay: quadrotor 1"));
  EXPECT_THAT(*f_late.reason(), HasSubstr("sensing.delay below 15.2 ms"));
  EXPECT_TRUE(f_prompt.feasible) << f_prompt.reason().value_or("");
  const FeasibilityCheck* c = find(f_prompt, "attitude_delay");
  ASSERT_NE(c, nullptr);
  EXPECT_NEAR(c->margin, 1.0 - 127.2 * 0.0105 / 2.0, 1e-3);
  // AND WHEN flown for 2 s, the late loop oscillates until a vehicle leaves its funnel (at
  //     ~0.5 s), with every state finite; the prompt one holds
  const Summary lost = simulate(late, nullptr);
  EXPECT_FALSE(lost.numerical_failure) << lost.numerical_failure.value_or("");
  EXPECT_FALSE(lost.constraints_held);
  const Summary held = simulate(prompt, nullptr);
  EXPECT_FALSE(held.numerical_failure) << held.numerical_failure.value_or("");
  EXPECT_TRUE(held.constraints_held);
}

TEST(Feasibility, ASettledAttitudeLoopTooFastForTheSensingDelayIsInfeasible) {
  // GIVEN paper-windy with its own inertia estimates (0.05 kg m^2, 0.8 x the smallest
  //       moment: k = 31.2 1/s at the start) and its sensing 50 ms late, so that the start
  //       passes (k tau = 1.58 <= 2) but the settled loop (K_3i + K_4i = 36 1/s) does not
  //       (36 x 0.0505 = 1.82 > 1.2)
  const Scenario late = windy(0.05, 0.050, 6.0);
  // WHEN checked
  const Feasibility f = check_feasibility(late);
  // THEN it is infeasible, with a delay that passes both bounds (1.2 / 36 - 0.5 ms)
  EXPECT_FALSE(f.feasible);
  ASSERT_TRUE(f.reason());
  EXPECT_THAT(*f.reason(), HasSubstr("sensing.delay below 32.8 ms"));
  // AND WHEN flown for 6 s, it loses a funnel (docs/paper-notes.md: at 3.3 s)
  EXPECT_FALSE(simulate(late, nullptr).constraints_held);
}

TEST(NumericsCheck, AnElasticCableTooStiffForTheStepIsRefusedWithASafeStep) {
  // GIVEN elastic cables of 1e8 N/m on 1 kg vehicles (mode ~1e4 1/s) and RK4 at 1 ms
  // WHEN checked; then with the step it proposes
  // THEN the message names the elastic cable mode and a dt; that dt passes.
  Scenario s = team(TeamSpec{});
  EXPECT_FALSE(numerics_check(s));
  s.model.cables.kind = CableKind::kElastic;
  s.model.cables.stiffness = 1e8;
  const auto msg = numerics_check(s);
  ASSERT_TRUE(msg);
  EXPECT_THAT(*msg, HasSubstr("elastic cable mode"));
  EXPECT_THAT(*msg, HasSubstr("simulation.dt"));
  s.integrator.dt = 1.9e-4;
  EXPECT_FALSE(numerics_check(s)) << numerics_check(s).value_or("");
}

TEST(NumericsCheck, AnInertiaGuessFarAboveTheVehiclesNeedsAFasterControlRate) {
  // GIVEN rho_hat_Ji0 = 100 x the vehicles' smallest principal moment at 1 kHz (attitude
  //       rate gain K_3 + K_4 x 100 = 2412 1/s)
  // WHEN checked, and at the control rate it proposes
  // THEN it names the attitude loop and a control_rate; that rate passes.
  Scenario s = team(TeamSpec{});
  s.controller.rho_hat_Ji0.assign(4, 100.0 * 0.0625);
  const auto msg = numerics_check(s);
  ASSERT_TRUE(msg);
  EXPECT_THAT(*msg, HasSubstr("attitude loop"));
  EXPECT_THAT(*msg, HasSubstr("control_rate >= 2412 Hz"));
  s.simulation.control_rate = 2500;
  EXPECT_FALSE(numerics_check(s));
}

}  // namespace
}  // namespace cotrans
