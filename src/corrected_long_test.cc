// Closed-loop evidence for the corrected design beyond Section V (docs/paper-notes.md,
// "Beyond Section V"): N = 3 and N = 6, another payload, another path with a moving attitude
// reference, a heterogeneous team, each flown 40 s with every objective checked; and a deliberately
// infeasible funnel whose crossing must be detected and reported with its time.
//
// The scenarios are built in code by the formation generator (include/cotrans/formation.h),
// every one started OFF its formation (a rigid offset of the whole team, so every tracking
// error starts at |offset| and the convergence is exercised, not only the holding). The
// heterogeneous team is flown from its file form (dumped by the io layer and loaded back
// through the YAML loader), as a user's file would be.
//
// Objectives checked on every flight (Summary of simulate(), which checks the constraints at
// every accepted integration step, and the logged rows as a cross-check):
//  - every constraint (11)-(13) held for the whole duration, the run completed, no
//    numerical failure, Assumption 5 never left;
//  - maxima of d_eL and d_ei over the last 10 s below half the final bound (0.1 m);
//  - commanded thrust within [0, F_Mi] at every control sample (none clamped);
//  - cables taut throughout: no slack event, least tension over the run > 0.
//
// Label "long" (the file name): runs in the Release CI run, skipped under sanitizers.
// Each 40 s flight takes about 0.5-1.5 s in Release.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cotrans/formation.h"
#include "cotrans/simulate.h"
#include "io/scenario_json.h"
#include "io/scenario_yaml.h"
#include "testing/closed_loop.h"

