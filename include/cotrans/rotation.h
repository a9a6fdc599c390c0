#pragma once
// Attitude conventions of the paper (see docs/notation.md):
//   z axis points down, ZYX Euler angles Theta = (phi, theta, psi),
//   R(Theta) of eq. (3) maps body-frame vectors to the world frame,
//   Gamma(Theta) of eq. (4) maps body angular velocity to Euler-angle rates.
// The plant integrates unit quaternions (no Euler singularity); Euler angles are
// derived for output and for the controller.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace cotrans {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

/// S(v) of Section I: S(a) b = a x b.
Mat3 skew(const Vec3& v);

/// Eq. (3): R(Theta) = Rz(psi) Ry(theta) Rx(phi), body -> world.
Mat3 rotation_zyx(const Vec3& euler);

/// Eq. (4): Theta_dot = Gamma(Theta) omega_body. Defined for |phi|,|theta| < pi/2.
Mat3 gamma_matrix(const Vec3& euler);

/// Eq. (66): Psi(Theta) = Gamma(Theta)^{-1}, omega_body = Psi(Theta) Theta_dot.
Mat3 psi_matrix(const Vec3& euler);

/// d/dt Psi(Theta) for a given Theta_dot (needed by eq. (71), (77), (89)).
Mat3 psi_matrix_dot(const Vec3& euler, const Vec3& euler_dot);

/// ZYX Euler angles (phi, theta, psi) of a rotation matrix, the inverse of eq. (3);
/// theta in [-pi/2, pi/2], phi and psi in (-pi, pi].
Vec3 euler_from_rotation(const Mat3& R_WB);

/// Unit quaternion of eq. (3)'s rotation.
Quat quaternion_from_euler(const Vec3& euler);

/// Wraps an angle to (-pi, pi].
double wrap_angle(double a);

}  // namespace cotrans
