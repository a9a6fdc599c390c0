// Tests of the hybrid integrators (docs/paper-notes.md, "Plant — integration and events"):
// conservation and its order, cable length while taut, slack release and re-tautening per cable,
// Zeno robustness, elastic -> rigid convergence, dopri5 against RK4, landing on t_end and on
// events, failures by name, and no heap allocation inside advance(); the feedback integration
// (continuous control mode) against an analytic closed loop, bit-for-bit against a held input,
// stage by stage, its failures, and no heap allocation inside advance_feedback().
#include "cotrans/integrate.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "testing/alloc_guard.h"  // defines the counting allocator: this file only

namespace cotrans {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

Eigen::VectorXd cable_excess(const Model& model, const Eigen::VectorXd& x) {
  Eigen::VectorXd g, g_dot;
  cable_kinematics(model, x, g, g_dot);
  return g;
}

Vec3 uav_acceleration(const PlantOutput& out, int i) {
  return out.x_dot.segment<3>(kBodyStateSize * (i + 1) + 3);
}

/// Advances in ZOH windows of `window` seconds, the input recomputed by `input_at(t, in)`.
template <class InputAt>
bool fly(Integrator& integ, State& s, PlantInput& in, double t_end, double window,
         InputAt&& input_at, const StepObserver& obs = {}) {
  while (s.t < t_end - 1e-12) {
    input_at(s.t, in);
    const double t_next = std::min(t_end, s.t + window);
    if (!integ.advance(s, in, t_next, obs)) return false;
  }
  return true;
}

// ---------------------------------------------------------------- a spinning team, no gravity

/// Three quadrotors around a payload in zero gravity, cables radial in the payload's x-y
/// plane, everything rotating as one rigid body about a mostly vertical axis: g_i = 0 and
/// g_i' = 0 exactly at t = 0, and centrifugal tension (~10 N) keeps every cable taut while the
/// tilted spin makes the motion non-trivial (nutation, cable swing). Asymmetric on purpose.
struct Spinning {
  Model model;
  State state;
  explicit Spinning(double spin = 3.0) : state(3) {
    model.gravity = 0.0;
    model.payload.mass = 2.0;
    model.payload.inertia << 0.10, 0.01, -0.005,  //
        0.01, 0.14, 0.008,                        //
        -0.005, 0.008, 0.22;
    const double angle[3] = {0.0, 2.0, 4.3}, radius[3] = {0.4, 0.5, 0.35};
    const double z[3] = {0.02, -0.03, 0.0}, length[3] = {1.0, 1.2, 0.9}, mass[3] = {1.0, 0.8, 1.2};
    for (int i = 0; i < 3; ++i) {
      QuadrotorModel q;
      q.mass = mass[i];
      q.inertia = Vec3(0.011, 0.012, 0.02).asDiagonal();
      q.max_thrust = 75.0;
      q.cable_length = length[i];
      q.attachment = Vec3(radius[i] * std::cos(angle[i]), radius[i] * std::sin(angle[i]), z[i]);
      model.quadrotors.push_back(q);
    }
    const Vec3 Omega_W(0.2, -0.15, spin);  // rigid-body spin, world frame
    set_body(state.x, 0, Vec3::Zero(), Vec3::Zero(), Quat::Identity(), Omega_W);
    for (int i = 0; i < 3; ++i) {
      const Vec3 radial(std::cos(angle[i]), std::sin(angle[i]), 0.0);
      const Vec3 p_i = model.quadrotors[i].attachment + length[i] * radial;  // n_i = -radial
      set_body(state.x, i + 1, p_i, Omega_W.cross(p_i), Quat::Identity(), Omega_W);
    }
  }
};

struct Drift {
  double energy = 0.0, momentum = 0.0, linear = 0.0;
  long slack_events = 0;
};

Drift spin_drift(double dt, double t_end) {
  Spinning sp;
  IntegratorSettings set;
  set.dt = dt;
  Integrator integ(sp.model, set);
  const SystemInvariants I0 = system_invariants(sp.model, sp.state.x);
  Drift d;
  const StepObserver obs = [&](const State& s, const PlantOutput&) {
    const SystemInvariants I = system_invariants(sp.model, s.x);
    d.energy = std::max(d.energy, std::abs(I.kinetic_energy - I0.kinetic_energy) /
                                      I0.kinetic_energy);
    d.momentum = std::max(d.momentum, (I.angular_momentum - I0.angular_momentum).norm() /
                                          I0.angular_momentum.norm());
    d.linear = std::max(d.linear, (I.linear_momentum - I0.linear_momentum).norm());
  };
  PlantInput in(3);  // zero thrust, zero torque
  EXPECT_TRUE(integ.advance(sp.state, in, t_end, obs)) << integ.error();
  d.slack_events = integ.stats().slack_events;
  return d;
}

TEST(Integrator, SpinningTeamConservesEnergyAndMomentumAtFourthOrder) {
  // GIVEN a team spinning in zero gravity with zero thrust, cables held taut by the rotation
  // WHEN RK4 integrates 10 s at dt = 2e-3 s, and again at 4e-3 s
  const Drift fine = spin_drift(2e-3, 10.0);
  const Drift coarse = spin_drift(4e-3, 10.0);
  // THEN no cable ever goes slack, kinetic energy and angular momentum stay within 1e-6
  // relative and linear momentum to round-off (internal forces cancel in every stage),
  EXPECT_EQ(fine.slack_events, 0);
  EXPECT_LT(fine.energy, 1e-6);
  EXPECT_LT(fine.momentum, 1e-6);
  EXPECT_LT(fine.linear, 1e-12);
  // AND halving dt shrinks the drift by at least 2^3.5 (fourth order)
  const double order_E = std::log2(coarse.energy / fine.energy);
  const double order_H = std::log2(coarse.momentum / fine.momentum);
  EXPECT_GE(order_E, 3.5) << "energy drift " << coarse.energy << " -> " << fine.energy;
  EXPECT_GE(order_H, 3.5) << "momentum drift " << coarse.momentum << " -> " << fine.momentum;
  RecordProperty("energy_drift", sci(coarse.energy) + " " + sci(fine.energy));
  RecordProperty("momentum_drift", sci(coarse.momentum) + " " + sci(fine.momentum));
  RecordProperty("linear_momentum_drift", sci(fine.linear));
  RecordProperty("order_energy", sci(order_E));
  RecordProperty("order_momentum", sci(order_H));
}

// ---------------------------------------------------------------- a hovering team, gravity

/// Four quadrotors above the corners of a payload, each cable leaning out by `beta` from the
/// vertical (n_i = -sin(beta) u_i + cos(beta) e_z, u_i the corner's outward direction), and
/// each vehicle tilted so that its thrust balances its weight and its cable: the analytic
/// equilibrium T_i = m_L g / (4 cos beta), F_i = |m_i g e_z + T_i n_i|. beta = 0: vertical
/// cables, T_i = m_L g / 4. The lean puts an internal (spreading) force into the cables.
struct HoverTeam {
  Model model;
  State state;
  std::vector<double> hover;  ///< F_i of the equilibrium
  std::vector<Quat> attitude;  ///< q_WB_i of the equilibrium
  explicit HoverTeam(CableKind kind = CableKind::kRigid, double beta = 0.5) : state(4) {
    model.gravity = 9.81;
    model.payload.mass = 2.0;
    model.payload.inertia = Vec3(0.05, 0.06, 0.1).asDiagonal();
    model.cables.kind = kind;
    const double sx[4] = {1, -1, -1, 1}, sy[4] = {1, 1, -1, -1};
    const Vec3 p_L(0.0, 0.0, 5.0);
    const double T = model.payload.mass * model.gravity / (4.0 * std::cos(beta));
    set_body(state.x, 0, p_L, Vec3::Zero(), Quat::Identity(), Vec3::Zero());
    for (int i = 0; i < 4; ++i) {
      QuadrotorModel q;
      q.mass = 1.0;
      q.inertia = Vec3(0.0109, 0.0103, 0.0165).asDiagonal();
      q.max_thrust = 75.0;
      q.cable_length = 1.0;
      q.attachment = Vec3(0.3 * sx[i], 0.25 * sy[i], -0.05);
      model.quadrotors.push_back(q);
      const Vec3 u = Vec3(sx[i] * 0.3, sy[i] * 0.25, 0.0).normalized();
      const Vec3 n = -std::sin(beta) * u + std::cos(beta) * Vec3::UnitZ();
      const Vec3 f = q.mass * model.gravity * Vec3::UnitZ() + T * n;  // = F_i R_i e_z
      hover.push_back(f.norm());
      attitude.push_back(Quat::FromTwoVectors(Vec3::UnitZ(), f.normalized()));
      set_body(state.x, i + 1, p_L + q.attachment - q.cable_length * n, Vec3::Zero(),
               attitude.back(), Vec3::Zero());
    }
  }
};

/// A smooth, all-taut flight of the leaning team: thrusts +-4% around hover (cosines, so the
/// forced response has no secular drift), small wiggle torques on top of a PD that holds each
/// vehicle near its hover attitude; the team heaves and wanders by decimetres.
void smooth_flight_input(const HoverTeam& h, const State& s, double t, PlantInput& in) {
  for (int i = 0; i < 4; ++i) {
    in.thrust[i] = h.hover[i] * (1.0 + 0.04 * std::cos((1.3 + 0.4 * i) * t));
    const BodyView b = body(s.x, i + 1);
    const Vec3 tilt = (h.attitude[i].conjugate() * b.q().normalized()).vec();  // ~ half angle
    const Vec3 wiggle(0.002 * std::sin(2.1 * t + i), 0.002 * std::cos(1.7 * t + 2 * i),
                      0.001 * std::sin(0.9 * t));
    in.torque.col(i) = wiggle - 0.5 * tilt - 0.05 * Vec3(b.w);
  }
}

TEST(Integrator, TautCablesKeepTheirLengthOverALongFlightWithThrusts) {
  // GIVEN the leaning hover team flown for 20 s with varying thrusts and attitude torques,
  // inputs held for 10 ms windows; RK4 at dt = 1e-3 s, and dopri5 at its default tolerances
  for (const IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5}) {
    SCOPED_TRACE(kind == IntegratorKind::kRk4 ? "rk4" : "dopri5");
    HoverTeam h;
    IntegratorSettings set;
    set.kind = kind;
    set.max_steps = 1000;  // per window
    Integrator integ(h.model, set);
    double worst = 0.0, min_tension = 1e9, travel = 0.0;
    const Vec3 p0 = body(h.state.x, 0).p;
    const StepObserver obs = [&](const State& s, const PlantOutput& out) {
      const Eigen::VectorXd g = cable_excess(h.model, s.x);
      for (int i = 0; i < 4; ++i) {
        if (s.taut[i]) worst = std::max(worst, std::abs(g[i]));
        min_tension = std::min(min_tension, out.tension[i]);
      }
      travel = std::max(travel, (Vec3(body(s.x, 0).p) - p0).norm());
    };
    PlantInput in(4);
    // WHEN it flies
    ASSERT_TRUE(fly(integ, h.state, in, 20.0, 0.01,
                    [&](double t, PlantInput& u) { smooth_flight_input(h, h.state, t, u); }, obs))
        << integ.error();
    // THEN every cable stays taut with positive tension, its length within 1e-6 of l_i,
    // and the flight really moved the payload
    EXPECT_EQ(integ.stats().slack_events, 0);
    EXPECT_GT(min_tension, 0.5);
    EXPECT_LT(worst, 1e-6);
    EXPECT_GT(travel, 0.05);
    const std::string k = kind == IntegratorKind::kRk4 ? "rk4_" : "dopri5_";
    RecordProperty(k + "max_abs_g", sci(worst));
    RecordProperty(k + "min_tension", sci(min_tension));
    RecordProperty(k + "travel", sci(travel));
    RecordProperty(k + "steps", std::to_string(integ.stats().steps));
  }
}

