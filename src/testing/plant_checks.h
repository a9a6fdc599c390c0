#pragma once
// Measurements the plant tests make of a derivative, independent of how the plant computes
// it (not part of the library). Header-only; any number of translation units may include it.
#include <algorithm>

#include <Eigen/Core>

#include "cotrans/model.h"
#include "cotrans/plant.h"
#include "cotrans/state.h"

namespace cotrans::testing {

/// g_i'' by a central difference of g_i'(x) along x_dot (the state's flow), h = 1e-6:
/// independent of the Delassus matrix and the free accelerations the plant builds.
inline Eigen::VectorXd g_ddot_fd(const Model& model, const Eigen::VectorXd& x,
                                 const Eigen::VectorXd& x_dot) {
  const double h = 1e-6;
  const int N = model.num_uavs();
  Eigen::VectorXd g(N), gp(N), gm(N);
  cable_kinematics(model, x + h * x_dot, g, gp);
  cable_kinematics(model, x - h * x_dot, g, gm);
  return (gp - gm) / (2.0 * h);
}

/// Mass and inertia of body k (0 the payload, k >= 1 quadrotor k - 1).
inline double body_mass(const Model& m, int k) {
  return k == 0 ? m.payload.mass : m.quadrotors[k - 1].mass;
}
inline const Mat3& body_inertia(const Model& m, int k) {
  return k == 0 ? m.payload.inertia : m.quadrotors[k - 1].inertia;
}

/// Newton and Euler for the whole team: the residuals of sum m_k a_k = external forces and
/// of dH/dt = external moments about the world origin (cable forces are internal: they pull
/// along the line UAV-attachment), relative to the size of the terms.
inline double whole_team_residual(const Model& model, const State& s, const PlantOutput& out) {
  const int N = model.num_uavs();
  Vec3 force = Vec3::Zero(), force_ext = Vec3::Zero();
  Vec3 H_dot = Vec3::Zero(), moment_ext = Vec3::Zero();
  double scale = 0.0;
  for (int k = 0; k <= N; ++k) {
    const BodyView b = body(s.x, k);
    const double m = body_mass(model, k);
    const Mat3& J = body_inertia(model, k);
    const Vec3 a = out.x_dot.segment<3>(kBodyStateSize * k + 3);
    const Vec3 w_dot = out.x_dot.segment<3>(kBodyStateSize * k + 10);
    const Mat3 R = b.R();
    force += m * a;
    H_dot += m * b.p.cross(a) + R * (J * w_dot + b.w.cross(J * b.w));
    Vec3 f = m * model.gravity * Vec3::UnitZ();
    if (k > 0) {
      f -= out.thrust_applied[k - 1] * R.col(2);
      moment_ext += R * out.torque_applied.col(k - 1);
    }
    force_ext += f;
    moment_ext += b.p.cross(f);
    scale += m * (a.norm() + model.gravity) * (1.0 + b.p.norm());
  }
  return std::max((force - force_ext).norm(), (H_dot - moment_ext).norm()) / scale;
}

}  // namespace cotrans::testing
