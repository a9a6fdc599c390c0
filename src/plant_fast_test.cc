// The plant at random teams, states and inputs (plant_derivative, resolve_cable_impulses, the
// low-rank tension LCP), judged by physics rather than by an older copy of the code: Newton
// and Euler for the whole team, the tension LCP measured by finite differences, momentum
// conservation of the impulses, and the low-rank LCP against the dense one.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "cotrans/plant.h"
#include "lcp.h"
#include "testing/plant_checks.h"

namespace cotrans {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRelTol = 1e-12;  // low-rank against dense LCP

/// A random team of N: random masses, full inertias, attachments, cable lengths.
Model random_model(int N, std::mt19937& rng, CableKind kind, bool rotor_level) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto full_inertia = [&](double scale) {
    Eigen::Matrix3d G = Eigen::Matrix3d::Random() * 0.3;
    Mat3 J = scale * (Mat3::Identity() + 0.5 * (G + G.transpose()) * 0.3);
    J = 0.5 * (J + J.transpose()).eval();
    return J;
  };
  Model m;
  m.gravity = 9.81;
  m.payload.mass = 1.0 + 3.0 * u(rng);
  m.payload.inertia = full_inertia(0.1 + 0.3 * u(rng));
  m.cables.kind = kind;
  for (int i = 0; i < N; ++i) {
    QuadrotorModel q;
    q.mass = 0.8 + 0.8 * u(rng);
    q.inertia = full_inertia(0.05 + 0.1 * u(rng));
    q.max_thrust = 60.0 + 30.0 * u(rng);
    q.cable_length = 1.5 + 1.5 * u(rng);
    const double phi = 2.0 * kPi * (i + 0.3 * u(rng)) / N;
    const double r = 0.2 + 0.4 * u(rng);
    q.attachment = Vec3(r * std::cos(phi), r * std::sin(phi), -0.15 + 0.3 * u(rng));
    if (rotor_level) q.rotor = RotorModel{};
    m.quadrotors.push_back(q);
  }
  return m;
}

Quat random_quat(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
}

/// Random state: cables within +-1% of their length (so elastic ones are stretched or not),
/// UAVs above their attachments, random velocities and rates; random taut set (`taut_mode`
/// 0: all taut, 1: all slack, 2: mixed). Quaternions slightly off unit norm.
State random_state(const Model& model, std::mt19937& rng, int taut_mode) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  const int N = model.num_uavs();
  State s(N);
  const Quat q_L = random_quat(rng);
  const Vec3 p_L(u(rng), u(rng), 3.0 + u(rng));
  set_body(s.x, 0, p_L, Vec3(u(rng), u(rng), u(rng)), q_L, Vec3(u(rng), u(rng), u(rng)));
  for (int i = 0; i < N; ++i) {
    const auto& quad = model.quadrotors[i];
    const Vec3 n_i = (Vec3(0, 0, 2.0) + Vec3(n(rng), n(rng), n(rng)).normalized()).normalized();
    const double L = quad.cable_length * (1.0 + 0.01 * u(rng));
    const Vec3 p_i = p_L + q_L.toRotationMatrix() * quad.attachment - L * n_i;
    set_body(s.x, i + 1, p_i, Vec3(u(rng), u(rng), u(rng)), random_quat(rng),
             Vec3(u(rng), u(rng), u(rng)));
    s.taut[i] = taut_mode == 0 ? 1 : taut_mode == 1 ? 0 : (u(rng) > -0.4 ? 1 : 0);
  }
  for (int k = 0; k <= N; ++k) s.x.segment<4>(kBodyStateSize * k + 6) *= 1.0 + 1e-3 * u(rng);
  return s;
}

PlantInput random_input(const Model& model, std::mt19937& rng) {
  std::uniform_real_distribution<double> F(-10.0, 100.0), t(-1.0, 1.0), w(-200.0, 3200.0);
  const int N = model.num_uavs();
  PlantInput in(N);
  for (int i = 0; i < N; ++i) {
    in.thrust[i] = F(rng);  // both clamps included
    in.torque.col(i) = Vec3(t(rng), t(rng), t(rng));
    for (int k = 0; k < 4; ++k) in.rotor_speed(k, i) = w(rng);
  }
  return in;
}

using testing::g_ddot_fd;
using testing::whole_team_residual;

