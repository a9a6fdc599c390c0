#include "cotrans/plant.h"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <gtest/gtest.h>

#include "lcp.h"
#include "testing/plant_checks.h"
#include "testing/alloc_guard.h"  // defines the counting allocator: this file only

namespace cotrans {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------- helpers

/// A team of N quadrotors around a payload with a full (non-diagonal) inertia.
Model make_model(int N, double attach_radius = 0.4) {
  Model m;
  m.gravity = 9.81;
  m.payload.mass = 2.0;
  m.payload.inertia << 0.20, 0.01, -0.02,  //
      0.01, 0.25, 0.015,                  //
      -0.02, 0.015, 0.30;
  for (int i = 0; i < N; ++i) {
    QuadrotorModel q;
    q.mass = 1.0 + 0.1 * i;
    q.inertia << 0.109, 0.002, 0.0,  //
        0.002, 0.103, 0.001,        //
        0.0, 0.001, 0.0625;
    q.max_thrust = 75.0;
    q.cable_length = 2.0 + 0.1 * i;
    const double phi = 2.0 * kPi * i / N;
    q.attachment = Vec3(attach_radius * std::cos(phi), attach_radius * std::sin(phi),
                        -0.1 + 0.05 * (i % 2));
    m.quadrotors.push_back(q);
  }
  return m;
}

Vec3 random_unit(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Vec3(n(rng), n(rng), n(rng)).normalized();
}

Quat random_quat(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
}

/// A random state: random payload pose and twist; UAV i at a_i - L_i n_i with n_i pointing
/// roughly down (UAV above its attachment) and L_i within +-1% of l_i; random UAV motion.
State random_state(const Model& model, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int N = model.num_uavs();
  State s(N);
  const Quat q_L = random_quat(rng);
  const Vec3 p_L(u(rng), u(rng), 3.0 + u(rng));
  set_body(s.x, 0, p_L, Vec3(u(rng), u(rng), u(rng)), q_L, Vec3(u(rng), u(rng), u(rng)));
  for (int i = 0; i < N; ++i) {
    const auto& quad = model.quadrotors[i];
    const Vec3 n_i = (Vec3(0, 0, 2.0) + random_unit(rng)).normalized();
    const double L = quad.cable_length * (1.0 + 0.01 * u(rng));
    const Vec3 p_i = p_L + q_L.toRotationMatrix() * quad.attachment - L * n_i;
    set_body(s.x, i + 1, p_i, Vec3(u(rng), u(rng), u(rng)), random_quat(rng),
             Vec3(u(rng), u(rng), u(rng)));
  }
  return s;
}

PlantInput random_input(const Model& model, std::mt19937& rng) {
  std::uniform_real_distribution<double> F(-10.0, 90.0), t(-1.0, 1.0);  // includes both clamps
  const int N = model.num_uavs();
  PlantInput in(N);
  for (int i = 0; i < N; ++i) {
    in.thrust[i] = F(rng);
    in.torque.col(i) = Vec3(t(rng), t(rng), t(rng));
  }
  return in;
}

struct Hover {
  Model model;
  State state;
  PlantInput input;
  Eigen::VectorXd tension;  // analytic
};

/// Symmetric hover: 4 equal UAVs at azimuths psi0 + k pi/2 around a payload whose
/// attachments are in its body x-y plane; every cable at angle alpha from the vertical.
/// Payload: m_L g = 4 T cos(alpha), moments cancel by symmetry. UAV: F R_i e_z = m g e_z + T n_i.
Hover make_hover(double alpha, double psi0, const Vec3& payload_euler) {
  Hover h;
  const int N = 4;
  h.model = make_model(N);
  for (int i = 0; i < N; ++i) {
    auto& q = h.model.quadrotors[i];
    q.mass = 1.2;
    q.cable_length = 2.5;
    const double phi = psi0 + 0.5 * kPi * i;
    q.attachment = Vec3(0.3 * std::cos(phi), 0.3 * std::sin(phi), 0.0);
  }
  // Payload inertia is full; the symmetric tensions give zero net moment whatever J_L is.
  const double g = h.model.gravity, m_L = h.model.payload.mass;
  const double T = m_L * g / (4.0 * std::cos(alpha));
  h.state = State(N);
  h.input = PlantInput(N);
  h.tension = Eigen::VectorXd::Constant(N, T);
  const Quat q_L = quaternion_from_euler(payload_euler);
  const Mat3 R_WL = q_L.toRotationMatrix();
  const Vec3 p_L(0.5, -0.2, 4.0);
  set_body(h.state.x, 0, p_L, Vec3::Zero(), q_L, Vec3::Zero());
  for (int i = 0; i < N; ++i) {
    const auto& quad = h.model.quadrotors[i];
    const Vec3 s_W = R_WL * quad.attachment;
    // Horizontal symmetric rays in the world frame: the payload only yaws in this test.
    const Vec3 radial = Vec3(s_W.x(), s_W.y(), 0.0).normalized();
    const Vec3 n_i = -std::sin(alpha) * radial + std::cos(alpha) * Vec3::UnitZ();
    const Vec3 p_i = p_L + s_W - quad.cable_length * n_i;
    const Vec3 thrust_dir = quad.mass * g * Vec3::UnitZ() + T * n_i;  // = F R_i e_z
    const Quat q_i = Quat::FromTwoVectors(Vec3::UnitZ(), thrust_dir.normalized());
    set_body(h.state.x, i + 1, p_i, Vec3::Zero(), q_i, Vec3::Zero());
    h.input.thrust[i] = thrust_dir.norm();
  }
  return h;
}

using testing::g_ddot_fd;

// ---------------------------------------------------------------- tests

TEST(Plant, FreeFallAcceleratesEveryBodyAtG) {
  // GIVEN a team at rest with zero thrust, cables taut (at length) or all slack
  // WHEN the derivative is evaluated
  // THEN every body accelerates at g e_z, angular accelerations vanish, tensions are zero and
  //      the cables keep their length (g'' = 0), to 1e-9.
  const Hover h = make_hover(0.3, 0.1, Vec3(0.0, 0.0, 0.2));  // geometry only: input unused
  for (int slack = 0; slack < 2; ++slack) {
    State s = h.state;
    for (auto& t : s.taut) t = slack ? 0 : 1;
    PlantInput in(4);  // zero thrust, zero torque
    PlantWorkspace ws(h.model);
    PlantOutput out(4);
    plant_derivative(h.model, s, in, ws, out);
    ASSERT_TRUE(out.lcp_ok);
    for (int k = 0; k <= 4; ++k) {
      const Eigen::Ref<const Eigen::VectorXd> d = out.x_dot.segment(13 * k, 13);
      EXPECT_LT((d.segment<3>(3) - Vec3(0, 0, h.model.gravity)).norm(), 1e-9) << "body " << k;
      EXPECT_LT(d.segment<3>(10).norm(), 1e-9) << "body " << k;
      EXPECT_LT(d.segment<4>(6).norm(), 1e-12) << "body " << k;  // at rest: no attitude rate
    }
    EXPECT_LT(out.tension.cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT(g_ddot_fd(h.model, s.x, out.x_dot).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Plant, HoverEquilibriumHoldsWithAnalyticTensions) {
  // GIVEN symmetric 4-UAV hover states (several cable angles and payload yaws) with the
  //       analytic thrusts F_i = |m_i g e_z + T n_i|, all cables taut
  // WHEN the derivative is evaluated
  // THEN every acceleration is ~0 and the solved tensions equal m_L g / (4 cos alpha) to 1e-9.
  for (double alpha : {0.1, 0.35, 0.7}) {
    for (double yaw : {0.0, 0.4, -1.2}) {
      const Hover h = make_hover(alpha, 0.2, Vec3(0.0, 0.0, yaw));
      PlantWorkspace ws(h.model);
      PlantOutput out(4);
      plant_derivative(h.model, h.state, h.input, ws, out);
      ASSERT_TRUE(out.lcp_ok);
      EXPECT_LT((out.tension - h.tension).cwiseAbs().maxCoeff(), 1e-9)
          << "alpha " << alpha << " yaw " << yaw;
      for (int k = 0; k <= 4; ++k) {
        EXPECT_LT(out.x_dot.segment<3>(13 * k + 3).norm(), 1e-9) << "body " << k;
        EXPECT_LT(out.x_dot.segment<3>(13 * k + 10).norm(), 1e-9) << "body " << k;
      }
    }
  }
}

TEST(Plant, NewtonAndEulerForTheWholeSystem) {
  // GIVEN random states, random taut sets and random inputs (including saturating ones),
  //       rigid and elastic cables
  // WHEN the derivative is evaluated
  // THEN sum m_k a_k = sum m_k g e_z - sum sat(F_i) R_i e_z (cable forces are internal), and the
  //      rate of total angular momentum about the world origin equals the moments of gravity and
  //      thrust plus the UAV body torques (cables pull along the line UAV-attachment).
  std::mt19937 rng(7);
  for (CableKind kind : {CableKind::kRigid, CableKind::kElastic}) {
    for (int N : {3, 4, 7}) {
      Model model = make_model(N);
      model.cables.kind = kind;
      model.cables.stiffness = 2e3;
      PlantWorkspace ws(model);
      PlantOutput out(N);
      for (int trial = 0; trial < 30; ++trial) {
        State s = random_state(model, rng);
        for (auto& t : s.taut) t = (rng() % 4) != 0;
        const PlantInput in = random_input(model, rng);
        plant_derivative(model, s, in, ws, out);
        ASSERT_TRUE(out.lcp_ok);
        EXPECT_LE(testing::whole_team_residual(model, s, out), 1e-12)
            << "N " << N << " trial " << trial;
        for (int i = 0; i < N; ++i) {
          EXPECT_GE(out.tension[i], 0.0);
          EXPECT_GE(out.thrust_applied[i], 0.0);
          EXPECT_LE(out.thrust_applied[i], model.quadrotors[i].max_thrust);
          if (kind == CableKind::kRigid && !s.taut[i]) {
            EXPECT_EQ(out.tension[i], 0.0);
          }
        }
      }
    }
  }
}

TEST(Plant, TautCablesSatisfyTheStabilisedConstraintAtRandomStates) {
  // GIVEN random states with every cable in the taut set and random inputs
  // WHEN the derivative is evaluated
  // THEN the LCP holds with g'' measured by finite differences of g' along x_dot
  //      (independent of the Delassus matrix and the free accelerations the code builds):
  //      w = -(g'' + 2 b g' + b^2 g) >= 0, T >= 0, and T_i > 0 => w_i = 0.
  std::mt19937 rng(11);
  const Model model = make_model(5);
  const double beta = model.cables.baumgarte_rate;
  PlantWorkspace ws(model);
  PlantOutput out(5);
  int pulling = 0, pushing_free = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const State s = random_state(model, rng);
    const PlantInput in = random_input(model, rng);
    plant_derivative(model, s, in, ws, out);
    ASSERT_TRUE(out.lcp_ok);
    Eigen::VectorXd g, gd;
    cable_kinematics(model, s.x, g, gd);
    const Eigen::VectorXd gdd = g_ddot_fd(model, s.x, out.x_dot);
    for (int i = 0; i < 5; ++i) {
      const double w_i = -(gdd[i] + 2.0 * beta * gd[i] + beta * beta * g[i]);
      EXPECT_GE(w_i, -1e-5);
      EXPECT_GE(out.tension[i], 0.0);
      if (out.tension[i] > 1e-9) {
        EXPECT_NEAR(w_i, 0.0, 1e-5) << "trial " << trial << " cable " << i;
        ++pulling;
      } else {
        ++pushing_free;
      }
      EXPECT_LT(std::abs(out.tension[i] * w_i), 1e-4);
    }
  }
  // Both regimes must have occurred, or the test checks less than it says.
  EXPECT_GT(pulling, 20);
  EXPECT_GT(pushing_free, 5);
}

TEST(Plant, MixedTautSlackIsNotSolveThenClamp) {
  // GIVEN the hover state where UAV 1 is tilted to thrust hard towards its attachment (its
  //       cable wants to go slack), cable 3 is slack (not in the taut set) and the others taut
  // WHEN the derivative is evaluated
  // THEN T >= 0, T_3 = 0, T_1 = 0, T_i > 0 => zero stabilised relative acceleration (by finite
  //      differences), T.w = 0 — and "solve all taut, clamp negatives" gives other tensions,
  //      which violate the constraint.
  Hover h = make_hover(0.4, 0.3, Vec3(0.0, 0.0, 0.5));
  const int N = 4;
  State s = h.state;
  s.taut[2] = 0;
  {  // UAV 1 (index 0): thrust along +n_1, i.e. -R_1 e_z = n_1
    PlantWorkspace ws0(h.model);
    PlantOutput o0(N);
    plant_derivative(h.model, s, h.input, ws0, o0);
    const Vec3 n1 = ws0.n.col(0);
    const BodyView b = body(s.x, 1);
    set_body(s.x, 1, b.p, b.v, Quat::FromTwoVectors(Vec3::UnitZ(), -n1), b.w);
    h.input.thrust[0] = 40.0;
  }
  PlantWorkspace ws(h.model);
  PlantOutput out(N);
  plant_derivative(h.model, s, h.input, ws, out);
  ASSERT_TRUE(out.lcp_ok);
  EXPECT_EQ(out.tension[2], 0.0);
  EXPECT_EQ(out.tension[0], 0.0);
  EXPECT_GT(out.tension[1], 1.0);
  EXPECT_GT(out.tension[3], 1.0);
  const double beta = h.model.cables.baumgarte_rate;
  Eigen::VectorXd g, gd;
  cable_kinematics(h.model, s.x, g, gd);
  const Eigen::VectorXd gdd = g_ddot_fd(h.model, s.x, out.x_dot);
  double Tw = 0.0;
  for (int i : {0, 1, 3}) {
    const double w_i = -(gdd[i] + 2.0 * beta * gd[i] + beta * beta * g[i]);
    EXPECT_GE(w_i, -1e-6) << i;
    if (out.tension[i] > 0.0) {
      EXPECT_NEAR(w_i, 0.0, 1e-6) << i;
    }
    Tw += out.tension[i] * w_i;
  }
  EXPECT_GT(-(gdd[0] + 2.0 * beta * gd[0]), 1.0);  // cable 1 really separates
  EXPECT_NEAR(Tw, 0.0, 1e-5);

  // The shortcut over the same taut set {0, 1, 3}: A T = -b, then clamp negatives to 0.
  // ws still holds A and b of that set (rows in the order ws.index).
  const int m = 3;
  const Eigen::MatrixXd A = ws.A.topLeftCorner(m, m);
  const Eigen::VectorXd b = ws.b.head(m);
  const Eigen::VectorXd T_all = A.ldlt().solve(-b);
  ASSERT_LT(T_all.minCoeff(), 0.0);  // the all-taut solution pushes on some cable
  const Eigen::VectorXd T_clamp = T_all.cwiseMax(0.0);
  Eigen::VectorXd T_lcp(m);
  for (int a = 0; a < m; ++a) T_lcp[a] = out.tension[ws.index[a]];
  EXPECT_GT((T_clamp - T_lcp).norm(), 0.05 * T_lcp.norm());
  const Eigen::VectorXd w_clamp = A * T_clamp + b;  // violates complementarity or feasibility
  double violation = 0.0;
  for (int a = 0; a < m; ++a)
    violation = std::max({violation, -w_clamp[a], T_clamp[a] > 0 ? std::abs(w_clamp[a]) : 0.0});
  EXPECT_GT(violation, 0.1);
}

/// Two cables (0 and 2) at full length, their UAVs moving away from their attachments; the
/// other cables slack (shorter than l_i).
State two_stretching(const Model& model) {
  const int N = model.num_uavs();
  State s(N);
  const Quat q_L = quaternion_from_euler(Vec3(0.1, -0.05, 0.3));
  const Vec3 p_L(0.0, 0.0, 5.0);
  set_body(s.x, 0, p_L, Vec3(0.1, -0.2, 0.3), q_L, Vec3(0.2, -0.1, 0.3));
  for (int i = 0; i < N; ++i) {
    const auto& quad = model.quadrotors[i];
    const Vec3 a_i = p_L + q_L.toRotationMatrix() * quad.attachment;
    const Vec3 n_i = (Vec3(0.3 * std::cos(1.0 + i), 0.3 * std::sin(1.0 + i), 1.0)).normalized();
    const bool stretching = (i == 0 || i == 2);
    const double L = stretching ? quad.cable_length : 0.9 * quad.cable_length;
    const Vec3 v_i = stretching ? Vec3(-1.5 * n_i + Vec3(0.2, 0.1, 0.0)) : Vec3(0.1, 0.0, -0.2);
    set_body(s.x, i + 1, a_i - L * n_i, v_i, quaternion_from_euler(Vec3(0.1 * i, 0.0, 0.2)),
             Vec3(0.1, 0.2 * i, 0.0));
    s.taut[i] = 0;
  }
  return s;
}

TEST(Plant, JointImpulseConservesMomentumAndDissipates) {
  // GIVEN two slack cables reaching full length in the same instant while stretching
  // WHEN resolve_cable_impulses is applied
  // THEN both become taut, linear and angular momentum are conserved to 1e-12 (relative),
  //      kinetic energy does not increase, g' <= 0 for both, Lambda_i g'_i = 0 — and resolving
  //      them one after the other gives a different state in which a cable stretches again.
  const Model model = make_model(4);
  const State s0 = two_stretching(model);
  Eigen::VectorXd g, gd;
  cable_kinematics(model, s0.x, g, gd);
  ASSERT_GT(gd[0], 0.5);
  ASSERT_GT(gd[2], 0.5);
  State s = s0;
  PlantWorkspace ws(model);
  const int count = resolve_cable_impulses(model, s, ws);
  EXPECT_EQ(count, 2);
  EXPECT_TRUE(s.taut[0] && s.taut[2]);
  EXPECT_FALSE(s.taut[1] || s.taut[3]);
  const SystemInvariants before = system_invariants(model, s0.x);
  const SystemInvariants after = system_invariants(model, s.x);
  EXPECT_LT((after.linear_momentum - before.linear_momentum).norm(),
            1e-12 * before.linear_momentum.norm());
  EXPECT_LT((after.angular_momentum - before.angular_momentum).norm(),
            1e-12 * before.angular_momentum.norm());
  EXPECT_LE(after.kinetic_energy, before.kinetic_energy);
  EXPECT_LT(after.kinetic_energy, before.kinetic_energy - 0.1);  // an inelastic impact
  cable_kinematics(model, s.x, g, gd);
  double impulse[4] = {0, 0, 0, 0};
  for (int a = 0; a < 2; ++a) impulse[ws.index[a]] = ws.T[a];
  for (int i : {0, 2}) {
    EXPECT_LE(gd[i], 1e-12);
    EXPECT_GE(impulse[i], 0.0);
    EXPECT_LT(std::abs(impulse[i] * gd[i]), 1e-12);
  }
  // Positions untouched.
  for (int k = 0; k <= 4; ++k)
    EXPECT_EQ((s.x.segment<3>(13 * k) - s0.x.segment<3>(13 * k)).norm(), 0.0);

  // Sequential: cable 0 alone (cable 2 made 1 mm longer so it is not at full length), then
  // cable 2 alone (cable 0 made longer).
  Model only0 = model, only2 = model;
  only0.quadrotors[2].cable_length += 1e-3;
  only2.quadrotors[0].cable_length += 1e-3;
  State seq = s0;
  PlantWorkspace ws_seq(model);
  EXPECT_EQ(resolve_cable_impulses(only0, seq, ws_seq), 1);
  EXPECT_EQ(resolve_cable_impulses(only2, seq, ws_seq), 1);
  cable_kinematics(model, seq.x, g, gd);
  EXPECT_GT(std::max(gd[0], gd[2]), 1e-3);  // the first cable stretches again
  EXPECT_GT((seq.x - s.x).norm(), 1e-3);
}

TEST(Plant, ImpulseOnAlreadyConsistentStateDoesNothing) {
  // GIVEN the hover state (all taut, at rest)
  // WHEN resolve_cable_impulses is applied
  // THEN no impulse is applied and the state is unchanged.
  Hover h = make_hover(0.3, 0.0, Vec3::Zero());
  State s = h.state;
  PlantWorkspace ws(h.model);
  EXPECT_EQ(resolve_cable_impulses(h.model, s, ws), 0);
  EXPECT_EQ((s.x - h.state.x).norm(), 0.0);
}

TEST(Plant, ElasticTensionApproachesRigidAsStiffnessGrows) {
  // GIVEN a taut spinning team with velocities consistent with the cables (g = 0, g' = 0),
  //       hovering thrusts, and the rigid tensions at that state
  // WHEN, for growing k, each elastic cable is given its quasi-static stretch delta_i (the
  //      stretch at which the elastic model's L_i'' = 0 for every cable, found by Newton's
  //      method on the elastic derivative alone, with g'' by finite differences)
  // THEN the elastic tensions k delta_i and the whole elastic x_dot converge to the rigid ones,
  //      the error shrinking ~1/k.
  Hover h = make_hover(0.35, 0.1, Vec3(0.0, 0.0, 0.3));
  const int N = 4;
  State s = h.state;
  // Rigid rotation of the whole team plus a common translation: consistent velocities.
  const Vec3 Omega(0.05, -0.03, 0.8), V(0.2, 0.1, 0.0);
  const BodyView bl = body(s.x, 0);
  const Vec3 p_L = bl.p;
  set_body(s.x, 0, p_L, V, bl.q(), bl.R().transpose() * Omega);
  for (int i = 0; i < N; ++i) {
    const BodyView b = body(s.x, i + 1);
    set_body(s.x, i + 1, b.p, V + Omega.cross(b.p - p_L), b.q(), b.w);
  }
  Eigen::VectorXd g, gd;
  cable_kinematics(h.model, s.x, g, gd);
  ASSERT_LT(gd.cwiseAbs().maxCoeff(), 1e-12);
  PlantWorkspace ws(h.model);
  PlantOutput rigid(N), elastic(N);
  plant_derivative(h.model, s, h.input, ws, rigid);
  ASSERT_GT(rigid.tension.minCoeff(), 1.0);
  const Eigen::Matrix3Xd n0 = ws.n;

  Model em = h.model;
  em.cables.kind = CableKind::kElastic;
  em.cables.damping = 10.0;
  PlantWorkspace wse(em);
  // L'' of the elastic model with UAV i moved out by delta_i along -n_i.
  auto stretched = [&](const Eigen::VectorXd& delta) {
    State se = s;
    for (int i = 0; i < N; ++i) se.x.segment<3>(13 * (i + 1)) -= delta[i] * n0.col(i);
    return se;
  };
  auto accel = [&](const Eigen::VectorXd& delta) {
    const State se = stretched(delta);
    plant_derivative(em, se, h.input, wse, elastic);
    return Eigen::VectorXd(g_ddot_fd(em, se.x, elastic.x_dot));
  };
  double last_T_err = 0.0, last_x_err = 0.0;
  for (double k : {1e3, 1e4, 1e5, 1e6}) {
    em.cables.stiffness = k;
    Eigen::VectorXd delta = Eigen::VectorXd::Constant(N, 10.0 / k);
    for (int it = 0; it < 8; ++it) {  // Newton on L''(delta) = 0, forward-difference Jacobian
      const Eigen::VectorXd f = accel(delta);
      Eigen::MatrixXd Jac(N, N);
      const double step = 1e-4 * delta.mean();
      for (int j = 0; j < N; ++j) {
        Eigen::VectorXd dj = delta;
        dj[j] += step;
        Jac.col(j) = (accel(dj) - f) / step;
      }
      delta -= Jac.partialPivLu().solve(f);
    }
    ASSERT_LT(accel(delta).cwiseAbs().maxCoeff(), 1e-6) << "k " << k;
    const State se = stretched(delta);
    plant_derivative(em, se, h.input, wse, elastic);
    const double T_err = (elastic.tension - rigid.tension).cwiseAbs().maxCoeff();
    Eigen::VectorXd dx = elastic.x_dot - rigid.x_dot;
    const double x_err = dx.cwiseAbs().maxCoeff();
    if (last_T_err > 0.0) {
      EXPECT_GT(last_T_err / T_err, 5.0) << "k " << k;
      EXPECT_LT(last_T_err / T_err, 20.0) << "k " << k;
      EXPECT_GT(last_x_err / x_err, 5.0) << "k " << k;
    }
    last_T_err = T_err;
    last_x_err = x_err;
  }
  EXPECT_LT(last_T_err, 1e-4 * rigid.tension.maxCoeff());
  EXPECT_LT(last_x_err, 1e-4);
}

TEST(Plant, ElasticCableOnlyPullsWhenStretched) {
  // GIVEN elastic cables, one stretched and receding, one stretched but closing fast, one short
  // WHEN the derivative is evaluated
  // THEN T = k (L - l) + c L' when positive, 0 if that is negative, 0 when L <= l.
  Hover h = make_hover(0.3, 0.0, Vec3::Zero());
  Model m = h.model;
  m.cables.kind = CableKind::kElastic;
  m.cables.stiffness = 1000.0;
  m.cables.damping = 20.0;
  State s = h.state;
  const double l = m.quadrotors[0].cable_length;
  m.quadrotors[0].cable_length = l - 0.01;  // stretched by 1 cm
  m.quadrotors[1].cable_length = l - 0.01;
  m.quadrotors[2].cable_length = l + 0.01;  // short by 1 cm
  PlantWorkspace ws(m);
  PlantOutput out(4);
  plant_derivative(m, s, h.input, ws, out);
  const Vec3 n1 = ws.n.col(1);
  s.x.segment<3>(13 * 2 + 3) = 1.0 * n1;  // UAV 2 moves towards its attachment at 1 m/s
  plant_derivative(m, s, h.input, ws, out);
  EXPECT_NEAR(out.tension[0], 1000.0 * 0.01, 1e-9);
  EXPECT_EQ(out.tension[1], 0.0);  // 10 N - 20 N s/m * 1 m/s < 0
  EXPECT_EQ(out.tension[2], 0.0);
  EXPECT_NEAR(out.tension[3], 0.0, 1e-9);  // exactly at length, at rest
}

TEST(Plant, ThrustSaturationAndNonFiniteInput) {
  // GIVEN commanded thrusts below 0, inside, above F_M, and NaN
  // WHEN the derivative is evaluated
  // THEN the applied thrust is clamped to [0, F_M]; a NaN command makes x_dot non-finite
  //      (reported, never silently clamped).
  Hover h = make_hover(0.3, 0.0, Vec3::Zero());
  PlantWorkspace ws(h.model);
  PlantOutput out(4);
  h.input.thrust << -5.0, 20.0, 1e6, 30.0;
  plant_derivative(h.model, h.state, h.input, ws, out);
  EXPECT_EQ(out.thrust_applied[0], 0.0);
  EXPECT_EQ(out.thrust_applied[1], 20.0);
  EXPECT_EQ(out.thrust_applied[2], h.model.quadrotors[2].max_thrust);
  EXPECT_TRUE(out.x_dot.allFinite());
  h.input.thrust[3] = std::numeric_limits<double>::quiet_NaN();
  plant_derivative(h.model, h.state, h.input, ws, out);
  EXPECT_FALSE(out.x_dot.allFinite());
  EXPECT_FALSE(out.lcp_ok);
  h.input.thrust[3] = 30.0;
  h.input.torque(1, 2) = std::numeric_limits<double>::infinity();
  plant_derivative(h.model, h.state, h.input, ws, out);
  EXPECT_FALSE(out.x_dot.allFinite());
}

TEST(Plant, RotorLevelReproducesRemark8AndClampsSpeeds) {
  // GIVEN rotor-level vehicles and rotor speeds obtained by inverting Remark 8's matrix for a
  //       random (F, tau)
  // WHEN the derivative is evaluated
  // THEN the applied (F, tau) is the one they came from (1e-9); speeds above max_speed act as
  //      max_speed, negative speeds as 0, and the thrust never exceeds F_M.
  Hover h = make_hover(0.3, 0.0, Vec3::Zero());
  RotorModel rot;
  rot.arm_length = 0.25;
  rot.thrust_factor = 2e-5;
  rot.drag_factor = 3e-7;
  rot.max_speed = 1200.0;
  for (auto& q : h.model.quadrotors) q.rotor = rot;
  ASSERT_TRUE(h.model.rotor_level());
  const double v = rot.thrust_factor, l = rot.arm_length, d = rot.drag_factor;
  Eigen::Matrix4d B;  // Remark 8, drag factor in the yaw row
  B << v, v, v, v,        //
      0, -l * v, 0, l * v,  //
      -l * v, 0, l * v, 0,  //
      d, -d, d, -d;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uF(10.0, 40.0), ut(-0.5, 0.5), uz(-0.02, 0.02);
  PlantWorkspace ws(h.model);
  PlantOutput out(4);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Matrix4d Ftau;
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector4d target(uF(rng), ut(rng), ut(rng), uz(rng));
      const Eigen::Vector4d omega2 = B.lu().solve(target);
      ASSERT_GT(omega2.minCoeff(), 0.0);
      h.input.rotor_speed.col(i) = omega2.cwiseSqrt();
      Ftau.col(i) = target;
    }
    plant_derivative(h.model, h.state, h.input, ws, out);
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(out.thrust_applied[i], Ftau(0, i), 1e-9);
      EXPECT_LT((out.torque_applied.col(i) - Ftau.col(i).tail<3>()).norm(), 1e-9);
    }
  }
  // Clamps: rotor 1 over the limit, rotor 2 negative.
  h.input.rotor_speed.col(0) << 5000.0, -300.0, 800.0, 900.0;
  const Eigen::Vector4d clamped(1200.0, 0.0, 800.0, 900.0);
  const Eigen::Vector4d expect = B * clamped.cwiseAbs2();
  plant_derivative(h.model, h.state, h.input, ws, out);
  EXPECT_NEAR(out.thrust_applied[0], expect[0], 1e-9);
  EXPECT_LT((out.torque_applied.col(0) - expect.tail<3>()).norm(), 1e-9);
  // All rotors at a speed whose thrust exceeds F_M: thrust clamped to F_M.
  h.input.rotor_speed.col(1).setConstant(1200.0);  // 4 * 2e-5 * 1200^2 = 115 N > 75 N
  plant_derivative(h.model, h.state, h.input, ws, out);
  EXPECT_EQ(out.thrust_applied[1], h.model.quadrotors[1].max_thrust);
}

