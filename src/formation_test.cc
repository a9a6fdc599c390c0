#include "cotrans/formation.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <sys/wait.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cotrans/control/allocation.h"
#include "cotrans/plant.h"
#include "cotrans/simulate.h"
#include "io/scenario_yaml.h"
#include "testing/temp_dir.h"

namespace cotrans {
namespace {

using ::testing::HasSubstr;

Scenario generate_ok(const TeamSpec& spec) {
  std::string error;
  std::optional<Scenario> s = generate_scenario(spec, &error);
  EXPECT_TRUE(s.has_value()) << error;
  return s ? std::move(*s) : Scenario{};
}

TeamSpec team(int N, TeamSpec::Shape shape = TeamSpec::Shape::kBox) {
  TeamSpec spec;
  spec.num_uavs = N;
  spec.shape = shape;
  return spec;
}

Eigen::Matrix3Xd stack(const std::vector<Vec3>& r) {
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(r.size()));
  for (size_t i = 0; i < r.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = r[i];
  return m;
}

TEST(AttachmentPoints, BoxRimEvenlySpacedAndRankSix) {
  // GIVEN the default 1.0 x 0.8 x 0.4 m box
  // WHEN four attachment points are placed THEN they are the mid-points of the four top
  //      edges (arc spacing 3.6 m / 4 from (0.5, 0)), at the top face z = -0.2.
  const std::vector<Vec3> r4 = attachment_points(team(4));
  ASSERT_EQ(r4.size(), 4u);
  const Vec3 expected[4] = {{0.5, 0, -0.2}, {0, 0.4, -0.2}, {-0.5, 0, -0.2}, {0, -0.4, -0.2}};
  for (int i = 0; i < 4; ++i) EXPECT_LT((r4[static_cast<size_t>(i)] - expected[i]).norm(), 1e-15);
  // AND for N = 3..12 every point is on the rim, at arc length 3.6 i / N from (0.5, 0)
  //     (measured independently: the rim unrolled edge by edge), and rank(P) = 6.
  auto arc = [](const Vec3& p) {  // arc length along the rim from (0.5, 0) towards +y
    if (std::fabs(p.x() - 0.5) < 1e-12 && p.y() >= 0) return p.y();
    if (std::fabs(p.y() - 0.4) < 1e-12) return 0.4 + (0.5 - p.x());
    if (std::fabs(p.x() + 0.5) < 1e-12) return 1.4 + (0.4 - p.y());
    if (std::fabs(p.y() + 0.4) < 1e-12) return 2.2 + (p.x() + 0.5);
    if (std::fabs(p.x() - 0.5) < 1e-12) return 3.2 + (p.y() + 0.4);
    return -1.0;  // not on the rim
  };
  for (int N = 3; N <= 12; ++N) {
    const std::vector<Vec3> r = attachment_points(team(N));
    ASSERT_EQ(static_cast<int>(r.size()), N);
    for (int i = 0; i < N; ++i) {
      const Vec3& p = r[static_cast<size_t>(i)];
      EXPECT_NEAR(arc(p), 3.6 * i / N, 1e-12) << N << " " << i << " " << p.transpose();
      EXPECT_DOUBLE_EQ(p.z(), -0.2);
    }
    EXPECT_EQ(allocation_rank(allocation_matrix(stack(r))), 6) << N;
  }
}

TEST(AttachmentPoints, PrismVerticesAndCoplanarRank) {
  // GIVEN a regular N-gon prism (circumradius 0.5 m) WHEN N points are placed THEN they are
  //       its vertices, and even three coplanar points give rank(P) = 6; collinear ones
  //       (a degenerate 2-gon walk is impossible, so check directly) do not.
  for (int N : {3, 5, 8}) {
    const std::vector<Vec3> r = attachment_points(team(N, TeamSpec::Shape::kPrism));
    for (int i = 0; i < N; ++i) {
      const double a = 2 * M_PI * i / N;
      EXPECT_LT((r[static_cast<size_t>(i)] - Vec3(0.5 * std::cos(a), 0.5 * std::sin(a), -0.2)).norm(),
                1e-12);
    }
    EXPECT_EQ(allocation_rank(allocation_matrix(stack(r))), 6);
  }
  EXPECT_LT(allocation_rank(allocation_matrix(stack({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0)}))), 6);
}

TEST(SolidInertia, BoxFormulaSquarePrismEqualsBoxAndManySidedPrismIsACylinder) {
  // GIVEN the uniform solids WHEN their inertias are computed THEN the box is m/12 (b^2 + c^2,
  //       ...); a 4-sided prism of circumradius rho equals the box with sides rho sqrt 2
  //       (rotated by 45 deg, which a square's isotropic in-plane inertia does not see); a
  //       400-sided prism approaches the solid cylinder (m rho^2 / 2, m (rho^2 / 4 + h^2 / 12)).
  TeamSpec box = team(4);
  const Mat3 Jb = solid_inertia(box);
  EXPECT_NEAR(Jb(0, 0), 2.0 / 12 * (0.64 + 0.16), 1e-15);
  EXPECT_NEAR(Jb(1, 1), 2.0 / 12 * (1.0 + 0.16), 1e-15);
  EXPECT_NEAR(Jb(2, 2), 2.0 / 12 * (1.0 + 0.64), 1e-15);
  TeamSpec sq = team(4, TeamSpec::Shape::kPrism);
  TeamSpec sq_box = team(4);
  sq_box.box_sides = Vec3(0.5 * std::sqrt(2.0), 0.5 * std::sqrt(2.0), 0.4);
  EXPECT_LT((solid_inertia(sq) - solid_inertia(sq_box)).norm(), 1e-14);
  TeamSpec cyl = team(4, TeamSpec::Shape::kPrism);
  cyl.prism_sides = 400;
  const Mat3 Jc = solid_inertia(cyl);
  EXPECT_NEAR(Jc(2, 2), 2.0 * 0.25 / 2, 1e-4);
  EXPECT_NEAR(Jc(0, 0), 2.0 * (0.25 / 4 + 0.16 / 12), 1e-4);
  EXPECT_NEAR(Jc(0, 1), 0.0, 1e-14);
}

// A lively reference for the equilibrium checks: curved, climbing, rotating payload, yawing
// UAVs, the balanced rule with the true J_L as nominal inertia, no filter.
Scenario lively(int N) {
  Scenario s = generate_ok(team(N));
  s.reference.payload_position = {"0.5*t + 0.3*sin(0.8*t)", "1.2*sin(0.4*t)", "-2 - 0.1*t + 0.05*cos(1.3*t)"};
  s.reference.payload_euler = {"0.1*sin(0.5*t)", "-0.08*cos(0.7*t)", "0.2*t"};
  s.reference.uav_yaw = {"0.3*sin(0.2*t)"};
  s.reference.formation.nominal_inertia = s.model.payload.inertia;
  // The balanced formation itself, from t = 0 (not the blend from the initial configuration).
  s.reference.formation.start = FormationSpec::Start::kBalanced;
  return s;
}

ReferenceSample sample_at(const Scenario& s, double t) {
  std::string error;
  auto gen = ReferenceGenerator::create(s.reference, formation_geometry(s.model), s.constraints, &error);
  EXPECT_TRUE(gen.has_value()) << error;
  ReferenceSample ref = gen->make_sample();
  ReferenceFault fault;
  EXPECT_TRUE(gen->sample(t, ref, &fault)) << gen->describe(fault);
  return ref;
}

TEST(PoseOnReference, BalancedFormationIsADynamicEquilibriumOfThePlant) {
  // GIVEN teams of 3 and 6 on a lively reference (curved climbing path, rotating payload,
  //       balanced rule with the true J_L as nominal inertia)
  // WHEN the plant (an independent implementation of eqs. (1)-(2) with its own cable LCP)
  //      is evaluated with every body exactly on the reference and the thrusts F_i of
  //      pose_on_reference
  // THEN the cables are at full length and not stretching, the plant's tensions are the
  //      reference tensions T_di, the payload accelerates exactly as p''_dL and turns as
  //      w'_d = Psi' Theta' + Psi Theta'', and each UAV accelerates exactly as p''_di: the
  //      formation is statically and dynamically consistent.
  for (int N : {3, 6}) {
    const Scenario s = lively(N);
    for (double t : {0.0, 3.7, 11.2}) {
      const ReferenceSample ref = sample_at(s, t);
      const FormationPose pose = pose_on_reference(s.model, ref);
      const State state = make_initial_state(s.model, pose.initial);
      Eigen::VectorXd g, g_dot;
      cable_kinematics(s.model, state.x, g, g_dot);
      EXPECT_LT(g.cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LT(g_dot.cwiseAbs().maxCoeff(), 1e-12);
      PlantInput in(N);
      for (int i = 0; i < N; ++i) in.thrust[i] = pose.thrust[static_cast<size_t>(i)];
      in.torque.setZero();
      PlantWorkspace ws(s.model);
      PlantOutput out(N);
      plant_derivative(s.model, state, in, ws, out);
      ASSERT_TRUE(out.lcp_ok);
      const double scale = 1.0 + s.model.payload.mass * s.model.gravity;
      for (int i = 0; i < N; ++i) {
        const size_t ui = static_cast<size_t>(i);
        EXPECT_NEAR(out.tension[i], ref.T_ref[ui](0, 0), 1e-9 * scale) << N << " " << t << " " << i;
        const Vec3 a_i = out.x_dot.segment<3>(kBodyStateSize * (i + 1) + 3);
        EXPECT_LT((a_i - Vec3(ref.p_di[ui].col(2))).norm(), 1e-8) << N << " " << t << " " << i;
        // The UAV's own velocity and position are the reference's.
        EXPECT_LT((state.x.segment<3>(kBodyStateSize * (i + 1)) - Vec3(ref.p_di[ui].col(0))).norm(), 1e-12);
        EXPECT_LT((state.x.segment<3>(kBodyStateSize * (i + 1) + 3) - Vec3(ref.p_di[ui].col(1))).norm(), 1e-12);
      }
      const Vec3 a_L = out.x_dot.segment<3>(3);
      EXPECT_LT((a_L - Vec3(ref.p_dL.col(2))).norm(), 1e-9) << N << " " << t;
      const Vec3 Th = ref.Theta_dL.col(0), dTh = ref.Theta_dL.col(1), ddTh = ref.Theta_dL.col(2);
      const Vec3 dw = psi_matrix_dot(Th, dTh) * dTh + psi_matrix(Th) * ddTh;
      EXPECT_LT((Vec3(out.x_dot.segment<3>(10)) - dw).norm(), 1e-9) << N << " " << t;
      EXPECT_GT(dw.norm(), 1e-3);  // the moment term is exercised
    }
  }
}

TEST(PoseOnReference, HeterogeneousTeamIsPlacedOnAConsistentFormation) {
  // GIVEN a generated team of 5 made heterogeneous (masses 0.8-1.6 kg, cable lengths
  //       2.0-3.0 m, unequal inertias), re-placed with place_on_reference and given funnels
  //       by survey_formation + choose_funnels
  // WHEN the plant is evaluated at the initial state with the pose's thrusts
  // THEN the plant's tensions are T_di and every body accelerates as its reference, and the
  //      scenario passes finalize_scenario and preflight.
  Scenario s = generate_ok(team(5));
  for (int i = 0; i < 5; ++i) {
    QuadrotorModel& q = s.model.quadrotors[static_cast<size_t>(i)];
    q.mass = 0.8 + 0.2 * i;
    q.cable_length = 2.0 + 0.25 * i;
    q.inertia = Vec3(0.02 + 0.01 * i, 0.03, 0.05 - 0.005 * i).asDiagonal();
  }
  std::string error;
  ASSERT_TRUE(place_on_reference(s, Vec3::Zero(), &error)) << error;
  FormationSurvey survey;
  ASSERT_TRUE(survey_formation(s, survey, &error)) << error;
  ASSERT_TRUE(choose_funnels(team(5), survey, s.constraints, &error)) << error;
  const auto bad = finalize_scenario(s);
  ASSERT_FALSE(bad.has_value()) << bad->key << ": " << bad->message;
  const std::optional<std::string> pre = preflight(s);
  EXPECT_FALSE(pre.has_value()) << pre.value_or("");
  const ReferenceSample ref = sample_at(s, 0.0);
  const FormationPose pose = pose_on_reference(s.model, ref);
  const State state = make_initial_state(s.model, s.initial);
  PlantInput in(5);
  for (int i = 0; i < 5; ++i) in.thrust[i] = pose.thrust[static_cast<size_t>(i)];
  in.torque.setZero();
  PlantWorkspace ws(s.model);
  PlantOutput out(5);
  plant_derivative(s.model, state, in, ws, out);
  for (int i = 0; i < 5; ++i) {
    const size_t ui = static_cast<size_t>(i);
    EXPECT_NEAR(out.tension[i], ref.T_ref[ui](0, 0), 1e-9 * 20) << i;
    EXPECT_LT((Vec3(out.x_dot.segment<3>(kBodyStateSize * (i + 1) + 3)) - Vec3(ref.p_di[ui].col(2))).norm(), 1e-8);
    // Each cable at its own length: ||a_i - p_i|| = l_i.
    const Vec3 a_i = state.x.head<3>() + s.model.quadrotors[ui].attachment;  // Theta_L = 0
    EXPECT_NEAR((a_i - Vec3(state.x.segment<3>(kBodyStateSize * (i + 1)))).norm(),
                s.model.quadrotors[ui].cable_length, 1e-12);
  }
  EXPECT_LT((Vec3(out.x_dot.segment<3>(3)) - Vec3(ref.p_dL.col(2))).norm(), 1e-9);
}

TEST(PoseOnReference, UavAngularVelocityKeepsTheThrustAxisOnTheReference) {
  // GIVEN the lively reference WHEN poses are taken at t - h, t, t + h
  // THEN the UAV attitudes' rate of change, R^T (R(t + h) - R(t - h)) / 2h, is the skew
  //      matrix of the pose's body angular velocity (to O(h^2)), and the body z axis is the
  //      thrust direction u_i / ||u_i||.
  const Scenario s = lively(4);
  const double t = 6.1, h = 1e-5;
  const FormationPose p0 = pose_on_reference(s.model, sample_at(s, t));
  const FormationPose pp = pose_on_reference(s.model, sample_at(s, t + h));
  const FormationPose pm = pose_on_reference(s.model, sample_at(s, t - h));
  const ReferenceSample ref = sample_at(s, t);
  for (size_t i = 0; i < 4; ++i) {
    const Mat3 R = rotation_zyx(p0.initial.uav_euler[i]);
    const Mat3 Rd = (rotation_zyx(pp.initial.uav_euler[i]) - rotation_zyx(pm.initial.uav_euler[i])) / (2 * h);
    const Mat3 W = R.transpose() * Rd;
    const Vec3 w(W(2, 1), W(0, 2), W(1, 0));
    EXPECT_LT((w - p0.initial.uav_angular_velocity[i]).norm(), 1e-6) << i;
    const Vec3 u = s.model.quadrotors[i].mass * (s.model.gravity * Vec3::UnitZ() - Vec3(ref.p_di[i].col(2))) +
                   ref.T_ref[i](0, 0) * Vec3(ref.e_di[i].col(0));
    EXPECT_LT((R.col(2) - u.normalized()).norm(), 1e-12);
    EXPECT_NEAR(p0.thrust[i], u.norm(), 1e-12);
    EXPECT_NEAR(p0.initial.uav_euler[i].z(), 0.3 * std::sin(0.2 * t), 1e-12);  // psi_di
  }
}

TEST(GenerateScenario, EveryTeamSizeStartsInsideEveryConstraint) {
  // GIVEN boxes and prisms for N = 3..8 WHEN generated
  // THEN the scenario is valid (finalize_scenario) and passes preflight (rank(P) = 6, every
  //      initial error inside its funnel), starts exactly on the reference, flies the
  //      corrected controller with the balanced formation, and its funnels follow the rule:
  //      tracking {1, 0.2, 0.4}, separation upper {1, 0.2, 0.1}, lower start
  //      min(1, vartheta_min - clearance) with vartheta_min the closest desired distance.
  for (TeamSpec::Shape shape : {TeamSpec::Shape::kBox, TeamSpec::Shape::kPrism}) {
    for (int N = 3; N <= 8; ++N) {
      const Scenario s = generate_ok(team(N, shape));
      const std::optional<std::string> pre = preflight(s);
      EXPECT_FALSE(pre.has_value()) << N << ": " << pre.value_or("");
      EXPECT_EQ(s.model.num_uavs(), N);
      EXPECT_EQ(s.controller.variant, ControllerVariant::kCorrected);
      EXPECT_EQ(s.reference.formation.rule, FormationRule::kBalanced);
      const ReferenceSample ref = sample_at(s, 0.0);
      const State st = make_initial_state(s.model, s.initial);
      EXPECT_LT((st.x.head<3>() - Vec3(ref.p_dL.col(0))).norm(), 1e-12);
      for (int i = 0; i < N; ++i)
        EXPECT_LT((st.x.segment<3>(kBodyStateSize * (i + 1)) - Vec3(ref.p_di[static_cast<size_t>(i)].col(0))).norm(),
                  1e-12);
      FormationSurvey survey;
      std::string error;
      ASSERT_TRUE(survey_formation(s, survey, &error)) << error;
      EXPECT_DOUBLE_EQ(s.constraints.payload.start, 1.0);
      EXPECT_DOUBLE_EQ(s.constraints.uav.end, 0.2);
      EXPECT_DOUBLE_EQ(s.constraints.separation_upper.rate, 0.1);
      EXPECT_DOUBLE_EQ(s.constraints.separation_lower.start, std::min(1.0, survey.min_distance - 0.6));
      EXPECT_GE(survey.min_distance - s.constraints.separation_lower.start, 0.6 - 1e-12);
      EXPECT_DOUBLE_EQ(clearance_of(team(N, shape)), 0.6);  // Section V's 1 kg vehicle
      EXPECT_GT(survey.min_tension, 0.0);
      EXPECT_LT(survey.max_thrust_ratio, 0.5);
    }
  }
}

TEST(GenerateScenario, OffsetStartWidensTheTrackingFunnels) {
  // GIVEN an initial offset of 0.5 m WHEN generated THEN every tracking error starts at
  //       0.5 m, the tracking funnels start at 1 + 2 * 0.5 = 2 m, and preflight passes.
  TeamSpec spec = team(5);
  spec.initial_offset = Vec3(0.3, 0.0, -0.4);
  const Scenario s = generate_ok(spec);
  EXPECT_DOUBLE_EQ(s.constraints.payload.start, 2.0);
  const std::optional<std::string> pre = preflight(s);
  EXPECT_FALSE(pre.has_value()) << pre.value_or("");
  const ReferenceSample ref = sample_at(s, 0.0);
  const State st = make_initial_state(s.model, s.initial);
  EXPECT_NEAR((st.x.head<3>() - Vec3(ref.p_dL.col(0))).norm(), 0.5, 1e-12);
  EXPECT_NEAR((st.x.segment<3>(kBodyStateSize * 3) - Vec3(ref.p_di[2].col(0))).norm(), 0.5, 1e-12);
}

TEST(GenerateScenario, CrowdedTeamIsRefusedWithTheReason) {
  // GIVEN twelve vehicles around a 0.3 m box with no spread WHEN generated THEN it fails,
  //       naming the closest pair and what to change; and N < 3 is refused.
  TeamSpec spec = team(12);
  spec.box_sides = Vec3(0.3, 0.3, 0.2);
  spec.formation.spread = 0.0;
  std::string error;
  EXPECT_FALSE(generate_scenario(spec, &error).has_value());
  EXPECT_THAT(error, HasSubstr("raise formation.spread"));
  EXPECT_FALSE(generate_scenario(team(2), &error).has_value());
  EXPECT_THAT(error, HasSubstr("N >= 3"));
}

TEST(GenerateScenario, TheClearanceScalesWithTheVehiclesSize) {
  // GIVEN eight vehicles on 0.4 m cables round the default box, whose formation puts two of
  //       them ~0.7 m apart
  TeamSpec heavy = team(8), light = team(8), told = team(8);
  for (TeamSpec* t : {&heavy, &light, &told}) t->cable_length = 0.4;
  light.uav_mass = told.uav_mass = 0.03;  // Crazyflie size
  told.clearance = 0.6;
  // WHEN generated with the default clearance
  std::string error;
  // THEN 1 kg vehicles are refused (0.6 m clearance plus the 0.2 m funnel end do not fit),
  //      30 g ones are not: their clearance is 0.6 m (0.03)^(1/3) = 0.186 m, and the lower
  //      separation funnel keeps exactly that distance; a clearance given still wins.
  EXPECT_FALSE(generate_scenario(heavy, &error).has_value());
  EXPECT_THAT(error, HasSubstr("above the clearance 0.6 m"));
  EXPECT_NEAR(clearance_of(light), 0.18643, 1e-5);
  EXPECT_NEAR(vehicle_clearance(5.0), 1.026, 1e-3);
  const Scenario s = generate_ok(light);
  FormationSurvey survey;
  ASSERT_TRUE(survey_formation(s, survey, &error)) << error;
  EXPECT_LT(survey.min_distance, 0.8);
  EXPECT_NEAR(survey.min_distance - s.constraints.separation_lower.start, clearance_of(light), 1e-12);
  EXPECT_FALSE(generate_scenario(told, &error).has_value());
}

TEST(GenerateScenario, DefaultSpreadSeparatesTheTeamTheCablesAloneWouldCrowd) {
  // GIVEN the default box and N = 6 WHEN generated with spread 0 and the default 0.5
  // THEN without spread the cables hang vertically and the closest UAVs are as close as
  //      their attachment points (0.45 m: no room for the lower separation funnel above the
  //      0.6 m clearance), while the default spread pushes them beyond 1.4 m; the cables
  //      lean atan(0.5) = 26.6 deg on this gentle path.
  TeamSpec spec = team(6);
  spec.formation.spread = 0.0;
  std::string error;
  EXPECT_FALSE(generate_scenario(spec, &error).has_value());
  const Scenario s = generate_ok(team(6));
  FormationSurvey survey;
  ASSERT_TRUE(survey_formation(s, survey, &error)) << error;
  EXPECT_GT(survey.min_distance, 1.4);
  EXPECT_NEAR(survey.max_cable_angle * 180 / M_PI, 26.57, 0.1);
}

// ---- `cotrans init`: the written file is the generated scenario.

void expect_same_scenario(const Scenario& a, const Scenario& b) {
  const int N = a.model.num_uavs();
  ASSERT_EQ(b.model.num_uavs(), N);
  EXPECT_EQ(a.model.gravity, b.model.gravity);
  EXPECT_EQ(a.duration, b.duration);
  EXPECT_EQ(a.model.payload.mass, b.model.payload.mass);
  EXPECT_EQ(a.model.payload.inertia, b.model.payload.inertia);
  for (int i = 0; i < N; ++i) {
    const size_t ui = static_cast<size_t>(i);
    const QuadrotorModel& qa = a.model.quadrotors[ui];
    const QuadrotorModel& qb = b.model.quadrotors[ui];
    EXPECT_EQ(qa.mass, qb.mass);
    EXPECT_EQ(qa.inertia, qb.inertia);
    EXPECT_EQ(qa.max_thrust, qb.max_thrust);
    EXPECT_EQ(qa.cable_length, qb.cable_length);
    EXPECT_EQ(qa.attachment, qb.attachment) << i;
    EXPECT_LT((a.initial.cable_direction[ui] - b.initial.cable_direction[ui]).norm(), 1e-15);
    EXPECT_EQ(a.initial.uav_euler[ui], b.initial.uav_euler[ui]);
    EXPECT_EQ(a.initial.uav_velocity[ui], b.initial.uav_velocity[ui]);
    EXPECT_EQ(a.initial.uav_angular_velocity[ui], b.initial.uav_angular_velocity[ui]);
  }
  EXPECT_EQ(a.initial.payload_position, b.initial.payload_position);
  EXPECT_EQ(a.initial.payload_euler, b.initial.payload_euler);
  EXPECT_EQ(a.initial.payload_velocity, b.initial.payload_velocity);
  EXPECT_EQ(a.initial.payload_angular_velocity, b.initial.payload_angular_velocity);
  EXPECT_EQ(a.integrator.kind, b.integrator.kind);
  EXPECT_EQ(a.integrator.dt, b.integrator.dt);
  EXPECT_EQ(a.simulation.control_rate, b.simulation.control_rate);
  EXPECT_EQ(a.simulation.mode, b.simulation.mode);
  EXPECT_EQ(a.simulation.output_rate, b.simulation.output_rate);
  EXPECT_EQ(a.reference.payload_position, b.reference.payload_position);
  EXPECT_EQ(a.reference.payload_euler, b.reference.payload_euler);
  EXPECT_EQ(a.reference.uav_yaw, b.reference.uav_yaw);
  const FormationSpec& fa = a.reference.formation;
  const FormationSpec& fb = b.reference.formation;
  EXPECT_EQ(fa.rule, fb.rule);
  EXPECT_EQ(fa.spread, fb.spread);
  EXPECT_EQ(fa.nominal_inertia, fb.nominal_inertia);
  EXPECT_EQ(fa.filter_bandwidth, fb.filter_bandwidth);
  EXPECT_EQ(fa.filter_order, fb.filter_order);
  EXPECT_EQ(fa.hover_distance, fb.hover_distance);
  for (auto [x, y] : {std::pair{&a.constraints.payload, &b.constraints.payload},
                      std::pair{&a.constraints.uav, &b.constraints.uav},
                      std::pair{&a.constraints.separation_upper, &b.constraints.separation_upper},
                      std::pair{&a.constraints.separation_lower, &b.constraints.separation_lower}}) {
    EXPECT_EQ(x->start, y->start);
    EXPECT_EQ(x->end, y->end);
    EXPECT_EQ(x->rate, y->rate);
  }
  EXPECT_EQ(a.controller.variant, b.controller.variant);
  std::vector<std::vector<double>> pa, pb;
  for_each_controller_param(a.controller, [&](std::string_view, const std::vector<double>& v) { pa.push_back(v); });
  for_each_controller_param(b.controller, [&](std::string_view, const std::vector<double>& v) { pb.push_back(v); });
  EXPECT_EQ(pa, pb);
  EXPECT_EQ(a.payload_shape.kind, b.payload_shape.kind);
  EXPECT_EQ(a.payload_shape.box_sides, b.payload_shape.box_sides);
  EXPECT_EQ(a.payload_shape.vertices, b.payload_shape.vertices);
  EXPECT_EQ(a.payload_shape.height, b.payload_shape.height);
  EXPECT_EQ(a.obstacles.size(), b.obstacles.size());
}

int run(const std::string& command, std::string* out = nullptr) {
  FILE* p = popen(command.c_str(), "r");
  if (!p) return -1;
  std::string text;
  char buf[4096];
  size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) text.append(buf, n);
  const int status = pclose(p);
  if (out) *out = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class CotransInit : public testing::TempDirTest {};

TEST_F(CotransInit, WrittenFileLoadsBackAsTheGeneratedScenario) {
  // GIVEN `cotrans init 5 --out FILE` and `cotrans init 4 --shape prism` (stdout)
  // WHEN the files are loaded with io::load_scenario_file / load_scenario_string
  // THEN each is exactly generate_scenario()'s Scenario (every number round-trips), and
  //      `cotrans check` accepts the file; an existing file is not replaced without --force.
  const std::string file = (dir_ / "team5.yaml").string();
  ASSERT_EQ(run(std::string(COTRANS_CLI) + " init 5 --out " + file), 0);
  Scenario loaded;
  const auto e = io::load_scenario_file(file, loaded);
  ASSERT_FALSE(e.has_value()) << e->to_string();
  expect_same_scenario(generate_ok(team(5)), loaded);
  std::string check;
  EXPECT_EQ(run(std::string(COTRANS_CLI) + " check " + file + " 2>&1", &check), 0) << check;
  EXPECT_EQ(run(std::string(COTRANS_CLI) + " init 5 --out " + file + " 2>/dev/null"), 2);
  EXPECT_EQ(run(std::string(COTRANS_CLI) + " init 5 --force --out " + file), 0);

  std::string text;
  ASSERT_EQ(run(std::string(COTRANS_CLI) + " init 4 --shape prism", &text), 0);
  EXPECT_THAT(text, HasSubstr("# 4 quadrotors carrying one prism payload"));
  Scenario from_stdout;
  const auto e2 = io::load_scenario_string(text, "stdout.yaml", from_stdout);
  ASSERT_FALSE(e2.has_value()) << e2->to_string();
  expect_same_scenario(generate_ok(team(4, TeamSpec::Shape::kPrism)), from_stdout);
  EXPECT_EQ(run(std::string(COTRANS_CLI) + " init 2 2>/dev/null"), 2);
}

}  // namespace
}  // namespace cotrans