/// The tension LCP of the rigid taut set, measured: w_i = -(g'' + 2 b g' + b^2 g) >= 0,
/// T_i >= 0, T_i w_i = 0, with g'' by finite differences; slack-set cables carry nothing.
/// Returns the worst violation relative to the cable's acceleration scale.
double lcp_violation(const Model& model, const State& s, const PlantOutput& out) {
  const int N = model.num_uavs();
  const double beta = model.cables.baumgarte_rate;
  Eigen::VectorXd g(N), gd(N);
  cable_kinematics(model, s.x, g, gd);
  const Eigen::VectorXd gdd = g_ddot_fd(model, s.x, out.x_dot);
  double worst = 0.0;
  for (int i = 0; i < N; ++i) {
    const double T = out.tension[i];
    if (!s.taut[i]) {
      worst = std::max(worst, std::abs(T));
      continue;
    }
    const double w = -(gdd[i] + 2.0 * beta * gd[i] + beta * beta * g[i]);
    const double a_scale = 1.0 + T / model.quadrotors[i].mass + model.gravity;
    worst = std::max({worst, -w / a_scale, -T, T > 1e-9 ? std::abs(w) / a_scale : 0.0});
  }
  return worst;
}

struct Tally {
  int cases = 0, pivoting = 0, low_rank = 0, with_slack_tension = 0;
  double worst_balance = 0.0, worst_lcp = 0.0;
};

void check_derivative(const Model& model, const State& s, const PlantInput& in, Tally& tally) {
  const int N = model.num_uavs();
  PlantWorkspace ws(model);
  PlantOutput out(N);
  plant_derivative(model, s, in, ws, out);
  ASSERT_TRUE(out.lcp_ok) << "N = " << N;
  const double balance = whole_team_residual(model, s, out);
  EXPECT_LE(balance, 1e-12) << "N = " << N;
  tally.worst_balance = std::max(tally.worst_balance, balance);
  int m = 0;
  for (int i = 0; i < N; ++i) {
    EXPECT_GE(out.tension[i], 0.0);
    EXPECT_GE(out.thrust_applied[i], 0.0);
    EXPECT_LE(out.thrust_applied[i], model.quadrotors[i].max_thrust);
    m += s.taut[i] ? 1 : 0;
    if (s.taut[i] && out.tension[i] == 0.0) ++tally.with_slack_tension;
  }
  if (model.cables.kind == CableKind::kRigid) {
    const double lcp = lcp_violation(model, s, out);
    EXPECT_LE(lcp, 1e-6) << "N = " << N;
    tally.worst_lcp = std::max(tally.worst_lcp, lcp);
    if (m > kDenseLcpMaxCables) ++tally.low_rank;
  }
  if (out.lcp_pivots > 0) ++tally.pivoting;
  ++tally.cases;
}

TEST(PlantFast, AtRandomTeamsTheDerivativeObeysNewtonEulerAndTheTensionLcp) {
  // GIVEN random teams N = 3..9 (and 12, 16, 24: the low-rank LCP with pivots), rigid and
  //       elastic cables, thrust- and rotor-level inputs, random states with every cable
  //       taut, every cable slack, or a random mix, and random inputs (clamps included)
  // WHEN the derivative is evaluated
  // THEN the whole team obeys Newton and Euler to 1e-12 (cable forces are internal), applied
  //      thrusts lie within their limits, and the rigid cables' tensions solve the LCP
  //      measured by finite differences (w >= 0, T >= 0, T w = 0; slack cables carry none);
  //      the samples cover pivoting LCPs, taut-set cables with zero tension and the low-rank
  //      path.
  std::mt19937 rng(20261213);
  Tally tally;
  for (int N : {3, 4, 5, 6, 7, 8, 9, 12, 16, 24}) {
    for (int rep = 0; rep < 40; ++rep) {
      const CableKind kind = rep % 4 == 3 ? CableKind::kElastic : CableKind::kRigid;
      const Model model = random_model(N, rng, kind, rep % 5 == 4);
      check_derivative(model, random_state(model, rng, rep % 3), random_input(model, rng),
                       tally);
    }
  }
  std::printf("worst balance %.3g, worst LCP violation %.3g over %d cases (%d pivoting, %d "
              "low-rank, %d zero tensions in the taut set)\n",
              tally.worst_balance, tally.worst_lcp, tally.cases, tally.pivoting,
              tally.low_rank, tally.with_slack_tension);
  EXPECT_GT(tally.pivoting, 20);
  EXPECT_GT(tally.low_rank, 50);
  EXPECT_GT(tally.with_slack_tension, 20);
}

