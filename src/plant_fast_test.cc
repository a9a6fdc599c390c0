// The optimised plant (plant_derivative, resolve_cable_impulses, the low-rank tension
// LCP) against the straightforward evaluation of the same equations, frozen before the
// optimisation (src/testing/plant_straightforward.h), to 1e-12 relative at random states.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "cotrans/plant.h"
#include "lcp.h"
#include "testing/plant_straightforward.h"

namespace cotrans {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRelTol = 1e-12;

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

/// max_j |a_j - b_j| / max_j |b_j| (normwise relative; 0 when both are exactly zero).
double rel_diff(const Eigen::Ref<const Eigen::MatrixXd>& a,
                const Eigen::Ref<const Eigen::MatrixXd>& b) {
  const double scale = b.cwiseAbs().maxCoeff();
  const double d = (a - b).cwiseAbs().maxCoeff();
  if (d == 0.0) return 0.0;
  return scale > 0.0 ? d / scale : HUGE_VAL;
}

/// Worst relative difference over every output field; pivots and the flag must be equal.
double compare(const PlantOutput& fast, const PlantOutput& ref, bool& same_discrete) {
  same_discrete = fast.lcp_ok == ref.lcp_ok && fast.lcp_pivots == ref.lcp_pivots;
  return std::max({rel_diff(fast.x_dot, ref.x_dot), rel_diff(fast.tension, ref.tension),
                   rel_diff(fast.thrust_applied, ref.thrust_applied),
                   rel_diff(fast.torque_applied, ref.torque_applied)});
}

struct Tally {
  double worst = 0.0;
  int cases = 0, pivoting = 0, low_rank = 0, with_slack_tension = 0;
};

void check_derivative(const Model& model, const State& s, const PlantInput& in, Tally& tally) {
  const int N = model.num_uavs();
  PlantWorkspace ws_fast(model), ws_ref(model);
  PlantOutput fast(N), ref(N);
  plant_derivative(model, s, in, ws_fast, fast);
  testing::plant_derivative_straightforward(model, s, in, ws_ref, ref);
  bool same = false;
  const double d = compare(fast, ref, same);
  EXPECT_TRUE(same) << "N = " << N << ": pivots " << fast.lcp_pivots << " vs "
                    << ref.lcp_pivots << ", ok " << fast.lcp_ok << " vs " << ref.lcp_ok;
  EXPECT_LE(d, kRelTol) << "N = " << N;
  ASSERT_TRUE(ref.lcp_ok);
  tally.worst = std::max(tally.worst, d);
  ++tally.cases;
  int m = 0;
  for (int i = 0; i < N; ++i) m += s.taut[i] ? 1 : 0;
  if (ref.lcp_pivots > 0) ++tally.pivoting;
  if (model.cables.kind == CableKind::kRigid && m > kDenseLcpMaxCables) ++tally.low_rank;
  for (int i = 0; i < N; ++i)
    if (s.taut[i] && ref.tension[i] == 0.0) ++tally.with_slack_tension;
}

TEST(PlantFast, DerivativeEqualsTheStraightforwardEvaluationAtRandomStates) {
  // GIVEN random teams N = 3..9 (and 12, 16, 24: the low-rank LCP with pivots), rigid and
  //       elastic cables, thrust- and rotor-level inputs, random states with every cable
  //       taut, every cable slack, or a random mix, and random inputs (clamps included)
  // WHEN the optimised plant_derivative and the frozen straightforward one are evaluated
  // THEN every output field (x_dot, tension, thrust_applied, torque_applied) agrees to 1e-12
  //      relative, lcp_pivots and lcp_ok are equal; the samples cover pivoting LCPs,
  //      taut-set cables with zero tension, and the low-rank path.
  std::mt19937 rng(20261213);
  Tally tally;
  std::vector<int> sizes = {3, 4, 5, 6, 7, 8, 9, 12, 16, 24};
  for (int N : sizes) {
    for (int rep = 0; rep < 40; ++rep) {
      const CableKind kind = rep % 4 == 3 ? CableKind::kElastic : CableKind::kRigid;
      const bool rotor = rep % 5 == 4;
      const Model model = random_model(N, rng, kind, rotor);
      const State s = random_state(model, rng, rep % 3);
      const PlantInput in = random_input(model, rng);
      check_derivative(model, s, in, tally);
    }
  }
  RecordProperty("worst_rel_diff", std::to_string(tally.worst));
  std::printf("worst relative difference %.3g over %d cases (%d pivoting, %d low-rank, %d "
              "zero tensions in the taut set)\n",
              tally.worst, tally.cases, tally.pivoting, tally.low_rank,
              tally.with_slack_tension);
  EXPECT_GT(tally.pivoting, 20);
  EXPECT_GT(tally.low_rank, 50);
  EXPECT_GT(tally.with_slack_tension, 20);
}

TEST(PlantFast, TheComparisonSeesASmallPerturbation) {
  // GIVEN a random rigid N = 5 team, all taut, and the same evaluation with one input
  //       perturbed by 1e-10 relative (thrust of UAV 2), or one state entry (payload
  //       angular velocity) by 1e-10 relative
  // WHEN both are compared as in the test above
  // THEN the difference exceeds the 1e-12 tolerance (the comparison can fail)
  std::mt19937 rng(7);
  for (int N : {5, 9}) {
    const Model model = random_model(N, rng, CableKind::kRigid, false);
    const State s = random_state(model, rng, 0);
    const PlantInput in = random_input(model, rng);
    PlantWorkspace ws_fast(model), ws_ref(model);
    PlantOutput fast(N), ref(N);
    testing::plant_derivative_straightforward(model, s, in, ws_ref, ref);
    bool same = false;

    PlantInput in2 = in;
    in2.thrust[1] = 0.5 * model.quadrotors[1].max_thrust * (1.0 + 1e-10);
    PlantInput in1 = in;
    in1.thrust[1] = 0.5 * model.quadrotors[1].max_thrust;
    testing::plant_derivative_straightforward(model, s, in1, ws_ref, ref);
    plant_derivative(model, s, in2, ws_fast, fast);
    EXPECT_GT(compare(fast, ref, same), kRelTol) << "N = " << N;
    plant_derivative(model, s, in1, ws_fast, fast);
    EXPECT_LE(compare(fast, ref, same), kRelTol) << "N = " << N;

    State s2 = s;
    s2.x[10] *= 1.0 + 1e-10;
    plant_derivative(model, s2, in1, ws_fast, fast);
    EXPECT_GT(compare(fast, ref, same), kRelTol) << "N = " << N;
  }
}

TEST(PlantFast, ImpulseEqualsTheStraightforwardEvaluation) {
  // GIVEN random teams N = 3..9, 16 with every cable at full length (g_i = 0) and random
  //       velocities (some cables stretching), random taut flags
  // WHEN the optimised resolve_cable_impulses and the frozen one are applied
  // THEN the returned counts, the taut flags and the impulses agree exactly / to 1e-12
  //      relative, and so do the post-impulse states
  std::mt19937 rng(99);
  double worst = 0.0;
  int impulses = 0;
  for (int N : {3, 4, 5, 6, 7, 8, 9, 16}) {
    for (int rep = 0; rep < 20; ++rep) {
      const Model model = random_model(N, rng, CableKind::kRigid, false);
      State s = random_state(model, rng, 2);
      // Put every UAV at exactly its cable length along its current direction.
      {
        PlantWorkspace ws(model);
        PlantOutput o(N);
        plant_derivative(model, s, random_input(model, rng), ws, o);
        const Mat3 R_WL = body(s.x, 0).R();
        for (int i = 0; i < N; ++i) {
          const BodyView b = body(s.x, i + 1);
          const Vec3 a_i = body(s.x, 0).p + R_WL * model.quadrotors[i].attachment;
          const Vec3 p_i = a_i - model.quadrotors[i].cable_length * Vec3(ws.n.col(i));
          set_body(s.x, i + 1, p_i, b.v, b.q(), b.w);
        }
      }
      State s_fast = s, s_ref = s;
      PlantWorkspace ws_fast(model), ws_ref(model);
      const int c_fast = resolve_cable_impulses(model, s_fast, ws_fast);
      const int c_ref = testing::resolve_cable_impulses_straightforward(model, s_ref, ws_ref);
      ASSERT_EQ(c_fast, c_ref) << "N = " << N;
      EXPECT_EQ(s_fast.taut, s_ref.taut);
      impulses += c_ref;
      worst = std::max(worst, rel_diff(s_fast.x - s.x, s_ref.x - s.x));
      worst = std::max(worst, rel_diff(s_fast.x, s_ref.x));
    }
  }
  std::printf("impulses: worst relative difference %.3g, %d positive impulses\n", worst,
              impulses);
  EXPECT_LE(worst, kRelTol);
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