TEST(Plant, QuaternionRateIsHalfQTimesOmega) {
  // GIVEN a random state
  // WHEN the derivative is evaluated
  // THEN each q_dot = 1/2 q (x) (0, w_B), so R(q + h q_dot) ~ R (I + h S(w_B)).
  std::mt19937 rng(5);
  const Model model = make_model(3);
  const State s = random_state(model, rng);
  PlantWorkspace ws(model);
  PlantOutput out(3);
  plant_derivative(model, s, random_input(model, rng), ws, out);
  for (int k = 0; k <= 3; ++k) {
    const BodyView b = body(s.x, k);
    const Quat q = b.q();
    const Quat ref = q * Quat(0.0, b.w.x(), b.w.y(), b.w.z());
    const Eigen::Vector4d qd = out.x_dot.segment<4>(13 * k + 6);
    EXPECT_LT((qd - 0.5 * Eigen::Vector4d(ref.w(), ref.x(), ref.y(), ref.z())).norm(), 1e-14);
    const double h = 1e-7;
    Eigen::Vector4d qn = b.q_coeffs + h * qd;
    const Mat3 Rn = Quat(qn[0], qn[1], qn[2], qn[3]).normalized().toRotationMatrix();
    EXPECT_LT(((Rn - b.R()) / h - b.R() * skew(b.w)).norm(), 1e-5);
  }
}