// ---------------------------------------------------------------- slack and re-taut per cable

struct Switch {
  int cable;
  bool to_taut;
  double t;
};

struct ReleaseResult {
  std::vector<Switch> switches;   ///< every flag change, in order
  double worst_free_accel = 0.0;  ///< |a_i - (g e_z - F_i/m_i R_i e_z)| while slack
  double worst_slack_tension = 0.0;
  double event_g = 1.0;           ///< |g_i| at the landed slack -> taut event of the cable
  double event_time_error = 1.0;  ///< |stats.last_event_time - t| at that event
  long slack_steps = 0;
  double min_dt_seen = 1.0;
};

/// Cable `cable` of the leaning hover team: its UAV's thrust is cut for 0.1 s (it falls, the
/// cable goes slack), then 1.3 x hover until the cable is caught again, then hover; the
/// flight ends 50 ms after the catch.
ReleaseResult release_and_retaut(IntegratorKind kind, int cable) {
  HoverTeam h;
  IntegratorSettings set;
  set.kind = kind;
  Integrator integ(h.model, set);
  ReleaseResult r;
  std::vector<char> prev = h.state.taut;
  double t_prev = 0.0, t_caught = -1.0;
  PlantInput in(4);
  const StepObserver obs = [&](const State& s, const PlantOutput& out) {
    r.min_dt_seen = std::min(r.min_dt_seen, s.t - t_prev);
    t_prev = s.t;
    for (int i = 0; i < 4; ++i)
      if (s.taut[i] != prev[i]) r.switches.push_back({i, s.taut[i] != 0, s.t});
    if (s.taut[cable] && !prev[cable] && t_caught < 0.0) {  // the catch: landed on?
      t_caught = s.t;
      r.event_g = std::abs(cable_excess(h.model, s.x)[cable]);
      r.event_time_error = std::abs(integ.stats().last_event_time - s.t);
    }
    if (!s.taut[cable]) {
      ++r.slack_steps;
      const Mat3 R_i = body(s.x, cable + 1).R();
      const Vec3 expected = h.model.gravity * Vec3::UnitZ() -
                            (out.thrust_applied[cable] / h.model.quadrotors[cable].mass) *
                                R_i.col(2);
      r.worst_free_accel =
          std::max(r.worst_free_accel, (uav_acceleration(out, cable) - expected).norm());
      r.worst_slack_tension = std::max(r.worst_slack_tension, std::abs(out.tension[cable]));
    }
    prev = s.taut;
  };
  while (h.state.t < 1.0 - 1e-12 && !(t_caught >= 0.0 && h.state.t > t_caught + 0.05)) {
    for (int i = 0; i < 4; ++i) in.thrust[i] = h.hover[i];
    if (h.state.t < 0.1)
      in.thrust[cable] = 0.0;
    else if (t_caught < 0.0)
      in.thrust[cable] = 1.3 * h.hover[cable];
    if (!integ.advance(h.state, in, h.state.t + 0.01, obs)) {
      ADD_FAILURE() << integ.error();
      break;
    }
  }
  return r;
}