TEST(PlantFast, TheChecksSeeASmallError) {
  // GIVEN a random rigid all-taut team (N = 5 dense, N = 9 low-rank) and its derivative
  // WHEN one UAV's acceleration is off by 1e-6 of gravity, or the payload's angular
  //      acceleration by 1e-3 rad/s^2
  // THEN the Newton-Euler balance and the LCP check both exceed their tolerances (the test
  //      above can fail), while the unperturbed derivative passes both
  std::mt19937 rng(7);
  for (int N : {5, 9}) {
    const Model model = random_model(N, rng, CableKind::kRigid, false);
    const State s = random_state(model, rng, 0);
    PlantWorkspace ws(model);
    PlantOutput out(N);
    plant_derivative(model, s, random_input(model, rng), ws, out);
    ASSERT_LE(whole_team_residual(model, s, out), 1e-12);
    ASSERT_LE(lcp_violation(model, s, out), 1e-6);
    PlantOutput off = out;
    off.x_dot[kBodyStateSize * 2 + 5] += 1e-6 * model.gravity;
    EXPECT_GT(whole_team_residual(model, s, off), 1e-12) << "N = " << N;
    off = out;
    off.x_dot.segment<3>(10) += Vec3(1e-3, -1e-3, 1e-3);
    EXPECT_GT(lcp_violation(model, s, off), 1e-6) << "N = " << N;
  }
}

TEST(PlantFast, AtRandomTeamsTheImpulseConservesMomentumAndStopsEveryStretch) {
  // GIVEN random teams N = 3..9, 16 with every cable at full length (g_i = 0) and random
  //       velocities (some cables stretching), random taut flags
  // WHEN resolve_cable_impulses is applied
  // THEN positions are untouched, linear and angular momentum are conserved to 1e-12, the
  //      kinetic energy does not grow, and every candidate (a cable taut or stretching
  //      before) is taut and no longer stretches (g' <= 0); impulses happened
  std::mt19937 rng(99);
  int impulses = 0;
  for (int N : {3, 4, 5, 6, 7, 8, 9, 16}) {
    for (int rep = 0; rep < 20; ++rep) {
      const Model model = random_model(N, rng, CableKind::kRigid, false);
      State s = random_state(model, rng, 2);
      const Mat3 R_WL = body(s.x, 0).R();
      for (int i = 0; i < N; ++i) {  // every UAV at exactly its cable length
        const BodyView b = body(s.x, i + 1);
        const Vec3 a_i = body(s.x, 0).p + R_WL * model.quadrotors[i].attachment;
        const Vec3 n_i = (a_i - b.p).normalized();
        set_body(s.x, i + 1, a_i - model.quadrotors[i].cable_length * n_i, b.v, b.q(), b.w);
      }
      Eigen::VectorXd g(N), gd_before(N), gd(N);
      cable_kinematics(model, s.x, g, gd_before);
      const State s0 = s;
      PlantWorkspace ws(model);
      impulses += resolve_cable_impulses(model, s, ws);
      cable_kinematics(model, s.x, g, gd);
      const SystemInvariants before = system_invariants(model, s0.x);
      const SystemInvariants after = system_invariants(model, s.x);
      EXPECT_LE((after.linear_momentum - before.linear_momentum).norm(),
                1e-12 * (1.0 + before.linear_momentum.norm()));
      EXPECT_LE((after.angular_momentum - before.angular_momentum).norm(),
                1e-12 * (1.0 + before.angular_momentum.norm()));
      EXPECT_LE(after.kinetic_energy, before.kinetic_energy * (1.0 + 1e-12));
      for (int k = 0; k <= N; ++k)
        EXPECT_EQ(s.x.segment<3>(kBodyStateSize * k), s0.x.segment<3>(kBodyStateSize * k));
      for (int i = 0; i < N; ++i) {  // the candidates: taut or stretching before
        if (!s0.taut[i] && gd_before[i] <= 0.0) continue;
        EXPECT_LE(gd[i], 1e-9) << "N = " << N << " cable " << i;
        EXPECT_TRUE(s.taut[i]) << "N = " << N << " cable " << i;
      }
    }
  }
  std::printf("impulses: %d positive impulses\n", impulses);
  EXPECT_GT(impulses, 100);
}

