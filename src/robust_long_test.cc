// Closed-loop evidence that the corrected design holds on teams it was not tuned on
// (docs/paper-notes.md, "Scale-free defaults", C10, "A formation that starts where the team
// is"): a Crazyflie-size team, a heavy-lift team, a team that starts off its formation, and
// a payload with a small yaw inertia on short cables whose inertia (and the vehicles') the
// controller does not know, and Section V with a light payload whose torsional mode the
// reference's fast term would pump (C11), and Section V in a steady wind (C12, C14). Each
// (Section V's asides) is made by the formation
// generator, flown 40 s, and must keep every constraint at every step with no numerical failure, its tail errors below
// half the final bound, and its inertia estimates moving towards the truth.
//
// Label "long" (the file name): Release CI only, skipped under sanitizers.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "cotrans/control/controller.h"
#include "cotrans/feasibility.h"
#include "cotrans/formation.h"
#include "cotrans/simulate.h"
#include "io/scenario_yaml.h"
#include "testing/closed_loop.h"

namespace cotrans {
namespace {

using testing::MemorySink;

Scenario generate_ok(const TeamSpec& spec) {
  std::string error;
  std::optional<Scenario> s = generate_scenario(spec, &error);
  EXPECT_TRUE(s.has_value()) << error;
  return s ? std::move(*s) : Scenario{};
}

/// Every vehicle's plant inertia multiplied by `scale` (unknown to the controller, which
/// only ever sees ControllerModel), the scenario finalized again.
void scale_vehicle_inertia(Scenario& s, double scale) {
  for (QuadrotorModel& q : s.model.quadrotors) q.inertia *= scale;
  ASSERT_FALSE(finalize_scenario(s));
}

Summary fly(const std::string& name, const Scenario& s, MemorySink& sink) {
  EXPECT_FALSE(feasibility(s)) << feasibility(s).value_or("");
  EXPECT_FALSE(preflight(s)) << preflight(s).value_or("");
  const Summary r = simulate(s, &sink, {});
  std::cout << "[" << name << "] held=" << r.constraints_held << " worst payload/uav/sep "
            << r.payload.worst_ratio << "/" << r.uav.worst_ratio << "/" << r.separation.worst_ratio
            << " last10 d_eL=" << r.d_eL.last_10s_max.value_or(NAN)
            << " d_ei=" << r.d_ei.last_10s_max.value_or(NAN) << " F<=" << r.max_commanded_thrust
            << " slack=" << r.slack_events << "\n";
  EXPECT_FALSE(r.numerical_failure) << r.numerical_failure.value_or("");
  EXPECT_TRUE(r.constraints_held);
  EXPECT_TRUE(r.completed);
  EXPECT_LT(r.d_eL.last_10s_max.value_or(1.0), 0.5 * s.constraints.payload.end);
  EXPECT_LT(r.d_ei.last_10s_max.value_or(1.0), 0.5 * s.constraints.uav.end);
  return r;
}

/// Last logged value of column `name`.
double last(const MemorySink& sink, const std::string& name) {
  return sink.rows().back()[static_cast<std::size_t>(sink.col(name))];
}

TEST(RobustClosedLoop, CrazyflieSizeTeamHoldsWithItsOwnScale) {
  // GIVEN four 30 g vehicles (J = diag(1.4, 1.4, 2.2) 1e-5 kg m^2, 0.6 N of thrust each,
  //       thrust-to-weight 2.0), 0.5 m cables and a 30 g payload on a 0.3 x 0.25 x 0.1 m box
  //       (the fixed priors rho_hat_Ji(0) = 0.05 kg m^2 were 3600 x the inertia: non-finite
  //       within milliseconds)
  TeamSpec spec;
  spec.uav_mass = 0.03;
  spec.uav_inertia = Vec3(1.4e-5, 1.4e-5, 2.2e-5);
  spec.max_thrust = 0.6;
  spec.cable_length = 0.5;
  spec.payload_mass = 0.03;
  spec.box_sides = Vec3(0.3, 0.25, 0.1);
  spec.clearance = 0.15;
  spec.path = {"0.1*t", "0.5*sin(0.1*t)", "-1 - 0.01*t"};
  const Scenario s = generate_ok(spec);
  // WHEN flown with every gain at its default
  MemorySink sink;
  fly("crazyflie", s, sink);
  // THEN every objective holds, and the derived priors are of the vehicle's scale.
  EXPECT_LT(s.controller.rho_hat_Ji0[0], 1e-3);
  EXPECT_GT(s.controller.rho_hat_Ji0[0], 1e-6);
}

TEST(RobustClosedLoop, HeavyLiftTeamHoldsWithInertiasTenTimesTheGeneratorsUnknown) {
  // GIVEN four 5 kg vehicles (inertia 10 x Section V's scaled by mass^2, unknown to the
  //       controller), thrust-to-weight 2.5 of the vehicle with its payload share, 4 m
  //       cables and a 10 kg payload
  TeamSpec spec;
  spec.uav_mass = 5.0;
  spec.uav_inertia = Vec3(0.109, 0.103, 0.0625) * 25.0;
  spec.payload_mass = 10.0;
  spec.max_thrust = 2.5 * (5.0 + 10.0 / 4) * 9.81;
  spec.cable_length = 4.0;
  Scenario s = generate_ok(spec);
  scale_vehicle_inertia(s, 10.0);
  // WHEN flown
  MemorySink sink;
  fly("heavy-lift", s, sink);
  // THEN every objective holds and C10 moved each inertia estimate from its prior (about
  //      1/20 of the true moments) to within a factor of 3 of them.
  for (int i = 1; i <= 4; ++i) {
    const double rho = last(sink, "rho_hat_J" + std::to_string(i));
    EXPECT_GT(rho, 0.3 * 10.0 * 0.0625 * 25.0) << "vehicle " << i;
    EXPECT_LT(rho, 3.0 * 10.0 * 0.109 * 25.0) << "vehicle " << i;
  }
}

TEST(RobustClosedLoop, TeamThatTookOffWhereItWasIsNotRefusedAndHolds) {
  // GIVEN the generator's 4-vehicle team whose cables start tilted up to 0.25 rad away from
  //       the balanced formation (so pair errors reach 0.9 m against a 1 m funnel ... and the
  //       balanced start would refuse it), finalized with the default start: initial
  TeamSpec spec;
  Scenario s = generate_ok(spec);
  const Vec3 tilt[4] = {{0.25, 0.0, 0.0}, {0.0, -0.2, 0.0}, {-0.15, 0.1, 0.0}, {0.1, 0.2, 0.0}};
  for (int i = 0; i < 4; ++i) {
    Vec3& e = s.initial.cable_direction[static_cast<std::size_t>(i)];
    e = (e + tilt[i]).normalized();
  }
  ASSERT_FALSE(finalize_scenario(s));
  Scenario balanced_start = s;
  balanced_start.reference.formation.start = FormationSpec::Start::kBalanced;
  ASSERT_FALSE(finalize_scenario(balanced_start));
  // WHEN checked and flown
  MemorySink sink;
  const Summary r = fly("offset-start", s, sink);
  // THEN it holds from a start at zero separation error (the reference begins at the team),
  //      whereas the balanced start begins with a separation ratio several times larger.
  EXPECT_LT(r.separation.worst_ratio, 1.0);
  EXPECT_TRUE(preflight(balanced_start).has_value() ||
              simulate(balanced_start, nullptr, {}).separation.worst_ratio > r.separation.worst_ratio);
}

TEST(RobustClosedLoop, SmallYawInertiaPayloadOnShortCablesHoldsWithUnknownInertias) {
  // GIVEN a 1.5 kg payload with yaw inertia 0.09 kg m^2 on three 1 m cables (the fixed prior
  //       rho_hat_JL(0) = 0.5 gave a growing yaw oscillation and a crossing of (12) after
  //       ~5 s), vehicle inertias 0.2 x the generator's, neither known to the controller
  TeamSpec spec;
  spec.num_uavs = 3;
  spec.payload_mass = 1.5;
  spec.payload_inertia = Mat3(Vec3(0.05, 0.06, 0.09).asDiagonal());
  spec.cable_length = 1.0;
  Scenario s = generate_ok(spec);
  scale_vehicle_inertia(s, 0.2);
  // WHEN flown
  MemorySink sink;
  fly("small-yaw-inertia", s, sink);
  // THEN every objective holds (the payload attitude error of the last 10 s included).
}

/// Peak-to-peak payload yaw error psi_L - psi_dL over t >= t0 [rad].
double yaw_error_peak_to_peak(const MemorySink& sink, double t0) {
  const auto t = static_cast<std::size_t>(sink.col("t"));
  const auto psi = static_cast<std::size_t>(sink.col("psiL"));
  const auto psi_d = static_cast<std::size_t>(sink.col("psidL"));
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& row : sink.rows()) {
    if (row[t] < t0) continue;
    lo = std::min(lo, row[psi] - row[psi_d]);
    hi = std::max(hi, row[psi] - row[psi_d]);
  }
  return hi - lo;
}

TEST(RobustClosedLoop, FastReferenceTermDoesNotPumpALightPayloadsTorsionalMode) {
  // GIVEN Section V (scenarios/paper.yaml, its 0.01 sin(25 t) term of z_dL: 6.25 m/s^2, so
  //       the cable tensions swing by ~60 % at 25 rad/s) with a payload inertia 0.134 x
  //       Section V's, unknown to the controller: the payload's torsional pendulum mode on
  //       its four 2.5 m cables then lies near half that frequency, where a modulated
  //       stiffness pumps it (parametric resonance)
  Scenario with;
  std::ifstream in(std::string(COTRANS_SOURCE_DIR) + "/scenarios/paper.yaml");
  std::stringstream text;
  text << in.rdbuf();
  const auto err = io::load_scenario_string(text.str(), "paper.yaml", with);
  ASSERT_FALSE(err) << err->to_string();
  with.model.payload.inertia *= 0.134;
  ASSERT_FALSE(finalize_scenario(with));
  Scenario only_C16 = with;
  only_C16.controller.corrections.filtered_path_feedforward = false;  // use_C11: 0
  Scenario without = only_C16;
  without.controller.corrections.along_cable_allocation = false;  // use_C16: 0
  // WHEN flown with C11 (the path's rates fed forward through the 10 rad/s filter), without
  //      it (the reference's own rates fed forward) but with C16 (the payload's feedback
  //      along the cables), and without either
  MemorySink sink_with, sink_only_C16, sink_without;
  fly("light payload, fast term, C11", with, sink_with);
  const Summary r_C16 = simulate(only_C16, &sink_only_C16, {});
  const Summary r = simulate(without, &sink_without, {});
  // THEN with C11 every objective holds and the yaw settles; without C11 and C16 the yaw mode
  //      is pumped into a sustained oscillation (the mechanism is real); C16 alone also keeps
  //      it from growing (0.011 rad peak to peak when this case was written)
  const double pp_with = yaw_error_peak_to_peak(sink_with, 10.0);
  const double pp_C16 = yaw_error_peak_to_peak(sink_only_C16, 10.0);
  const double pp_without = yaw_error_peak_to_peak(sink_without, 10.0);
  std::cout << "[fast-term] yaw p-p after 10 s: with C11 " << pp_with << " rad, C16 alone "
            << pp_C16 << " rad (held: " << r_C16.constraints_held << "), neither "
            << pp_without << " rad (held: " << r.constraints_held << ")\n";
  EXPECT_LT(pp_with, 0.02);
  EXPECT_LT(pp_C16, 0.02);
  EXPECT_GT(pp_without, 0.2);
}

TEST(RobustClosedLoop, SteadyWindIsCarriedByTheForceEstimatesAndALeaningFormation) {
  // GIVEN Section V in scenarios/paper-windy.yaml's 3 m/s mean wind, its turbulence and
  //       sensing errors removed: a steady drag of ~2.6 N on the payload box and ~1.3 N on
  //       each vehicle that the controller is not told about
  //       (in Section V's formation, spread 0.3, projected: paper-windy flies 1.2 with the
  //       horizontal internal force, which holds the payload stiffer, docs/robustness.md,
  //       "A spread that moves no weight")
  Scenario with = testing::load_shipped_scenario("paper-windy.yaml");
  with.environment.wind.turbulence.reset();
  with.sensing = SensingSpec{};
  with.reference.formation.spread = 0.3;
  with.reference.formation.internal_force = FormationSpec::InternalForce::kProjected;
  // AND the default payload gain (paper-windy doubles it for gusts, which needs its wider
  //     spread's tension margin: docs/paper-notes.md, C16): K_2L 3 m_L, omega_IL its sixth
  with.controller.K_2L = 3.0 * with.model.payload.mass;
  with.controller.omega_IL = with.controller.K_2L / with.model.payload.mass / 6.0;
  ASSERT_FALSE(finalize_scenario(with));
  Scenario without = with, upright = with;
  without.controller.corrections.steady_force_estimates = false;  // use_C12: 0
  upright.controller.corrections.leaning_formation = false;  // use_C14: 0
  // WHEN flown with C12's steady-force estimates and C14's leaning formation, without the
  //      estimates, and with the estimates but the formation of still air
  MemorySink sink_with, sink_without, sink_upright;
  const Summary r_with = fly("steady 3 m/s wind, C12 + C14", with, sink_with);
  const Summary r_without = simulate(without, &sink_without, {});
  const Summary r_upright = simulate(upright, &sink_upright, {});
  // THEN with both every objective holds (fly) and the wind takes nothing from the start's
  //      margin; without the estimates the payload settles downwind and crosses (11); with
  //      them but an upright formation the cables cannot tilt into the force without
  //      taking payload or UAVs out of their funnels: both mechanisms are real
  std::cout << "[steady-wind] without C12: held " << r_without.constraints_held
            << ", without C14: held " << r_upright.constraints_held << "\n";
  EXPECT_LT(r_with.payload.worst_ratio, 0.9);
  EXPECT_FALSE(r_without.constraints_held);
  EXPECT_FALSE(r_upright.constraints_held);
}

/// Largest horizontal payload error |(x_L - x_dL, y_L - y_dL)| logged over [t0, t1].
double horizontal_payload_error(const MemorySink& sink, double t0, double t1) {
  const auto t = static_cast<std::size_t>(sink.col("t"));
  const auto x = static_cast<std::size_t>(sink.col("xL")), y = static_cast<std::size_t>(sink.col("yL"));
  const auto xd = static_cast<std::size_t>(sink.col("xdL")), yd = static_cast<std::size_t>(sink.col("ydL"));
  double worst = 0.0;
  for (const auto& r : sink.rows())
    if (r[t] >= t0 && r[t] <= t1) worst = std::max(worst, std::hypot(r[x] - r[xd], r[y] - r[yd]));
  return worst;
}

TEST(RobustClosedLoop, WidePayloadsSwingIsDampedWhenC9MovesTheSlotC17) {
  // GIVEN the generator's 16-vehicle team: a prism payload of circumradius 2.7 m whose cable
  //       lines all meet in one point 5.3 m below it, so that no tension acts on its swing
  //       about that point (docs/paper-notes.md, C17), started 0.6 m off in x
  TeamSpec spec;
  spec.num_uavs = 16;
  spec.duration = 20.0;
  scale_payload_to_team(spec);  // N > 8: cotrans init's prism, 1.5 m between neighbours
  Scenario c9 = generate_ok(spec);
  c9.initial.payload_position.x() += 0.6;
  ASSERT_FALSE(finalize_scenario(c9));
  Scenario c17 = c9;
  c17.controller.corrections.swing_moves_slot = true;  // use_C17: 1
  // WHEN flown with C9's command as a velocity (the default) and as a moving slot (C17)
  MemorySink sink_c9, sink_c17;
  const Summary r9 = simulate(c9, &sink_c9, {});
  const Summary r17 = fly("wide payload, C17", c17, sink_c17);
  const double late9 = horizontal_payload_error(sink_c9, 12.0, 20.0);
  const double late17 = horizontal_payload_error(sink_c17, 12.0, 20.0);
  std::cout << "[wide-swing] largest horizontal payload error over 12-20 s: C9 " << late9
            << " m, C17 " << late17 << " m; C9 held " << r9.constraints_held << "\n";
  // THEN with C17 the swing has died out where with C9 alone it still rings: the tracking
  //      law no longer pulls the vehicles back from the swing's command
  EXPECT_LT(late17, 0.5 * late9);
  EXPECT_LT(r17.payload.worst_ratio, 1.0);
}

}  // namespace
}  // namespace cotrans
