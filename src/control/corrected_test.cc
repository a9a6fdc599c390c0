// Tests of the corrected law (corrected.cc): its switches run exactly the printed
// equations, its derivatives are exact, its signs and frames are physical, its estimates
// stay in their intervals, and a step allocates nothing.
#include "cotrans/control/corrected.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>

#include <gtest/gtest.h>

#include "control/controller_test_util.h"
#include "cotrans/control/printed.h"
#include "cotrans/control/ubf.h"
#include "testing/alloc_guard.h"

namespace cotrans {
namespace {

ControllerParams resolved(ControllerParams p, const ControllerModel& m) {
  std::string err;
  EXPECT_TRUE(resolve_controller_params(p, m, &err)) << err;
  return p;
}

/// The GIVEN most tests here share: a random team and state (testing::random_scenario of
/// `seed`) at time t, with the corrected defaults resolved for it.
struct CorrectedCase {
  testing::Scenario sc;
  ControllerParams p;
  ReferenceSample ref;
  Measurement meas;
};
CorrectedCase corrected_case(unsigned seed, double t) {
  std::mt19937 rng(seed);
  testing::Scenario sc = testing::random_scenario(rng);
  ControllerParams p = resolved(default_params(ControllerVariant::kCorrected, sc.N), sc.model);
  ReferenceSample ref(sc.N);
  Measurement meas(sc.N);
  sc.fill(t, ref, meas);
  return {std::move(sc), std::move(p), std::move(ref), std::move(meas)};
}

/// With the correction `switch_k` turned off, estimate vectors a and b (differing only in
/// that correction's states) give the same commands; the outputs are left in out_a, out_b.
void expect_switched_off_ignores(ControllerParams p, bool Corrections::*switch_k,
                                 const testing::Scenario& sc, const ReferenceSample& ref,
                                 const Measurement& meas, const Eigen::VectorXd& a,
                                 const Eigen::VectorXd& b, ControllerOutput& out_a,
                                 ControllerOutput& out_b) {
  p.corrections.*switch_k = false;
  ControllerWorkspace ws(sc.model);
  controller_step(p, sc.model, ref, meas, a, ws, out_a);
  controller_step(p, sc.model, ref, meas, b, ws, out_b);
  EXPECT_EQ(out_a.F, out_b.F);
  EXPECT_EQ(out_a.tau, out_b.tau);
}

/// Every correction on or off (C10 and C14 included: C10 acts only inside C6 and C8, C14
/// only with C12).
Corrections all_corrections(bool on) {
  Corrections c;
  for (bool Corrections::*member : testing::kEveryCorrection) c.*member = on;
  return c;
}

TEST(CorrectedStep, WithEveryCorrectionOffAndPrintedGainsItIsThePrintedLaw) {
  // GIVEN random states, the printed gains, and the corrected variant with C1-C9, C11-C13 off
  for (int trial = 0; trial < 20; ++trial) {
    std::mt19937 rng(100 + trial);
    const testing::Scenario sc = testing::random_scenario(rng);
    ReferenceSample ref(sc.N);
    Measurement meas(sc.N);
    sc.fill(0.4, ref, meas);
    const ControllerParams printed =
        resolved(default_params(ControllerVariant::kPrinted, sc.N), sc.model);
    ControllerParams off = testing::printed_gains_in_corrected(printed, sc.N);
    off.corrections = all_corrections(false);
    off = resolved(off, sc.model);
    Eigen::VectorXd x_c = initial_estimates(off, sc.model, meas);
    std::uniform_real_distribution<double> U(0.0, 0.5);
    for (int k = 0; k < est::size(sc.N); ++k) x_c[k] += U(rng);  // non-trivial estimates
    const Eigen::VectorXd x_p = x_c.head(est::size(sc.N));
    ControllerWorkspace ws(sc.model);
    ControllerOutput a(printed, sc.N), b(off, sc.N);
    // WHEN both are stepped
    controller_step(printed, sc.model, ref, meas, x_p, ws, a);
    controller_step(off, sc.model, ref, meas, x_c, ws, b);
    // THEN thrusts, torques and the printed estimates' derivatives are identical
    // (a correction that leaked into its "off" path would change at least one of them)
    ASSERT_TRUE(a.ok) << a.failure;
    EXPECT_EQ(a.F, b.F);
    EXPECT_EQ(a.tau, b.tau);
    EXPECT_EQ(a.estimate_dot, b.estimate_dot.head(est::size(sc.N)));
    EXPECT_EQ(a.alpha_dot_pi, b.alpha_dot_pi);
  }
}

TEST(CorrectedStep, SwitchingOneCorrectionOffChangesTheCommands) {
  // GIVEN a random state and the corrected defaults
  std::mt19937 rng(7);
  const testing::Scenario sc = testing::random_scenario(rng);
  ReferenceSample ref(sc.N);
  Measurement meas(sc.N);
  sc.fill(0.2, ref, meas);
  const ControllerParams on =
      resolved(default_params(ControllerVariant::kCorrected, sc.N), sc.model);
  const Eigen::VectorXd x = initial_estimates(on, sc.model, meas);
  ControllerWorkspace ws(sc.model);
  ControllerOutput base(on, sc.N);
  controller_step(on, sc.model, ref, meas, x, ws, base);
  ASSERT_TRUE(base.ok) << base.failure;
  bool Corrections::* const sw[] = {
      &Corrections::certainty_equivalence_thrust, &Corrections::weighted_barrier_cross_terms,
      &Corrections::projected_mass_estimate, &Corrections::superposed_kinematic_laws,
      &Corrections::attitude_command_filter, &Corrections::speed_caps,
      &Corrections::certainty_equivalence_payload_torque, &Corrections::swing_damping};
  for (const auto& member : sw) {
    // WHEN one switch is off
    ControllerParams p = on;
    p.corrections.*member = false;
    ControllerOutput out(p, sc.N);
    controller_step(p, sc.model, ref, meas, x, ws, out);
    // THEN the step differs (every switch reaches the law); C5 needs a formation's tensions,
    // which the random reference lacks, and is covered by the closed-loop ablation instead
    const bool differs = (out.F - base.F).norm() + (out.tau - base.tau).norm() +
                             (out.estimate_dot - base.estimate_dot).norm() > 1e-9;
    EXPECT_TRUE(differs) << "switch " << (&member - &sw[0]);
  }
}

TEST(CorrectedStep, ExactDerivativesMatchFiniteDifferences) {
  // GIVEN random smooth trajectories and the corrected defaults (C4, C7, C9 all on), and C17
  for (int trial = 0; trial < 10; ++trial) {
    std::mt19937 rng(300 + trial);
    testing::Scenario sc = testing::random_scenario(rng);
    // the test trajectory holds attitudes constant: make the measured rates agree (C9
    // differentiates the attachment points with w_L)
    sc.w_L.setZero();
    ControllerParams p = resolved(default_params(ControllerVariant::kCorrected, sc.N), sc.model);
    // (odd trials with C17, its slot offsets started away from zero)
    p.corrections.swing_moves_slot = trial % 2 == 1;
    ReferenceSample ref(sc.N);
    Measurement meas(sc.N);
    sc.fill(0.0, ref, meas);
    Eigen::VectorXd x0 = initial_estimates(p, sc.model, meas);
    const int sm = est::swing_mean(0, 0, sc.N), ss = est::swing_slot(0, 0, sc.N);
    if (p.corrections.swing_moves_slot)
      for (int k = 0; k < 3 * sc.N; ++k) x0[ss + k] = 0.3 * std::sin(1.0 + k);
    ControllerWorkspace ws(sc.model);
    ControllerOutput o(p, sc.N), op(p, sc.N), om(p, sc.N);
    const double t = 0.3, h = 1e-5;
    // C15's washout and C17's slot states move along at their rates at t
    Eigen::VectorXd state_rate = Eigen::VectorXd::Zero(6 * sc.N);
    auto at = [&](double tt, ControllerOutput& out) {
      sc.fill(tt, ref, meas);
      Eigen::VectorXd x = x0;
      x.segment(sm, 6 * sc.N) += (tt - t) * state_rate;
      controller_step(p, sc.model, ref, meas, x, ws, out);
    };
    at(t, o);
    state_rate = o.estimate_dot.segment(sm, 6 * sc.N);
    // WHEN alpha_pL and alpha_pi are differentiated along time by central differences
    at(t, o);
    at(t + h, op);
    at(t - h, om);
    ASSERT_TRUE(o.ok) << o.failure;
    // THEN they match the exact derivatives of the step
    const Vec3 fd_L = (op.alpha_pL - om.alpha_pL) / (2 * h);
    EXPECT_LT((fd_L - o.alpha_dot_pL).norm(), 1e-6 * (1.0 + o.alpha_dot_pL.norm()));
    const Eigen::Matrix3Xd fd_i = (op.alpha_pi - om.alpha_pi) / (2 * h);
    EXPECT_LT((fd_i - o.alpha_dot_pi).norm(), 1e-6 * (1.0 + o.alpha_dot_pi.norm()));
  }
}

TEST(CorrectedStep, PayloadMomentOpposesTheAttitudeError) {
  // GIVEN a payload rolled, pitched and yawed away from a constant attitude reference, at rest
  std::mt19937 rng(11);
  testing::Scenario sc = testing::random_scenario(rng);
  sc.Theta_dL = testing::SinePath{};
  sc.Theta_L = Vec3(0.1, -0.06, 0.15);
  sc.w_L.setZero();
  const ControllerParams p =
      resolved(default_params(ControllerVariant::kCorrected, sc.N), sc.model);
  ReferenceSample ref(sc.N);
  Measurement meas(sc.N);
  sc.fill(0.0, ref, meas);
  const Eigen::VectorXd x = initial_estimates(p, sc.model, meas);
  ControllerWorkspace ws(sc.model);
  ControllerOutput out(p, sc.N);
  // WHEN the step allocates the tensions
  controller_step(p, sc.model, ref, meas, x, ws, out);
  ASSERT_TRUE(out.ok) << out.failure;
  // THEN the cables' moment on the payload, sum S(r_i)(-T_di e_di) of (2), turns it back
  // towards the reference (with the sign of M_dL flipped it would turn it further away)
  Vec3 moment = Vec3::Zero();
  for (int i = 0; i < sc.N; ++i) moment -= sc.model.r_i.col(i).cross(out.T_d.col(i));
  EXPECT_LT(moment.dot(out.z_3L), 0.0);
  EXPECT_NEAR((moment + out.M_dL).norm(), 0.0, 1e-9 * (1.0 + moment.norm()));
}

TEST(CorrectedStep, ThrustIsUprightAndRoundTrips) {
  // GIVEN random states, some far from the reference
  for (int trial = 0; trial < 50; ++trial) {
    std::mt19937 rng(500 + trial);
    const testing::Scenario sc = testing::random_scenario(rng, 1.0);
    const ControllerParams p =
        resolved(default_params(ControllerVariant::kCorrected, sc.N), sc.model);
    ReferenceSample ref(sc.N);
    Measurement meas(sc.N);
    sc.fill(0.1, ref, meas);
    const Eigen::VectorXd x = initial_estimates(p, sc.model, meas);
    ControllerWorkspace ws(sc.model);
    ControllerOutput out(p, sc.N);
    // WHEN stepped
    controller_step(p, sc.model, ref, meas, x, ws, out);
    if (!out.ok) continue;  // outside a barrier: no command to check
    for (int i = 0; i < sc.N; ++i) {
      const Vec3 u = out.u_i.col(i);
      // THEN u_i3 >= u_min m_i g (C1), the tilt is within tilt_max, and
      // F R(Theta_di) e_z = u_i ((85)-(87) with atan2)
      EXPECT_GE(u.z(), p.u_min_i[i] * sc.model.m_i[i] * sc.model.g);
      EXPECT_LE(std::atan2(u.head<2>().norm(), u.z()), p.tilt_max_i[i] + 1e-12);
      const Vec3 back = out.F[i] * rotation_zyx(out.Theta_di.col(i)).col(2);
      EXPECT_LT((back - u).norm(), 1e-10 * (1.0 + u.norm()));
    }
  }
}

TEST(CorrectedStep, ProjectedEstimatesNeverLeaveTheirIntervals) {
  // GIVEN estimates sitting on the bounds of their projection intervals
  for (int trial = 0; trial < 40; ++trial) {
    std::mt19937 rng(700 + trial);
    const testing::Scenario sc = testing::random_scenario(rng);
    const ControllerParams p =
        resolved(default_params(ControllerVariant::kCorrected, sc.N), sc.model);
    ReferenceSample ref(sc.N);
    Measurement meas(sc.N);
    sc.fill(0.2, ref, meas);
    for (int upper = 0; upper < 2; ++upper) {
      Eigen::VectorXd x = initial_estimates(p, sc.model, meas);
      x[est::kRhoJL] = upper ? p.rho_JL_max : p.rho_JL_min;
      for (int i = 0; i < sc.N; ++i) {
        const double m = sc.model.m_i[i];
        x[est::uav(i, est::kRhomi)] = upper ? p.rho_mi_max_ratio[i] * m : m;
        x[est::uav(i, est::kRhoJi)] = upper ? p.rho_Ji_max[i] : p.rho_Ji_min[i];
      }
      ControllerWorkspace ws(sc.model);
      ControllerOutput out(p, sc.N);
      // WHEN stepped
      controller_step(p, sc.model, ref, meas, x, ws, out);
      // THEN no projected law points out of its interval (C3, C6, C8)
      auto inward = [&](int k) { return upper ? out.estimate_dot[k] <= 0.0 : out.estimate_dot[k] >= 0.0; };
      EXPECT_TRUE(inward(est::kRhoJL));
      for (int i = 0; i < sc.N; ++i) {
        EXPECT_TRUE(inward(est::uav(i, est::kRhomi)));
        EXPECT_TRUE(inward(est::uav(i, est::kRhoJi)));
      }
    }
  }
}

TEST(CorrectedStep, CommandFilterIsTheDocumentedSecondOrderSystem) {
  // GIVEN a random state and filter states away from the command
  auto [sc, p, ref, meas] = corrected_case(9, 0.2);
  Eigen::VectorXd x = initial_estimates(p, sc.model, meas);
  for (int i = 0; i < sc.N; ++i) {
    x[est::filter(i, est::kPhiDotF, sc.N)] = 0.3 * (i + 1);
    x[est::filter(i, est::kThetaDotF, sc.N)] = -0.2 * (i + 1);
  }
  ControllerWorkspace ws(sc.model);
  ControllerOutput out(p, sc.N);
  // WHEN stepped
  controller_step(p, sc.model, ref, meas, x, ws, out);
  ASSERT_TRUE(out.ok) << out.failure;
  // THEN phi_f'' = w^2 (phi_d - phi_f) - 2 zeta w phi_f' (and theta), and the filtered
  // command is the filter's state
  for (int i = 0; i < sc.N; ++i) {
    const double w = p.omega_fi[i], z = p.zeta_fi[i];
    const int f = est::filter(i, est::kPhiF, sc.N), fd = est::filter(i, est::kPhiDotF, sc.N);
    const int th = est::filter(i, est::kThetaF, sc.N),
              thd = est::filter(i, est::kThetaDotF, sc.N);
    EXPECT_DOUBLE_EQ(out.estimate_dot[f], x[fd]);
    EXPECT_NEAR(out.estimate_dot[fd], w * w * (out.Theta_di(0, i) - x[f]) - 2 * z * w * x[fd],
                1e-9);
    EXPECT_NEAR(out.estimate_dot[thd],
                w * w * (out.Theta_di(1, i) - x[th]) - 2 * z * w * x[thd], 1e-9);
    EXPECT_EQ(out.Theta_ci(0, i), x[f]);
    EXPECT_EQ(out.Theta_ci(1, i), x[th]);
  }
}

TEST(CorrectedStep, PathFeedforwardIsTheDocumentedFilterAndTheOnlyPathRateFedForward) {
  // GIVEN a random state, and the C11 filter's state away from the reference's path rates
  auto [sc, p, ref, meas] = corrected_case(21, 0.2);
  Eigen::VectorXd x = initial_estimates(p, sc.model, meas);
  const int vf = est::feedforward(est::kVf, sc.N), af = est::feedforward(est::kAf, sc.N);
  x.segment<3>(vf) = Vec3(ref.p_dL.col(1)) + Vec3(0.3, -0.2, 0.1);
  x.segment<3>(af) = Vec3(0.5, 0.4, -0.6);
  Eigen::VectorXd x2 = x;
  const Vec3 dv(0.05, -0.03, 0.02);
  x2.segment<3>(vf) += dv;
  ControllerWorkspace ws(sc.model);
  ControllerOutput out(p, sc.N), out2(p, sc.N);
  // WHEN stepped from both estimate vectors (differing in v_f only)
  controller_step(p, sc.model, ref, meas, x, ws, out);
  controller_step(p, sc.model, ref, meas, x2, ws, out2);
  ASSERT_TRUE(out.ok && out2.ok) << out.failure << out2.failure;
  // THEN v_f' = a_f, a_f' = w^2 (p_dot_dL - v_f) - 2 w a_f
  const double w = p.omega_ffL;
  for (int a = 0; a < 3; ++a) {
    EXPECT_DOUBLE_EQ(out.estimate_dot[vf + a], x[af + a]);
    EXPECT_NEAR(out.estimate_dot[af + a],
                w * w * (ref.p_dL(a, 1) - x[vf + a]) - 2.0 * w * x[af + a], 1e-12);
  }
  // AND the kinematic laws (18), (38) feed v_f forward one for one (the errors, judged on
  // the true reference, are unchanged), while a_f is alpha_pL's rate
  EXPECT_NEAR((out2.alpha_pL - out.alpha_pL - dv).norm(), 0.0, 1e-12);
  for (int i = 0; i < sc.N; ++i)
    EXPECT_NEAR((out2.alpha_pi.col(i) - out.alpha_pi.col(i) - dv).norm(), 0.0, 1e-12);
  EXPECT_EQ(out2.d_eL, out.d_eL);
  // AND with C11 off the filter state changes no command
  expect_switched_off_ignores(p, &Corrections::filtered_path_feedforward, sc, ref, meas, x, x2, out, out2);
}

TEST(CorrectedStep, SteadyForceEstimatesEnterTheForceLawsAndAdaptByTheVelocityErrors) {
  // GIVEN a state, the corrected defaults, and steady-force estimates d_hat_L, d_hat_i
  auto [sc, p, ref, meas] = corrected_case(31, 0.3);
  const Eigen::VectorXd x0 = initial_estimates(p, sc.model, meas);
  Eigen::VectorXd x = x0;
  const Vec3 d_L(1.5, -0.8, 0.4);
  x.segment<3>(est::disturbance_L(0, sc.N)) = d_L;
  ControllerWorkspace ws(sc.model);
  ControllerOutput zero(p, sc.N), with(p, sc.N);
  // WHEN stepped with and without them
  controller_step(p, sc.model, ref, meas, x0, ws, zero);
  controller_step(p, sc.model, ref, meas, x, ws, with);
  ASSERT_TRUE(zero.ok && with.ok) << zero.failure << with.failure;
  // THEN d_hat_L is added to F_dL one for one, and each estimate's rate is omega K_2 z_2
  EXPECT_NEAR((with.F_dL - zero.F_dL - d_L).norm(), 0.0, 1e-12);
  const Vec3 rate_L = zero.estimate_dot.segment<3>(est::disturbance_L(0, sc.N));
  EXPECT_NEAR((rate_L - p.omega_IL * p.K_2L * zero.z_2L).norm(), 0.0, 1e-12);
  for (int i = 0; i < sc.N; ++i) {
    const Vec3 rate_i = zero.estimate_dot.segment<3>(est::disturbance_i(i, 0, sc.N));
    EXPECT_NEAR((rate_i - p.omega_Ii[i] * p.K_2i[i] * zero.z_2i.col(i)).norm(), 0.0, 1e-12);
  }
  // AND on its bound |d_hat_L| = m_L g the estimate cannot grow: its rate has no outward part
  Eigen::VectorXd x_edge = x0;
  const Vec3 outward = zero.z_2L.normalized() * (sc.model.m_L * sc.model.g);
  x_edge.segment<3>(est::disturbance_L(0, sc.N)) = outward;
  ControllerOutput edge(p, sc.N);
  controller_step(p, sc.model, ref, meas, x_edge, ws, edge);
  const Vec3 rate_edge = edge.estimate_dot.segment<3>(est::disturbance_L(0, sc.N));
  EXPECT_LE(rate_edge.dot(outward), 1e-9 * outward.norm());
  // AND with C12 off the estimates change no command and stay where they are
  expect_switched_off_ignores(p, &Corrections::steady_force_estimates, sc, ref, meas, x0, x, zero, with);
  const int from = est::disturbance_L(0, sc.N), count = est::swing_mean(0, 0, sc.N) - from;
  EXPECT_EQ(with.estimate_dot.segment(from, count), Eigen::VectorXd::Zero(count));
}

TEST(CorrectedStep, AMeasuredErrorOutsideAFunnelIsHeldAtItsInnerEdgeNotAFailure) {
  // GIVEN a state whose measured payload error lies 20 % outside the funnel (11), as noise
  //       can put it while the true payload is inside
  auto [sc, p, ref, meas] = corrected_case(41, 0.3);
  const Vec3 dir = Vec3(0.6, -0.3, 0.74).normalized();
  const double Omega = ref.Omega_dHL(0);
  meas.p_L = ref.p_dL.col(0) + 1.2 * Omega * dir;
  const Eigen::VectorXd x = initial_estimates(p, sc.model, meas);
  ControllerWorkspace ws(sc.model);
  ControllerOutput out(p, sc.N);
  // WHEN stepped with C13 (the default) and without it
  controller_step(p, sc.model, ref, meas, x, ws, out);
  // THEN the law is defined: every output finite, the error reported as measured, the
  //      barrier evaluated at the inner edge, and the payload's kinematic law pointing back
  ASSERT_TRUE(out.ok) << out.failure;
  EXPECT_TRUE(out.F.allFinite() && out.tau.allFinite() && out.estimate_dot.allFinite());
  EXPECT_GE(out.barrier_clipped, 1);
  EXPECT_NEAR(out.d_eL, 1.2 * Omega, 1e-9 * Omega);
  const double edge = 1.0 - p.barrier_margin;
  EXPECT_NEAR(out.eta_eL, ubf::upper(edge * Omega, Omega).eta, 1e-9 * out.eta_eL);
  EXPECT_LT((out.alpha_pL - Vec3(x.segment<3>(est::feedforward(est::kVf, sc.N)))).dot(dir), 0.0);
  ControllerParams off = p;
  off.corrections.funnel_projection = false;
  ControllerOutput out_off(off, sc.N);
  controller_step(off, sc.model, ref, meas, x, ws, out_off);
  EXPECT_FALSE(out_off.ok);
  // AND inside the inner edge C13 changes nothing
  meas.p_L = ref.p_dL.col(0) + 0.5 * edge * Omega * dir;
  controller_step(p, sc.model, ref, meas, x, ws, out);
  controller_step(off, sc.model, ref, meas, x, ws, out_off);
  ASSERT_TRUE(out.ok && out_off.ok) << out.failure << out_off.failure;
  EXPECT_EQ(out.F, out_off.F);
  EXPECT_EQ(out.barrier_clipped, 0);
}

/// A state whose payload is displaced by dx from where the desired cable directions were
/// measured: every cable off its formation direction by the same displacement (the swing
/// tests of C9 and C15).
struct SwingCase {
  testing::Scenario sc;
  ControllerParams on;
  ReferenceSample ref;
  Measurement meas;
};
SwingCase displaced_payload(unsigned seed, const Vec3& dx) {
  std::mt19937 rng(seed);
  testing::Scenario sc = testing::random_scenario(rng);
  const ControllerParams on =
      resolved(default_params(ControllerVariant::kCorrected, sc.N), sc.model);
  ReferenceSample ref(sc.N);
  Measurement meas(sc.N);
  sc.L.p0 += dx;
  sc.fill(0.0, ref, meas);
  // the desired cable directions: the measured ones before the displacement
  for (int i = 0; i < sc.N; ++i) {
    const Vec3 a = meas.p_L - dx + rotation_zyx(sc.Theta_L) * sc.model.r_i.col(i) - meas.p_i.col(i);
    ref.e_di[i].setZero();
    ref.e_di[i].col(0) = a.normalized();
  }
  return {sc, on, ref, meas};
}

/// The case stepped once with its parameters (a) and once with one correction off (b).
struct OnOff {
  ControllerOutput a, b;
};
OnOff step_with_and_without(const SwingCase& c, bool Corrections::*correction) {
  ControllerParams off = c.on;
  off.corrections.*correction = false;
  const Eigen::VectorXd x = initial_estimates(c.on, c.sc.model, c.meas);
  ControllerWorkspace ws(c.sc.model);
  OnOff r{ControllerOutput(c.on, c.sc.N), ControllerOutput(c.on, c.sc.N)};
  controller_step(c.on, c.sc.model, c.ref, c.meas, x, ws, r.a);
  controller_step(off, c.sc.model, c.ref, c.meas, x, ws, r.b);
  return r;
}

TEST(CorrectedStep, SwingDampingMovesTheUavOverItsSwingingPayload) {
  // GIVEN a state, stepped with and without C9, and the payload displaced by +dx
  const Vec3 dx(0.2, -0.1, 0.0);
  const SwingCase c = displaced_payload(13, dx);
  const auto& [sc, on, ref, meas] = c;
  // WHEN stepped
  const auto [a, b] = step_with_and_without(c, &Corrections::swing_damping);
  // THEN C9 adds k_sw g (n_i - e_di) to alpha_pi, which points along the displacement
  for (int i = 0; i < sc.N; ++i) {
    const Vec3 d = a.alpha_pi.col(i) - b.alpha_pi.col(i);
    const Vec3 expect = on.k_sw_i[i] * sc.model.g * (meas.n_i.col(i) - ref.e_di[i].col(0));
    EXPECT_LT((d - expect).norm(), 1e-9);
    EXPECT_GT(d.dot(dx), 0.0);
  }
}

TEST(CorrectedStep, SwingWashoutRemovesASteadyCableDifferenceFromTheDamping) {
  // GIVEN the displaced payload of the test above (every cable off its desired direction)
  auto [sc, on, ref, meas] = displaced_payload(13, Vec3(0.2, -0.1, 0.0));
  ControllerParams plain = on;
  plain.corrections.swing_washout = false;
  ControllerParams off = on;
  off.corrections.swing_damping = false;
  const Eigen::VectorXd x0 = initial_estimates(on, sc.model, meas);
  // AND a washout state that has settled on that difference
  Eigen::VectorXd x_settled = x0;
  for (int i = 0; i < sc.N; ++i)
    x_settled.segment<3>(est::swing_mean(i, 0, sc.N)) = meas.n_i.col(i) - ref.e_di[i].col(0);
  ControllerWorkspace ws(sc.model);
  ControllerOutput fresh(on, sc.N), settled(on, sc.N), without(on, sc.N), none(on, sc.N);
  // WHEN stepped with C15 from rest and settled, without C15, and without C9
  controller_step(on, sc.model, ref, meas, x0, ws, fresh);
  controller_step(on, sc.model, ref, meas, x_settled, ws, settled);
  controller_step(plain, sc.model, ref, meas, x0, ws, without);
  controller_step(off, sc.model, ref, meas, x0, ws, none);
  for (int i = 0; i < sc.N; ++i) {
    const Vec3 diff = meas.n_i.col(i) - ref.e_di[i].col(0);
    const Eigen::Index k = est::swing_mean(i, 0, sc.N);
    // THEN from rest the damping is C9's own, and the state moves towards the difference
    EXPECT_LT((fresh.alpha_pi.col(i) - without.alpha_pi.col(i)).norm(), 1e-12);
    EXPECT_LT((fresh.estimate_dot.segment<3>(k) - on.omega_sw_i[i] * diff).norm(), 1e-12);
    // AND once settled the steady difference no longer moves the vehicle, nor the state
    EXPECT_LT((settled.alpha_pi.col(i) - none.alpha_pi.col(i)).norm(), 1e-12);
    EXPECT_LT(settled.estimate_dot.segment<3>(k).norm(), 1e-12);
    // AND without C15 (or C9) the state rests
    EXPECT_EQ(without.estimate_dot.segment<3>(k).norm(), 0.0);
    EXPECT_EQ(none.estimate_dot.segment<3>(k).norm(), 0.0);
    EXPECT_GT(diff.norm(), 1e-3);
  }
}

TEST(CorrectedStep, SwingCommandMovesTheTrackedSlotWithC17) {
  // GIVEN the displaced payload (every cable off its desired direction), with C17 on
  auto [sc, plain, ref, meas] = displaced_payload(13, Vec3(0.2, -0.1, 0.0));
  ControllerParams on = plain;
  on.corrections.swing_moves_slot = true;
  const Eigen::VectorXd x0 = initial_estimates(on, sc.model, meas);
  // AND the same state with every slot offset at q, and at 2 q
  Eigen::VectorXd x1 = x0, x2 = x0;
  std::vector<Vec3> q(static_cast<std::size_t>(sc.N));
  for (int i = 0; i < sc.N; ++i) {
    q[static_cast<std::size_t>(i)] = Vec3(0.03, -0.02, 0.01) * (1.0 + 0.1 * i);
    x1.segment<3>(est::swing_slot(i, 0, sc.N)) = q[static_cast<std::size_t>(i)];
    x2.segment<3>(est::swing_slot(i, 0, sc.N)) = 2.0 * q[static_cast<std::size_t>(i)];
  }
  ControllerWorkspace ws(sc.model);
  ControllerOutput c9(on, sc.N), fresh(on, sc.N), one(on, sc.N), two(on, sc.N);
  // WHEN stepped with C9 alone, and with C17 from rest, at q and at 2 q
  controller_step(plain, sc.model, ref, meas, x0, ws, c9);
  controller_step(on, sc.model, ref, meas, x0, ws, fresh);
  controller_step(on, sc.model, ref, meas, x1, ws, one);
  controller_step(on, sc.model, ref, meas, x2, ws, two);
  for (int i = 0; i < sc.N; ++i) {
    const Eigen::Index k = est::swing_slot(i, 0, sc.N);
    const Vec3 s = on.k_sw_i[i] * sc.model.g * (meas.n_i.col(i) - ref.e_di[i].col(0));
    const Vec3& qi = q[static_cast<std::size_t>(i)];
    // THEN from rest the command is C9's own, and the slot moves at C9's command
    EXPECT_LT((fresh.alpha_pi.col(i) - c9.alpha_pi.col(i)).norm(), 1e-12);
    EXPECT_LT((fresh.estimate_dot.segment<3>(k) - s).norm(), 1e-12);
    // AND an offset slot leaks back at omega_slot_i, faster past half the funnel
    const double c = kSlotFraction * ref.Omega_dHi(0);
    const double r1 = 1.0 + qi.squaredNorm() / (c * c), r2 = 1.0 + 4.0 * qi.squaredNorm() / (c * c);
    EXPECT_LT((one.estimate_dot.segment<3>(k) - (s - on.omega_slot_i[i] * r1 * qi)).norm(), 1e-12);
    // AND beyond the leak, the vehicle is sent towards its moved slot, linearly in the
    //     offset: the tracking law pulls it to p_di + q, not back to p_di
    const Vec3 d1 = one.alpha_pi.col(i) - fresh.alpha_pi.col(i) + on.omega_slot_i[i] * r1 * qi;
    const Vec3 d2 = two.alpha_pi.col(i) - fresh.alpha_pi.col(i) + on.omega_slot_i[i] * r2 * 2.0 * qi;
    EXPECT_LT((d2 - 2.0 * d1).norm(), 1e-12);
    EXPECT_GT(d1.dot(qi), 0.0);
    EXPECT_LT(d1.cross(qi).norm(), 1e-12 * (1.0 + d1.norm()));
    // AND with C17 off the slot state rests
    EXPECT_EQ(c9.estimate_dot.segment<3>(k).norm(), 0.0);
  }
}

TEST(CorrectedStep, AlongCableAllocationKeepsTheWrenchAndAsksLessAcrossTheCables) {
  // GIVEN the displaced payload of the tests above (its loop asks for a sideways force),
  // stepped with C16 and without (C5's minimum-norm correction)
  const SwingCase c = displaced_payload(13, Vec3(0.2, -0.1, 0.0));
  const auto& [sc, on, ref, meas] = c;
  // WHEN stepped
  const auto [a, b] = step_with_and_without(c, &Corrections::along_cable_allocation);
  ASSERT_TRUE(a.ok && b.ok) << a.failure << b.failure;
  // THEN both deliver the same wrench to the payload,
  const Mat3 R_dL_T = rotation_zyx(ref.Theta_dL.col(0)).transpose();
  Vec3 dF = Vec3::Zero(), dM = Vec3::Zero();
  double across_a = 0.0, across_b = 0.0;
  for (int i = 0; i < sc.N; ++i) {
    const Vec3 d = a.T_d.col(i) - b.T_d.col(i);
    dF += d;
    dM += sc.model.r_i.col(i).cross(d);
    const Vec3 u = R_dL_T * ref.e_di[i].col(0);
    across_a += (a.T_d.col(i) - a.T_d.col(i).dot(u) * u).squaredNorm();
    across_b += (b.T_d.col(i) - b.T_d.col(i).dot(u) * u).squaredNorm();
  }
  EXPECT_LT(dF.norm(), 1e-9);
  EXPECT_LT(dM.norm(), 1e-9);
  // AND C16 asks the cables for less force across their formation directions
  EXPECT_LT(across_a, 0.5 * across_b);
  // AND the two differ (the switch reaches the law)
  EXPECT_GT((a.T_d - b.T_d).norm(), 1e-3);
}

TEST(CorrectedStep, MakesNoHeapAllocation) {
  // GIVEN a sized workspace and output and a random state
  ASSERT_TRUE(testing::allocation_counter_works());
  std::mt19937 rng(22);
  testing::Scenario sc = testing::random_scenario(rng);
  sc.model.rotor_level = true;
  const ControllerParams p =
      resolved(default_params(ControllerVariant::kCorrected, sc.N), sc.model);
  ReferenceSample ref(sc.N);
  Measurement meas(sc.N);
  sc.fill(0.2, ref, meas);
  const Eigen::VectorXd x = initial_estimates(p, sc.model, meas);
  ControllerWorkspace ws(sc.model);
  ControllerOutput out(p, sc.N);
  // AND the same with the option C17 on
  ControllerParams p17 = p;
  p17.corrections.swing_moves_slot = true;
  ControllerOutput out17(p17, sc.N);
  // WHEN stepped
  const long n = testing::count_allocations(
      [&] { controller_step(p, sc.model, ref, meas, x, ws, out); });
  const long n17 = testing::count_allocations(
      [&] { controller_step(p17, sc.model, ref, meas, x, ws, out17); });
  // THEN nothing was allocated
  EXPECT_EQ(n, 0);
  EXPECT_EQ(n17, 0);
  EXPECT_TRUE(out.ok) << out.failure;
  EXPECT_TRUE(out17.ok) << out17.failure;
}

}  // namespace
}  // namespace cotrans

