#pragma once
// State: what the plant integrates, one flat vector so every integrator can use it.
//
// Layout, body k = 0 (payload) and k = 1..N (quadrotor i = k):
//   x[13k + 0..2]   p_W_k     position of the centre of mass, world frame [m]
//   x[13k + 3..5]   v_W_k     velocity, world frame [m/s]
//   x[13k + 6..9]   q_WB_k    unit quaternion (w, x, y, z), body -> world
//   x[13k + 10..12] w_B_k     angular velocity, body frame [rad/s]
// The discrete part (which cables are taut) lives beside the vector in `taut`.
#include <vector>

#include <Eigen/Core>

#include "cotrans/model.h"

namespace cotrans {

inline constexpr int kBodyStateSize = 13;

struct State {
  double t = 0.0;
  Eigen::VectorXd x;        ///< size 13 (N + 1)
  std::vector<char> taut;   ///< per cable: 1 taut (in the constraint set), 0 slack

  explicit State(int num_uavs = 0);
  int num_uavs() const { return static_cast<int>(taut.size()); }
};

/// Typed read-only / writable views of one body's block of the state vector.
struct BodyView {
  Eigen::Map<const Vec3> p, v, w;
  Eigen::Map<const Eigen::Vector4d> q_coeffs;  ///< (w, x, y, z)
  Quat q() const { return Quat(q_coeffs[0], q_coeffs[1], q_coeffs[2], q_coeffs[3]); }
  Mat3 R() const { return q().normalized().toRotationMatrix(); }
};
BodyView body(const Eigen::VectorXd& x, int k);

void set_body(Eigen::VectorXd& x, int k, const Vec3& p, const Vec3& v, const Quat& q,
              const Vec3& w_body);

/// Normalises every quaternion block (projection back onto the unit sphere).
void normalize_quaternions(Eigen::VectorXd& x);

/// Initial condition of Section V: payload pose, and each UAV placed at
/// p_i = p_L + R_L r_i - l_i e_i(0) with e_i(0) a world-frame unit vector; all cables taut.
/// Velocities that would stretch a cable are made consistent by the plant's inelastic
/// cable impulse (resolve_cable_impulses), as when a slack cable becomes taut.
struct InitialCondition {
  Vec3 payload_position = Vec3::Zero();
  Vec3 payload_euler = Vec3::Zero();
  Vec3 payload_velocity = Vec3::Zero();          ///< world frame
  Vec3 payload_angular_velocity = Vec3::Zero();  ///< body frame
  std::vector<Vec3> cable_direction;  ///< e_i(0), world frame, UAV -> attachment, unit
  std::vector<Vec3> uav_euler;
  std::vector<Vec3> uav_velocity;          ///< world frame; empty = zero
  std::vector<Vec3> uav_angular_velocity;  ///< body frame; empty = zero
};
State make_initial_state(const Model& model, const InitialCondition& ic);

}  // namespace cotrans
