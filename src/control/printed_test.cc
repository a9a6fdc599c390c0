// Tests of the printed controller (Section IV): (85)-(87), Remark 8, the adaptive laws
// against hand-computed values, the exact derivatives against finite differences along
// trajectories, the Lyapunov identities (19) and (39), the removable 0/0 point and the
// Remark 4 deadlock.
#include "cotrans/control/printed.h"

#include <cmath>
#include <random>

#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "control/controller_test_util.h"
#include "cotrans/control/ubf.h"

namespace cotrans {
namespace {

using testing::Scenario;

struct Rig {
  Scenario sc;
  ControllerParams prm;
  ReferenceSample ref;
  Measurement meas;
  ControllerWorkspace ws;
  ControllerOutput out;
  Eigen::VectorXd est;
  explicit Rig(Scenario s)
      : sc(std::move(s)),
        prm(default_params(ControllerVariant::kPrinted, sc.N)),
        ref(sc.N),
        meas(sc.N),
        ws(sc.model),
        out(prm, sc.N) {
    std::string err;
    EXPECT_TRUE(resolve_controller_params(prm, sc.model, &err)) << err;
    est = initial_estimates(prm, sc.model);
  }
  const ControllerOutput& at(double t) {
    sc.fill(t, ref, meas);
    printed_step(prm, sc.model, ref, meas, est, ws, out);
    return out;
  }
};

// 4th-order central difference of a vector signal.
template <class F>
Vec3 fd3(F&& f, double t, double h) {
  return (-f(t + 2 * h) + 8 * f(t + h) - 8 * f(t - h) + f(t - 2 * h)) / (12 * h);
}

TEST(PrintedThrustAttitude, RoundTripReproducesUForUpwardThirdComponent) {
  // GIVEN random u with u_3 > 0 and random yaw references
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int k = 0; k < 500; ++k) {
    const Vec3 u(30 * U(rng), 30 * U(rng), 1.0 + 40.0 * (U(rng) + 1.0));
    const double psi = 3.0 * U(rng);
    // WHEN (85)-(87) give F, phi_d, theta_d
    const ThrustAttitude ta = thrust_and_attitude(u, psi);
    // THEN F R(phi_d, theta_d, psi_d) e_z = u
    const Vec3 back = ta.F * rotation_zyx(Vec3(ta.phi_d, ta.theta_d, psi)) * Vec3::UnitZ();
    EXPECT_LT((back - u).norm(), 1e-12 * u.norm());
  }
}

TEST(PrintedThrustAttitude, ArctanMapsADownwardUToAnUprightAttitude) {
  // GIVEN u with u_3 < 0 (pointing up in the z-down world, which no upright UAV can make)
  const Vec3 u(3.0, -2.0, -10.0);
  // WHEN (86)-(87) are applied literally (arctan, not atan2)
  const ThrustAttitude ta = thrust_and_attitude(u, 0.0);
  const Vec3 back = ta.F * rotation_zyx(Vec3(ta.phi_d, ta.theta_d, 0.0)) * Vec3::UnitZ();
  // THEN the attitude is upright (|phi|, |theta| < pi/2) and F R_d e_z differs from u:
  // its vertical component has the opposite sign (docs/paper-notes.md, "Corrected design", C1)
  EXPECT_LT(std::abs(ta.theta_d), M_PI / 2);
  EXPECT_GT(back.z(), 0.0);
  EXPECT_GT((back - u).norm(), 1.0);
  EXPECT_DOUBLE_EQ(ta.F, u.norm());
}

TEST(PrintedRotors, InverseOfRemark8ReproducesThrustAndTorque) {
  // GIVEN a thrust and torque and rotor constants
  const double F = 12.0, l = 0.2, v = 1e-5, drag = 1e-7;
  const Vec3 tau(0.05, -0.03, 0.002);
  // WHEN the squares of the rotor speeds are solved for
  const Eigen::Vector4d s = rotor_speeds_squared(F, tau, l, v, drag);
  // THEN Remark 8's forward map (docs/notation.md's rotor order) gives F and tau back
  EXPECT_NEAR(v * s.sum(), F, 1e-12);
  EXPECT_NEAR(l * v * (s[3] - s[1]), tau.x(), 1e-14);
  EXPECT_NEAR(l * v * (s[2] - s[0]), tau.y(), 1e-14);
  EXPECT_NEAR(drag * (s[0] - s[1] + s[2] - s[3]), tau.z(), 1e-14);
}

TEST(PrintedNorms, SpectralNormEqualsLargestSingularValue) {
  // GIVEN random matrices, including Psi of (66) at random attitudes
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int k = 0; k < 50; ++k) {
    const Mat3 A = k % 2 ? Mat3(Mat3::Random()) : psi_matrix(Vec3(1.4 * U(rng), 1.4 * U(rng), U(rng)));
    // WHEN the induced 2-norm is computed
    // THEN it equals the largest singular value
    Eigen::JacobiSVD<Mat3> svd(A);
    EXPECT_NEAR(spectral_norm(A), svd.singularValues()(0), 1e-12);
  }
}

