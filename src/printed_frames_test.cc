// Frames of the printed law with a non-zero payload attitude reference ("a
// closed-loop case with a non-zero payload attitude reference, so that a frame error in e_i
// or e_di shows"; Section V's Theta_dL = 0 cannot catch one, since then R(Theta_dL) = I).
//
// The paper's e_i is a payload-frame vector in (1)-(2), (35) and (42); the formation's e_di
// (Section V's p_di = p_dL + R(Theta_dL) r_i - l_i e_di) and the scenario's cable_direction
// are world-frame (docs/paper-notes.md, "Plant" and "References and formation"). With a
// tilted, yawed payload the two frames differ, so each check below fails if one of them is
// read in the other frame:
//  (a) the team placed exactly on a balanced formation (hover, no spread): the UAVs are on
//      p_di, the cables along e_di; the printed allocation (35) T_d (payload frame) is the
//      formation's own T_di e_di rotated into the payload frame; and the cable feedforward
//      of (42), read back from the law's own adaptive rate (44), points along the measured
//      cable with magnitude T_di / m_i;
//  (b) a short closed loop of the printed law from that start, with a slowly varying
//      attitude reference, keeps every constraint and tracks the attitude.
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "cotrans/control/controller.h"
#include "cotrans/control/simulator_bridge.h"
#include "cotrans/formation.h"
#include "cotrans/reference.h"
#include "cotrans/rotation.h"
#include "cotrans/simulate.h"
#include "testing/closed_loop.h"

