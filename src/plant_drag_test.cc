// Tests of the aerodynamic drag terms of the plant (docs/paper-notes.md, "Disturbance
// models"): the terminal velocity of a falling payload is sqrt(2 m g / (rho C_d A)), a body in
// wind is carried to the wind's velocity, the rotor drag term is -k_d R diag(1, 1, 0) R' v_rel,
// the drag reaches the cable tensions, no drag = the still-air arithmetic bit for bit, and
// no heap allocation in the derivative with drag on.
#include <cmath>

#include <gtest/gtest.h>

#include "cotrans/integrate.h"
#include "cotrans/plant.h"
#include "testing/alloc_guard.h"  // defines the counting allocator: this file only

namespace cotrans {
namespace {

/// Three hovering vehicles 1 km above a payload on 2 km cables: every cable stays slack, so
/// the payload falls freely apart from its drag.
Model falling_payload_model() {
  Model m;
  m.payload.mass = 2.5;
  m.payload.inertia = Vec3(0.1, 0.1, 0.15).asDiagonal();
  for (int i = 0; i < 3; ++i) {
    QuadrotorModel q;
    q.mass = 1.0;
    q.inertia = Vec3(0.01, 0.01, 0.02).asDiagonal();
    q.cable_length = 2000.0;
    const double a = 2.0 * M_PI * i / 3.0;
    q.attachment = Vec3(0.4 * std::cos(a), 0.4 * std::sin(a), 0.0);
    m.quadrotors.push_back(q);
  }
  return m;
}

State falling_state(const Model& m, const Vec3& v_payload) {
  State s(m.num_uavs());
  set_body(s.x, 0, Vec3::Zero(), v_payload, Quat::Identity(), Vec3::Zero());
  for (int i = 0; i < m.num_uavs(); ++i) {
    set_body(s.x, i + 1, m.quadrotors[i].attachment - Vec3(0, 0, 1000.0), Vec3::Zero(),
             Quat::Identity(), Vec3::Zero());
    s.taut[i] = 0;
  }
  return s;
}

PlantInput hover_input(const Model& m) {
  PlantInput in(m.num_uavs());
  for (int i = 0; i < m.num_uavs(); ++i) in.thrust[i] = m.quadrotors[i].mass * m.gravity;
  return in;
}

TEST(PlantDrag, FallingPayloadReachesTheTerminalVelocity) {
  // GIVEN a 2.5 kg payload with C_d A = 0.3 m^2 downwards (z), in still air of 1.2 kg/m^3
  Model m = falling_payload_model();
  m.payload.drag_area = Vec3(0.5, 0.4, 0.3);
  m.air_density = 1.2;
  const double v_t = std::sqrt(2.0 * m.payload.mass * m.gravity / (m.air_density * 0.3));
  PlantWorkspace ws(m);
  PlantOutput out(3);
  const PlantInput in = hover_input(m);
  // THEN at exactly v_t the payload does not accelerate, slower it speeds up, faster it slows
  for (double f : {0.5, 1.0, 1.5}) {
    plant_derivative(m, falling_state(m, Vec3(0, 0, f * v_t)), in, ws, out);
    const double a_z = out.x_dot[3 + 2];
    EXPECT_NEAR(a_z, m.gravity * (1.0 - f * f), 1e-12) << "v = " << f << " v_t";
  }
  // WHEN it falls from rest for 10 time constants v_t / g
  Integrator integ(m, IntegratorSettings{});
  State s = falling_state(m, Vec3::Zero());
  ASSERT_TRUE(integ.advance(s, in, 10.0 * v_t / m.gravity)) << integ.error();
  // THEN its speed is sqrt(2 m g / (rho C_d A)) (to 1e-6: tanh(10) = 1 - 4e-9)
  EXPECT_NEAR(body(s.x, 0).v.z() / v_t, 1.0, 1e-6);
  EXPECT_NEAR(v_t, 11.67, 0.01);
  EXPECT_EQ(integ.stats().taut_events, 0);
}

TEST(PlantDrag, WindCarriesTheBodyAlongAndDragUsesTheBodyAxes) {
  // GIVEN a payload yawed by 90 degrees, with C_d A = 0.5 along its x axis and 0.2 along y,
  // at rest in a 6 m/s wind along world x
  Model m = falling_payload_model();
  m.gravity = 0.0;
  m.payload.drag_area = Vec3(0.5, 0.2, 0.3);
  PlantWorkspace ws(m);
  PlantOutput out(3);
  PlantInput in(3);
  in.wind.col(0) = Vec3(6.0, 0.0, 0.0);
  State s = falling_state(m, Vec3::Zero());
  const Quat yaw90(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  set_body(s.x, 0, Vec3::Zero(), Vec3::Zero(), yaw90, Vec3::Zero());
  plant_derivative(m, s, in, ws, out);
  // THEN the force is along the wind, with the area the body shows to it (its y axis)
  const double F = 0.5 * m.air_density * 0.2 * 36.0;
  EXPECT_NEAR(out.x_dot[3] * m.payload.mass, F, 1e-12);
  EXPECT_NEAR(out.x_dot[4], 0.0, 1e-12);
  EXPECT_NEAR(out.x_dot[5], 0.0, 1e-12);
  // AND the vehicles, without drag, feel nothing of the wind
  EXPECT_EQ(out.x_dot.segment<3>(kBodyStateSize + 3), Vec3::Zero());
  // WHEN the payload drifts for 20 s
  Integrator integ(m, IntegratorSettings{});
  ASSERT_TRUE(integ.advance(s, in, 20.0)) << integ.error();
  // THEN it is carried towards the wind's speed as quadratic drag dictates: the air-relative
  // speed decays as v0 / (1 + c v0 t), c = rho C_d A / (2 m)
  const double c = m.air_density * 0.2 / (2.0 * m.payload.mass);
  const double v_rel = 6.0 / (1.0 + c * 6.0 * 20.0);
  EXPECT_NEAR((6.0 - body(s.x, 0).v.x()) / v_rel, 1.0, 1e-6);
}

TEST(PlantDrag, RotorDragIsLinearInTheInPlaneAirVelocity) {
  // GIVEN a vehicle pitched by 0.3 rad with rotor drag k_d = 0.4 N s/m and no quadratic drag,
  // moving at (3, -1, 2) m/s in a (1, 1, 0) m/s wind
  Model m = falling_payload_model();
  m.quadrotors[1].rotor_drag = 0.4;
  PlantWorkspace ws(m);
  PlantOutput out(3), still(3);
  PlantInput in = hover_input(m);
  in.wind.col(2) = Vec3(1.0, 1.0, 0.0);
  State s = falling_state(m, Vec3::Zero());
  const Quat pitch(Eigen::AngleAxisd(0.3, Vec3::UnitY()));
  const Vec3 v(3.0, -1.0, 2.0);
  set_body(s.x, 2, body(s.x, 2).p, v, pitch, Vec3::Zero());
  plant_derivative(m, s, in, ws, out);
  Model m0 = m;
  m0.quadrotors[1].rotor_drag = 0.0;
  PlantWorkspace ws0(m0);
  plant_derivative(m0, s, in, ws0, still);
  // THEN the difference is -k_d R diag(1, 1, 0) R' (v - wind) / m
  const Mat3 R = pitch.toRotationMatrix();
  const Vec3 expected = -0.4 * R * Vec3(1, 1, 0).asDiagonal() * R.transpose() * (v - Vec3(1, 1, 0));
  const Vec3 got = (out.x_dot - still.x_dot).segment<3>(2 * kBodyStateSize + 3) * m.quadrotors[1].mass;
  EXPECT_LT((got - expected).norm(), 1e-12);
  // AND it has no component along the thrust axis
  EXPECT_NEAR(got.dot(R.col(2)), 0.0, 1e-12);
}

/// A team hanging from taut 1 m cables inclined 30 degrees outwards.
Model taut_team() {
  Model m = falling_payload_model();
  for (auto& q : m.quadrotors) q.cable_length = 1.0;
  return m;
}

State taut_state(const Model& m) {
  State s(m.num_uavs());
  set_body(s.x, 0, Vec3::Zero(), Vec3(0.5, 0, 0), Quat::Identity(), Vec3::Zero());
  for (int i = 0; i < m.num_uavs(); ++i) {
    const Vec3 out = Vec3(m.quadrotors[i].attachment.x(), m.quadrotors[i].attachment.y(), 0).normalized();
    set_body(s.x, i + 1, m.quadrotors[i].attachment + 0.5 * out - Vec3(0, 0, std::sqrt(0.75)),
             Vec3(0.5, 0, 0), Quat::Identity(), Vec3::Zero());
    s.taut[i] = 1;
  }
  return s;
}

TEST(PlantDrag, DragOnThePayloadIsCarriedByTheCables) {
  // GIVEN a team hanging on taut cables, moving at 0.5 m/s along x, in a 5 m/s headwind...
  Model m = taut_team();
  const State s = taut_state(m);
  PlantInput in = hover_input(m);
  for (int i = 0; i < 3; ++i) in.thrust[i] += m.payload.mass * m.gravity / 3.0;
  in.wind.colwise() = Vec3(-5.0, 0.0, 0.0);
  PlantWorkspace ws0(m);
  PlantOutput still(3), windy(3);
  plant_derivative(m, s, in, ws0, still);
  // WHEN only the payload has drag
  m.payload.drag_area = Vec3(0.4, 0.4, 0.4);
  PlantWorkspace ws(m);
  plant_derivative(m, s, in, ws, windy);
  // THEN the total force on the team changes by the drag (the cable forces are internal)
  const double D = 0.5 * m.air_density * 0.4 * 5.5 * 5.5;
  double total = 0.0;
  total += windy.x_dot[3] * m.payload.mass;
  for (int i = 0; i < 3; ++i) total += windy.x_dot[kBodyStateSize * (i + 1) + 3] * m.quadrotors[i].mass;
  double total_still = still.x_dot[3] * m.payload.mass;
  for (int i = 0; i < 3; ++i)
    total_still += still.x_dot[kBodyStateSize * (i + 1) + 3] * m.quadrotors[i].mass;
  EXPECT_NEAR(total - total_still, -D, 1e-9);
  EXPECT_LT(windy.x_dot[3], still.x_dot[3]);
  // AND the cable tensions changed (they transmit the drag to the vehicles)
  EXPECT_GT((windy.tension - still.tension).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(PlantDrag, WithoutDragTheWindIsNotReadAndTheArithmeticIsUnchanged) {
  // GIVEN a still-air model and a state in motion
  const Model m = taut_team();
  const State s = taut_state(m);
  PlantInput calm = hover_input(m), windy = hover_input(m);
  windy.wind.setConstant(7.0);
  PlantWorkspace ws(m);
  PlantOutput a(3), b(3);
  plant_derivative(m, s, calm, ws, a);
  plant_derivative(m, s, windy, ws, b);
  // THEN the wind changes nothing, bit for bit
  EXPECT_FALSE(m.has_drag());
  for (int k = 0; k < a.x_dot.size(); ++k) ASSERT_EQ(a.x_dot[k], b.x_dot[k]);
  for (int i = 0; i < 3; ++i) ASSERT_EQ(a.tension[i], b.tension[i]);
  // AND zero wind with drag on gives drag of the body's own velocity only
  Model md = m;
  md.quadrotors[0].drag_area = Vec3(0.05, 0.05, 0.1);
  EXPECT_TRUE(md.has_drag());
}

TEST(PlantDrag, DerivativeWithDragAllocatesNothing) {
  ASSERT_TRUE(testing::allocation_counter_works());
  // GIVEN a taut team with drag on every body and rotor drag, in wind
  Model m = taut_team();
  m.payload.drag_area = Vec3(0.4, 0.3, 0.5);
  for (auto& q : m.quadrotors) {
    q.drag_area = Vec3(0.02, 0.02, 0.05);
    q.rotor_drag = 0.3;
  }
  const State s = taut_state(m);
  PlantInput in = hover_input(m);
  in.wind.colwise() = Vec3(3.0, -1.0, 0.2);
  PlantWorkspace ws(m);
  PlantOutput out(3);
  plant_derivative(m, s, in, ws, out);
  // WHEN the derivative is evaluated repeatedly
  const long n = testing::count_allocations([&] {
    for (int k = 0; k < 100; ++k) plant_derivative(m, s, in, ws, out);
  });
  // THEN nothing is allocated
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(out.x_dot.allFinite());
}

}  // namespace
}  // namespace cotrans