TEST(PrintedNorms, EulerKinematicsMatchesRotationHeaderAndClosedFormNorm) {
  // GIVEN random attitudes inside Assumption 5 and random Euler rates
  std::mt19937 rng(19);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int k = 0; k < 100; ++k) {
    const Vec3 Th(1.5 * U(rng), 1.5 * U(rng), 3.1 * U(rng)), Th_dot(U(rng), U(rng), U(rng));
    // WHEN the shared-trigonometry kinematics are formed
    const EulerKinematics kin = euler_kinematics(Th);
    // THEN they equal (3), (4), (66) and d/dt (66) of rotation.h, and ||Psi|| = sqrt(1+|s theta|)
    EXPECT_LT((kin.Gamma - gamma_matrix(Th)).norm(), 1e-12 * (1 + kin.Gamma.norm()));
    EXPECT_LT((kin.Psi - psi_matrix(Th)).norm(), 1e-14);
    EXPECT_LT((kin.Psi_dot(Th_dot) - psi_matrix_dot(Th, Th_dot)).norm(), 1e-14);
    EXPECT_LT((kin.R(Th.z()) - rotation_zyx(Th)).norm(), 1e-14);
    EXPECT_NEAR(kin.Psi_norm, spectral_norm(kin.Psi), 1e-12);
  }
}

TEST(PrintedDerivatives, AlphaDotMatchesFiniteDifferencesAlongTrajectories) {
  // GIVEN random smooth trajectories of the team and of every reference, inside all
  // constraints
  std::mt19937 rng(13);
  for (int trial = 0; trial < 10; ++trial) {
    Rig rig(testing::random_scenario(rng));
    const double t0 = 0.5, h = 1e-3;
    const ControllerOutput o = rig.at(t0);
    ASSERT_TRUE(o.ok) << o.failure;
    // WHEN alpha_pL (18) and alpha_pi (38) are differentiated by finite differences in t
    const Vec3 fdL = fd3([&](double t) -> Vec3 { return rig.at(t).alpha_pL; }, t0, h);
    // THEN the exact (dual-number) derivatives agree
    const double sL = 1.0 + o.alpha_dot_pL.norm();
    EXPECT_LT((o.alpha_dot_pL - fdL).norm(), 1e-6 * sL) << "trial " << trial;
    for (int i = 0; i < rig.sc.N; ++i) {
      const Vec3 fdi = fd3([&](double t) -> Vec3 { return rig.at(t).alpha_pi.col(i); }, t0, h);
      const double si = 1.0 + o.alpha_dot_pi.col(i).norm();
      EXPECT_LT((o.alpha_dot_pi.col(i) - fdi).norm(), 1e-6 * si)
          << "trial " << trial << " uav " << i;
    }
  }
}

TEST(PrintedDerivatives, DerivativeCheckCanFail) {
  // GIVEN a trajectory whose measured velocity is NOT the derivative of its position
  std::mt19937 rng(14);
  Rig rig(testing::random_scenario(rng));
  const double t0 = 0.5, h = 1e-3;
  rig.sc.L.v_bias = Vec3(0.5, 0.0, 0.0);  // v_L(t) no longer equals p_L'(t)
  const ControllerOutput o = rig.at(t0);
  // WHEN compared as above
  const Vec3 fdL = fd3([&](double t) -> Vec3 { return rig.at(t).alpha_pL; }, t0, h);
  // THEN the check detects the inconsistency (the derivative uses the seeds)
  EXPECT_GT((o.alpha_dot_pL - fdL).norm(), 1e-3);
}