class PerCable : public ::testing::TestWithParam<std::tuple<IntegratorKind, int>> {};

TEST_P(PerCable, ASlackCableReleasesItsUavAndItsOwnEventIsLandedOn) {
  // GIVEN the leaning hover team and one cable (each of the four in turn, RK4 and dopri5)
  const auto [kind, cable] = GetParam();
  // WHEN that cable's UAV drops its thrust, falls towards the payload, then climbs back
  const ReleaseResult r = release_and_retaut(kind, cable);
  // THEN the first switch is that cable going slack and the second is that cable becoming
  // taut again: its own guard fired, no other cable's
  ASSERT_GE(r.switches.size(), 2u);
  EXPECT_EQ(r.switches[0].cable, cable);
  EXPECT_FALSE(r.switches[0].to_taut);
  EXPECT_EQ(r.switches[1].cable, cable);
  EXPECT_TRUE(r.switches[1].to_taut);
  // AND while slack the UAV moves freely: no tension, acceleration = gravity + own thrust
  EXPECT_GT(r.slack_steps, 20);
  EXPECT_EQ(r.worst_slack_tension, 0.0);
  EXPECT_LT(r.worst_free_accel, 1e-12);
  // AND the event time is landed on: g_i = 0 to 1e-9 at the state of the event, and time
  // always advanced
  EXPECT_LT(r.event_g, 1e-9);
  EXPECT_EQ(r.event_time_error, 0.0);
  EXPECT_GT(r.min_dt_seen, 0.0);
}

INSTANTIATE_TEST_SUITE_P(
    Integrator, PerCable,
    ::testing::Combine(::testing::Values(IntegratorKind::kRk4, IntegratorKind::kDopri5),
                       ::testing::Values(0, 1, 2, 3)),
    [](const ::testing::TestParamInfo<PerCable::ParamType>& p) {
      return std::string(std::get<0>(p.param) == IntegratorKind::kRk4 ? "Rk4" : "Dopri5") +
             "Cable" + std::to_string(std::get<1>(p.param) + 1);
    });

TEST(Integrator, RetauteningConservesMomentumAndDoesNotCreateEnergy) {
  // GIVEN the spinning team in zero gravity, UAV 2 (cable index 1, not the last) thrown
  // towards the payload at 1.5 m/s along its cable: the cable goes slack, the UAV flies
  // straight, and the rotating attachment point catches it again
  for (const IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5}) {
    SCOPED_TRACE(kind == IntegratorKind::kRk4 ? "rk4" : "dopri5");
    Spinning sp;
    const int c = 1;
    const Vec3 n_c = -Vec3(std::cos(2.0), std::sin(2.0), 0.0);
    sp.state.x.segment<3>(kBodyStateSize * (c + 1) + 3) += 1.5 * n_c;
    IntegratorSettings set;
    set.kind = kind;
    set.dt = 1e-3;
    set.rtol = 1e-10;
    set.atol = 1e-12;
    Integrator integ(sp.model, set);
    const SystemInvariants I0 = system_invariants(sp.model, sp.state.x);
    double E_prev = I0.kinetic_energy, worst_rise = 0.0, worst_drop_at_event = 0.0;
    double worst_L = 0.0, worst_H = 0.0, worst_free = 0.0, worst_g = 0.0;
    long taut_prev = 0, other_events = 0;
    std::vector<char> prev = sp.state.taut;
    const StepObserver obs = [&](const State& s, const PlantOutput& out) {
      const SystemInvariants I = system_invariants(sp.model, s.x);
      const bool event = integ.stats().taut_events > taut_prev;
      taut_prev = integ.stats().taut_events;
      if (event) {
        worst_drop_at_event = std::max(worst_drop_at_event, E_prev - I.kinetic_energy);
        worst_g = std::max(worst_g, std::abs(cable_excess(sp.model, s.x)[c]));
      } else {
        worst_rise = std::max(worst_rise, I.kinetic_energy - E_prev);
      }
      E_prev = I.kinetic_energy;
      worst_L = std::max(worst_L, (I.linear_momentum - I0.linear_momentum).norm());
      worst_H = std::max(worst_H, (I.angular_momentum - I0.angular_momentum).norm() /
                                      I0.angular_momentum.norm());
      if (!s.taut[c]) worst_free = std::max(worst_free, uav_acceleration(out, c).norm());
      for (int i = 0; i < 3; ++i)
        if (i != c && s.taut[i] != prev[i]) ++other_events;
      prev = s.taut;
    };
    // WHEN it is integrated for 2 s
    PlantInput in(3);
    ASSERT_TRUE(integ.advance(sp.state, in, 2.0, obs)) << integ.error();
    // THEN the cable went slack and was caught again, and no other cable switched
    EXPECT_GE(integ.stats().slack_events, 1);
    EXPECT_GE(integ.stats().taut_events, 1);
    EXPECT_EQ(other_events, 0);
    // AND while slack its UAV is free (zero gravity, zero thrust: zero acceleration)
    EXPECT_LT(worst_free, 1e-12);
    // AND linear momentum is conserved to round-off, angular momentum to 1e-8 relative,
    // across the impulses as well
    EXPECT_LT(worst_L, 1e-11);
    EXPECT_LT(worst_H, 1e-8);
    // AND kinetic energy never rises (1e-9 J integration noise) and drops at the inelastic
    // catch (the UAV had a relative velocity along the cable)
    EXPECT_LT(worst_rise, 1e-9);
    EXPECT_GT(worst_drop_at_event, 1e-3);
    EXPECT_LT(worst_g, 1e-9);
  }
}

