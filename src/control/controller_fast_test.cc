// Properties that guard the optimised controller_step (docs/benchmarks.md: the lean forms of
// Step 6, the shared reciprocals, the sparse Gamma/Psi products, the cached tan(tilt_max)) on
// random teams N = 3..9 with per-vehicle gains that differ from vehicle to vehicle, both
// variants, the corrected design with every correction on, every one off and random
// subsets, rotor-level output on and off:
//  - the exact rates alpha_dot_pL, alpha_dot_pi are the time derivatives of alpha_pL (18),
//    alpha_pi (38) (finite differences along a trajectory);
//  - the tensions of (35) reproduce the wrench they allocate, P t = (R_dL^T F_dL; M_dL);
//  - the bound estimates' laws (22), (30), (31), (43), (61) grow from 0 and leak from above;
//  - the corrected law with every correction off is the printed law, field for field;
//  - a reused workspace gives what a fresh one gives (no stale scratch or parameter cache);
//  - wrap_angle is the fmod form it replaced, bit for bit.
// The numbers of the shipped scenarios are guarded by their golden trajectories.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include <gtest/gtest.h>

#include "control/controller_test_util.h"
#include "cotrans/control/allocation.h"
#include "cotrans/control/controller.h"

namespace cotrans {
namespace {

/// Correction sets of the corrected design: all on, all off, and random subsets.
enum class Switches { kAllOn, kAllOff, kRandom };

struct Rng {
  explicit Rng(unsigned seed) : gen(seed) {}
  double u(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(gen); }
  Vec3 v(double s) { return Vec3(u(-s, s), u(-s, s), u(-s, s)); }
  std::mt19937 gen;
};

/// A random team of N on a ring (masses, cables, thrust limits, attachment points and
/// rotors drawn per vehicle) with analytic references and a measured trajectory inside
/// every constraint (testing::Scenario), attitudes held constant with zero body rates.
testing::Scenario random_team(Rng& rng, int N, bool rotor_level) {
  testing::Scenario sc;
  sc.N = N;
  ControllerModel& m = sc.model;
  m.num_uavs = N;
  m.g = 9.81;
  m.m_L = rng.u(0.5, 3.0);
  m.m_i.resize(N);
  m.l_i.resize(N);
  m.F_Mi.resize(N);
  m.r_i.resize(3, N);
  m.rotor_level = rotor_level;
  m.rotor_arm.resize(N);
  m.rotor_thrust_factor.resize(N);
  m.rotor_drag_factor.resize(N);
  for (int i = 0; i < N; ++i) {
    m.m_i[i] = rng.u(0.5, 2.0);
    m.l_i[i] = rng.u(1.0, 3.0);
    m.F_Mi[i] = rng.u(40.0, 80.0);
    const double a = 2.0 * M_PI * i / N + rng.u(-0.2, 0.2);
    m.r_i.col(i) = Vec3(0.5 * std::cos(a), 0.4 * std::sin(a), rng.u(-0.3, 0.3));
    m.rotor_arm[i] = rng.u(0.15, 0.3);
    m.rotor_thrust_factor[i] = rng.u(0.5e-5, 2e-5);
    m.rotor_drag_factor[i] = rng.u(0.5e-7, 2e-7);
  }
  sc.p_dL.c = Vec3(0.0, 0.0, -1.5) + rng.v(0.5);
  sc.p_dL.b = rng.v(0.3);
  sc.p_dL.A = rng.v(0.5);
  sc.p_dL.w = Vec3(0.7, 0.4, 1.5) + rng.v(0.1);
  sc.p_dL.phi = rng.v(1.0);
  sc.Theta_dL.A = rng.v(0.2);
  sc.Theta_dL.w = Vec3(0.5, 0.7, 0.3) + rng.v(0.1);
  sc.Theta_dL.phi = rng.v(1.0);
  sc.L.p0 = sc.p_dL.derivative(0.0, 0) + rng.v(0.5);
  sc.L.v0 = rng.v(1.0);
  sc.L.a0 = rng.v(1.0);
  sc.L.j0 = rng.v(1.0);
  sc.Theta_L = rng.v(0.3);
  const double radius = 1.2 + 0.25 * N;
  for (int i = 0; i < N; ++i) {
    const double a = 2.0 * M_PI * i / N + rng.u(-0.1, 0.1);
    testing::SinePath pd = sc.p_dL;
    pd.c += Vec3(radius * std::cos(a), radius * std::sin(a), -2.3) + rng.v(0.2);
    pd.A += rng.v(0.1);
    sc.p_di.push_back(pd);
    testing::SinePath y;
    y.c = Vec3(rng.u(-3.0, 3.0), 0.0, 0.0);
    y.A = rng.v(0.3);
    y.phi = rng.v(1.0);
    sc.psi_di.push_back(y);
    testing::Scenario::Poly q;
    // Near the reference and drifting slowly from it, so every pair stays inside (13).
    q.p0 = pd.derivative(0.0, 0) + rng.v(0.2);
    q.v0 = pd.derivative(0.0, 1) + rng.v(0.3);
    q.a0 = pd.derivative(0.0, 2) + rng.v(0.3);
    q.j0 = rng.v(0.3);
    sc.uav.push_back(q);
    sc.Theta_i.push_back(Vec3(rng.u(-0.4, 0.4), rng.u(-0.4, 0.4), rng.u(-3.1, 3.1)));
    sc.w_i.push_back(rng.v(0.8));
  }
  return sc;
}

/// The variant's defaults resolved for the team, every per-vehicle gain scaled per vehicle
/// (so that the pair terms see K_eij[i] != K_eij[j]), and the correction set.
ControllerParams random_params(Rng& rng, const ControllerModel& model, ControllerVariant v,
                               Switches sw) {
  const int N = model.num_uavs;
  ControllerParams p = default_params(v, N);
  std::string err;
  EXPECT_TRUE(resolve_controller_params(p, model, &err)) << err;
  for (auto* g : {&p.K_ei, &p.K_eij, &p.K_2i, &p.K_3i, &p.K_4i, &p.nu_i, &p.eps_i,
                  &p.n_deltai, &p.sigma_deltai, &p.n_rhomi, &p.sigma_rhomi, &p.n_rhoJi,
                  &p.sigma_rhoJi, &p.n_zetai, &p.sigma_zetai})
    for (double& x : *g) x *= rng.u(0.8, 1.2);
  if (v == ControllerVariant::kCorrected) {
    for (auto* g : {&p.kappa_i, &p.v_max_i, &p.a_br_i, &p.a_max_i, &p.tilt_max_i, &p.u_min_i,
                    &p.omega_fi, &p.zeta_fi, &p.k_sw_i})
      for (double& x : *g) x *= rng.u(0.8, 1.2);
    for (bool Corrections::*c : testing::kEveryCorrection)
      p.corrections.*c = sw == Switches::kAllOn    ? true
                         : sw == Switches::kAllOff ? false
                                                   : rng.u(0.0, 1.0) < 0.5;
  }
  return p;
}

/// Estimates inside their intervals, command filters near the attitudes, C11's filter
/// moving (v_f away from the path's rate, a_f non-zero), non-zero steady-force estimates.
Eigen::VectorXd random_estimates(Rng& rng, const ControllerParams& p, const ControllerModel& m,
                                 const Measurement& ms) {
  const int N = m.num_uavs;
  Eigen::VectorXd x = initial_estimates(p, m, ms);
  x[est::kDelta1L] = rng.u(0.0, 2.0);
  x[est::kRhoJL] = rng.u(0.05, 2.0);
  x[est::kZetaL] = rng.u(0.0, 2.0);
  x[est::kDelta2L] = rng.u(0.0, 2.0);
  for (int i = 0; i < N; ++i) {
    x[est::uav(i, est::kDeltai)] = rng.u(0.0, 2.0);
    x[est::uav(i, est::kRhomi)] = m.m_i[i] * rng.u(1.02, 1.5);
    x[est::uav(i, est::kRhoJi)] = rng.u(0.01, 0.5);
    x[est::uav(i, est::kZetai)] = rng.u(0.0, 2.0);
  }
  if (p.variant != ControllerVariant::kCorrected) return x;
  for (int i = 0; i < N; ++i) {
    x[est::filter(i, est::kPhiF, N)] += rng.u(-0.1, 0.1);
    x[est::filter(i, est::kThetaF, N)] += rng.u(-0.1, 0.1);
    x[est::filter(i, est::kPhiDotF, N)] = rng.u(-1.0, 1.0);
    x[est::filter(i, est::kThetaDotF, N)] = rng.u(-1.0, 1.0);
    x.segment<3>(est::disturbance_i(i, 0, N)) = rng.v(0.5);
  }
  x.segment<3>(est::feedforward(est::kVf, N)) += rng.v(0.3);
  x.segment<3>(est::feedforward(est::kAf, N)) = rng.v(0.5);
  x.segment<3>(est::disturbance_L(0, N)) = rng.v(1.0);
  return x;
}

/// One random problem at time t: team, parameters, reference, measurement, estimates.
struct Problem {
  testing::Scenario sc;
  ControllerParams p;
  ReferenceSample ref;
  Measurement meas;
  Eigen::VectorXd x;
};

Problem random_problem(Rng& rng, int N, ControllerVariant v, Switches sw, bool rotor_level,
                       double t) {
  testing::Scenario sc = random_team(rng, N, rotor_level);
  ControllerParams p = random_params(rng, sc.model, v, sw);
  ReferenceSample ref(N);
  Measurement meas(N);
  sc.fill(t, ref, meas);
  const Eigen::VectorXd x = random_estimates(rng, p, sc.model, meas);
  return {std::move(sc), std::move(p), std::move(ref), std::move(meas), x};
}

struct Sweep {
  ControllerVariant variant;
  Switches switches;
  const char* name;
};
constexpr Sweep kSweeps[] = {
    {ControllerVariant::kPrinted, Switches::kAllOn, "printed"},
    {ControllerVariant::kCorrected, Switches::kAllOn, "corrected, every correction on"},
    {ControllerVariant::kCorrected, Switches::kAllOff, "corrected, every correction off"},
    {ControllerVariant::kCorrected, Switches::kRandom, "corrected, random subsets"},
};

/// Calls check(problem, label) for 2 problems per team size N = 3..9 and sweep (rotor-level
/// output on every second one).
template <class Check>
void for_random_problems(unsigned seed, double t, Check check) {
  Rng rng(seed);
  for (const Sweep& s : kSweeps)
    for (int N = 3; N <= 9; ++N)
      for (int rep = 0; rep < 2; ++rep) {
        Problem pb = random_problem(rng, N, s.variant, s.switches, rep == 1, t);
        check(pb, std::string(s.name) + ", N = " + std::to_string(N) + ", rep " +
                      std::to_string(rep));
      }
}

// 4th-order central difference of a signal f(t).
template <class F>
auto fd4(F&& f, double t, double h) -> std::decay_t<decltype(f(t))> {
  return ((f(t - 2 * h) - f(t + 2 * h)) + 8.0 * (f(t + h) - f(t - h))) / (12 * h);
}

// GIVEN random teams, gains, correction sets, references and measured trajectories (and,
//       for the corrected variant, C11's filter state moving at its rate a_f)
// WHEN  alpha_pL and alpha_pi are differentiated along time by finite differences
// THEN  they match the step's exact rates alpha_dot_pL, alpha_dot_pi.
TEST(ControllerFast, ExactRatesAreTheTimeDerivativesOfTheKinematicLaws) {
  for_random_problems(11, 0.5, [](Problem& pb, const std::string& label) {
    const int N = pb.sc.N;
    const bool corrected = pb.p.variant == ControllerVariant::kCorrected;
    const int vf = corrected ? est::feedforward(est::kVf, N) : 0;
    const Eigen::VectorXd x0 = pb.x;
    const double t0 = 0.5, h = 1e-3;
    ControllerWorkspace ws(pb.sc.model);
    ControllerOutput out(pb.p, N);
    // C15: the washout state m_i moves at its rate at t0 (m_i(t) = m_i + m_i' (t - t0)).
    const int sm = corrected ? est::swing_mean(0, 0, N) : 0;
    Eigen::VectorXd mean_rate = Eigen::VectorXd::Zero(3 * N);
    auto at = [&](double t) -> const ControllerOutput& {
      pb.sc.fill(t, pb.ref, pb.meas);
      Eigen::VectorXd x = x0;  // C11: v_f(t) = v_f + a_f (t - t0), a_f held
      if (corrected) {
        x.segment<3>(vf) += (t - t0) * x0.segment<3>(est::feedforward(est::kAf, N));
        x.segment(sm, 3 * N) += (t - t0) * mean_rate;
      }
      controller_step(pb.p, pb.sc.model, pb.ref, pb.meas, x, ws, out);
      return out;
    };
    if (corrected) mean_rate = at(t0).estimate_dot.segment(sm, 3 * N);
    const ControllerOutput o = at(t0);
    ASSERT_TRUE(o.ok) << label << ": " << o.failure;
    const Vec3 fd_L = fd4([&](double t) -> Vec3 { return at(t).alpha_pL; }, t0, h);
    EXPECT_LT((fd_L - o.alpha_dot_pL).norm(), 1e-6 * (1.0 + o.alpha_dot_pL.norm())) << label;
    const Eigen::Matrix3Xd fd_i =
        fd4([&](double t) -> Eigen::Matrix3Xd { return at(t).alpha_pi; }, t0, h);
    for (int i = 0; i < N; ++i)
      EXPECT_LT((fd_i.col(i) - o.alpha_dot_pi.col(i)).norm(),
                1e-6 * (1.0 + o.alpha_dot_pi.col(i).norm()))
          << label << ", vehicle " << i;
  });
}

// GIVEN a trajectory whose measured payload velocity is not the derivative of its position
// WHEN  compared as above
// THEN  the check sees it (the exact rates follow the measured seeds).
TEST(ControllerFast, RateCheckCanFail) {
  Rng rng(12);
  Problem pb = random_problem(rng, 5, ControllerVariant::kCorrected, Switches::kAllOn, false, 0.5);
  pb.sc.L.v_bias = Vec3(0.5, 0.0, 0.0);
  ControllerWorkspace ws(pb.sc.model);
  ControllerOutput out(pb.p, 5);
  auto alpha_at = [&](double t) -> Vec3 {
    pb.sc.fill(t, pb.ref, pb.meas);
    controller_step(pb.p, pb.sc.model, pb.ref, pb.meas, pb.x, ws, out);
    return out.alpha_pL;
  };
  const Vec3 fd = fd4(alpha_at, 0.5, 1e-3);
  alpha_at(0.5);
  EXPECT_GT((fd - out.alpha_dot_pL).norm(), 1e-3);
}

// GIVEN random problems of every sweep
// WHEN  a step allocates the desired tensions T_di e_di (35)
// THEN  they produce the wrench they were asked for: P t = (R_dL^T F_dL; M_dL), to rounding
//       (C5's tensions around the formation's included: P P^+ = I).
TEST(ControllerFast, DesiredTensionsReproduceTheAllocatedWrench) {
  for_random_problems(21, 0.4, [](Problem& pb, const std::string& label) {
    const int N = pb.sc.N;
    ControllerWorkspace ws(pb.sc.model);
    ControllerOutput out(pb.p, N);
    controller_step(pb.p, pb.sc.model, pb.ref, pb.meas, pb.x, ws, out);
    ASSERT_TRUE(out.ok) << label << ": " << out.failure;
    const Allocation alloc(pb.sc.model.r_i);
    Eigen::VectorXd t(3 * N);
    for (int i = 0; i < N; ++i) t.segment<3>(3 * i) = out.T_d.col(i);
    Vector6d w;
    w.head<3>() = rotation_zyx(pb.ref.Theta_dL.col(0)).transpose() * out.F_dL;
    w.tail<3>() = out.M_dL;
    const Vector6d Pt = alloc.P * t;
    EXPECT_LT((Pt - w).norm(), 1e-9 * (1.0 + w.norm())) << label;
    for (int i = 0; i < N; ++i) EXPECT_DOUBLE_EQ(out.T_d_norm[i], out.T_d.col(i).norm());
  });
}

// GIVEN random problems of every sweep, with the bound estimates (delta_hat_1L,
//       zeta_hat_L, delta_hat_2L, delta_hat_i, zeta_hat_i) at 0 and then far above any
//       value their gradients could hold
// WHEN  stepped
// THEN  from 0 none decreases (n lemma1(.) >= 0 of (22), (30), (31), (43), (61)), and from
//       above every one decreases (the sigma-leak wins).
TEST(ControllerFast, BoundEstimatesGrowFromZeroAndLeakFromAbove) {
  for_random_problems(31, 0.4, [](Problem& pb, const std::string& label) {
    const int N = pb.sc.N;
    std::vector<int> bounds = {est::kDelta1L, est::kZetaL, est::kDelta2L};
    for (int i = 0; i < N; ++i) {
      bounds.push_back(est::uav(i, est::kDeltai));
      bounds.push_back(est::uav(i, est::kZetai));
    }
    ControllerWorkspace ws(pb.sc.model);
    ControllerOutput out(pb.p, N);
    for (const double level : {0.0, 1e6}) {
      Eigen::VectorXd x = pb.x;
      for (int k : bounds) x[k] = level;
      controller_step(pb.p, pb.sc.model, pb.ref, pb.meas, x, ws, out);
      for (int k : bounds) {
        if (level == 0.0) EXPECT_GE(out.estimate_dot[k], 0.0) << label << ", entry " << k;
        else EXPECT_LT(out.estimate_dot[k], 0.0) << label << ", entry " << k;
      }
    }
  });
}

// GIVEN random printed problems, and the same gains run as the corrected variant with every
//       correction off (its own settings at their defaults)
// WHEN  both are stepped from the same printed estimates
// THEN  every output field the two laws share is identical, bit for bit.
TEST(ControllerFast, CorrectedWithEveryCorrectionOffIsThePrintedLaw) {
  Rng rng(41);
  for (int N = 3; N <= 9; ++N) {
    for (int rep = 0; rep < 2; ++rep) {
      const Problem pb = random_problem(rng, N, ControllerVariant::kPrinted, Switches::kAllOn,
                                        rep == 1, 0.4);
      ControllerParams off = testing::printed_gains_in_corrected(pb.p, N);
      for (bool Corrections::*c : testing::kEveryCorrection) off.corrections.*c = false;
      std::string err;
      ASSERT_TRUE(resolve_controller_params(off, pb.sc.model, &err)) << err;
      Eigen::VectorXd x_c = initial_estimates(off, pb.sc.model, pb.meas);
      x_c.head(est::size(N)) = pb.x;
      ControllerWorkspace ws(pb.sc.model);
      ControllerOutput a(pb.p, N), b(off, N);
      controller_step(pb.p, pb.sc.model, pb.ref, pb.meas, pb.x, ws, a);
      controller_step(off, pb.sc.model, pb.ref, pb.meas, x_c, ws, b);
      const std::string label = "N = " + std::to_string(N) + ", rep " + std::to_string(rep);
      ASSERT_TRUE(a.ok && b.ok) << label << ": " << a.failure << b.failure;
      EXPECT_EQ(a.F, b.F) << label;
      EXPECT_EQ(a.tau, b.tau) << label;
      EXPECT_EQ(a.rotor_speed, b.rotor_speed) << label;
      EXPECT_EQ(a.estimate_dot, b.estimate_dot.head(est::size(N))) << label;
      EXPECT_EQ(a.F_dL, b.F_dL) << label;
      EXPECT_EQ(a.M_dL, b.M_dL) << label;
      EXPECT_EQ(a.Xi_L, b.Xi_L) << label;
      EXPECT_EQ(a.T_d, b.T_d) << label;
      EXPECT_EQ(a.alpha_pi, b.alpha_pi) << label;
      EXPECT_EQ(a.alpha_dot_pi, b.alpha_dot_pi) << label;
      EXPECT_EQ(a.eta_eij, b.eta_eij) << label;
      EXPECT_EQ(a.E_norm, b.E_norm) << label;
      EXPECT_EQ(a.deadlock, b.deadlock) << label;
      EXPECT_EQ(a.u_i, b.u_i) << label;
      EXPECT_EQ(a.Theta_di, b.Theta_di) << label;
      EXPECT_EQ(a.z_4i, b.z_4i) << label;
      EXPECT_EQ(a.Xi_i, b.Xi_i) << label;
    }
  }
}

// GIVEN one workspace used for a step of one problem, then for a second team of the same
//       size whose parameter-only constants differ (tilt limits, filter bandwidths, pair
//       gains)
// WHEN  the second problem is stepped on the reused workspace and on a fresh one
// THEN  the outputs are identical (no stale scratch, no stale parameter cache).
TEST(ControllerFast, AReusedWorkspaceGivesWhatAFreshOneGives) {
  Rng rng(51);
  for (const Sweep& s : kSweeps) {
    const Problem first = random_problem(rng, 6, s.variant, s.switches, true, 0.3);
    Problem second = first;
    second.x = random_estimates(rng, second.p, second.sc.model, second.meas);
    for (int i = 0; i < 6; ++i) {
      second.meas.p_i.col(i) += rng.v(0.05);
      second.p.K_eij[i] *= 1.5;
      if (s.variant == ControllerVariant::kCorrected) {
        second.p.tilt_max_i[i] *= 0.7;
        second.p.omega_fi[i] *= 1.3;
      }
    }
    ControllerWorkspace reused(first.sc.model), fresh(second.sc.model);
    ControllerOutput a(first.p, 6), b(second.p, 6);
    controller_step(first.p, first.sc.model, first.ref, first.meas, first.x, reused, a);
    controller_step(second.p, second.sc.model, second.ref, second.meas, second.x, reused, a);
    controller_step(second.p, second.sc.model, second.ref, second.meas, second.x, fresh, b);
    EXPECT_TRUE(a.ok) << s.name << ": " << a.failure;
    EXPECT_EQ(a.F, b.F) << s.name;
    EXPECT_EQ(a.tau, b.tau) << s.name;
    EXPECT_EQ(a.estimate_dot, b.estimate_dot) << s.name;
    EXPECT_EQ(a.alpha_dot_pi, b.alpha_dot_pi) << s.name;
    EXPECT_EQ(a.T_d, b.T_d) << s.name;
  }
}

/// The fmod form wrap_angle replaced: (-pi, pi].
double wrap_angle_fmod(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a <= 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

// GIVEN angles across (-4 pi, 4 pi) (with the edges +-pi, +-3 pi), and beyond
// WHEN  the library's wrap_angle (a fast path without fmod) and the fmod form wrap
// THEN  the results are equal bit for bit.
TEST(ControllerFast, WrapAngleEqualsTheFmodForm) {
  Rng rng(61);
  std::vector<double> xs = {0.0, -0.0, M_PI, -M_PI, 3 * M_PI, -3 * M_PI, 2 * M_PI, -2 * M_PI,
                            std::nextafter(M_PI, 0.0), std::nextafter(-M_PI, 0.0),
                            std::nextafter(3 * M_PI, 10.0), std::nextafter(-3 * M_PI, -10.0),
                            100.0, -1e6, 4 * M_PI, -4 * M_PI};
  for (int k = 0; k < 20000; ++k) xs.push_back(rng.u(-4.2 * M_PI, 4.2 * M_PI));
  for (double x : xs) {
    const double a = wrap_angle(x), b = wrap_angle_fmod(x);
    EXPECT_TRUE(a == b && std::signbit(a) == std::signbit(b)) << x << ": " << a << " vs " << b;
  }
}

}  // namespace
}  // namespace cotrans