double V_1(const ControllerOutput& o) {
  // Eq. (36): sum_i (V_ei + sum_{j != i} V_eij), each pair counted twice
  double V = 0.5 * o.eta_ei.squaredNorm();
  V += o.eta_eij.squaredNorm();  // 2 * (1/2) eta_eij^2 per pair
  return V;
}

TEST(PrintedLyapunov, Identities19And39HoldAlongArbitraryMotion) {
  // GIVEN random states and velocities (not following alpha)
  std::mt19937 rng(15);
  for (int trial = 0; trial < 10; ++trial) {
    Rig rig(testing::random_scenario(rng));
    const int N = rig.sc.N;
    const double t0 = 0.4, h = 1e-3;
    const ControllerOutput o = rig.at(t0);
    ASSERT_TRUE(o.ok) << o.failure;
    const Eigen::VectorXd eta_ei = o.eta_ei, d_ei = o.d_ei, eta_eij = o.eta_eij;
    const Eigen::Matrix3Xd z_2i = o.z_2i, E = rig.ws.E;
    const double eta_eL = o.eta_eL;
    const Vec3 z_2L = o.z_2L;
    // WHEN d/dt V_eL and d/dt V_1 are differentiated numerically
    auto fd1 = [&](auto f) {
      return (-f(t0 + 2 * h) + 8 * f(t0 + h) - 8 * f(t0 - h) + f(t0 - 2 * h)) / (12 * h);
    };
    const double VeL_dot = fd1([&](double t) { return 0.5 * std::pow(rig.at(t).eta_eL, 2); });
    const double V1_dot = fd1([&](double t) { return V_1(rig.at(t)); });
    // THEN (19): V_eL' = eta (d eta/d d) E_L^T z_2L - K_1L eta^2
    rig.at(t0);
    const Vec3 e_L = rig.meas.p_L - rig.ref.p_dL.col(0);
    const double rhs19 = ubf::eta_deta_dd_over_d(o.d_eL, rig.ref.Omega_dHL(0)) * e_L.dot(z_2L)
                         - rig.prm.K_1L * eta_eL * eta_eL;
    EXPECT_NEAR(VeL_dot, rhs19, 1e-6 * (1 + std::abs(rhs19)));
    // AND (39): V_1' = sum_i (E_i^T z_2i - K_ei eta_ei^2 - sum_{j != i} K_eij eta_eij^2)
    double rhs39 = 0.0;
    for (int i = 0; i < N; ++i) {
      rhs39 += E.col(i).dot(z_2i.col(i)) - rig.prm.K_ei[i] * eta_ei[i] * eta_ei[i];
      for (int j = 0; j < N; ++j) {
        if (j == i) continue;
        const double e = eta_eij[pair_index(std::min(i, j), std::max(i, j), N)];
        rhs39 -= rig.prm.K_eij[i] * e * e;
      }
    }
    EXPECT_NEAR(V1_dot, rhs39, 1e-6 * (1 + std::abs(rhs39))) << "trial " << trial;
  }
}

TEST(PrintedE, MatchesThePrintedComponentFormula) {
  // GIVEN a random state
  std::mt19937 rng(16);
  Rig rig(testing::random_scenario(rng));
  const int N = rig.sc.N;
  rig.at(0.3);
  // WHEN E_i is evaluated by (37)'s printed component formula, without simplification
  for (int i = 0; i < N; ++i) {
    const Vec3 e = rig.meas.p_i.col(i) - rig.ref.p_di[i].col(0);
    const double d = e.norm();
    const auto u = ubf::upper(d, rig.ref.Omega_dHi(0));
    Vec3 E = u.eta * u.deta_dd / d * e;
    for (int j = 0; j < N; ++j) {
      if (j == i) continue;
      const Vec3 r = rig.meas.p_i.col(i) - rig.meas.p_i.col(j);
      const double vt = (rig.ref.p_di[i].col(0) - rig.ref.p_di[j].col(0)).norm();
      const auto w = ubf::two_sided(r.norm() - vt, rig.ref.Omega_Hij(0), rig.ref.Omega_Wij(0));
      E += 2.0 * w.eta * w.deta_dx / r.norm() * r;
    }
    // THEN the controller's E_i is the same, and E_i^T alpha_pi is the bracket of (38)
    EXPECT_LT((rig.ws.E.col(i) - E).norm(), 1e-12 * (1 + E.norm()));
    EXPECT_NEAR(rig.ws.E.col(i).dot(rig.out.alpha_pi.col(i)), rig.ws.bracket[i],
                1e-12 * (1 + std::abs(rig.ws.bracket[i])));
  }
}