namespace cotrans {
namespace {

TEST(CorrectedStep, CompositeAdaptationMovesTheInertiaEstimateTowardsTheTruth) {
  // GIVEN a random state, and C10's filters set so that the filtered angular acceleration
  //       y = lambda (w - w_f) and the filtered torque tau_f = j y of a vehicle of isotropic
  //       inertia j = 0.02 kg m^2
  std::mt19937 rng(31);
  const testing::Scenario sc = testing::random_scenario(rng);
  ControllerParams p = default_params(ControllerVariant::kCorrected, sc.N);
  p.rho_Ji_min.assign(static_cast<std::size_t>(sc.N), 1e-4);  // both test values inside
  p.rho_Ji_max.assign(static_cast<std::size_t>(sc.N), 10.0);
  p = resolved(p, sc.model);
  ReferenceSample ref(sc.N);
  Measurement meas(sc.N);
  sc.fill(0.2, ref, meas);
  const double j = 0.02;
  for (double rho : {0.002, 0.2}) {
    Eigen::VectorXd x = initial_estimates(p, sc.model, meas);
    std::vector<Vec3> y(static_cast<std::size_t>(sc.N));
    for (int i = 0; i < sc.N; ++i) {
      x[est::uav(i, est::kRhoJi)] = rho;
      const Vec3 w_f = meas.w_i.col(i) - Vec3(0.05, -0.02, 0.03) * (i + 1);
      y[static_cast<std::size_t>(i)] = p.lambda_Ji[i] * (meas.w_i.col(i) - w_f);
      for (int a = 0; a < 3; ++a) {
        x[est::filter(i, est::kWf + a, sc.N)] = w_f[a];
        x[est::filter(i, est::kTauf + a, sc.N)] = j * y[static_cast<std::size_t>(i)][a];
      }
    }
    ControllerWorkspace ws(sc.model);
    ControllerOutput out(p, sc.N);
    // WHEN stepped with the estimate 10 x too small and 10 x too large
    controller_step(p, sc.model, ref, meas, x, ws, out);
    ASSERT_TRUE(out.ok) << out.failure;
    // THEN rho_hat_Ji moves towards j at exactly -gamma (rho - j) |y|^2 / (|y|^2 + y0^2)
    //      (within the relative-rate bound 2 gamma rho), and the filters follow
    //      lambda (input - state).
    for (int i = 0; i < sc.N; ++i) {
      const Vec3& yi = y[static_cast<std::size_t>(i)];
      const double y0 = p.y0_Ji[i];
      const double cap = 2.0 * p.gamma_Ji[i] * rho;  // C10's bound on the relative rate
      const double expect = std::clamp(
          -p.gamma_Ji[i] * (rho - j) * yi.squaredNorm() / (yi.squaredNorm() + y0 * y0), -cap, cap);
      const double got = out.estimate_dot[est::uav(i, est::kRhoJi)];
      EXPECT_NEAR(got, expect, 1e-9 * std::abs(expect) + 1e-12) << "vehicle " << i;
      EXPECT_EQ(got > 0.0, rho < j);
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(out.estimate_dot[est::filter(i, est::kWf + a, sc.N)], yi[a], 1e-12);
        EXPECT_NEAR(out.estimate_dot[est::filter(i, est::kTauf + a, sc.N)],
                    p.lambda_Ji[i] * (out.tau(a, i) - j * yi[a]), 1e-9);
      }
    }
  }
}

}  // namespace
}  // namespace cotrans

