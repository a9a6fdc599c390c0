#pragma once
// Model: the physical system of eqs. (1)-(2), built once and then const.
// Everything is SI: m, kg, s, N, rad. Frames: see docs/notation.md.
#include <optional>
#include <string>
#include <vector>

#include "cotrans/rotation.h"

namespace cotrans {

/// Remark 8 rotor-level actuation of one quadrotor (front, right, rear, left rotors).
struct RotorModel {
  double arm_length = 0.2;      ///< l_i of Remark 8: rotor centre to vehicle centre [m]
  double thrust_factor = 1e-5;  ///< v_i of Remark 8: F = v_i * omega^2 [N s^2]
  double drag_factor = 1e-7;    ///< yaw torque factor of Remark 8 [N m s^2]
  double max_speed = 3000.0;    ///< per-rotor speed limit, omega in [0, max_speed] [rad/s]
};

struct PayloadModel {
  double mass = 2.0;          ///< m_L [kg]
  Mat3 inertia = Mat3::Identity();  ///< J_L, payload body frame [kg m^2]
  /// Quadratic drag: C_d A per axis of the payload body frame [m^2]; zero = no drag. The
  /// force is -1/2 rho |v_rel| R diag(C_d A) R' v_rel at the centre of mass, v_rel = v - wind
  /// (docs/paper-notes.md, "Disturbance models").
  Vec3 drag_area = Vec3::Zero();
};

struct QuadrotorModel {
  double mass = 1.0;                 ///< m_i [kg]
  Mat3 inertia = Mat3::Identity();   ///< J_i, vehicle body frame [kg m^2]
  double max_thrust = 75.0;          ///< F_Mi: thrust clamped to [0, F_Mi] [N]
  double cable_length = 2.5;         ///< l_i [m]
  Vec3 attachment = Vec3::Zero();    ///< r_i, payload body frame [m]
  std::optional<RotorModel> rotor;   ///< set: inputs are rotor speeds (Remark 8)
  /// Quadratic drag: C_d A per axis of the vehicle body frame [m^2] (as the payload's).
  Vec3 drag_area = Vec3::Zero();
  /// Linear rotor drag k_d [N s/m = kg/s]: the force -k_d R diag(1, 1, 0) R' v_rel (blade
  /// flapping and induced drag, proportional to the in-plane air-relative velocity).
  double rotor_drag = 0.0;
};

enum class CableKind { kRigid, kElastic };

/// How the cables are simulated.
struct CableSettings {
  CableKind kind = CableKind::kRigid;
  /// Rigid: Baumgarte stabilisation of the length constraint, g'' + 2 b g' + b^2 g = 0 [1/s].
  double baumgarte_rate = 20.0;
  /// Rigid: a taut cable becomes slack once it is shorter than l_i by this much [m]
  /// (hysteresis band; slack -> taut happens at exactly l_i, located as an event). 10 um:
  /// below it, a 1 ms step of noisy thrust (2 m/s^2 across a cable is 1 um) made cables
  /// chatter slack and taut at 250 Hz (docs/paper-notes.md, "Taut -> slack").
  double slack_threshold = 1e-5;
  /// Elastic: tension k (L - l) + c dL/dt while L > l, never negative.
  double stiffness = 1e5;  ///< k [N/m]
  double damping = 50.0;   ///< c [N s/m]
};

struct Model {
  double gravity = 9.81;  ///< g, along +z (z points down) [m/s^2]
  PayloadModel payload;
  std::vector<QuadrotorModel> quadrotors;
  CableSettings cables;
  double air_density = 1.225;  ///< rho [kg/m^3] (ISA sea level), for the drag terms

  int num_uavs() const { return static_cast<int>(quadrotors.size()); }
  bool rotor_level() const;  ///< true when every vehicle has a RotorModel
  /// True when some body has a nonzero drag term; false: the wind has no effect, and the
  /// plant evaluates exactly the still-air equations.
  bool has_drag() const;
};

/// Checks physical validity; returns an empty string if valid, else a message.
std::string validate(const Model& model);

}  // namespace cotrans