// ---------------------------------------------------------------- Zeno

TEST(Integrator, ACableOscillatingAtTheSwitchingSurfaceDoesNotStallTime) {
  // GIVEN the team with vertical cables where UAVs 1 and 3 (one diagonal) carry the payload,
  // F = m g + m_L g / 2, and UAVs 2 and 4 only their own weight: cables 2 and 4 sit exactly
  // at the switching surface (taut, zero tension). UAV 2's thrust then cycles every 40 ms:
  // 10 ms at 2% below its weight, 30 ms at 2% above. Its cable keeps leaving the surface by
  // ~2e-5 m (slack below -1e-6 m) and being caught again at ~3 mm/s
  for (const IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5}) {
    SCOPED_TRACE(kind == IntegratorKind::kRk4 ? "rk4" : "dopri5");
    HoverTeam h(CableKind::kRigid, 0.0);
    const double mg = 9.81, carry = mg + 2.0 * 9.81 / 2.0;
    IntegratorSettings set;
    set.kind = kind;
    set.max_steps = 5000;  // per 10 ms window: a stall fails instead of hanging
    Integrator integ(h.model, set);
    PlantInput in(4);
    double t_prev = 0.0, smallest = 1.0;
    long observed = 0;
    const StepObserver obs = [&](const State& s, const PlantOutput&) {
      smallest = std::min(smallest, s.t - t_prev);
      t_prev = s.t;
      ++observed;
    };
    auto input_at = [&](double t, PlantInput& u) {
      u.thrust << carry, mg, carry, mg;
      u.torque.setZero();
      const double phase = t - 0.04 * std::floor(t / 0.04 + 1e-9);
      u.thrust[1] = mg * (phase < 0.01 - 1e-9 ? 0.98 : 1.02);
    };
    // WHEN it is integrated for 2 s
    ASSERT_TRUE(fly(integ, h.state, in, 2.0, 0.01, input_at, obs)) << integ.error();
    // THEN time reaches t_end exactly, every step advanced by at least min_dt, the cable
    // really switched many times, and the number of steps stays bounded (an event costs a
    // few extra steps, not a stall)
    EXPECT_EQ(h.state.t, 2.0);
    EXPECT_GE(smallest, set.min_dt);
    EXPECT_GE(integ.stats().taut_events, 10);
    EXPECT_GE(integ.stats().slack_events, 10);
    EXPECT_EQ(observed, integ.stats().steps);
    const long budget = kind == IntegratorKind::kRk4 ? 2000 : 20000;
    EXPECT_LT(integ.stats().steps, budget + 3 * integ.stats().taut_events);
    RecordProperty(kind == IntegratorKind::kRk4 ? "rk4_taut_events" : "dopri5_taut_events",
                   std::to_string(integ.stats().taut_events));
  }
}

TEST(Integrator, ASlackCableGrazingItsLengthAtTheStartDoesNotStall) {
  // GIVEN zero gravity, cable 1 marked slack and about to reach its length: once exactly at
  // l_1 at rest, once 2e-12 m short and stretching at 1 m/s (the root lies below dt by 1e-9)
  for (const double gap : {0.0, 2e-12}) {
    SCOPED_TRACE(gap);
    Spinning sp(0.0);
    for (int k = 0; k <= 3; ++k) {
      sp.state.x.segment<3>(kBodyStateSize * k + 3).setZero();
      sp.state.x.segment<3>(kBodyStateSize * k + 10).setZero();
    }
    sp.state.x.segment<3>(kBodyStateSize * 1) -= gap * Vec3::UnitX();  // UAV 1 at a_1 + l_1 x
    if (gap > 0.0) sp.state.x.segment<3>(kBodyStateSize * 1 + 3) = Vec3(1.0, 0, 0);
    sp.state.taut[0] = 0;
    Integrator integ(sp.model, IntegratorSettings{});
    PlantInput in(3);
    // WHEN it is advanced by 10 ms
    ASSERT_TRUE(integ.advance(sp.state, in, 0.01)) << integ.error();
    // THEN it gets there in a bounded number of steps, and the cable is taut
    EXPECT_EQ(sp.state.t, 0.01);
    EXPECT_LE(integ.stats().steps, 11);
    EXPECT_EQ(integ.stats().taut_events, 1);
    EXPECT_TRUE(sp.state.taut[0]);
  }
}

// ---------------------------------------------------------------- elastic -> rigid

Vec3 payload_after(CableKind kind, double k, double c, double t_end) {
  HoverTeam h(kind);
  h.model.cables.stiffness = k;
  h.model.cables.damping = c;
  IntegratorSettings set;
  set.dt = 1e-4;
  Integrator integ(h.model, set);
  PlantInput in(4);
  EXPECT_TRUE(fly(integ, h.state, in, t_end, 0.01,
                  [&](double t, PlantInput& u) { smooth_flight_input(h, h.state, t, u); }))
      << integ.error();
  return body(h.state.x, 0).p;
}

TEST(Integrator, ElasticCablesConvergeToRigidOnesAsStiffnessGrows) {
  // GIVEN the smooth flight of the hovering team, RK4 at dt = 1e-4 s, elastic cables with
  // k = 1e4, 1e5, 1e6 N/m and damping near critical, c = 2 sqrt(k m), m = 1/3 kg (a UAV
  // against a quarter of the payload)
  const Vec3 rigid = payload_after(CableKind::kRigid, 0, 0, 1.0);
  double d[3];
  const double ks[3] = {1e4, 1e5, 1e6};
  for (int j = 0; j < 3; ++j)
    d[j] = (payload_after(CableKind::kElastic, ks[j], 2.0 * std::sqrt(ks[j] / 3.0), 1.0) - rigid)
               .norm();
  // WHEN the payload positions after 1 s are compared with the rigid model's
  // THEN the difference shrinks monotonically, by at least 3x per decade of stiffness
  // (the static stretch m_L g / (4 k) is 4.9e-4 m at k = 1e4)
  EXPECT_LT(d[1], d[0] / 3.0) << d[0] << " " << d[1];
  EXPECT_LT(d[2], d[1] / 3.0) << d[1] << " " << d[2];
  EXPECT_LT(d[2], 1e-5);
  RecordProperty("elastic_minus_rigid", sci(d[0]) + " " + sci(d[1]) + " " +
                                            sci(d[2]));
}

// ---------------------------------------------------------------- dopri5 against RK4

