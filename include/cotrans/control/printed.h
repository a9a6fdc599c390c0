#pragma once
// Section IV of the paper exactly as printed (controller variant kPrinted), Steps 1-9,
// and the pieces of it that are worth testing on their own. See src/control/printed.cc for
// the list of interpretations (also in docs/paper-notes.md, "Controller — printed variant").
#include <Eigen/Core>

#include "cotrans/control/controller.h"
#include "cotrans/rotation.h"

namespace cotrans {

/// Thrust magnitude and desired roll/pitch from u_i, eqs. (85)-(87), literally:
///   F = ||u||, phi_d = arcsin((u1 s psi_d - u2 c psi_d)/||u||),
///   theta_d = arctan((u1 c psi_d + u2 s psi_d)/u3)   (arctan, not atan2).
/// u = 0 gives F = phi_d = theta_d = 0 (the printed formulas are 0/0 there).
struct ThrustAttitude {
  double F = 0.0;
  double phi_d = 0.0;
  double theta_d = 0.0;
};
ThrustAttitude thrust_and_attitude(const Vec3& u, double psi_d);

/// Remark 8 inverted: rotor speeds squared (front, right, rear, left) for thrust F and body
/// torque tau, with F = v sum w_k^2, tau_phi = l v (w4^2 - w2^2), tau_theta = l v (w3^2 - w1^2),
/// tau_psi = d (w1^2 - w2^2 + w3^2 - w4^2) (docs/notation.md). May be negative.
Eigen::Vector4d rotor_speeds_squared(double F, const Vec3& tau, double arm_length,
                                     double thrust_factor, double drag_factor);

/// Eqs. (3), (4), (66) and d/dt (66) at one attitude, sharing one set of sines and cosines
/// (the same matrices as rotation.h's rotation_zyx, gamma_matrix, psi_matrix and
/// psi_matrix_dot). Psi^T Psi = [1 0 -s theta; 0 1 0; -s theta 0 1], so the induced 2-norm
/// of Psi is sqrt(1 + |sin theta|).
struct EulerKinematics {
  double sf = 0.0, cf = 1.0, st = 0.0, ct = 1.0;  ///< sin/cos of phi and theta
  Mat3 Gamma;        ///< Eq. (4)
  Mat3 Psi;          ///< Eq. (66)
  double Psi_norm;   ///< ||Psi||_2
  Mat3 Psi_dot(const Vec3& Theta_dot) const;  ///< d/dt Psi for the given Theta_dot
  Mat3 R(double psi) const;                   ///< Eq. (3)
};
EulerKinematics euler_kinematics(const Vec3& Theta);

/// Induced 2-norm of a 3 x 3 matrix (largest singular value), as the paper's ||.|| of
/// matrices in (77) and (89). No allocation.
double spectral_norm(const Mat3& A);

/// The printed law, Steps 1-9. Same contract as controller_step.
void printed_step(const ControllerParams& params, const ControllerModel& model,
                  const ReferenceSample& ref, const Measurement& meas,
                  const Eigen::VectorXd& estimates, ControllerWorkspace& ws,
                  ControllerOutput& out);

}  // namespace cotrans