TEST(Plant, NoHeapAllocationInDerivativeOrImpulse) {
  // GIVEN workspaces built for N = 4 and N = 16 (rigid, elastic, rotor-level)
  // WHEN plant_derivative, cable_kinematics and resolve_cable_impulses run
  // THEN no heap allocation happens (testing/alloc_guard.h: the counter works, for std and,
  // in the normal build, Eigen).
  ASSERT_TRUE(testing::allocation_counter_works());
  std::mt19937 rng(13);
  for (int N : {4, 16}) {
    for (int variant = 0; variant < 3; ++variant) {
      Model model = make_model(N);
      if (variant == 1) model.cables.kind = CableKind::kElastic;
      if (variant == 2)
        for (auto& q : model.quadrotors) q.rotor = RotorModel{};
      PlantWorkspace ws(model);
      PlantOutput out(N);
      State s = random_state(model, rng);
      PlantInput in = random_input(model, rng);
      in.rotor_speed.setConstant(800.0);
      Eigen::VectorXd g(N), gd(N);
      const State s_imp = two_stretching(model);
      State s2 = s_imp;
      const long n = testing::count_allocations([&] {
        for (int rep = 0; rep < 3; ++rep) plant_derivative(model, s, in, ws, out);
        cable_kinematics(model, s.x, g, gd);
        resolve_cable_impulses(model, s2, ws);
      });
      EXPECT_EQ(n, 0) << "N " << N << " variant " << variant;
      EXPECT_TRUE(out.x_dot.allFinite());
    }
  }
}

TEST(Plant, InvariantsOfARestingTeam) {
  // GIVEN the hover state (at rest) WHEN system_invariants is evaluated
  // THEN momentum and kinetic energy are zero and the potential is -sum m g z.
  const Hover h = make_hover(0.3, 0.0, Vec3::Zero());
  const SystemInvariants inv = system_invariants(h.model, h.state.x);
  EXPECT_EQ(inv.linear_momentum.norm(), 0.0);
  EXPECT_EQ(inv.kinetic_energy, 0.0);
  double pe = -h.model.payload.mass * h.model.gravity * h.state.x[2];
  for (int i = 0; i < 4; ++i)
    pe -= h.model.quadrotors[i].mass * h.model.gravity * h.state.x[13 * (i + 1) + 2];
  EXPECT_NEAR(inv.potential_energy, pe, 1e-12 * std::abs(pe));
}

}  // namespace
}  // namespace cotrans
