#pragma once
// Measurements the plant tests make of a derivative, independent of how the plant computes
// it (not part of the library). Header-only; any number of translation units may include it.
#include <Eigen/Core>

#include "cotrans/model.h"
#include "cotrans/plant.h"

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

}  // namespace cotrans::testing