TEST(PrintedAllocation, DesiredTensionsProduceTheDesiredWrenchInTheDesiredFrame) {
  // GIVEN a random state with a non-zero, moving payload attitude reference
  std::mt19937 rng(20);
  Rig rig(testing::random_scenario(rng));
  const ControllerOutput& o = rig.at(0.6);
  ASSERT_TRUE(o.ok) << o.failure;
  const Mat3 R_dL = rotation_zyx(rig.ref.Theta_dL.col(0));
  ASSERT_GT((R_dL - Mat3::Identity()).norm(), 0.05);
  // WHEN the allocated payload-frame vectors T_di e_di of (35) are summed
  Vec3 F = Vec3::Zero(), M = Vec3::Zero();
  for (int i = 0; i < rig.sc.N; ++i) {
    F += o.T_d.col(i);
    M += rig.sc.model.r_i.col(i).cross(o.T_d.col(i));
  }
  // THEN (78) holds: sum T_di e_di = R_dL^T F_dL and sum S(r_i) T_di e_di = M_dL,
  // i.e. sum_i T_di R_dL e_di = F_dL of (21) in the world frame
  EXPECT_LT((F - R_dL.transpose() * o.F_dL).norm(), 1e-10 * (1 + o.F_dL.norm()));
  EXPECT_LT((M - o.M_dL).norm(), 1e-10 * (1 + o.M_dL.norm()));
  EXPECT_LT((R_dL * F - o.F_dL).norm(), 1e-10 * (1 + o.F_dL.norm()));
  for (int i = 0; i < rig.sc.N; ++i) EXPECT_NEAR(o.T_d_norm[i], o.T_d.col(i).norm(), 1e-14);
}

/// A static scenario: references constant, Omega constant, everything on its reference.
Scenario static_scenario() {
  std::mt19937 rng(17);
  Scenario sc = testing::random_scenario(rng);
  sc.p_dL.b.setZero();
  sc.p_dL.A.setZero();
  sc.Theta_dL.A.setZero();
  sc.Theta_dL.c.setZero();
  sc.OmL = {3.0, 3.0, 0.0};
  sc.OmI = {3.0, 3.0, 0.0};
  sc.OmH = {2.0, 2.0, 0.0};
  sc.OmW = {1.8, 1.8, 0.0};
  sc.L = {};
  sc.L.p0 = sc.p_dL.derivative(0.0, 0);
  sc.Theta_L.setZero();
  sc.w_L.setZero();
  for (int i = 0; i < sc.N; ++i) {
    sc.p_di[i].b.setZero();
    sc.p_di[i].A.setZero();
    sc.psi_di[i].A.setZero();
    sc.psi_di[i].c.setZero();
    sc.uav[i] = {};
    sc.uav[i].p0 = sc.p_di[i].derivative(0.0, 0);
    sc.Theta_i[i].setZero();
    sc.w_i[i].setZero();
  }
  return sc;
}

TEST(PrintedRemovable, ZeroErrorIsFiniteAndGivesTheFeedforward) {
  // GIVEN the payload and every UAV exactly on its (moving) reference: d_eL = d_ei =
  // d_eij = 0, where E_L = (p_L - p_dL)/d_eL and 1/(E_i^T E_i) are 0/0
  std::mt19937 rng(18);
  Scenario sc = testing::random_scenario(rng);
  sc.L.p0 = sc.p_dL.derivative(0.0, 0);
  for (int i = 0; i < sc.N; ++i) sc.uav[i].p0 = sc.p_di[i].derivative(0.0, 0);
  Rig rig(sc);
  // WHEN the controller is evaluated
  const ControllerOutput& o = rig.at(0.0);
  // THEN every output is finite and alpha_pL = p_dot_dL (18), alpha_pi = 0 (Remark 4)
  EXPECT_TRUE(o.ok) << o.failure;
  EXPECT_EQ(o.d_eL, 0.0);
  EXPECT_LT((o.alpha_pL - rig.ref.p_dL.col(1)).norm(), 1e-15);
  EXPECT_TRUE(o.alpha_dot_pL.allFinite());
  EXPECT_TRUE(o.alpha_pi.allFinite());
  EXPECT_TRUE(o.alpha_dot_pi.allFinite());
  EXPECT_LT(o.alpha_pi.norm(), 1e-12);
  EXPECT_TRUE(o.F.allFinite());
  EXPECT_TRUE(o.tau.allFinite());
  EXPECT_EQ(o.deadlock_count, 0);
}