namespace cotrans {
namespace {

TEST(CorrectedStep, WithC10OnlyThePredictionErrorMovesTheInertiaEstimate) {
  // GIVEN a random state with C10's prediction error silent (its filtered angular
  //       acceleration y = lambda (w - w_f) is zero) and the estimates at their priors
  const CorrectedCase c = corrected_case(37, 0.2);
  const testing::Scenario& sc = c.sc;
  const Measurement& meas = c.meas;
  auto inertia_rates = [&](bool C10, double n) {
    ControllerParams p = default_params(ControllerVariant::kCorrected, sc.N);
    p.corrections.composite_inertia_adaptation = C10;
    p.n_rhoJi.assign(static_cast<std::size_t>(sc.N), n);
    p = resolved(p, sc.model);
    Eigen::VectorXd x = initial_estimates(p, sc.model, meas);
    for (int i = 0; i < sc.N; ++i)
      for (int a = 0; a < 3; ++a) x[est::filter(i, est::kWf + a, sc.N)] = meas.w_i(a, i);
    ControllerWorkspace ws(sc.model);
    ControllerOutput out(p, sc.N);
    controller_step(p, sc.model, c.ref, meas, x, ws, out);
    EXPECT_TRUE(out.ok) << out.failure;
    Eigen::VectorXd r(sc.N);
    for (int i = 0; i < sc.N; ++i) r[i] = out.estimate_dot[est::uav(i, est::kRhoJi)];
    return r;
  };
  // WHEN stepped with C6's gradient gain n and 2 n, with C10 and without it
  const double n = 0.05;
  const Eigen::VectorXd off_n = inertia_rates(false, n), off_2n = inertia_rates(false, 2.0 * n);
  const Eigen::VectorXd on_n = inertia_rates(true, n), on_2n = inertia_rates(true, 2.0 * n);
  for (int i = 0; i < sc.N; ++i) {
    // THEN without C10 the estimate follows C6's gradient -n s^T a_r (its leak is zero at
    //      the prior): the rate is nonzero and proportional to n ...
    ASSERT_GT(std::abs(off_n[i]), 1e-12) << "vehicle " << i << " is not excited";
    EXPECT_NEAR(off_2n[i], 2.0 * off_n[i], 1e-9 * std::abs(off_n[i])) << i;
    // ... AND with C10 the gradient plays no part: with nothing to predict, it stays put
    //     whatever n is (docs/paper-notes.md, C10, "The gradient under a delay")
    EXPECT_EQ(on_n[i], 0.0) << i;
    EXPECT_EQ(on_2n[i], 0.0) << i;
  }
}

}  // namespace
}  // namespace cotrans