TEST(Integrator, Dopri5AgreesWithRk4OnASmoothFlight) {
  // GIVEN the smooth flight of the hovering team for 2 s, once with RK4 at dt = 1e-3 s and
  // once with dopri5 at rtol = 1e-10, atol = 1e-12
  HoverTeam a, b;
  IntegratorSettings rk, dp;
  dp.kind = IntegratorKind::kDopri5;
  dp.rtol = 1e-10;
  dp.atol = 1e-12;
  Integrator ia(a.model, rk), ib(b.model, dp);
  PlantInput ua(4), ub(4);
  // WHEN both fly with the same state-dependent inputs
  ASSERT_TRUE(fly(ia, a.state, ua, 2.0, 0.01,
                  [&](double t, PlantInput& u) { smooth_flight_input(a, a.state, t, u); }));
  ASSERT_TRUE(fly(ib, b.state, ub, 2.0, 0.01,
                  [&](double t, PlantInput& u) { smooth_flight_input(b, b.state, t, u); }));
  // THEN every body's position agrees to 1e-10 m and velocity to 1e-9 m/s (measured: 1e-13
  // and 4e-12; the flight is slow, so RK4's h^4 error at 1e-3 s is tiny)
  double dp_max = 0.0, dv_max = 0.0;
  for (int k = 0; k <= 4; ++k) {
    dp_max = std::max(dp_max, (Vec3(body(a.state.x, k).p) - Vec3(body(b.state.x, k).p)).norm());
    dv_max = std::max(dv_max, (Vec3(body(a.state.x, k).v) - Vec3(body(b.state.x, k).v)).norm());
  }
  EXPECT_LT(dp_max, 1e-10);
  EXPECT_LT(dv_max, 1e-9);
  EXPECT_EQ(a.state.t, b.state.t);
  RecordProperty("position_difference", sci(dp_max));
  RecordProperty("velocity_difference", sci(dv_max));
  RecordProperty("dopri5_steps", std::to_string(ib.stats().steps));
}

// ---------------------------------------------------------------- landing, ZOH, failures

TEST(Integrator, AdvanceLandsExactlyOnTEnd) {
  // GIVEN the hovering team at rest, RK4 at dt = 1e-3 s and dopri5
  for (const IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5}) {
    HoverTeam h;
    IntegratorSettings set;
    set.kind = kind;
    Integrator integ(h.model, set);
    PlantInput in(4);
    for (int i = 0; i < 4; ++i) in.thrust[i] = h.hover[i];
    long calls = 0;
    // WHEN advanced to an off-grid time, then to the same time again
    ASSERT_TRUE(integ.advance(h.state, in, 0.0123,
                              [&](const State&, const PlantOutput&) { ++calls; }));
    const long steps = integ.stats().steps;
    ASSERT_TRUE(integ.advance(h.state, in, 0.0123));
    // THEN the state time is exactly t_end, the observer ran once per step, RK4 took 13
    // steps, the second call took none, and the equilibrium held
    EXPECT_EQ(h.state.t, 0.0123);
    EXPECT_EQ(calls, steps);
    if (kind == IntegratorKind::kRk4) {
      EXPECT_EQ(steps, 13);
    }
    EXPECT_EQ(integ.stats().steps, steps);
    EXPECT_LT((Vec3(body(h.state.x, 0).p) - Vec3(0, 0, 5)).norm(), 1e-12);
  }
}

TEST(Integrator, FirstStageIsReusedFromEvaluate) {
  // GIVEN a logger that evaluates the plant at the state before each advance (same input)
  HoverTeam h;
  Integrator integ(h.model, IntegratorSettings{});
  PlantInput in(4);
  for (int i = 0; i < 4; ++i) in.thrust[i] = h.hover[i];
  const PlantOutput& out = integ.evaluate(h.state, in);
  const double T0 = out.tension[0];
  const long before = integ.stats().derivative_calls;
  // WHEN one RK4 step is advanced without an observer, then evaluated and one more advanced
  // with an observer
  ASSERT_TRUE(integ.advance(h.state, in, 1e-3));
  const long first = integ.stats().derivative_calls - before;
  integ.evaluate(h.state, in);
  const long before2 = integ.stats().derivative_calls;
  ASSERT_TRUE(integ.advance(h.state, in, 2e-3, [](const State&, const PlantOutput&) {}));
  // THEN the first step costs its 3 new stages only (nobody needs the end-of-step output),
  // the second 3 + the observer's end-of-step evaluation, and the evaluated tension is the
  // analytic m_L g / (4 cos beta)
  EXPECT_EQ(first, 3);
  EXPECT_EQ(integ.stats().derivative_calls - before2, 4);
  EXPECT_NEAR(T0, 2.0 * 9.81 / (4.0 * std::cos(0.5)), 1e-9);
}

TEST(Integrator, NonFiniteInputOrStateFailsWithTimeAndSignal) {
  HoverTeam h;
  Integrator integ(h.model, IntegratorSettings{});
  PlantInput in(4);
  for (int i = 0; i < 4; ++i) in.thrust[i] = h.hover[i];
  ASSERT_TRUE(integ.advance(h.state, in, 0.01));
  // GIVEN a NaN thrust for UAV 2
  in.thrust[1] = std::nan("");
  // WHEN advancing THEN it fails, naming the time and the input, and the state is untouched
  const Eigen::VectorXd x_before = h.state.x;
  EXPECT_FALSE(integ.advance(h.state, in, 0.02));
  EXPECT_NE(integ.error().find("t = 0.01"), std::string::npos) << integ.error();
  EXPECT_NE(integ.error().find("thrust F_2"), std::string::npos) << integ.error();
  EXPECT_TRUE(h.state.x == x_before);
  // GIVEN a torque so large that UAV 3's state overflows within a step
  in.thrust[1] = h.hover[1];
  in.torque(0, 2) = 1e306;
  // WHEN advancing THEN it fails naming a time and a state signal of a body, and the state
  // holds the last finite step
  EXPECT_FALSE(integ.advance(h.state, in, 0.05));
  EXPECT_NE(integ.error().find("non-finite state at t = "), std::string::npos) << integ.error();
  EXPECT_NE(integ.error().find("quadrotor 3"), std::string::npos) << integ.error();
  EXPECT_TRUE(h.state.x.allFinite());
  // GIVEN a NaN in the state WHEN advancing THEN the message names the signal
  in.torque.setZero();
  h.state.x[kBodyStateSize * 0 + 5] = std::nan("");
  EXPECT_FALSE(integ.advance(h.state, in, 0.1));
  EXPECT_NE(integ.error().find("payload v_W.z"), std::string::npos) << integ.error();
}

TEST(Integrator, SettingsAreValidated) {
  // GIVEN settings with a bad field WHEN validated THEN the message names the field
  IntegratorSettings s;
  EXPECT_EQ(validate(s), "");
  s.dt = 0.0;
  EXPECT_NE(validate(s).find("dt"), std::string::npos);
  // (min_dt above dt is said in terms of dt, the setting a scenario or a flag can change)
  s = IntegratorSettings{};
  s.min_dt = 1.0;
  EXPECT_NE(validate(s).find("dt = 0.001 s is below the smallest step"), std::string::npos)
      << validate(s);
  s.min_dt = -1.0;
  EXPECT_NE(validate(s).find("min_dt"), std::string::npos);
  s = IntegratorSettings{};
  s.rtol = -1.0;
  EXPECT_NE(validate(s).find("rtol"), std::string::npos);
}