TEST(PrintedAdaptiveLaws, PayloadLawsMatchHandComputedValues) {
  // GIVEN the payload on its static reference (alpha_pL = 0) moving with v_L = (0.3, 0, 0.4)
  // and rotating with w_L = (0.2, 0, 0) at Theta_L = Theta_dL = 0
  Scenario sc = static_scenario();
  sc.L.v0 = Vec3(0.3, 0.0, 0.4);
  sc.w_L = Vec3(0.2, 0.0, 0.0);
  Rig rig(sc);
  rig.est[est::kDelta1L] = 0.7;
  rig.est[est::kRhoJL] = 1.3;
  rig.est[est::kZetaL] = 0.4;
  rig.est[est::kDelta2L] = 0.6;
  // WHEN the controller is evaluated
  const ControllerOutput& o = rig.at(0.0);
  ASSERT_TRUE(o.ok) << o.failure;
  // THEN z_2L = v_L, z_3L = 0, z_4L = w_L, Xi_L = K_3L |w_L| (Psi = I, alpha_ThetaL = 0),
  const double n = 0.25, s = 0.1, eps = 0.1, K3 = 2.35, K4 = 2.35;
  EXPECT_LT((o.z_2L - Vec3(0.3, 0.0, 0.4)).norm(), 1e-14);
  EXPECT_LT((o.z_4L - Vec3(0.2, 0.0, 0.0)).norm(), 1e-14);
  EXPECT_NEAR(o.Xi_L, K3 * 0.2, 1e-14);
  // (22): n |z|^2/sqrt(|z|^2 + eps^2) - sigma delta = 0.25*0.25/sqrt(0.26) - 0.07
  EXPECT_NEAR(o.estimate_dot[est::kDelta1L], n * 0.25 / std::sqrt(0.26) - s * 0.7, 1e-14);
  // (30): with |z_4L|^2 Xi^2 = 0.04 * 0.47^2
  const double q = 0.04 * 0.47 * 0.47;
  EXPECT_NEAR(o.estimate_dot[est::kZetaL], n * q / std::sqrt(q + eps * eps) - s * 0.4, 1e-14);
  // (31)
  EXPECT_NEAR(o.estimate_dot[est::kDelta2L], n * 0.04 / std::sqrt(0.04 + eps * eps) - s * 0.6,
              1e-14);
  // (28): mu_bar = z_4 (K_4 + zeta Xi^2/sqrt(q + eps^2) + delta_2/sqrt(0.04 + eps^2))
  const double mu_gain = K4 + 0.4 * 0.47 * 0.47 / std::sqrt(q + eps * eps) +
                         0.6 / std::sqrt(0.04 + eps * eps);
  const double mu = 0.2 * mu_gain;  // |mu_bar|, along x
  // (29) as interpreted: n z_4^T Psi^T mu_bar - sigma rho = 0.25 * 0.2 * mu - 0.13
  EXPECT_NEAR(o.estimate_dot[est::kRhoJL], n * 0.2 * mu - s * 1.3, 1e-13);
  // (27): M_dL = Psi z_4 |mu|^2 rho^2 / sqrt(|z_4|^2 |mu|^2 rho^2 + eps^2)
  const double m2r2 = mu * mu * 1.3 * 1.3;
  EXPECT_NEAR(o.M_dL.x(), 0.2 * m2r2 / std::sqrt(0.04 * m2r2 + eps * eps), 1e-12);
  EXPECT_NEAR(o.M_dL.tail<2>().norm(), 0.0, 1e-14);
}