namespace cotrans {
namespace {

using testing::MemorySink;

/// Section V's team and printed gains, hovering at a fixed point with the payload attitude
/// reference `euler`, a balanced formation without spread (so that the formation's cables
/// are exactly the printed minimum-norm allocation (35) of the hover wrench), wide constant
/// funnels, and the team placed on the formation at t = 0 (translated by `offset`).
Scenario tilted_hover(const std::array<std::string, 3>& euler, double duration,
                      const Vec3& offset = Vec3::Zero()) {
  Scenario s = testing::load_shipped_scenario("paper-printed.yaml");
  s.reference.payload_position = {"0.3", "-0.2", "-2"};
  s.reference.payload_euler = euler;
  s.reference.formation.rule = FormationRule::kBalanced;
  s.reference.formation.spread = 0.0;
  s.reference.formation.filter_bandwidth = 0.0;
  // These checks are of the balanced formation itself, from t = 0 (not the start blend).
  s.reference.formation.start = FormationSpec::Start::kBalanced;
  s.constraints.payload = BoundSpec{2.0, 2.0, 0.0};
  s.constraints.uav = BoundSpec{2.0, 2.0, 0.0};
  s.constraints.separation_upper = BoundSpec{1.0, 1.0, 0.0};
  s.constraints.separation_lower = BoundSpec{0.3, 0.3, 0.0};
  s.duration = duration;
  std::string err;
  EXPECT_TRUE(place_on_reference(s, offset, &err)) << err;
  return s;
}

/// One printed-law evaluation at t = 0 of a scenario's initial state.
struct StepAtStart {
  ControllerModel known;
  ControllerParams params;
  ReferenceSample ref;
  Measurement meas;
  Eigen::VectorXd estimates;
  ControllerOutput out;
  explicit StepAtStart(const Scenario& s) {
    const int N = s.model.num_uavs();
    known = known_parameters(s.model);
    params = s.controller;
    std::string err;
    EXPECT_TRUE(resolve_controller_params(params, known, &err)) << err;
    auto gen = ReferenceGenerator::create(s.reference, formation_geometry(s.model),
                                          s.constraints, &err);
    EXPECT_TRUE(gen) << err;
    ref = gen->make_sample();
    ReferenceFault fault;
    EXPECT_TRUE(gen->sample(0.0, ref, &fault, nullptr)) << gen->describe(fault);
    meas = Measurement(N);
    measure(s.model, make_initial_state(s.model, s.initial), meas);
    estimates = initial_estimates(params, known, meas);
    out = ControllerOutput(N, estimate_count(params, N));
  }
  void step(const Measurement& m, ControllerWorkspace& ws) {
    controller_step(params, known, ref, m, estimates, ws, out);
  }
};

const std::array<std::string, 3> kTiltedYawed = {"0.25", "-0.2", "0.7"};
constexpr double kHoldDuration = 0.15;  // [s]

TEST(PrintedFrames, TeamOnATiltedFormationIsWherePdiAndEdiSayInTheWorldFrame) {
  // GIVEN the team placed on a balanced hover formation under a payload attitude reference
  // rolled 0.25, pitched -0.2 and yawed 0.7 rad
  const Scenario s = tilted_hover(kTiltedYawed, 1.0);
  const int N = s.model.num_uavs();
  StepAtStart a(s);
  const Mat3 R_dL = rotation_zyx(a.ref.Theta_dL.col(0));
  // THEN the payload pose is the reference, every UAV is on p_di and every measured cable
  // (world frame, UAV -> attachment) is e_di: the world-frame reading of e_di in p_di and of
  // cable_direction agree (reading either in the payload frame moves a UAV by l_i ||R_dL^T
  // e_di - e_di||, measured 0.51-1.12 m)
  EXPECT_LT((a.meas.p_L - a.ref.p_dL.col(0)).norm(), 1e-12);
  EXPECT_LT((rotation_zyx(a.meas.Theta_L) - R_dL).norm(), 1e-12);
  for (int i = 0; i < N; ++i) {
    EXPECT_LT((a.meas.p_i.col(i) - a.ref.p_di[i].col(0)).norm(), 1e-12) << "UAV " << i + 1;
    EXPECT_LT((a.meas.n_i.col(i) - a.ref.e_di[i].col(0)).norm(), 1e-12) << "UAV " << i + 1;
    // (and the two frames do differ here, by far more than the tolerance)
    const double shift = s.model.quadrotors[i].cable_length *
                         (R_dL.transpose() * a.ref.e_di[i].col(0) - a.ref.e_di[i].col(0)).norm();
    EXPECT_GT(shift, 0.4);
    RecordProperty("frame_error_shift_uav" + std::to_string(i + 1), fmt::format("{:.3f}", shift));
  }
}

TEST(PrintedFrames, AllocationOnATiltedFormationIsTheFormationsTensionsInThePayloadFrame) {
  // GIVEN the team at rest on the tilted, yawed hover formation
  const Scenario s = tilted_hover(kTiltedYawed, 1.0);
  const int N = s.model.num_uavs();
  StepAtStart a(s);
  ControllerWorkspace ws(a.known);
  // WHEN the printed law is evaluated there
  a.step(a.meas, ws);
  ASSERT_TRUE(a.out.ok) << a.out.failure;
  // THEN F_dL is the hover force m_L g e_z (world) and M_dL = 0, so (35) allocates
  // P+ [R_dL^T m_L g e_z; 0], which is the formation's own wrench: T_d (payload frame) equals
  // R_dL^T T_di e_di of the formation (world), to 1e-9 N
  const Mat3 R_dL = rotation_zyx(a.ref.Theta_dL.col(0));
  EXPECT_LT((a.out.F_dL - s.model.payload.mass * s.model.gravity * Vec3::UnitZ()).norm(), 1e-9);
  EXPECT_LT(a.out.M_dL.norm(), 1e-9);
  for (int i = 0; i < N; ++i) {
    const Vec3 t_ref_W = a.ref.T_ref[i](0) * a.ref.e_di[i].col(0);
    EXPECT_GT(a.ref.T_ref[i](0), 1.0);
    EXPECT_LT((a.out.T_d.col(i) - R_dL.transpose() * t_ref_W).norm(), 1e-9) << "UAV " << i + 1;
    EXPECT_NEAR(a.out.T_d_norm[i], a.ref.T_ref[i](0), 1e-9);
    // AND the allocated tension, taken back to the world frame with the measured R_L, lies
    // along the measured cable n_i (the payload-frame e_i = R_L^T n_i of (42) is parallel to it)
    const Mat3 R_L = rotation_zyx(a.meas.Theta_L);
    EXPECT_LT((R_L * a.out.T_d.col(i) / a.out.T_d_norm[i] - a.meas.n_i.col(i)).norm(), 1e-9);
  }
}

TEST(PrintedFrames, CableFeedforwardOfEq42PointsAlongTheMeasuredCable) {
  // GIVEN the team on the tilted, yawed hover formation, and three probes in which UAV i
  // alone moves at 1 mm/s along a world axis (its position error stays zero, so E_i = 0,
  // alpha_pi = 0 and z_2i = its velocity)
  const Scenario s = tilted_hover(kTiltedYawed, 1.0);
  const int N = s.model.num_uavs();
  StepAtStart a(s);
  ControllerWorkspace ws(a.known);
  const double v = 1e-3;
  for (int i = 0; i < N; ++i) {
    const int r = est::uav(i, est::kRhomi);
    const double n_rho = a.params.n_rhomi[i], sigma_rho = a.params.sigma_rhomi[i];
    ASSERT_EQ(a.estimates[est::uav(i, est::kDeltai)], 0.0);  // no delta_hat_i term in (42)
    Mat3 Z;
    Vec3 rhs;
    for (int k = 0; k < 3; ++k) {
      Measurement m = a.meas;
      m.v_i.col(i) = v * Vec3::Unit(k);
      // WHEN the printed law is evaluated
      a.step(m, ws);
      ASSERT_TRUE(a.out.ok) << a.out.failure;
      const Vec3 z = a.out.z_2i.col(i);
      // (44): rho_hat_mi' = n_rhomi z_2i . u_bar_i - sigma_rhomi rho_hat_mi gives z . u_bar,
      // and (42) u_bar_i = E_i - alpha_dot_pi + g e_z + K_2i z_2i + cable_i
      const double z_dot_ubar = (a.out.estimate_dot[r] + sigma_rho * a.estimates[r]) / n_rho;
      const Vec3 known_part = ws.E.col(i) - a.out.alpha_dot_pi.col(i) +
                              s.model.gravity * Vec3::UnitZ() + a.params.K_2i[i] * z;
      Z.row(k) = z.transpose();
      rhs[k] = z_dot_ubar - z.dot(known_part);
    }
    const Vec3 cable = Z.fullPivLu().solve(rhs);
    // THEN the cable term (1/m_i)(T_di e_di . e_i) R_L e_i of (42) is (T_di / m_i) n_i: along
    // the measured cable (world), with the formation's tension (payload-frame T_d against
    // payload-frame e_i). With e_i = n_i (world frame) in printed.cc, tried as a local edit of
  // a private copy, this fails by 1.2-1.9 m/s^2 out of ~5.5 (the term is turned by R_L and
  // projected on the wrong axis); the other three tests here do not see that error.
    const Vec3 expected = a.ref.T_ref[i](0) / s.model.quadrotors[i].mass * a.meas.n_i.col(i);
    EXPECT_LT((cable - expected).norm(), 1e-6 * expected.norm())
        << "UAV " << i + 1 << ": " << cable.transpose() << " vs " << expected.transpose();
    RecordProperty("cable_term_error_uav" + std::to_string(i + 1),
                   fmt::format("{:.3g}", (cable - expected).norm()));
  }
}

TEST(PrintedFrames, PrintedLawHoldsAndTracksASlowlyTurningPayloadFromTheFormation) {
  // GIVEN the balanced hover formation under the attitude reference
  // Theta_dL = (0.1 sin(0.5 t), 0.05, 0.3) (roll swinging, pitched, yawed), wide funnels,
  // Section V's printed gains, and the whole team placed on it 5 cm low (z down). Placed
  // exactly on it, z_2i = p_dot_di is horizontal (the printed alpha_pi is 0 at zero error),
  // so u_i of (41), which is parallel to z_2i, is horizontal and (86)-(87) command roll and
  // pitch near +-pi/2 from the first sample. 5 cm low, alpha_pi points up and z_2i down.
  // The printed law loses that too after ~0.17 s: its vertical velocity error is small
  // (near hover it settles at (eps_i^2 / (2 m_i K_2i F_i))^(1/3) ~ 0.05 m/s), so horizontal
  // errors of mm/s tilt u_i by tens of degrees, and (87)'s arctan flips (UAV 1's desired
  // roll passes 0.8 rad at 0.2 s, its pitch jumps by pi at 0.26 s; the constraints still
  // hold until a separation bound is crossed at 0.93 s). The window is the 0.15 s before.
  const Scenario s = tilted_hover({"0.1*sin(0.5*t)", "0.05", "0.3"}, kHoldDuration,
                                  Vec3(0.0, 0.0, 0.05));
  ASSERT_FALSE(preflight(s));
  MemorySink sink;
  // WHEN the printed law flies it
  const Summary sum = simulate(s, &sink, {});
  // THEN it completes with every constraint held, far inside every funnel (measured worst
  // ratios 0.025, 0.025, 0.0023)
  ASSERT_FALSE(sum.numerical_failure) << *sum.numerical_failure;
  EXPECT_TRUE(sum.completed);
  EXPECT_TRUE(sum.constraints_held);
  EXPECT_FALSE(sum.first_violation);
  EXPECT_LT(std::max({sum.payload.worst_ratio, sum.uav.worst_ratio, sum.separation.worst_ratio}),
            0.1);
  // AND the payload attitude follows the moving reference: the roll reference turns by
  // 7.5 mrad in the window, the wrapped Euler error stays below 2 mrad (measured 0.32 mrad),
  // while the payload closes on its position reference
  const auto& last = sink.rows().back();
  EXPECT_GT(last[sink.col("phidL")], 0.007);
  EXPECT_LT(sum.payload_attitude_error.max, 2e-3);
  EXPECT_LT(sum.d_eL.final_value, sum.d_eL.max);
  // AND the desired UAV attitudes of (86)-(87) stay moderate (measured 0.40 rad)
  const int N = s.model.num_uavs();
  double worst_cmd = 0.0;
  for (const auto& r : sink.rows())
    for (int i = 1; i <= N; ++i)
      worst_cmd = std::max({worst_cmd, std::abs(r[sink.col("phid" + std::to_string(i))]),
                            std::abs(r[sink.col("thetad" + std::to_string(i))])});
  EXPECT_LT(worst_cmd, 0.5);
  RecordProperty("payload_attitude_error_max", std::to_string(sum.payload_attitude_error.max));
  RecordProperty("d_eL_max_final", std::to_string(sum.d_eL.max) + " " +
                                       std::to_string(sum.d_eL.final_value));
  RecordProperty("worst_ratios", std::to_string(sum.payload.worst_ratio) + " " +
                                     std::to_string(sum.uav.worst_ratio) + " " +
                                     std::to_string(sum.separation.worst_ratio));
  RecordProperty("worst_desired_roll_pitch", std::to_string(worst_cmd));
}

}  // namespace
}  // namespace cotrans
