#pragma once
// The plant: eqs. (1)-(2) with N quadrotors, one rigid payload and N massless,
// inextensible cables that can go slack.
//
//   UAV i:   m_i a_i = -sat(F_i) R_i e_z + m_i g e_z + T_i n_i
//            J_i w_dot_i + w_i x J_i w_i = tau_i
//   payload: m_L a_L = m_L g e_z - sum_i T_i n_i
//            J_L w_dot_L + w_L x J_L w_L = sum_i r_i x (-T_i R_L^T n_i)
// with n_i the world-frame unit vector from UAV i to its attachment point
// (the paper's R(Theta_L) e_i) and T_i >= 0 the cable tension.
#include <Eigen/Core>

#include "cotrans/model.h"
#include "cotrans/state.h"

namespace cotrans {

/// Inputs to the plant, held over an integration step.
struct PlantInput {
  Eigen::VectorXd thrust;   ///< F_i commanded, before saturation (N)  [N]
  Eigen::Matrix3Xd torque;  ///< tau_i, body frames (3 x N)  [N m]
  Eigen::Matrix4Xd rotor_speed;  ///< used instead when model.rotor_level(): (4 x N) [rad/s]
  explicit PlantInput(int num_uavs = 0);
};

/// Scratch sized once from the model; no allocation afterwards.
struct PlantWorkspace {
  explicit PlantWorkspace(const Model& model);
  // (implementation-defined members)
  Eigen::MatrixXd A;     ///< N x N Delassus matrix of the cable set
  Eigen::VectorXd b, T, w;
  Eigen::MatrixXd scratch_mat;
  Eigen::VectorXd scratch_vec;
  Eigen::VectorXi index;
  Eigen::Matrix3Xd n;    ///< unit cable directions, world (3 x N)
  Eigen::VectorXd length, length_rate;
};

/// What the derivative evaluation reports besides x_dot.
struct PlantOutput {
  Eigen::VectorXd x_dot;        ///< d/dt of State::x
  Eigen::VectorXd tension;      ///< T_i (N), 0 for a slack cable
  Eigen::VectorXd thrust_applied;  ///< sat(F_i) (N)
  Eigen::Matrix3Xd torque_applied; ///< tau_i actually applied (3 x N)
  explicit PlantOutput(int num_uavs = 0);
};

/// (model, state, input) => (x_dot, tensions). Pure, no allocation.
/// Rigid cables: the tensions solve the N x N LCP
///   w = A T + b >= 0, T >= 0, T' w = 0 over the taut set, with w = -(g'' + 2 b g' + b^2 g)
/// and g_i = |a_i - p_i| - l_i; slack cables carry no tension.
/// Elastic cables: T_i = max(0, k (L - l) + c L') for L > l, else 0.
void plant_derivative(const Model& model, const State& state, const PlantInput& input,
                      PlantWorkspace& ws, PlantOutput& out);

/// Cable length excess g_i = L_i - l_i and its rate, for every cable (no allocation).
void cable_kinematics(const Model& model, const Eigen::VectorXd& x, Eigen::VectorXd& g,
                      Eigen::VectorXd& g_dot);

/// Inelastic impulses: for every cable at full length (g_i >= -slack_threshold) that is
/// taut or stretching, solve one joint velocity-level LCP so that afterwards no such
/// cable stretches (g_dot_i <= 0, impulse >= 0, complementary). Marks those cables taut.
/// Conserves linear and angular momentum, never adds kinetic energy. Returns the number of
/// cables that received a positive impulse.
int resolve_cable_impulses(const Model& model, State& state, PlantWorkspace& ws);

}  // namespace cotrans