TEST(Integrator, NoHeapAllocationInsideAdvanceOrEvaluate) {
  // GIVEN the release scenario of cable 2 (slack, free flight, event, impulse), an observer
  // (a std::function built once), and a warm-up call for each integrator
  if (!testing::kCountsMalloc)
    GTEST_SKIP() << "malloc belongs to AddressSanitizer here; the plain build counts it";
  ASSERT_TRUE(testing::allocation_counter_works());  // operator new and Eigen's malloc
  for (const IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5}) {
    SCOPED_TRACE(kind == IntegratorKind::kRk4 ? "rk4" : "dopri5");
    HoverTeam h;
    IntegratorSettings set;
    set.kind = kind;
    Integrator integ(h.model, set);
    PlantInput in(4);
    double sum = 0.0;
    const StepObserver obs = [&sum](const State& s, const PlantOutput& out) {
      sum += s.t + out.tension[0];
    };
    for (int i = 0; i < 4; ++i) in.thrust[i] = h.hover[i];
    ASSERT_TRUE(integ.advance(h.state, in, 0.01, obs));  // warm-up
    long allocations = 0;
    // WHEN the whole release-and-catch flight is advanced window by window
    while (h.state.t < 0.5 - 1e-12) {
      for (int i = 0; i < 4; ++i) in.thrust[i] = h.hover[i];
      if (h.state.t < 0.1)
        in.thrust[1] = 0.0;
      else if (integ.stats().taut_events == 0)
        in.thrust[1] = 1.3 * h.hover[1];
      const double t_next = h.state.t + 0.01;
      bool ok = true;
      allocations += testing::count_allocations([&] {
        ok = integ.advance(h.state, in, t_next, obs);
        integ.evaluate(h.state, in);
      });
      ASSERT_TRUE(ok) << integ.error();
    }
    // THEN the events happened and not one heap allocation was made
    EXPECT_GE(integ.stats().slack_events, 1);
    EXPECT_GE(integ.stats().taut_events, 1);
    EXPECT_EQ(allocations, 0);
    EXPECT_GT(sum, 0.0);
  }
}

// ---------------------------------------------------------------- feedback (continuous mode)

/// The vertical-cable hover team (beta = 0) under a vertical PD on the payload height that
/// asks every vehicle for its share of the team's weight, F_i = (m_i + m_L / 4)(g - a) with
/// a = -k_p e - k_d e', e = z_L - z_ref: the team then moves as one rigid body (equal
/// tensions m_L (g - a) / 4 by symmetry), so e'' + k_d e' + k_p e = 0 exactly. With k_p = 4,
/// k_d = 2, e(0) = e0, e'(0) = 0:
///   e(t) = e0 e^-t (cos(w t) + sin(w t) / w),  w = sqrt(3),
///   e'(t) = -e0 e^-t sin(w t) k_p / w,  int_0^t e = (-e'(t) - k_d (e(t) - e0)) / k_p.
/// Auxiliary state, a' = (c, e, 3 t^2): a constant rate, one that depends on the plant state,
/// and one that depends on the stage time.
struct VerticalPd {
  static constexpr double kp = 4.0, kd = 2.0, z_ref = 5.3, c = 0.7;
  HoverTeam h{CableKind::kRigid, 0.0};
  long calls = 0;
  double e0() const { return 5.0 - z_ref; }
  static double w() { return std::sqrt(3.0); }
  double e(double t) const {
    return e0() * std::exp(-t) * (std::cos(w() * t) + std::sin(w() * t) / w());
  }
  double e_dot(double t) const { return -e0() * std::exp(-t) * std::sin(w() * t) * kp / w(); }
  double e_integral(double t) const { return (-e_dot(t) - kd * (e(t) - e0())) / kp; }
  FeedbackFn feedback() {
    return [this](double t, const State& s, const Eigen::VectorXd&, PlantInput& in,
                  Eigen::VectorXd& aux_dot) {
      ++calls;
      const BodyView L = body(s.x, 0);
      const double e_ = L.p.z() - z_ref;
      const double a = -kp * e_ - kd * L.v.z();
      for (int i = 0; i < 4; ++i)
        in.thrust[i] = (h.model.quadrotors[i].mass + h.model.payload.mass / 4.0) *
                       (h.model.gravity - a);
      in.torque.setZero();
      aux_dot << c, e_, 3.0 * t * t;
      return true;
    };
  }
};

struct PdErrors {
  double z = 0.0, aux_state = 0.0, aux_exact = 0.0;
};

/// Flies VerticalPd for 2 s in 0.1 s advance_feedback() windows; the largest errors against
/// the analytic solution at the window ends.
PdErrors fly_vertical_pd(const IntegratorSettings& set) {
  VerticalPd pd;
  Integrator integ(pd.h.model, set, 3);
  const FeedbackFn fb = pd.feedback();
  Eigen::VectorXd aux = Eigen::VectorXd::Zero(3);
  aux[0] = 1.0;
  PdErrors err;
  for (int w = 1; w <= 20; ++w) {
    const double t_end = 0.1 * w;
    if (!integ.advance_feedback(pd.h.state, aux, fb, t_end)) {
      ADD_FAILURE() << integ.error();
      return err;
    }
    err.z = std::max(err.z, std::abs(body(pd.h.state.x, 0).p.z() - (pd.z_ref + pd.e(t_end))));
    err.aux_state = std::max(err.aux_state, std::abs(aux[1] - pd.e_integral(t_end)));
    err.aux_exact = std::max({err.aux_exact, std::abs(aux[0] - (1.0 + pd.c * t_end)),
                              std::abs(aux[2] - t_end * t_end * t_end)});
  }
  return err;
}

TEST(IntegratorFeedback, LinearFeedbackReproducesTheAnalyticSolutionAtFourthOrder) {
  // GIVEN the team under a vertical PD evaluated at every stage, with auxiliary rates
  // (c, e, 3 t^2), flown by RK4 at dt = 0.02 s and 0.01 s
  IntegratorSettings coarse, fine;
  coarse.dt = 0.02;
  fine.dt = 0.01;
  // WHEN both fly 2 s
  const PdErrors ec = fly_vertical_pd(coarse);
  const PdErrors ef = fly_vertical_pd(fine);
  // THEN the payload height and the state-dependent auxiliary follow the analytic solution
  // (measured: 5.1e-9 / 3.1e-10 m), halving dt divides both errors by at least 2^3.5
  // (measured 2^4.0; a held input would be first order), and the constant-rate and
  // polynomial auxiliaries are exact to round-off (RK4 integrates t^2 exactly)
  EXPECT_LT(ef.z, 1e-8);
  EXPECT_LT(ef.aux_state, 1e-8);
  EXPECT_GE(std::log2(ec.z / ef.z), 3.5) << ec.z << " -> " << ef.z;
  EXPECT_GE(std::log2(ec.aux_state / ef.aux_state), 3.5)
      << ec.aux_state << " -> " << ef.aux_state;
  EXPECT_LT(ef.aux_exact, 1e-12);
  EXPECT_LT(ec.aux_exact, 1e-12);
  RecordProperty("rk4_z_error", sci(ec.z) + " " + sci(ef.z));
  RecordProperty("rk4_aux_error", sci(ec.aux_state) + " " + sci(ef.aux_state));
  RecordProperty("rk4_order", sci(std::log2(ec.z / ef.z)));
}