TEST(PrintedAdaptiveLaws, PositionLawsMatchHandComputedValues) {
  // GIVEN every UAV on its static reference (E_i = 0, bracket = 0, so alpha_pi = 0)
  // moving with velocity v_i, and a tilted payload (so that R_L != I shows frame errors)
  Scenario sc = static_scenario();
  const Vec3 v0(0.2, -0.1, 0.3);
  sc.uav[0].v0 = v0;
  sc.Theta_L = Vec3(0.25, -0.15, 0.4);
  Rig rig(sc);
  rig.est[est::uav(0, est::kDeltai)] = 0.5;
  rig.est[est::uav(0, est::kRhomi)] = 1.2;
  // WHEN the controller is evaluated
  const ControllerOutput& o = rig.at(0.0);
  ASSERT_TRUE(o.ok) << o.failure;
  // THEN z_20 = v_0 and, with the cable term formed from T_d0 e_d0 of (35) and
  // e_0 = R_L^T n_0, (41)-(44) give:
  const double eps = 0.1, K2 = 3.15, n_d = 0.15, s_d = 0.05, n_r = 0.1, s_r = 0.01;
  EXPECT_LT((o.z_2i.col(0) - v0).norm(), 1e-14);
  EXPECT_EQ(o.deadlock_count, 0);
  const double z2 = v0.squaredNorm();
  const Vec3 n0 = rig.meas.n_i.col(0);                              // world frame
  const Vec3 e0 = rotation_zyx(sc.Theta_L).transpose() * n0;         // payload frame
  const Vec3 cable = o.T_d.col(0).dot(e0) * n0;  // (1/m_0) R_L (T_d0 e_d0^T e_0) e_0, m_0 = 1
  const Vec3 u_bar = 9.81 * Vec3::UnitZ() + K2 * v0 + 0.5 * v0 / std::sqrt(z2 + eps * eps) + cable;
  EXPECT_NEAR(o.estimate_dot[est::uav(0, est::kDeltai)],
              n_d * z2 / std::sqrt(z2 + eps * eps) - s_d * 0.5, 1e-14);       // (43)
  EXPECT_NEAR(o.estimate_dot[est::uav(0, est::kRhomi)], n_r * v0.dot(u_bar) - s_r * 1.2,
              1e-12);                                                          // (44)
  const double ur = u_bar.squaredNorm() * 1.44;
  const Vec3 u = v0 * ur / std::sqrt(z2 * ur + eps * eps);                    // (41)
  EXPECT_LT((o.u_i.col(0) - u).norm(), 1e-11);
  EXPECT_NEAR(o.F[0], u.norm(), 1e-11);                                       // (85)
  // AND a UAV at rest on its reference commands nothing (z_2i = 0 in (41))
  EXPECT_EQ(o.F[1], 0.0);
}

TEST(PrintedAdaptiveLaws, AttitudeLawsMatchHandComputedValues) {
  // GIVEN UAV 0 at rest on its reference (u_0 = 0, so Theta_d0 = 0), at Theta_0 = 0 and
  // rotating with w_0 = (0, 0.3, 0)
  Scenario sc = static_scenario();
  sc.w_i[0] = Vec3(0.0, 0.3, 0.0);
  Rig rig(sc);
  rig.est[est::uav(0, est::kRhoJi)] = 0.8;
  rig.est[est::uav(0, est::kZetai)] = 0.25;
  // WHEN the controller is evaluated
  const ControllerOutput& o = rig.at(0.0);
  ASSERT_TRUE(o.ok) << o.failure;
  // THEN z_30 = 0, z_40 = w_0, Psi = I, and (89) gives Xi = (K_3 + nu/2)(|w_0| + 1)
  const double K3nu = 0.75 + 0.25, K4 = 1.2, eps = 0.1, n = 0.15, s = 0.05;
  EXPECT_LT(o.z_3i.col(0).norm(), 1e-15);
  EXPECT_LT((o.z_4i.col(0) - Vec3(0.0, 0.3, 0.0)).norm(), 1e-15);
  const double Xi = K3nu * 1.3;
  EXPECT_NEAR(o.Xi_i[0], Xi, 1e-14);
  const double q = 0.09 * Xi * Xi;
  const double tb = 0.3 * (K4 + 0.25 * Xi * Xi / std::sqrt(q + eps * eps));  // (59), along y
  EXPECT_NEAR(o.estimate_dot[est::uav(0, est::kRhoJi)], n * 0.3 * tb - s * 0.8, 1e-13);  // (60)
  EXPECT_NEAR(o.estimate_dot[est::uav(0, est::kZetai)],
              n * q / std::sqrt(q + eps * eps) - s * 0.25, 1e-14);                      // (61)
  const double t2r2 = tb * tb * 0.64;
  EXPECT_NEAR(o.tau(1, 0), -0.3 * t2r2 / std::sqrt(0.09 * t2r2 + eps * eps), 1e-12);     // (58)
  EXPECT_NEAR(o.tau(0, 0), 0.0, 1e-15);
  EXPECT_NEAR(o.tau(2, 0), 0.0, 1e-15);
}