namespace cotrans {
namespace {

using testing::MemorySink;
using testing::RowRatios;
using testing::row_ratios;

Scenario generate_ok(const TeamSpec& spec) {
  std::string error;
  std::optional<Scenario> s = generate_scenario(spec, &error);
  EXPECT_TRUE(s.has_value()) << error;
  return s ? std::move(*s) : Scenario{};
}

/// One line with the Summary's numbers, for the record (ctest --verbose shows it).
void print_summary(const std::string& name, const Summary& r) {
  std::cout << "[" << name << "] held=" << r.constraints_held << " t=" << r.simulated_time
            << " worst d/Omega payload=" << r.payload.worst_ratio << " uav=" << r.uav.worst_ratio
            << " separation=" << r.separation.worst_ratio
            << " last10 d_eL=" << r.d_eL.last_10s_max.value_or(NAN)
            << " d_ei=" << r.d_ei.last_10s_max.value_or(NAN)
            << " |d_eij|=" << r.d_eij_abs.last_10s_max.value_or(NAN)
            << " att L/i=" << r.payload_attitude_error.last_10s_max.value_or(NAN) << "/"
            << r.uav_attitude_error.last_10s_max.value_or(NAN) << " F=[" << r.min_commanded_thrust
            << ", " << r.max_commanded_thrust << "] sat=" << r.time_saturated
            << " Tmin=" << r.min_tension << " slack=" << r.slack_events
            << " wall=" << r.wall_time << " s\n";
}

/// Every objective of the corrected design on one completed flight (see the file comment). `sink`
/// holds the logged rows of the same run: they must agree with the Summary.
void expect_every_objective(const Scenario& s, const Summary& r, const MemorySink& sink) {
  const int N = s.model.num_uavs();
  // Constraints (11)-(13) at every integration step, for the whole duration.
  EXPECT_FALSE(r.numerical_failure) << r.numerical_failure.value_or("") << " at t = "
                                    << r.numerical_failure_time;
  EXPECT_TRUE(r.constraints_held);
  EXPECT_FALSE(r.first_violation) << "first violation: "
                                  << (r.first_violation ? family_name(r.first_violation->family) : "")
                                  << " at t = " << (r.first_violation ? r.first_violation->time : 0.0);
  EXPECT_TRUE(r.completed);
  EXPECT_NEAR(r.simulated_time, s.duration, 1e-9);
  EXPECT_LT(r.payload.worst_ratio, 1.0);
  EXPECT_LT(r.uav.worst_ratio, 1.0);
  EXPECT_LT(r.separation.worst_ratio, 1.0);
  EXPECT_EQ(r.attitude_assumption_samples, 0);
  // Last 10 s: d_eL and every d_ei below half of the final bound.
  ASSERT_TRUE(r.d_eL.last_10s_max.has_value());
  ASSERT_TRUE(r.d_ei.last_10s_max.has_value());
  EXPECT_LT(*r.d_eL.last_10s_max, 0.5 * s.constraints.payload.end);
  EXPECT_LT(*r.d_ei.last_10s_max, 0.5 * s.constraints.uav.end);
  // Commanded thrust within [0, F_Mi]: never clamped at any control sample.
  double F_M_min = std::numeric_limits<double>::infinity();
  for (const QuadrotorModel& q : s.model.quadrotors) F_M_min = std::min(F_M_min, q.max_thrust);
  EXPECT_GE(r.min_commanded_thrust, 0.0);
  EXPECT_LE(r.max_commanded_thrust, F_M_min);
  EXPECT_EQ(r.time_saturated, 0.0);
  // Cables taut throughout.
  EXPECT_EQ(r.slack_events, 0);
  EXPECT_GT(r.min_tension, 0.0);

  // Cross-check on the logged rows (100 Hz): inside every bound, each vehicle's commanded
  // thrust within its own [0, F_Mi], every cable pulling, no cable counted slack.
  ASSERT_GT(sink.rows().size(), 100u);
  EXPECT_NEAR(sink.rows().back()[0], s.duration, 1e-9);
  const int c_slack = sink.col("slack_count");
  for (const std::vector<double>& row : sink.rows()) {
    const RowRatios q = row_ratios(sink, row, N);
    ASSERT_LT(q.max(), 1.0) << "t = " << row[0];
    ASSERT_EQ(row[static_cast<size_t>(c_slack)], 0.0) << "t = " << row[0];
    for (int i = 1; i <= N; ++i) {
      const std::string k = std::to_string(i);
      const double F = row[static_cast<size_t>(sink.col("F" + k))];
      const double T = row[static_cast<size_t>(sink.col("T" + k))];
      ASSERT_GE(F, 0.0) << "F" << k << " at t = " << row[0];
      ASSERT_LE(F, s.model.quadrotors[static_cast<size_t>(i - 1)].max_thrust)
          << "F" << k << " at t = " << row[0];
      ASSERT_GT(T, 0.0) << "T" << k << " at t = " << row[0];
    }
  }
}

/// Flies s (must pass preflight) and checks every objective.
Summary fly_and_check(const std::string& name, const Scenario& s, MemorySink& sink) {
  EXPECT_FALSE(preflight(s)) << preflight(s).value_or("");
  const Summary r = simulate(s, &sink, {});
  print_summary(name, r);
  expect_every_objective(s, r, sink);
  return r;
}

// ---------------------------------------------------------------------------------------
// (a), (b): team sizes

TEST(CorrectedClosedLoop, ThreeVehiclesConvergeFromAnOffsetStartAndHoldEveryConstraint) {
  // GIVEN a generated team of 3 (the fewest that give rank(P) = 6; every cable is needed for
  //       the wrench, no redundancy), started 1.24 m off its formation (whole team rigidly
  //       offset by (1, -0.6, 0.4) m), on the generator's default path for 40 s
  TeamSpec spec;
  spec.num_uavs = 3;
  spec.initial_offset = Vec3(1.0, -0.6, 0.4);
  const Scenario s = generate_ok(spec);
  ASSERT_EQ(s.model.num_uavs(), 3);
  // WHEN flown by the corrected law
  MemorySink sink;
  fly_and_check("N=3", s, sink);
  // THEN every objective holds (expect_every_objective). Can fail: with three cables the
  //      allocation (35) has no null space to absorb a wrench error, so a wrong sign or frame
  //      in the tensions, or an attitude loop too slow to tilt, shows as a crossing, a slack
  //      cable or a tail error above 0.1 m.
}

TEST(CorrectedClosedLoop, SixVehiclesConvergeFromAnOffsetStartAndHoldEveryConstraint) {
  // GIVEN a generated team of 6 (15 separation pairs, a 12-dimensional null space of P),
  //       started 1.24 m off its formation, default path, 40 s
  TeamSpec spec;
  spec.num_uavs = 6;
  spec.initial_offset = Vec3(1.0, -0.6, 0.4);
  const Scenario s = generate_ok(spec);
  ASSERT_EQ(s.model.num_uavs(), 6);
  // WHEN flown by the corrected law
  MemorySink sink;
  fly_and_check("N=6", s, sink);
  // THEN every objective holds. Can fail: the separation terms of 15 pairs superpose in each
  //      vehicle's alpha_pi (C4); a pair term with the wrong sign or weight, or internal
  //      forces that fight the formation's, crosses (13) or slackens a cable (an earlier
  //      design failed N = 6 within 4 s).
}

// ---------------------------------------------------------------------------------------
// (c): another payload

TEST(CorrectedClosedLoop, HeavierElongatedPayloadIsCarriedWithinEveryConstraint) {
  // GIVEN a heavier, elongated box: 6 kg (3x Section V's, 1.5x the team's mass), sides
  //       2.4 x 0.6 x 0.4 m (attachment points spread along a long thin rim), the uniform
  //       solid's inertia diag(0.26, 2.96, 3.06) kg m^2 (x30 about y and z), 4 vehicles,
  //       started 0.71 m off the formation
  TeamSpec spec;
  spec.num_uavs = 4;
  spec.payload_mass = 6.0;
  spec.box_sides = Vec3(2.4, 0.6, 0.4);
  spec.initial_offset = Vec3(0.5, 0.5, 0.0);
  const Scenario s = generate_ok(spec);
  ASSERT_NEAR(s.model.payload.mass, 6.0, 0.0);
  ASSERT_GT(s.model.payload.inertia(2, 2), 10.0 * 0.2388);  // far from Section V's J_L
  // WHEN flown by the corrected law (which knows m_L but not J_L, Assumption 3)
  MemorySink sink;
  fly_and_check("heavy elongated payload", s, sink);
  // THEN every objective holds. Can fail: the cables carry ~15 N each (3x the default team's)
  //      and lean along an elongated rim, so a thrust law that distorts the horizontal part
  //      of u_i (e.g. a tilt cap acting below its limit) leaves a steady UAV offset that
  //      grows with the tension; a payload attitude law that needs J_L diverges here.
}

// ---------------------------------------------------------------------------------------
// (d): another path, with a moving attitude reference

TEST(CorrectedClosedLoop, FigureEightWithClimbAndMovingAttitudeReferenceIsTracked) {
  // GIVEN a figure-eight with a climb, x = 3 sin(0.2 t), y = 1.5 sin(0.4 t),
  //       z = -2 - 0.05 t (up to 0.85 m/s, 0.25 m/s^2), a payload attitude reference with
  //       roll 0.1 sin(0.3 t), pitch 0.08 sin(0.25 t) and a yaw ramp 0.05 t (2 rad over the
  //       flight, so the payload frame L turns far from the world frame), the UAVs' yaw
  //       following it, 4 vehicles started 0.5 m off the formation
  TeamSpec spec;
  spec.num_uavs = 4;
  spec.path = {"3*sin(0.2*t)", "1.5*sin(0.4*t)", "-2 - 0.05*t"};
  spec.payload_euler = {"0.1*sin(0.3*t)", "0.08*sin(0.25*t)", "0.05*t"};
  spec.uav_yaw = "0.05*t";
  spec.initial_offset = Vec3(0.3, -0.3, 0.28);
  const Scenario s = generate_ok(spec);
  // WHEN flown by the corrected law
  MemorySink sink;
  const Summary r = fly_and_check("figure-eight, moving attitude", s, sink);
  // THEN every objective holds, and the payload follows its attitude reference: the yaw
  //      really turned (the last row's psi_L is within 0.05 rad of psi_dL = 2 rad) and the
  //      attitude error of the last 10 s is below 0.05 rad.
  //      Can fail: this is the frame check of e_i against e_di. The allocation (35) works in
  //      the payload frame (e_i = R_L^T n_i) while the formation's e_di and the measured n_i
  //      are world vectors; at Theta_L = 0 (every other test) the two frames coincide and a
  //      missing R_L or R_dL is invisible. Here a 2 rad yaw turns such a mistake into
  //      tensions pulling the wrong way: the payload's position and attitude errors grow and
  //      (11) or a cable fails.
  ASSERT_TRUE(r.payload_attitude_error.last_10s_max.has_value());
  EXPECT_LT(*r.payload_attitude_error.last_10s_max, 0.05);
  const std::vector<double>& last = sink.rows().back();
  EXPECT_NEAR(last[static_cast<size_t>(sink.col("psidL"))], 0.05 * s.duration, 1e-9);
  EXPECT_NEAR(last[static_cast<size_t>(sink.col("psiL"))],
              last[static_cast<size_t>(sink.col("psidL"))], 0.05);
}

// ---------------------------------------------------------------------------------------
// (e): a heterogeneous team

TEST(CorrectedClosedLoop, HeterogeneousTeamFlownFromItsFileHoldsEveryConstraint) {
  // GIVEN a team of 5 with unequal vehicles: masses 0.7-1.5 kg, cable lengths 3.0-2.0 m (the
  //       heaviest on the shortest cable), inertias scaled 0.7-1.5 about x and y and unequal
  //       about z; re-placed on its (now unequal) formation, funnels re-chosen, the initial
  //       estimates rho_hat_mi0 taken from the new masses; started 0.5 m off the formation;
  //       then written in the file format (io layer) and loaded back through the YAML loader,
  //       so the flight is the one a user's file gives
  TeamSpec spec;
  spec.num_uavs = 5;
  spec.initial_offset = Vec3(0.3, -0.4, 0.0);
  Scenario built = generate_ok(spec);
  const int N = 5;
  for (int i = 0; i < N; ++i) {
    QuadrotorModel& q = built.model.quadrotors[static_cast<size_t>(i)];
    const double f = 0.7 + 0.2 * i;  // 0.7 .. 1.5
    q.mass = f;
    q.cable_length = 3.0 - 0.25 * i;
    q.inertia = Vec3(0.109 * f, 0.103 * f, 0.0625 * (1.3 - 0.1 * i)).asDiagonal();
  }
  built.controller.rho_hat_mi0.assign(static_cast<size_t>(N), std::nan(""));  // m_i (resolved)
  std::string error;
  ASSERT_TRUE(place_on_reference(built, spec.initial_offset, &error)) << error;
  FormationSurvey survey;
  ASSERT_TRUE(survey_formation(built, survey, &error)) << error;
  ASSERT_TRUE(choose_funnels(spec, survey, built.constraints, &error)) << error;
  const auto bad = finalize_scenario(built);
  ASSERT_FALSE(bad) << bad->key << ": " << bad->message;
  const std::string text = io::scenario_to_json(built).dump();
  Scenario s;
  const auto load_error = io::load_scenario_string(text, "heterogeneous.yaml", s);
  ASSERT_FALSE(load_error) << load_error->to_string();
  ASSERT_EQ(s.model.num_uavs(), N);
  EXPECT_EQ(s.model.quadrotors[4].mass, 1.5);
  EXPECT_EQ(s.model.quadrotors[0].cable_length, 3.0);
  EXPECT_EQ(s.controller.rho_hat_mi0[4], 1.5);
  // WHEN flown by the corrected law
  MemorySink sink;
  fly_and_check("heterogeneous N=5", s, sink);
  // THEN every objective holds. Can fail: a law that assumes one mass (g e_z and the
  //      feedforward scaled by a common m, rho_hat_mi starting at 1 kg below the 1.5 kg
  //      vehicle's projection interval) or one cable length (p_di with a common l) puts
  //      unequal vehicles on the wrong spheres around their attachment points: a steady
  //      d_ei above 0.1 m, slack or overloaded cables (an earlier design
  //      failed unequal vehicles within 4 s).
}

// ---------------------------------------------------------------------------------------
// (f): a deliberately infeasible funnel

TEST(CorrectedClosedLoop, FunnelClosingFasterThanTheTeamCanFlyIsReportedWithItsTime) {
  // GIVEN a team of 4 started 3 m off its formation (d_eL(0) = 3 m) with a payload funnel
  //       Omega_dHL = 6.8 exp(-10 t) + 0.2 m (start 7 m), which is below 0.3 m at t = 0.2 s:
  //       meeting it would close 2.7 m in 0.2 s, an average 135 m/s^2 from rest relative to
  //       the reference, while a vehicle's own thrust-to-weight is 7.6 g and the whole
  //       team's centre of mass can accelerate at most (sum F_Mi) / (m_L + sum m_i) + g
  //       = 60 m/s^2. The vehicles' own funnels keep the generator's slow rate.
  TeamSpec spec;
  spec.num_uavs = 4;
  spec.initial_offset = Vec3(3.0, 0.0, 0.0);
  spec.duration = 5.0;  // the crossing comes within 0.2 s; the rest is never flown
  Scenario s = generate_ok(spec);
  s.constraints.payload = BoundSpec{7.0, 0.2, 10.0};
  ASSERT_FALSE(preflight(s)) << preflight(s).value_or("");  // starts inside every funnel
  auto Omega_L = [&](double t) {
    const BoundSpec& b = s.constraints.payload;
    return (b.start - b.end) * std::exp(-b.rate * t) + b.end;
  };
  // The crossing cannot come before the funnel reaches the initial error (to within the
  // 0.1 m the error can change in those first 0.09 s) and must come by t = 0.2 s.
  const double t_lo = std::log((7.0 - 0.2) / (3.0 + 0.1 - 0.2)) / 10.0;  // Omega = 3.1 m
  const double t_hi = 0.2;
  // WHEN flown by the corrected law
  MemorySink sink;
  const Summary r = simulate(s, &sink, {});
  print_summary("infeasible funnel", r);
  // THEN the crossing is detected and reported, not hidden: the verdict is "violated", the
  //      run stopped early and did not complete, the first violation is the payload's (11)
  //      (no vehicle index), at a time in [t_lo, t_hi] where d_eL = Omega_dHL, and the
  //      output is complete up to it: one row every 0.01 s from t = 0, each inside every
  //      bound before the crossing, and a last row at the end of the crossing's control
  //      period that shows it.
  //      Can fail: a monitor that checks only output samples reports it late (or never, if
  //      the law pulls the error back inside before the next sample); a run that does not
  //      stop flies on with undefined barriers (NaN, or a "held" verdict from clamped
  //      ratios); a run that stops without logging hides where it went wrong.
  EXPECT_FALSE(r.numerical_failure) << r.numerical_failure.value_or("");
  EXPECT_FALSE(r.constraints_held);
  EXPECT_FALSE(r.completed);
  EXPECT_FALSE(r.payload.held);
  ASSERT_TRUE(r.first_violation.has_value());
  EXPECT_EQ(r.first_violation->family, ConstraintFamily::kPayload);
  EXPECT_TRUE(r.first_violation->indices.empty());
  const double t_v = r.first_violation->time;
  EXPECT_GE(t_v, t_lo);
  EXPECT_LE(t_v, t_hi);
  EXPECT_GE(r.first_violation->ratio, 1.0);
  EXPECT_LT(r.first_violation->ratio, 1.01);  // caught within the step it happened
  EXPECT_GE(r.payload.worst_ratio, 1.0);
  EXPECT_LE(t_v, r.simulated_time + 1e-12);
  EXPECT_LT(r.simulated_time, t_v + 1.0 / s.simulation.control_rate + 1e-9);
  // The output: regular rows from 0 up to the crossing, then the row that shows it.
  const std::vector<std::vector<double>>& rows = sink.rows();
  ASSERT_GE(rows.size(), 3u);
  const double dt_out = 1.0 / s.simulation.output_rate;
  EXPECT_EQ(rows.front()[0], 0.0);
  const size_t n_regular = rows.size() - 1;
  EXPECT_EQ(n_regular, static_cast<size_t>(std::floor(t_v / dt_out)) + 1);
  for (size_t k = 0; k < n_regular; ++k) {
    EXPECT_NEAR(rows[k][0], static_cast<double>(k) * dt_out, 1e-9);
    EXPECT_LT(row_ratios(sink, rows[k], 4).max(), 1.0) << "t = " << rows[k][0];
  }
  const std::vector<double>& last = rows.back();
  EXPECT_NEAR(last[0], r.simulated_time, 1e-12);
  EXPECT_GE(row_ratios(sink, last, 4).payload, 1.0);
  EXPECT_NEAR(last[static_cast<size_t>(sink.col("OmegaL"))], Omega_L(last[0]), 1e-9);
  // At the crossing the payload is still far from its reference: the funnel closed on it.
  EXPECT_GT(last[static_cast<size_t>(sink.col("deL"))], 2.0);
}

}  // namespace
}  // namespace cotrans
