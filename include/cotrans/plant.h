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
#include <vector>

#include <Eigen/Core>

#include "cotrans/model.h"
#include "cotrans/state.h"

namespace cotrans {

/// Inputs to the plant, held over an integration step.
struct PlantInput {
  Eigen::VectorXd thrust;   ///< F_i commanded, before saturation (N)  [N]
  Eigen::Matrix3Xd torque;  ///< tau_i, body frames (3 x N)  [N m]
  Eigen::Matrix4Xd rotor_speed;  ///< used instead when model.rotor_level(): (4 x N) [rad/s]
  /// Wind velocity at each body, world frame (3 x (N+1)): column 0 the payload, column i
  /// vehicle i [m/s]. Zeros = still air. Acts only through the drag terms of the model.
  Eigen::Matrix3Xd wind;
  explicit PlantInput(int num_uavs = 0);
};

/// Scratch sized once from the model; no allocation afterwards. A workspace belongs to the
/// model it was built from (it caches the inverse inertias).
struct PlantWorkspace {
  explicit PlantWorkspace(const Model& model);
  // (implementation-defined members)
  /// N x N Delassus matrix of the cable set (leading m x m used). Formed only when the set
  /// has m <= kDenseLcpMaxCables cables; larger sets solve the LCP in the low-rank form
  /// A = diag(1/m_i) + B' W B (lcp_d, lcp_B, lcp_S0 = W^-1 = blockdiag(m_L I, J_L)), O(m).
  Eigen::MatrixXd A;
  Eigen::VectorXd b, T, w;  ///< LCP data and solution over the cable set (leading m)
  Eigen::MatrixXd scratch_mat;  ///< LCP: Cholesky factor of the free set
  Eigen::VectorXd scratch_vec;  ///< LCP: right-hand side / solution of the free set
  Eigen::VectorXi index;  ///< cable set: index[j] = cable of LCP row j
  Eigen::Matrix3Xd n;    ///< unit cable directions, world (3 x N)
  Eigen::VectorXd length, length_rate;  ///< L_i = |a_i - p_i| and dL_i/dt (N)
  Eigen::Matrix3Xd e_L;  ///< e_i = R_WL' n_i, the paper's e_i, payload frame (3 x N)
  Eigen::Matrix3Xd c_L;  ///< r_i x e_i, payload frame (3 x N)
  Eigen::Matrix3Xd u_L;  ///< J_L^-1 (r_i x e_i): payload angular accel. per unit tension
  Eigen::VectorXd accel_free;  ///< L_i'' with every tension zero (N)
  Eigen::VectorXi lcp_free, lcp_members;  ///< LCP scratch (N)
  Eigen::Matrix<double, 6, Eigen::Dynamic> lcp_B;  ///< column a = (n_i; c_i), i = index[a]
  Eigen::VectorXd lcp_d;     ///< 1 / m_i of LCP row a (low-rank form)
  Eigen::VectorXd lcp_diag;  ///< diag(A) of LCP row a (low-rank form)
  Eigen::Matrix<double, 6, 6> lcp_S0;  ///< W^-1 = blockdiag(m_L I_3, J_L) (low-rank form)
  Eigen::VectorXd inv_mass;  ///< 1 / m_i per quadrotor (N)
  std::vector<Mat3> inertia_inv;  ///< J^-1 per body: [0] payload, [i] quadrotor i
  int lcp_max_pivots = 0;  ///< fallback bound of the LCP pivoting (set by the ctor)
  bool drag = false;       ///< model.has_drag() (set by the ctor)
};

/// Largest cable set whose tension (and impulse) LCP is solved with the dense N x N Delassus
/// matrix (ws.A); larger sets use the equivalent low-rank form (same results to rounding).
inline constexpr int kDenseLcpMaxCables = 6;

/// What the derivative evaluation reports besides x_dot.
struct PlantOutput {
  Eigen::VectorXd x_dot;        ///< d/dt of State::x
  Eigen::VectorXd tension;      ///< T_i (N), 0 for a slack cable
  Eigen::VectorXd thrust_applied;  ///< sat(F_i) (N)
  Eigen::Matrix3Xd torque_applied; ///< tau_i actually applied (3 x N)
  int lcp_pivots = 0;       ///< rigid cables: principal pivots the tension LCP took
  /// false when the tension LCP failed (non-finite data or pivot bound): the tensions and
  /// x_dot are then NaN, so an integrator's finiteness check reports it.
  bool lcp_ok = true;
  explicit PlantOutput(int num_uavs = 0);
};

/// (model, state, input) => (x_dot, tensions). Pure, no allocation.
/// Inputs: state.x (13 (N+1)), state.taut (N); input.thrust (N) and input.torque (3 x N), or
/// input.rotor_speed (4 x N) when model.rotor_level(). Outputs: every field of `out`, which
/// must be sized for N (PlantOutput(N)). Quaternions need not be exactly unit: rotations use
/// the normalised quaternion, q_dot = 1/2 q (x) (0, w) the stored one.
/// Saturation: F_i is clamped to [0, F_Mi]; rotor speeds to [0, max_speed] and then the
/// resulting thrust to [0, F_Mi]. A non-finite F_i (or rotor speed) is not clamped: the
/// applied thrust is NaN, hence x_dot is non-finite and the integrator reports the failure.
/// Rigid cables: the tensions solve the N x N LCP
///   w = A T + b >= 0, T >= 0, T' w = 0 over the taut set, with w = -(g'' + 2 b g' + b^2 g)
/// and g_i = |a_i - p_i| - l_i; slack cables carry no tension.
/// Elastic cables: T_i = max(0, k (L - l) + c L') for L > l, else 0.
/// Drag (model.has_drag()): on each body -1/2 rho |v_rel| R diag(C_d A) R' v_rel, plus on each
/// vehicle -k_d R diag(1, 1, 0) R' v_rel, with v_rel = v - input.wind.col(body), at the
/// centre of mass (no aerodynamic moment). Without drag the wind is not read.
void plant_derivative(const Model& model, const State& state, const PlantInput& input,
                      PlantWorkspace& ws, PlantOutput& out);

/// Cable length excess g_i = L_i - l_i and its rate, for every cable (no allocation when
/// g and g_dot already have size N; they are resized otherwise).
void cable_kinematics(const Model& model, const Eigen::VectorXd& x, Eigen::VectorXd& g,
                      Eigen::VectorXd& g_dot);

/// Inelastic impulses: for every cable at full length (g_i >= -slack_threshold) that is
/// taut or stretching, solve one joint velocity-level LCP so that afterwards no such
/// cable stretches (g_dot_i <= 0, impulse >= 0, complementary). Marks those cables taut.
/// Conserves linear and angular momentum, never adds kinetic energy. Returns the number of
/// cables that received a positive impulse, or -1 if the impulse LCP failed (state unchanged).
/// Impulses are stored in ws.T[j] for cable ws.index[j], j < number of candidates (ws.b is -g').
int resolve_cable_impulses(const Model& model, State& state, PlantWorkspace& ws);

/// Invariants of the whole system (payload + UAVs), for conservation checks.
struct SystemInvariants {
  Vec3 linear_momentum = Vec3::Zero();   ///< sum m v, world [kg m/s]
  Vec3 angular_momentum = Vec3::Zero();  ///< about the world origin, world [kg m^2/s]
  double kinetic_energy = 0.0;           ///< translational + rotational [J]
  double potential_energy = 0.0;         ///< gravity, -sum m g z (z down) [J]
};
SystemInvariants system_invariants(const Model& model, const Eigen::VectorXd& x);

}  // namespace cotrans
