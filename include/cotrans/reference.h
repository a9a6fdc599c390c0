#pragma once
// References of time with exact derivatives, the desired formation and the constraint
// bounds Omega(t). Filled in place, no allocation after construction.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cotrans/rotation.h"

namespace cotrans {

/// Highest time derivative carried for every reference signal (index 0 = value).
inline constexpr int kRefOrder = 4;
using RefJet3 = Eigen::Matrix<double, 3, kRefOrder + 1>;   ///< column k = k-th derivative
using RefJet1 = Eigen::Matrix<double, 1, kRefOrder + 1>;

/// Omega(t) = (start - end) exp(-rate t) + end, for one constraint family.
struct BoundSpec {
  double start = 1.0;
  double end = 0.1;
  double rate = 0.1;
};
/// Values and derivatives of Omega at t (index k = k-th derivative).
RefJet1 bound_jet(const BoundSpec& spec, double t);

/// The four constraint families of (11)-(13).
struct ConstraintSpec {
  BoundSpec payload{7.8, 0.2, 0.4};           ///< Omega_dHL of (11)
  BoundSpec uav{7.8, 0.2, 0.4};               ///< Omega_dHi of (12)
  BoundSpec separation_upper{2.0, 0.1, 0.1};  ///< Omega_Hij of (13)
  BoundSpec separation_lower{1.8, 0.1, 0.15}; ///< Omega_Wij of (13)
};

enum class FormationRule { kLookahead, kBalanced };

/// How the desired cable directions e_di (and so p_di) are made.
struct FormationSpec {
  FormationRule rule = FormationRule::kLookahead;
  double phi = 0.35;        ///< Section V's varphi_i (lookahead rule)
  double lookahead = 2.0;   ///< Section V's varpi_dL,i [s] (lookahead rule)
  double spread = 0.0;      ///< balanced rule: internal force fraction of m_L g / N
};

/// Reference trajectories as expressions of t (parsed and differentiated exactly).
struct ReferenceSpec {
  std::array<std::string, 3> payload_position{"0", "0", "0"};  ///< x_dL, y_dL, z_dL
  std::array<std::string, 3> payload_euler{"0", "0", "0"};     ///< phi_dL, theta_dL, psi_dL
  std::vector<std::string> uav_yaw{"0"};  ///< psi_di: one for all, or one per vehicle
  FormationSpec formation;
};

/// Everything the controller needs from the references at one instant.
struct ReferenceSample {
  double t = 0.0;
  RefJet3 p_dL;                  ///< payload position reference and derivatives
  RefJet3 Theta_dL;              ///< payload attitude reference (phi, theta, psi) and derivatives
  std::vector<RefJet1> psi_di;   ///< UAV yaw references
  std::vector<RefJet3> p_di;     ///< desired UAV positions p_dL + R(Theta_dL) r_i - l_i e_di
  std::vector<RefJet3> e_di;     ///< desired cable directions, world frame, unit
  RefJet1 Omega_dHL, Omega_dHi, Omega_Hij, Omega_Wij;  ///< constraint bounds
  explicit ReferenceSample(int num_uavs = 0);
};

}  // namespace cotrans