TEST(PlantFast, LowRankLcpEqualsTheDenseOne) {
  // GIVEN random Delassus-structured problems M = diag(d) + B' W B (n = 1..40, W SPD with a
  //       payload-like block structure) with right-hand sides of mixed sign
  // WHEN they are solved by solve_lcp_spd on the dense M and by solve_lcp_spd_low_rank
  // THEN z and w agree to 1e-12 relative (normwise, against the larger of |z|, |w| scales)
  //      and the pivot counts are equal
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst = 0.0;
  int pivoting = 0;
  for (int n = 1; n <= 40; ++n) {
    for (int rep = 0; rep < 10; ++rep) {
      Eigen::Matrix<double, 6, 6> G = Eigen::Matrix<double, 6, 6>::Random();
      const Eigen::Matrix<double, 6, 6> S0 =
          G * G.transpose() + (0.5 + u(rng)) * Eigen::Matrix<double, 6, 6>::Identity();
      const Eigen::Matrix<double, 6, 6> W = S0.inverse();
      Eigen::Matrix<double, 6, Eigen::Dynamic> B(6, n);
      Eigen::VectorXd d(n), q(n);
      for (int j = 0; j < n; ++j) {
        for (int k = 0; k < 6; ++k) B(k, j) = g(rng);
        d[j] = 0.3 + u(rng);
        q[j] = g(rng) - 0.5;
      }
      Eigen::MatrixXd M = B.transpose() * W * B;
      M.diagonal() += d;
      M = 0.5 * (M + M.transpose()).eval();
      Eigen::VectorXd z1(n), w1(n), z2(n), w2(n), y(n);
      Eigen::MatrixXd chol(n, n);
      Eigen::VectorXi f(n), mem(n);
      const int bound = detail::default_lcp_pivot_bound(n);
      const detail::LcpResult r1 =
          detail::solve_lcp_spd(n, M, q, z1, w1, chol, y, f, mem, bound);
      const Eigen::VectorXd diag = M.diagonal();
      const detail::LcpResult r2 = detail::solve_lcp_spd_low_rank(
          n, d.data(), B.data(), S0.data(), diag.data(), q, z2, w2, y, f, mem, bound);
      ASSERT_TRUE(r1.ok && r2.ok) << n;
      EXPECT_EQ(r1.pivots, r2.pivots) << n;
      const double sz = std::max(z1.cwiseAbs().maxCoeff(), 1e-300);
      const double sw = std::max(w1.cwiseAbs().maxCoeff(), 1e-300);
      const double dz = (z1 - z2).cwiseAbs().maxCoeff() / sz;
      const double dw = (w1 - w2).cwiseAbs().maxCoeff() / sw;
      EXPECT_LE(dz, kRelTol) << n;
      EXPECT_LE(dw, kRelTol) << n;
      worst = std::max({worst, dz, dw});
      if (r1.pivots > 0) ++pivoting;
    }
  }
  std::printf("low-rank LCP: worst relative difference %.3g (%d pivoting problems)\n", worst,
              pivoting);
  EXPECT_GT(pivoting, 100);
}

TEST(PlantFast, LowRankLcpFailsOnNonFiniteData) {
  // GIVEN a low-rank problem with a NaN in q, and one with a non-positive diagonal d
  // WHEN it is solved
  // THEN ok is false and z, w are NaN
  const int n = 8;
  Eigen::Matrix<double, 6, Eigen::Dynamic> B = Eigen::Matrix<double, 6, Eigen::Dynamic>::Ones(6, n);
  const Eigen::Matrix<double, 6, 6> S0 = Eigen::Matrix<double, 6, 6>::Identity();
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n), q = -Eigen::VectorXd::Ones(n);
  Eigen::VectorXd z(n), w(n), y(n), diag = Eigen::VectorXd::Constant(n, 3.0);
  Eigen::VectorXi f(n), mem(n);
  q[3] = std::nan("");
  detail::LcpResult r = detail::solve_lcp_spd_low_rank(n, d.data(), B.data(), S0.data(),
                                                       diag.data(), q, z, w, y, f, mem, 100);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(std::isnan(z[0]));
  q[3] = -1.0;
  d[2] = 0.0;
  r = detail::solve_lcp_spd_low_rank(n, d.data(), B.data(), S0.data(), diag.data(), q, z, w,
                                     y, f, mem, 100);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(std::isnan(w[0]));
}

}  // namespace
}  // namespace cotrans