TEST(PrintedDeadlock, CancellingGradientsAreDetectedAndRegularised) {
  // GIVEN three UAVs on a static reference where UAV 0's own-error gradient exactly
  // cancels its separation gradient to UAV 1 (E_0 = 0 with d_e0 > 0: Remark 4's deadlock)
  Scenario sc = static_scenario();
  sc.N = 3;
  ControllerModel& c = sc.model;
  c.num_uavs = 3;
  c.m_i.conservativeResize(3);
  c.l_i.conservativeResize(3);
  c.F_Mi.conservativeResize(3);
  c.rotor_arm.conservativeResize(3);
  c.rotor_thrust_factor.conservativeResize(3);
  c.rotor_drag_factor.conservativeResize(3);
  c.r_i.resize(3, 3);
  c.r_i << 0.5, -0.5, 0.0,
           0.0, 0.3, -0.3,
           0.1, 0.0, -0.1;
  sc.p_di.resize(3);
  sc.psi_di.resize(3);
  sc.uav.resize(3);
  sc.Theta_i.resize(3);
  sc.w_i.resize(3);
  const Vec3 base = sc.p_dL.derivative(0, 0) + Vec3(0, 0, -2.5);
  sc.p_di[0].c = base;
  sc.p_di[1].c = base + Vec3(-2.0, 0, 0);
  sc.p_di[2].c = base + Vec3(0, 2.0, 0);
  const double s = 0.2;  // UAV 0 displaced by -s along x
  const double Om = sc.OmI[0], OH = sc.OmH[0], OW = sc.OmW[0];
  // E_0,x(q) = -s Omega^3/(Omega - s)^3 + 2 eta(q - s) eta'(q - s) (2 - s + q)/(2 - s + q)
  auto E0 = [&](double q) {
    const auto w = ubf::two_sided(q - s, OH, OW);
    return -s * ubf::eta_deta_dd_over_d(s, Om) + 2.0 * w.eta * w.deta_dx;
  };
  double lo = s, hi = s + 1.0;  // E0(lo) < 0 < E0(hi)
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (E0(mid) < 0 ? lo : hi) = mid;
  }
  const double q = 0.5 * (lo + hi);
  sc.uav[0].p0 = base + Vec3(-s, 0, 0);
  sc.uav[1].p0 = sc.p_di[1].c + Vec3(-q, 0, 0);
  sc.uav[2].p0 = sc.uav[0].p0 + Vec3(0, 2.0, 0);  // d_02 = vartheta_02: no gradient
  Rig rig(sc);
  // WHEN the controller is evaluated
  const ControllerOutput& o = rig.at(0.0);
  // THEN the deadlock of UAV 0 is flagged and counted, and alpha_p0 stays finite (the
  // saturated inverse), while UAV 1 (far from E = 0) is not flagged
  ASSERT_TRUE(o.ok) << o.failure;
  EXPECT_LT(o.E_norm[0], rig.prm.deadlock_threshold);
  EXPECT_GT(o.d_ei[0], 0.1);
  EXPECT_EQ(o.deadlock[0], 1);
  EXPECT_EQ(o.deadlock[1], 0);
  EXPECT_GE(o.deadlock_count, 1);
  EXPECT_TRUE(o.alpha_pi.allFinite());
  EXPECT_TRUE(o.alpha_dot_pi.allFinite());
  EXPECT_LT(o.alpha_pi.col(0).norm(), 1.0);
}

TEST(PrintedStatus, CrossedConstraintIsReported) {
  // GIVEN a payload farther from its reference than Omega_dHL
  Scenario sc = static_scenario();
  sc.L.p0 += Vec3(3.5, 0, 0);  // Omega_dHL = 3
  Rig rig(sc);
  // WHEN the controller is evaluated
  const ControllerOutput& o = rig.at(0.0);
  // THEN it says so
  EXPECT_FALSE(o.ok);
  EXPECT_NE(std::string(o.failure).find("(11)"), std::string::npos);
}

}  // namespace
}  // namespace cotrans
