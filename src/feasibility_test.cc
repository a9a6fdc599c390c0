// The feasibility and numerics checks (include/cotrans/feasibility.h): each check must be
// able to fail on the physics it names and pass on a flyable team.
#include "cotrans/feasibility.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cotrans/formation.h"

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
  ASSERT_EQ(f.checks.size(), 4u);  // thrust, formation_thrust, payload_funnel, uav_funnel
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