TEST(IntegratorFeedback, Dopri5ReproducesTheAnalyticSolutionToItsTolerance) {
  // GIVEN the same closed loop under dopri5 at rtol = 1e-10, atol = 1e-12 (error control
  // over plant and auxiliary state), and at rtol = 1e-6, atol = 1e-8
  IntegratorSettings tight, loose;
  tight.kind = loose.kind = IntegratorKind::kDopri5;
  tight.rtol = 1e-10;
  tight.atol = 1e-12;
  loose.rtol = 1e-6;
  loose.atol = 1e-8;
  // WHEN both fly 2 s
  const PdErrors et = fly_vertical_pd(tight);
  const PdErrors el = fly_vertical_pd(loose);
  // THEN the errors follow the tolerance (measured: tight 5.3e-12 m, loose 1.5e-8 m), and
  // the polynomial auxiliaries are exact to round-off
  EXPECT_LT(et.z, 1e-10);
  EXPECT_LT(et.aux_state, 1e-10);
  EXPECT_LT(el.z, 1e-6);
  EXPECT_GT(el.z, et.z);
  EXPECT_LT(et.aux_exact, 1e-12);
  RecordProperty("dopri5_z_error", sci(et.z) + " " + sci(el.z));
  RecordProperty("dopri5_aux_error", sci(et.aux_state) + " " + sci(el.aux_state));
}

TEST(IntegratorFeedback, AConstantFeedbackIsTheHeldInputBitForBit) {
  // GIVEN the leaning hover team at 2 % above hover thrust (it climbs and sways), once with
  // the input held (advance) and once returned by a feedback that ignores the state, with a
  // zero auxiliary rate
  for (const IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5}) {
    SCOPED_TRACE(kind == IntegratorKind::kRk4 ? "rk4" : "dopri5");
    HoverTeam a, b;
    IntegratorSettings set;
    set.kind = kind;
    Integrator ia(a.model, set), ib(b.model, set, 2);
    PlantInput in(4);
    for (int i = 0; i < 4; ++i) in.thrust[i] = 1.02 * a.hover[i];
    in.torque.col(1) = Vec3(0.001, -0.002, 0.0005);
    const FeedbackFn fb = [&in](double, const State&, const Eigen::VectorXd&, PlantInput& u,
                                Eigen::VectorXd& aux_dot) {
      u.thrust = in.thrust;
      u.torque = in.torque;
      aux_dot.setZero();
      return true;
    };
    Eigen::VectorXd aux = Eigen::VectorXd::Constant(2, 0.25);
    // WHEN both fly 0.5 s in 10 ms windows
    for (int w = 1; w <= 50; ++w) {
      ASSERT_TRUE(ia.advance(a.state, in, 0.01 * w)) << ia.error();
      ASSERT_TRUE(ib.advance_feedback(b.state, aux, fb, 0.01 * w)) << ib.error();
    }
    // THEN the states are identical bit for bit, as are the step counts, and aux is unchanged
    EXPECT_TRUE(a.state.x == b.state.x);
    EXPECT_EQ(a.state.t, b.state.t);
    EXPECT_EQ(ia.stats().steps, ib.stats().steps);
    EXPECT_TRUE(aux == Eigen::VectorXd::Constant(2, 0.25));
    EXPECT_GT((Vec3(body(a.state.x, 0).p) - Vec3(0, 0, 5)).norm(), 1e-3);  // it moved
  }
}

TEST(IntegratorFeedback, TheFeedbackSeesEveryStageAndTheFirstStageIsReused) {
  // GIVEN the vertical PD with a recorder of the stage times and payload heights it is
  // called at, evaluated once at the start (the logging call)
  VerticalPd pd;
  Integrator integ(pd.h.model, IntegratorSettings{}, 3);
  double times[16], heights[16], climb[16];
  int n = 0;
  const FeedbackFn inner = pd.feedback();
  const FeedbackFn fb = [&](double t, const State& s, const Eigen::VectorXd& aux,
                            PlantInput& in, Eigen::VectorXd& aux_dot) {
    if (n < 16) {
      times[n] = t;
      heights[n] = body(s.x, 0).p.z();
      climb[n] = body(s.x, 0).v.z();
      ++n;
    }
    return inner(t, s, aux, in, aux_dot);
  };
  Eigen::VectorXd aux = Eigen::VectorXd::Zero(3);
  ASSERT_TRUE(integ.evaluate(pd.h.state, aux, fb)) << integ.error();
  const double F0 = integ.feedback_input().thrust[0];
  // WHEN one RK4 step of 1 ms is advanced with an observer, and evaluate() is called at its end
  ASSERT_TRUE(integ.advance_feedback(pd.h.state, aux, fb, 1e-3,
                                     [](const State&, const PlantOutput&) {}));
  const int after_step = n;
  ASSERT_TRUE(integ.evaluate(pd.h.state, aux, fb));
  // THEN the feedback was called at t = 0 (evaluate), at the three new stages 0.5, 0.5, 1 ms
  // (the first stage reused), and once at the step's end for the observer; evaluate() at the
  // end reused that call; the stage states differ (the input is a function of the state)
  ASSERT_EQ(after_step, 5);
  EXPECT_EQ(n, 5);
  const double expected[5] = {0.0, 0.5e-3, 0.5e-3, 1e-3, 1e-3};
  for (int k = 0; k < 5; ++k) EXPECT_DOUBLE_EQ(times[k], expected[k]) << k;
  EXPECT_NE(climb[1], climb[0]);
  EXPECT_NE(climb[2], climb[1]);
  EXPECT_NE(heights[2], heights[0]);
  EXPECT_NE(heights[3], heights[2]);
  EXPECT_EQ(heights[4], body(pd.h.state.x, 0).p.z());
  EXPECT_NE(integ.feedback_input().thrust[0], F0);
  EXPECT_EQ(integ.stats().derivative_calls, 5);
}

TEST(IntegratorFeedback, FailuresNameTheTimeAndKeepTheLastGoodStep) {
  VerticalPd pd;
  Integrator integ(pd.h.model, IntegratorSettings{}, 3);
  const FeedbackFn inner = pd.feedback();
  double fail_after = 0.0502;
  int nan_uav = -1;
  const FeedbackFn fb = [&](double t, const State& s, const Eigen::VectorXd& aux,
                            PlantInput& in, Eigen::VectorXd& aux_dot) {
    if (t > fail_after) return false;
    const bool ok = inner(t, s, aux, in, aux_dot);
    if (nan_uav >= 0) in.thrust[nan_uav] = std::nan("");
    return ok;
  };
  Eigen::VectorXd aux = Eigen::VectorXd::Zero(3);
  // GIVEN a feedback that fails beyond t = 0.0502 s WHEN advanced to 0.1 s THEN the call
  // fails naming the stage time 0.0505 s, with state and aux at the last good step (0.05 s)
  EXPECT_FALSE(integ.advance_feedback(pd.h.state, aux, fb, 0.1));
  EXPECT_NE(integ.error().find("feedback failed at t = 0.0505"), std::string::npos)
      << integ.error();
  EXPECT_NEAR(pd.h.state.t, 0.05, 1e-12);
  EXPECT_TRUE(pd.h.state.x.allFinite());
  EXPECT_NEAR(aux[0], pd.c * 0.05, 1e-12);
  // GIVEN a feedback returning a NaN thrust for UAV 3 WHEN advanced THEN the message names it
  fail_after = 1.0;
  nan_uav = 2;
  EXPECT_FALSE(integ.advance_feedback(pd.h.state, aux, fb, 0.1));
  EXPECT_NE(integ.error().find("thrust F_3"), std::string::npos) << integ.error();
  EXPECT_TRUE(pd.h.state.x.allFinite());
  // GIVEN an aux of the wrong size WHEN advanced or evaluated THEN refused, naming the sizes
  Eigen::VectorXd wrong = Eigen::VectorXd::Zero(2);
  EXPECT_FALSE(integ.advance_feedback(pd.h.state, wrong, fb, 0.1));
  EXPECT_NE(integ.error().find("aux has size 2"), std::string::npos) << integ.error();
  EXPECT_FALSE(integ.evaluate(pd.h.state, wrong, fb));
}

/// Release-and-catch of cable 2 as a feedback of (t, state): thrust cut for 0.1 s, then
/// 1.3 x hover while the cable is slack, hover once taut; aux' = (1, -aux_1).
FeedbackFn release_feedback(const HoverTeam& h) {
  return [&h](double t, const State& s, const Eigen::VectorXd& aux, PlantInput& in,
              Eigen::VectorXd& aux_dot) {
    for (int i = 0; i < 4; ++i) in.thrust[i] = h.hover[i];
    if (t < 0.1)
      in.thrust[1] = 0.0;
    else if (!s.taut[1])
      in.thrust[1] = 1.3 * h.hover[1];
    in.torque.setZero();
    aux_dot << 1.0, -aux[1];
    return true;
  };
}

TEST(IntegratorFeedback, CableEventsAreLandedOnWithTheFeedbackAndAuxIsContinuous) {
  // GIVEN the release-and-catch feedback of cable 2, RK4 and dopri5
  for (const IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5}) {
    SCOPED_TRACE(kind == IntegratorKind::kRk4 ? "rk4" : "dopri5");
    HoverTeam h;
    IntegratorSettings set;
    set.kind = kind;
    set.rtol = 1e-10;
    set.atol = 1e-12;
    Integrator integ(h.model, set, 2);
    const FeedbackFn fb = release_feedback(h);
    Eigen::VectorXd aux = Eigen::VectorXd::Ones(2);
    double g_at_catch = 1.0, t_catch = -1.0, event_at_catch = -1.0;
    bool was_slack = false;
    const StepObserver obs = [&](const State& s, const PlantOutput&) {
      if (!s.taut[1]) was_slack = true;
      if (was_slack && s.taut[1] && t_catch < 0.0) {
        t_catch = s.t;
        g_at_catch = std::abs(cable_excess(h.model, s.x)[1]);
        event_at_catch = integ.stats().last_event_time;
      }
    };
    // WHEN it flies 0.5 s in 10 ms windows
    for (int w = 1; w <= 50; ++w)
      ASSERT_TRUE(integ.advance_feedback(h.state, aux, fb, 0.01 * w, obs)) << integ.error();
    // THEN the cable went slack and was caught on its event (g = 0 to 1e-9, at the landed
    // time), and aux followed aux' = (1, -aux_1) through the impulse: (1.5, e^-0.5)
    ASSERT_TRUE(was_slack);
    ASSERT_GT(t_catch, 0.1);
    EXPECT_LT(g_at_catch, 1e-9);
    EXPECT_EQ(event_at_catch, t_catch);
    EXPECT_NEAR(aux[0], 1.5, 1e-12);
    EXPECT_NEAR(aux[1], std::exp(-0.5), 1e-9);
  }
}

TEST(IntegratorFeedback, NoHeapAllocationInsideAdvanceFeedbackOrEvaluate) {
  // GIVEN the release-and-catch feedback of cable 2 (slack, free flight, event, impulse), an
  // auxiliary state, an observer, and a warm-up call, for each integrator
  if (!testing::kCountsMalloc)
    GTEST_SKIP() << "malloc belongs to AddressSanitizer here; the plain build counts it";
  for (const IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5}) {
    SCOPED_TRACE(kind == IntegratorKind::kRk4 ? "rk4" : "dopri5");
    HoverTeam h;
    IntegratorSettings set;
    set.kind = kind;
    Integrator integ(h.model, set, 2);
    const FeedbackFn fb = release_feedback(h);
    double sum = 0.0;
    const StepObserver obs = [&sum](const State& s, const PlantOutput& out) {
      sum += s.t + out.tension[0];
    };
    Eigen::VectorXd aux = Eigen::VectorXd::Ones(2);
    ASSERT_TRUE(integ.advance_feedback(h.state, aux, fb, 0.01, obs));  // warm-up
    long allocations = 0;
    // WHEN the whole release-and-catch flight is advanced window by window, with a logging
    // evaluation at every window start
    while (h.state.t < 0.5 - 1e-12) {
      const double t_next = h.state.t + 0.01;
      bool ok = true;
      allocations += testing::count_allocations([&] {
        ok = integ.evaluate(h.state, aux, fb) &&
             integ.advance_feedback(h.state, aux, fb, t_next, obs);
      });
      ASSERT_TRUE(ok) << integ.error();
    }
    // THEN the events happened, aux integrated (aux_0' = 1), and not one heap allocation
    EXPECT_GE(integ.stats().slack_events, 1);
    EXPECT_GE(integ.stats().taut_events, 1);
    EXPECT_NEAR(aux[0], 1.5, 1e-9);
    EXPECT_EQ(allocations, 0);
    EXPECT_GT(sum, 0.0);
  }
}

}  // namespace
}  // namespace cotrans
