#pragma once
// The controller step as it was before the optimisation of docs/benchmarks.md, FROZEN: a
// straightforward evaluation of the same equations (Section IV as printed, printed.cc; the
// corrected design, corrected.cc; with the helpers they called: rotation.cc's rotation_zyx and
// wrap_angle, the Euler kinematics, (85)-(87), Remark 8). Test code only (src/testing/, not in the
// library): src/control/controller_fast_test.cc compares the optimised controller_step with it.
// Do not optimise or edit this copy; it is the reference the optimised code answers to.
// Functions carry an sf_ prefix so that argument-dependent lookup never mixes them with the
// library's functions of the same signature.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>

#include <Eigen/Core>

#include "control/dual.h"
#include "cotrans/control/allocation.h"
#include "cotrans/control/controller.h"
#include "cotrans/control/ubf.h"
#include "cotrans/rotation.h"

namespace cotrans::testing::straightforward {

// NOLINTBEGIN
// Eq. (3).
inline Mat3 sf_rotation_zyx(const Vec3& euler) {
  const double cf = std::cos(euler.x()), sf = std::sin(euler.x());
  const double ct = std::cos(euler.y()), st = std::sin(euler.y());
  const double cp = std::cos(euler.z()), sp = std::sin(euler.z());
  Mat3 R;
  R << ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp,
       ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp,
       -st,     sf * ct,                cf * ct;
  return R;
}

inline double sf_wrap_angle(double a) {
  constexpr double pi = std::numbers::pi;
  a = std::fmod(a + pi, 2.0 * pi);
  if (a <= 0.0) a += 2.0 * pi;
  return a - pi;
}


/// a - b with the third (yaw) component wrapped to (-pi, pi].
inline Vec3 sf_attitude_error(const Vec3& a, const Vec3& b) {
  Vec3 e = a - b;
  e.z() = sf_wrap_angle(e.z());
  return e;
}

inline int sf_clamp_index(int i, std::size_t size) {
  return std::min(i, static_cast<int>(size) - 1);
}

inline void sf_set_failure(ControllerOutput& out, const char* why) {
  if (out.ok) {
    out.ok = false;
    out.failure = why;
  }
}

struct ThrustAttitude {
  double F = 0.0;
  double phi_d = 0.0;
  double theta_d = 0.0;
};

struct EulerKinematics {
  double sf = 0.0, cf = 1.0, st = 0.0, ct = 1.0;
  Mat3 Gamma;
  Mat3 Psi;
  double Psi_norm;
  Mat3 Psi_dot(const Vec3& Theta_dot) const;
  Mat3 R(double psi) const;
};

inline ThrustAttitude sf_thrust_and_attitude(const Vec3& u, double psi_d) {
  ThrustAttitude r;
  r.F = u.norm();  // Eq. (85)
  if (r.F == 0.0) return r;
  const double c = std::cos(psi_d), s = std::sin(psi_d);
  const double arg = std::clamp((u.x() * s - u.y() * c) / r.F, -1.0, 1.0);
  r.phi_d = std::asin(arg);                               // Eq. (86)
  r.theta_d = std::atan((u.x() * c + u.y() * s) / u.z()); // Eq. (87), arctan as printed
  return r;
}

inline Eigen::Vector4d sf_rotor_speeds_squared(double F, const Vec3& tau, double l, double v,
                                     double drag) {
  // Remark 8: [F; tau_phi; tau_theta; tau_psi] = A [w1^2; w2^2; w3^2; w4^2], inverted.
  const double A = F / v;                 // w1^2 + w2^2 + w3^2 + w4^2
  const double B = tau.x() / (l * v);     // w4^2 - w2^2
  const double C = tau.y() / (l * v);     // w3^2 - w1^2
  const double D = tau.z() / drag;        // w1^2 - w2^2 + w3^2 - w4^2
  const double s13 = 0.5 * (A + D), s24 = 0.5 * (A - D);
  return {0.5 * (s13 - C), 0.5 * (s24 - B), 0.5 * (s13 + C), 0.5 * (s24 + B)};
}

inline EulerKinematics sf_euler_kinematics(const Vec3& Theta) {
  EulerKinematics k;
  k.sf = std::sin(Theta.x());
  k.cf = std::cos(Theta.x());
  k.st = std::sin(Theta.y());
  k.ct = std::cos(Theta.y());
  const double tt = k.st / k.ct;
  k.Gamma << 1.0, k.sf * tt, k.cf * tt,      // Eq. (4)
             0.0, k.cf, -k.sf,
             0.0, k.sf / k.ct, k.cf / k.ct;
  k.Psi << 1.0, 0.0, -k.st,                  // Eq. (66), Psi = Gamma^{-1}
           0.0, k.cf, k.sf * k.ct,
           0.0, -k.sf, k.cf * k.ct;
  k.Psi_norm = std::sqrt(1.0 + std::abs(k.st));  // ||Psi||_2 (eigenvalues of Psi^T Psi: 1, 1 +- |s theta|)
  return k;
}

inline Mat3 EulerKinematics::Psi_dot(const Vec3& Theta_dot) const {
  const double fd = Theta_dot.x(), td = Theta_dot.y();
  Mat3 P;
  P << 0.0, 0.0, -ct * td,
       0.0, -sf * fd, cf * ct * fd - sf * st * td,
       0.0, -cf * fd, -sf * ct * fd - cf * st * td;
  return P;
}

inline Mat3 EulerKinematics::R(double psi) const {
  const double sp = std::sin(psi), cp = std::cos(psi);
  Mat3 R;
  R << ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp,   // Eq. (3)
       ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp,
       -st, sf * ct, cf * ct;
  return R;
}

inline Vec3 sf_printed_payload_attitude(const ControllerParams& prm, const ReferenceSample& ref,
                              const Measurement& ms, const Eigen::VectorXd& est,
                              const EulerKinematics& kin_L, ControllerOutput& out) {
  const double rho_hat_JL = est[est::kRhoJL];
  const double zeta_hat_L = est[est::kZetaL];
  const double delta_hat_2L = est[est::kDelta2L];
  const double eps_L = prm.eps_L;
  const double eps_L2 = eps_L * eps_L;

  // ===== Step 3: payload attitude kinematics ==============================================
  const Vec3 Theta_dL = ref.Theta_dL.col(0);
  const Vec3 Theta_dot_dL = ref.Theta_dL.col(1);
  const Vec3 Theta_ddot_dL = ref.Theta_dL.col(2);
  const Mat3& Gamma_L = kin_L.Gamma;                                 // Eq. (4)
  const Mat3& Psi_L = kin_L.Psi;                                     // Eq. (66)
  const Vec3 Theta_dot_L = Gamma_L * ms.w_L;                         // Eq. (2), Theta_dot_L
  const Vec3 z_3L = sf_attitude_error(ms.Theta_L, Theta_dL);            // z_3L = Theta_L - Theta_dL
  const Vec3 alpha_ThetaL = -prm.K_3L * z_3L + Theta_dot_dL;         // Eq. (25)
  const Vec3 z_4L = Theta_dot_L - alpha_ThetaL;                      // z_4L
  // d/dt of (25): -K_3L (Theta_dot_L - Theta_dot_dL) + Theta_ddot_dL (exact)
  const Vec3 alpha_dot_ThetaL = -prm.K_3L * (Theta_dot_L - Theta_dot_dL) + Theta_ddot_dL;
  out.z_3L = z_3L;
  out.z_4L = z_4L;

  // ===== Step 4: payload attitude dynamics ================================================
  const Mat3 Psi_dot_L = kin_L.Psi_dot(Theta_dot_L);
  const double Psi_L_norm = kin_L.Psi_norm;                          // ||Psi_L||, induced 2-norm
  const double Xi_L = Psi_L_norm * ((Psi_L * alpha_dot_ThetaL + Psi_dot_L * alpha_ThetaL).norm()
                                    + (Psi_L * Theta_dot_L).norm()
                                          * (Psi_L * alpha_ThetaL).norm());  // Eq. (77)
  const double z_4L_sq = z_4L.squaredNorm();
  const double Xi_L2 = Xi_L * Xi_L;
  const Vec3 GzL = Gamma_L.transpose() * z_4L;
  const Vec3 mu_bar_L = prm.K_4L * GzL + Gamma_L.transpose() * z_3L              // Eq. (28)
                        + zeta_hat_L * GzL * Xi_L2 / std::sqrt(z_4L_sq * Xi_L2 + eps_L2)
                        + delta_hat_2L * GzL / std::sqrt(z_4L_sq + eps_L2);      // Eq. (28)
  const Vec3 Psi_z_4L = Psi_L * z_4L;
  const double mu2_rho2_L = mu_bar_L.squaredNorm() * rho_hat_JL * rho_hat_JL;
  const Vec3 M_dL =
      Psi_z_4L * mu2_rho2_L / std::sqrt(Psi_z_4L.squaredNorm() * mu2_rho2_L + eps_L2);  // (27)
  // Eq. (29) as a scalar law, by analogy with (60) (printed as a vector; see header).
  out.estimate_dot[est::kRhoJL] =
      prm.n_rhoJL * Psi_z_4L.dot(mu_bar_L) - prm.sigma_rhoJL * rho_hat_JL;          // Eq. (29)
  out.estimate_dot[est::kZetaL] =
      prm.n_zetaL * ubf::lemma1(z_4L_sq * Xi_L2, eps_L) - prm.sigma_zetaL * zeta_hat_L;  // (30)
  out.estimate_dot[est::kDelta2L] =
      prm.n_delta2L * ubf::lemma1(z_4L_sq, eps_L) - prm.sigma_delta2L * delta_hat_2L;  // (31)
  out.M_dL = M_dL;
  out.Xi_L = Xi_L;
  return M_dL;
}

inline void sf_printed_uav_kinematics(const ControllerParams& prm, const ReferenceSample& ref,
                            const Measurement& ms, ControllerWorkspace& ws,
                            ControllerOutput& out) {
  const int N = ws.num_uavs;
  auto fail = [&out](const char* why) { sf_set_failure(out, why); };

  // ===== Step 6: UAV position kinematics (E_i, alpha_pi) ==================================
  const Dual Omega_dHi(ref.Omega_dHi(0), ref.Omega_dHi(1));
  const Dual Omega_dot_dHi(ref.Omega_dHi(1), ref.Omega_dHi(2));
  const Dual Omega_Hij(ref.Omega_Hij(0), ref.Omega_Hij(1));
  const Dual Omega_dot_Hij(ref.Omega_Hij(1), ref.Omega_Hij(2));
  const Dual Omega_Wij(ref.Omega_Wij(0), ref.Omega_Wij(1));
  const Dual Omega_dot_Wij(ref.Omega_Wij(1), ref.Omega_Wij(2));
  // Own-tracking terms of E_i (37) and of the bracket of (38).
  for (int i = 0; i < N; ++i) {
    const Vec3D p_i = make_dual(ms.p_i.col(i), ms.v_i.col(i));
    const Vec3D p_di = make_dual(ref.p_di[i].col(0), ref.p_di[i].col(1));
    const Vec3D p_dot_di = make_dual(ref.p_di[i].col(1), ref.p_di[i].col(2));
    const Vec3D e_i = p_i - p_di;                                    // (x_i - x_di, ...)
    const Dual d_ei = sqrt(e_i.squaredNorm());                       // Eq. (8)
    const Dual k = ubf::eta_deta_dd_over_d(d_ei, Omega_dHi);         // eta (deta/dd) / d_ei
    const Dual eta_ei = Omega_dHi * d_ei / (Omega_dHi - d_ei);       // Eq. (15)
    const Vec3D E_own = e_i * k;                                     // Eq. (37), own term
    // eta_ei zeta_i, zeta_i the time-derivative term of (80):
    const Dual eta_zeta_i = k * e_i.dot(p_dot_di)
                            - ubf::eta_deta_dOmega(d_ei, Omega_dHi) * Omega_dot_dHi;  // (80)
    const Dual br = -prm.K_ei[i] * eta_ei * eta_ei + eta_zeta_i;     // Eq. (38), own terms
    ws.E.col(i) = value(E_own);
    ws.E_dot.col(i) = deriv(E_own);
    ws.bracket[i] = br.v;
    ws.bracket_dot[i] = br.d;
    out.d_ei[i] = d_ei.v;
    out.eta_ei[i] = eta_ei.v;
    if (!ubf::inside_upper(d_ei.v, Omega_dHi.v)) fail("UAV tracking constraint (12) crossed");
  }
  // Separation terms, each pair once (eta_eij = eta_eji).
  for (int i = 0; i < N; ++i) {
    for (int j = i + 1; j < N; ++j) {
      const Vec3D r_ij = make_dual(ms.p_i.col(i) - ms.p_i.col(j), ms.v_i.col(i) - ms.v_i.col(j));
      const Vec3D rd_ij = make_dual(ref.p_di[i].col(0) - ref.p_di[j].col(0),
                                    ref.p_di[i].col(1) - ref.p_di[j].col(1));
      const Vec3D rd_dot_ij = make_dual(ref.p_di[i].col(1) - ref.p_di[j].col(1),
                                        ref.p_di[i].col(2) - ref.p_di[j].col(2));
      const Dual d_ij = sqrt(r_ij.squaredNorm());                    // Eq. (10)
      const Dual vartheta_ij = sqrt(rd_ij.squaredNorm());            // Eq. (9)
      const Dual vartheta_dot_ij = rd_ij.dot(rd_dot_ij) / vartheta_ij;  // (82), vartheta_dot
      const Dual d_eij = d_ij - vartheta_ij;                         // d_eij = d_ij - vartheta_ij
      const auto U = ubf::two_sided(d_eij, Omega_Hij, Omega_Wij);    // Eq. (15), eta_eij
      const Dual zeta_eij = U.deta_dx * vartheta_dot_ij
                            - (U.deta_dOmegaH * Omega_dot_Hij + U.deta_dOmegaW * Omega_dot_Wij);  // (82)
      const Dual c = 2.0 * U.eta * U.deta_dx / d_ij;                 // Eq. (37), 2 eta deta/dd / d_ij
      const Vec3D E_pair = r_ij * c;                                 // (x_i - x_j, ...) term
      const Dual eta2 = U.eta * U.eta;
      const Dual eta_zeta = U.eta * zeta_eij;
      const Dual br_i = -prm.K_eij[i] * eta2 + eta_zeta;             // Eq. (38), pair terms
      const Dual br_j = -prm.K_eij[j] * eta2 + eta_zeta;             // Eq. (38), pair terms
      ws.E.col(i) += value(E_pair);
      ws.E_dot.col(i) += deriv(E_pair);
      ws.E.col(j) -= value(E_pair);                                  // (x_j - x_i) = -(x_i - x_j)
      ws.E_dot.col(j) -= deriv(E_pair);
      ws.bracket[i] += br_i.v;
      ws.bracket_dot[i] += br_i.d;
      ws.bracket[j] += br_j.v;
      ws.bracket_dot[j] += br_j.d;
      const int k = pair_index(i, j, N);
      out.d_eij[k] = d_eij.v;
      out.eta_eij[k] = U.eta.v;
      out.theta_ij[k] = vartheta_ij.v;
      if (!ubf::inside_two_sided(d_eij.v, Omega_Hij.v, Omega_Wij.v))
        fail("inter-UAV safety constraint (13) crossed");
    }
  }
  out.deadlock_count = 0;
  const double thr2 = prm.deadlock_threshold * prm.deadlock_threshold;
  for (int i = 0; i < N; ++i) {
    const Vec3D E_i = make_dual(ws.E.col(i), ws.E_dot.col(i));
    const Dual bracket(ws.bracket[i], ws.bracket_dot[i]);
    const Dual EtE = E_i.squaredNorm();
    const bool small = EtE.v < thr2;
    // Eq. (38); Remark 4 deadlock: saturated inverse 1/max(E^T E, threshold^2).
    const Dual inv = small ? Dual(1.0 / thr2, 0.0) : Dual(1.0) / EtE;
    const Vec3D alpha_pi_D = E_i * (bracket * inv);                  // Eq. (38)
    out.alpha_pi.col(i) = value(alpha_pi_D);
    out.alpha_dot_pi.col(i) = deriv(alpha_pi_D);
    out.E_norm[i] = std::sqrt(EtE.v);
    const bool dl = small && std::abs(bracket.v) > prm.deadlock_bracket_tol;
    out.deadlock[static_cast<std::size_t>(i)] = dl ? 1 : 0;
    out.deadlock_count += dl ? 1 : 0;
  }
}

inline Vec3 sf_printed_uav_attitude(const ControllerParams& prm, int i, const Vec3& Theta_di,
                          const Measurement& ms, const Eigen::VectorXd& est,
                          ControllerOutput& out) {
  const double eps_i = prm.eps_i[i];
  const double eps_i2 = eps_i * eps_i;
  const double rho_hat_Ji = est[est::uav(i, est::kRhoJi)];
  const double zeta_hat_i = est[est::uav(i, est::kZetai)];

  // --- Step 8: attitude kinematics ---
  const Vec3 Theta_i = ms.Theta_i.col(i);
  const EulerKinematics kin_i = sf_euler_kinematics(Theta_i);
  const Mat3& Gamma_i = kin_i.Gamma;                               // Eq. (4)
  const Mat3& Psi_i = kin_i.Psi;                                   // Eq. (66)
  const Vec3 Theta_dot_i = Gamma_i * ms.w_i.col(i);                // Eq. (1), Theta_dot_i
  const Vec3 z_3i = sf_attitude_error(Theta_i, Theta_di);             // z_3i = Theta_i - Theta_di
  const double K3nu = prm.K_3i[i] + 0.5 * prm.nu_i[i];             // K_3i + nu_i / 2
  const Vec3 alpha_Thetai = -K3nu * z_3i;                          // Eq. (56)
  const Vec3 z_4i = Theta_dot_i - alpha_Thetai;                    // z_4i

  // --- Step 9: attitude dynamics ---
  const Mat3 Psi_dot_i = kin_i.Psi_dot(Theta_dot_i);
  const double Psi_i_norm = kin_i.Psi_norm;                        // ||Psi_i||, induced 2-norm
  const Vec3 Psi_Thd = Psi_i * Theta_dot_i;
  const Vec3 Psi_alpha = Psi_i * alpha_Thetai;
  const double Xi_i = Psi_i_norm * ((Psi_dot_i * alpha_Thetai).norm()   // Eq. (89)
                                    + K3nu * Psi_Thd.norm()
                                    + Psi_Thd.norm() * Psi_alpha.norm()
                                    + K3nu * Psi_i_norm);              // Eq. (89)
  const double z_4i_sq = z_4i.squaredNorm();
  const double Xi_i2 = Xi_i * Xi_i;
  const Vec3 Gz = Gamma_i.transpose() * z_4i;
  const Vec3 tau_bar = prm.K_4i[i] * Gz + Gamma_i.transpose() * z_3i           // Eq. (59)
                       + zeta_hat_i * Gz * Xi_i2 / std::sqrt(z_4i_sq * Xi_i2 + eps_i2);  // (59)
  const Vec3 Psi_z_4i = Psi_i * z_4i;
  const double tb2_rho2 = tau_bar.squaredNorm() * rho_hat_Ji * rho_hat_Ji;
  const Vec3 tau_i =
      -Psi_z_4i * tb2_rho2 / std::sqrt(Psi_z_4i.squaredNorm() * tb2_rho2 + eps_i2);  // (58)
  out.estimate_dot[est::uav(i, est::kRhoJi)] =
      prm.n_rhoJi[i] * Psi_z_4i.dot(tau_bar) - prm.sigma_rhoJi[i] * rho_hat_Ji;  // Eq. (60)
  out.estimate_dot[est::uav(i, est::kZetai)] =
      prm.n_zetai[i] * ubf::lemma1(z_4i_sq * Xi_i2, eps_i)
      - prm.sigma_zetai[i] * zeta_hat_i;                                          // Eq. (61)
  out.tau.col(i) = tau_i;
  out.z_3i.col(i) = z_3i;
  out.z_4i.col(i) = z_4i;
  out.Xi_i[i] = Xi_i;
  return tau_i;
}

inline void sf_rotor_level_output(const ControllerModel& mdl, int i, double F, const Vec3& tau,
                        ControllerOutput& out) {
  const Eigen::Vector4d w2 = sf_rotor_speeds_squared(F, tau, mdl.rotor_arm[i],
                                                  mdl.rotor_thrust_factor[i],
                                                  mdl.rotor_drag_factor[i]);  // Remark 8
  for (int k = 0; k < 4; ++k) {
    if (w2[k] < 0.0) ++out.rotor_clamped;
    out.rotor_speed(k, i) = std::sqrt(std::max(0.0, w2[k]));
  }
}

inline void sf_check_finite(ControllerOutput& out) {
  if (!out.F.allFinite() || !out.tau.allFinite() || !out.estimate_dot.allFinite())
    sf_set_failure(out, "non-finite controller output");
}

inline void sf_printed_step(const ControllerParams& prm, const ControllerModel& mdl,
                  const ReferenceSample& ref, const Measurement& ms,
                  const Eigen::VectorXd& est, ControllerWorkspace& ws, ControllerOutput& out) {
  const int N = mdl.num_uavs;
  const double g = mdl.g;
  const Vec3 e_z = Vec3::UnitZ();
  out.ok = true;
  out.failure = "";
  auto fail = [&out](const char* why) { sf_set_failure(out, why); };

  const double delta_hat_1L = est[est::kDelta1L];
  const double eps_L = prm.eps_L;
  const double eps_L2 = eps_L * eps_L;

  // ===== Step 1: payload position kinematics ==============================================
  // Dual numbers carry (value, time derivative): p_L' = v_L, p_dL' = p_dot_dL, ...
  const Vec3D p_L = make_dual(ms.p_L, ms.v_L);
  const Vec3D p_dL = make_dual(ref.p_dL.col(0), ref.p_dL.col(1));
  const Vec3D p_dot_dL = make_dual(ref.p_dL.col(1), ref.p_dL.col(2));
  const Dual Omega_dHL(ref.Omega_dHL(0), ref.Omega_dHL(1));
  const Dual Omega_dot_dHL(ref.Omega_dHL(1), ref.Omega_dHL(2));
  const Vec3D e_L = p_L - p_dL;                                      // (x_L - x_dL, ...)
  const Dual d_eL = sqrt(e_L.squaredNorm());                         // Eq. (7)
  // Eq. (18) with E_L / (d eta/d d)(...) simplified (removable at d_eL = 0):
  const Vec3D alpha_pL_D =
      e_L * ubf::alpha_gain(d_eL, Omega_dHL, Omega_dot_dHL, prm.K_1L) + p_dot_dL;  // Eq. (18)
  const Vec3 alpha_pL = value(alpha_pL_D);
  const Vec3 alpha_dot_pL = deriv(alpha_pL_D);
  const auto U_L = ubf::upper(d_eL.v, Omega_dHL.v);                  // Eq. (15), eta_eL
  if (!ubf::inside_upper(d_eL.v, Omega_dHL.v)) fail("payload tracking constraint (11) crossed");
  out.d_eL = d_eL.v;
  out.eta_eL = U_L.eta;
  out.alpha_pL = alpha_pL;
  out.alpha_dot_pL = alpha_dot_pL;

  // ===== Step 2: payload translational dynamics ===========================================
  const Vec3 z_2L = ms.v_L - alpha_pL;                               // z_2L = p_dot_L - alpha_pL
  const double z_2L_sq = z_2L.squaredNorm();
  // eta_eL (d eta_eL/d d_eL) E_L = Omega^3 (p_L - p_dL)/(Omega - d)^3 (removable form)
  const Vec3 eta_deta_E_L = ubf::eta_deta_dd_over_d(d_eL.v, Omega_dHL.v) * value(e_L);
  const Vec3 F_dL = mdl.m_L * g * e_z - mdl.m_L * alpha_dot_pL + prm.K_2L * z_2L  // Eq. (21)
                    + eta_deta_E_L                                                // Eq. (21)
                    + delta_hat_1L * z_2L / std::sqrt(z_2L_sq + eps_L2);          // Eq. (21)
  out.estimate_dot[est::kDelta1L] =
      prm.n_delta1L * ubf::lemma1(z_2L_sq, eps_L) - prm.sigma_delta1L * delta_hat_1L;  // Eq. (22)
  out.z_2L = z_2L;
  out.F_dL = F_dL;

  // ===== Steps 3-4: payload attitude ======================================================
  const EulerKinematics kin_L = sf_euler_kinematics(ms.Theta_L);
  const Vec3 M_dL = sf_printed_payload_attitude(prm, ref, ms, est, kin_L, out);  // Eq. (27)
  const Vec3 Theta_dL = ref.Theta_dL.col(0);

  // ===== Step 5: desired cable tensions ===================================================
  const Mat3 R_dL = sf_rotation_zyx(Theta_dL);                          // R_dL = R(Theta_dL), (3)
  Vector6d w;
  w.head<3>() = R_dL.transpose() * F_dL;                             // Eq. (35), R_dL^T F_dL
  w.tail<3>() = M_dL;                                                // Eq. (35), M_dL
  if (ws.rank_P != 6) fail("rank(P) < 6 (Assumption 4)");
  ws.t.noalias() = ws.P_pinv * w;                                    // Eq. (35)
  for (int i = 0; i < N; ++i) {
    out.T_d.col(i) = ws.t.segment<3>(3 * i);                         // T_di e_di, payload frame
    out.T_d_norm[i] = out.T_d.col(i).norm();
  }

  // ===== Step 6: UAV position kinematics (E_i, alpha_pi) ==================================
  sf_printed_uav_kinematics(prm, ref, ms, ws, out);                    // Eqs. (37)-(38)

  // ===== Steps 7-9 per UAV ================================================================
  const Mat3 R_L = kin_L.R(ms.Theta_L.z());                          // R_L = R(Theta_L), (3)
  out.rotor_clamped = 0;
  for (int i = 0; i < N; ++i) {
    const double m_i = mdl.m_i[i];
    const double eps_i = prm.eps_i[i];
    const double eps_i2 = eps_i * eps_i;
    const double delta_hat_i = est[est::uav(i, est::kDeltai)];
    const double rho_hat_mi = est[est::uav(i, est::kRhomi)];

    // --- Step 7: translational dynamics ---
    const Vec3 z_2i = ms.v_i.col(i) - out.alpha_pi.col(i);           // z_2i = p_dot_i - alpha_pi
    const double z_2i_sq = z_2i.squaredNorm();
    const Vec3 e_i = R_L.transpose() * ms.n_i.col(i);                // payload-frame e_i
    const Vec3 Td_e_di = ws.t.segment<3>(3 * i);                     // T_di e_di of (35)
    const Vec3 cable = (1.0 / m_i) * (R_L * (Td_e_di.dot(e_i) * e_i));  // (1/m_i) R_L (T_di e_di^T e_i) e_i
    const Vec3 u_bar = ws.E.col(i) - out.alpha_dot_pi.col(i) + g * e_z + prm.K_2i[i] * z_2i  // (42)
                       + delta_hat_i * z_2i / std::sqrt(z_2i_sq + eps_i2) + cable;  // Eq. (42)
    const double ub2_rho2 = u_bar.squaredNorm() * rho_hat_mi * rho_hat_mi;
    const Vec3 u_i = z_2i * ub2_rho2 / std::sqrt(z_2i_sq * ub2_rho2 + eps_i2);  // Eq. (41)
    out.estimate_dot[est::uav(i, est::kDeltai)] =
        prm.n_deltai[i] * ubf::lemma1(z_2i_sq, eps_i) - prm.sigma_deltai[i] * delta_hat_i;  // (43)
    out.estimate_dot[est::uav(i, est::kRhomi)] =
        prm.n_rhomi[i] * z_2i.dot(u_bar) - prm.sigma_rhomi[i] * rho_hat_mi;  // Eq. (44)
    out.z_2i.col(i) = z_2i;
    out.u_i.col(i) = u_i;

    // --- thrust and desired attitude, Appendix F ---
    const double psi_di = ref.psi_di[sf_clamp_index(i, ref.psi_di.size())](0);
    const ThrustAttitude ta = sf_thrust_and_attitude(u_i, psi_di);      // Eqs. (85)-(87)
    out.F[i] = ta.F;                                                 // Eq. (85)
    const Vec3 Theta_di(ta.phi_d, ta.theta_d, psi_di);
    out.Theta_di.col(i) = Theta_di;

    // --- Steps 8-9: attitude ---
    const Vec3 tau_i = sf_printed_uav_attitude(prm, i, Theta_di, ms, est, out);  // Eq. (58)

    if (mdl.rotor_level) sf_rotor_level_output(mdl, i, ta.F, tau_i, out);  // Remark 8
  }
  sf_check_finite(out);
}

/// C7: the gain g of alpha - p_dot_d = e g for (18) and the own term of (38), with the
/// convergence part capped. The printed gain (ubf::alpha_gain) is
///   g = d Omega_dot / Omega^2 - K (Omega - d) / Omega
/// (funnel following + convergence). The convergence speed |e| K (Omega - d)/Omega is
/// smoothly capped at c = v_max sqrt(2 a_br d) / sqrt(v_max^2 + 2 a_br d), which is below
/// min(v_max, sqrt(2 a_br d)) and equals it asymptotically:
///   f / sqrt(1 + |f|^2 / c^2),  |f|^2 / c^2 = k^2 d (v_max^2 + 2 a_br d) / (2 a_br v_max^2),
/// a rational function of d, so the result is smooth at d = 0 (no sqrt(d)) and keeps the
/// linear gain K there. The funnel-following part is not capped: it is what keeps
/// d / Omega from growing as Omega shrinks, and it is bounded by |Omega_dot| d^2 / Omega^2.
template <class T>
T capped_gain(const T& d, const T& Omega, const T& Omega_dot, double K, double v_max,
              double a_br) {
  using std::sqrt;
  const T funnel = d * Omega_dot / (Omega * Omega);
  const T k = K * (Omega - d) / Omega;
  const T q = k * k * d * (v_max * v_max + 2.0 * a_br * d) / (2.0 * a_br * v_max * v_max);
  return funnel - k / sqrt(1.0 + q);
}

/// C7: v / sqrt(1 + |v|^2 / c^2), a smooth cap of |v| at c that is ~v for |v| << c and
/// keeps v^T cap(v) > 0 (the Lyapunov decrease of a velocity loop stays negative).
inline Vec3 smooth_cap(const Vec3& v, double c) {
  return v / std::sqrt(1.0 + v.squaredNorm() / (c * c));
}

/// Projection of an adaptive law onto [lo, hi]: the derivative is zeroed where it would
/// leave the interval (the standard projection operator for a scalar estimate).
inline double project(double x, double x_dot, double lo, double hi) {
  if ((x >= hi && x_dot > 0.0) || (x <= lo && x_dot < 0.0)) return 0.0;
  return x_dot;
}

/// Smooth max(x, lo): lo + ((x - lo) + sqrt((x - lo)^2 + w^2)) / 2 (C-infinity; exceeds
/// max(x, lo) by at most w / 2, at x = lo).
inline double smooth_floor(double x, double lo, double w) {
  const double y = x - lo;
  return lo + 0.5 * (y + std::sqrt(y * y + w * w));
}

/// C6 / C8: certainty-equivalence backstepping torque on the Euler-angle errors of
/// Steps 3-4 / 8-9. With z_3 = Theta - Theta_c, alpha = Theta_dot_c - K_3 z_3 ((25),
/// (56) with the command's rate), z_4 = Theta_dot - alpha, the body-rate error is
/// s = Psi z_4 = w - Psi alpha and the reference body acceleration a_r = Psi_dot alpha +
/// Psi alpha_dot. For J w_dot + w x J w = tau, tau = rho (a_r - K_4 s - Gamma^T z_3)
/// gives J s_dot = -rho K_4 s - rho Gamma^T z_3 + (rho - J) a_r - w x J w, whose
/// Gamma^T z_3 term cancels z_3^T Gamma s of d/dt |z_3|^2 / 2; for an isotropic J = j I the
/// gradient law rho_dot = -n s^T a_r cancels the (rho - j) term of V = ... + (rho - j)^2/(2n).
struct AttitudeCE {
  Vec3 z_3, z_4, s, a_r, tau;
  double rho_dot_gradient = 0.0;  ///< -s^T a_r (times n: the adaptive law)
};
inline AttitudeCE attitude_ce(const EulerKinematics& kin, const Vec3& Theta, const Vec3& w_body,
                       const Vec3& Theta_c, const Vec3& Theta_dot_c, const Vec3& Theta_ddot_c,
                       double K_3, double K_4, double rho) {
  AttitudeCE r;
  const Vec3 Theta_dot = kin.Gamma * w_body;                        // Eqs. (1)-(2)
  r.z_3 = sf_attitude_error(Theta, Theta_c);                          // z_3 (yaw wrapped)
  const Vec3 alpha = Theta_dot_c - K_3 * r.z_3;                    // (25) / (56) + feedforward
  r.z_4 = Theta_dot - alpha;
  const Vec3 alpha_dot = Theta_ddot_c - K_3 * (Theta_dot - Theta_dot_c);  // exact
  r.s = kin.Psi * r.z_4;                                           // Eq. (66): w - Psi alpha
  r.a_r = kin.Psi_dot(Theta_dot) * alpha + kin.Psi * alpha_dot;
  r.tau = rho * (r.a_r - K_4 * r.s - kin.Gamma.transpose() * r.z_3);
  r.rho_dot_gradient = -r.s.dot(r.a_r);
  return r;
}

inline void sf_corrected_step(const ControllerParams& prm, const ControllerModel& mdl,
                    const ReferenceSample& ref, const Measurement& ms,
                    const Eigen::VectorXd& est, ControllerWorkspace& ws, ControllerOutput& out) {
  const int N = mdl.num_uavs;
  const double g = mdl.g;
  const Vec3 e_z = Vec3::UnitZ();
  out.ok = true;
  out.failure = "";
  auto fail = [&out](const char* why) { sf_set_failure(out, why); };
  const Corrections& on = prm.corrections;
  const bool C1 = on.certainty_equivalence_thrust, C2 = on.weighted_barrier_cross_terms,
             C3 = on.projected_mass_estimate, C4 = on.superposed_kinematic_laws,
             C5 = on.formation_tensions, C6 = on.attitude_command_filter, C7 = on.speed_caps,
             C8 = on.certainty_equivalence_payload_torque, C9 = on.swing_damping;
  if (est.size() != est::size_corrected(N) || out.estimate_dot.size() != est.size()) {
    fail("estimate vector of the wrong size for the corrected variant");
    return;
  }

  const double delta_hat_1L = est[est::kDelta1L];
  const double eps_L = prm.eps_L;
  const double eps_L2 = eps_L * eps_L;

  // ===== Step 1: payload position kinematics ==============================================
  const Vec3D p_L = make_dual(ms.p_L, ms.v_L);
  const Vec3D p_dL = make_dual(ref.p_dL.col(0), ref.p_dL.col(1));
  const Vec3D p_dot_dL = make_dual(ref.p_dL.col(1), ref.p_dL.col(2));
  const Dual Omega_dHL(ref.Omega_dHL(0), ref.Omega_dHL(1));
  const Dual Omega_dot_dHL(ref.Omega_dHL(1), ref.Omega_dHL(2));
  const Vec3D e_L = p_L - p_dL;                                      // (x_L - x_dL, ...)
  const Dual d_eL = sqrt(e_L.squaredNorm());                         // Eq. (7)
  const Dual gain_L =
      C7 ? capped_gain(d_eL, Omega_dHL, Omega_dot_dHL, prm.K_1L, prm.v_max_L, prm.a_br_L)  // C7
         : ubf::alpha_gain(d_eL, Omega_dHL, Omega_dot_dHL, prm.K_1L);                     // (18)
  const Vec3D alpha_pL_D = e_L * gain_L + p_dot_dL;                  // Eq. (18)
  const Vec3 alpha_pL = value(alpha_pL_D);
  const Vec3 alpha_dot_pL = deriv(alpha_pL_D);
  out.d_eL = d_eL.v;
  out.eta_eL = ubf::upper(d_eL.v, Omega_dHL.v).eta;                  // Eq. (15)
  if (!ubf::inside_upper(d_eL.v, Omega_dHL.v)) fail("payload tracking constraint (11) crossed");
  out.alpha_pL = alpha_pL;
  out.alpha_dot_pL = alpha_dot_pL;

  // ===== Step 2: payload translational dynamics ===========================================
  const Vec3 z_2L = ms.v_L - alpha_pL;
  const double z_2L_sq = z_2L.squaredNorm();
  const double kappa_L = C2 ? prm.kappa_L : 1.0;                     // C2 (printed: 1)
  const Vec3 eta_deta_E_L = ubf::eta_deta_dd_over_d(d_eL.v, Omega_dHL.v) * value(e_L);
  // C7: the velocity feedback K_2L z_2L smoothly capped at m_L a_max_L.
  const Vec3 fb_L = C7 ? smooth_cap(Vec3(prm.K_2L * z_2L), mdl.m_L * prm.a_max_L)
                       : Vec3(prm.K_2L * z_2L);
  const Vec3 F_dL = mdl.m_L * g * e_z - mdl.m_L * alpha_dot_pL + fb_L            // Eq. (21)
                    + kappa_L * eta_deta_E_L                                      // (21), C2
                    + delta_hat_1L * z_2L / std::sqrt(z_2L_sq + eps_L2);          // Eq. (21)
  out.estimate_dot[est::kDelta1L] =
      prm.n_delta1L * ubf::lemma1(z_2L_sq, eps_L) - prm.sigma_delta1L * delta_hat_1L;  // (22)
  out.z_2L = z_2L;
  out.F_dL = F_dL;

  // ===== Steps 3-4: payload attitude ======================================================
  const EulerKinematics kin_L = sf_euler_kinematics(ms.Theta_L);
  const Vec3 Theta_dL = ref.Theta_dL.col(0);
  Vec3 M_dL;
  if (C8) {
    const double rho_hat_JL = std::clamp(est[est::kRhoJL], prm.rho_JL_min, prm.rho_JL_max);
    const AttitudeCE a = attitude_ce(kin_L, ms.Theta_L, ms.w_L, Theta_dL, ref.Theta_dL.col(1),
                                     ref.Theta_dL.col(2), prm.K_3L, prm.K_4L, rho_hat_JL);
    // (2), (27): the cables' moment on the payload is sum S(r_i)(-T_i e_i) = -M_dL, so the
    // certainty-equivalence moment enters the allocation with a minus sign.
    M_dL = -a.tau;                                                   // C8, replaces (27)
    out.estimate_dot[est::kRhoJL] = project(                         // C8, replaces (29)
        est[est::kRhoJL],
        prm.n_rhoJL * a.rho_dot_gradient - prm.sigma_rhoJL * (est[est::kRhoJL] - prm.rho_hat_JL0),
        prm.rho_JL_min, prm.rho_JL_max);
    // (30)-(31) have no term left in C8's law: their estimates only decay.
    out.estimate_dot[est::kZetaL] = -prm.sigma_zetaL * est[est::kZetaL];
    out.estimate_dot[est::kDelta2L] = -prm.sigma_delta2L * est[est::kDelta2L];
    out.z_3L = a.z_3;
    out.z_4L = a.z_4;
    out.M_dL = M_dL;
    out.Xi_L = 0.0;
  } else {
    M_dL = sf_printed_payload_attitude(prm, ref, ms, est, kin_L, out);  // Eqs. (25)-(31)
  }

  // ===== Step 5: desired cable tensions ===================================================
  const Mat3 R_dL = sf_rotation_zyx(Theta_dL);                          // R_dL = R(Theta_dL), (3)
  Vector6d w;
  w.head<3>() = R_dL.transpose() * F_dL;                             // Eq. (35), R_dL^T F_dL
  w.tail<3>() = M_dL;                                                // Eq. (35), M_dL
  if (ws.rank_P != 6) fail("rank(P) < 6 (Assumption 4)");
  if (C5) {
    // C5: around the formation's tensions t_ref (payload frame): t = t_ref + P^+ (w - P t_ref),
    // the wrench of (35) with the formation's internal force.
    for (int i = 0; i < N; ++i)
      ws.t_ref.segment<3>(3 * i) = ref.T_ref[static_cast<std::size_t>(i)](0) *
                                   (R_dL.transpose() * ref.e_di[static_cast<std::size_t>(i)].col(0));
    Vector6d w_ref;
    w_ref.noalias() = ws.P * ws.t_ref;
    const Vector6d dw = w - w_ref;
    ws.t.noalias() = ws.P_pinv * dw;
    ws.t += ws.t_ref;
  } else {
    ws.t.noalias() = ws.P_pinv * w;                                  // Eq. (35)
  }
  for (int i = 0; i < N; ++i) {
    out.T_d.col(i) = ws.t.segment<3>(3 * i);                         // T_di e_di, payload frame
    out.T_d_norm[i] = out.T_d.col(i).norm();
  }

  // ===== Step 6: UAV position kinematics ==================================================
  const Mat3 R_L = kin_L.R(ms.Theta_L.z());                          // R_L = R(Theta_L), (3)
  if (C4) {
    const Dual Omega_dHi(ref.Omega_dHi(0), ref.Omega_dHi(1));
    const Dual Omega_dot_dHi(ref.Omega_dHi(1), ref.Omega_dHi(2));
    const Dual Omega_Hij(ref.Omega_Hij(0), ref.Omega_Hij(1));
    const Dual Omega_dot_Hij(ref.Omega_Hij(1), ref.Omega_Hij(2));
    const Dual Omega_Wij(ref.Omega_Wij(0), ref.Omega_Wij(1));
    const Dual Omega_dot_Wij(ref.Omega_Wij(1), ref.Omega_Wij(2));
    // C4, own tracking: alpha_pi = p_dot_di + e_i g_i (the whole p_dot_di fed forward; the
    // own barrier's rate law is the same as the payload's (18)).
    for (int i = 0; i < N; ++i) {
      const Vec3D p_i = make_dual(ms.p_i.col(i), ms.v_i.col(i));
      const Vec3D p_di = make_dual(ref.p_di[i].col(0), ref.p_di[i].col(1));
      const Vec3D p_dot_di = make_dual(ref.p_di[i].col(1), ref.p_di[i].col(2));
      const Vec3D e_i = p_i - p_di;                                  // (x_i - x_di, ...)
      const Dual d_ei = sqrt(e_i.squaredNorm());                     // Eq. (8)
      const Dual gain =
          C7 ? capped_gain(d_ei, Omega_dHi, Omega_dot_dHi, prm.K_ei[i], prm.v_max_i[i],
                           prm.a_br_i[i])                            // C7
             : ubf::alpha_gain(d_ei, Omega_dHi, Omega_dot_dHi, prm.K_ei[i]);
      Vec3D alpha = e_i * gain + p_dot_di;                           // C4, replaces (38)
      if (C9) {
        // C9: swing damping. The measured cable direction n_i (UAV -> attachment point
        // a_i = p_L + R_L r_i) and its exact rate from measured velocities
        // (a_i' = v_L + R_L (w_L x r_i)); moving the UAV at k_sw g (n_i - e_di) places it
        // at -k_sw times the swing velocity, which damps the pendulum mode of the payload
        // on its cables (zeta ~ k_sw sqrt(g / l_i) / 2).
        const Vec3 r_i = mdl.r_i.col(i);
        const Vec3D a_i = make_dual(ms.p_L + R_L * r_i, ms.v_L + R_L * ms.w_L.cross(r_i));
        const Vec3D c_i = a_i - p_i;
        const Vec3D n_i = c_i / sqrt(c_i.squaredNorm());
        const Vec3D e_di = make_dual(ref.e_di[i].col(0), ref.e_di[i].col(1));
        alpha += (n_i - e_di) * Dual(prm.k_sw_i[i] * g);             // C9
      }
      const Vec3D& alpha_i = alpha;
      out.alpha_pi.col(i) = value(alpha_i);
      out.alpha_dot_pi.col(i) = deriv(alpha_i);
      // Own part of E_i (37): eta (d eta / d d) e / d, the gradient of eta_ei^2 / 2.
      ws.E.col(i) = ubf::eta_deta_dd_over_d(d_ei.v, Omega_dHi.v) * value(e_i);
      out.d_ei[i] = d_ei.v;
      out.eta_ei[i] = ubf::upper(d_ei.v, Omega_dHi.v).eta;          // Eq. (15)
      if (!ubf::inside_upper(d_ei.v, Omega_dHi.v)) fail("UAV tracking constraint (12) crossed");
    }
    // C4, each pair: the two-sided barrier's own rate law d_eij_dot = x_des, with
    // eta_dot = -K_eij eta (from (15): x_des = (-K eta - deta/dOmega_H Omega_H_dot -
    // deta/dOmega_W Omega_W_dot) / (deta/dx)), split half to each vehicle along n_ij after
    // what the feedforward already gives (n_ij^T (p_dot_di - p_dot_dj) - vartheta_dot_ij).
    ws.f_sep.setZero();
    ws.f_sep_dot.setZero();
    for (int i = 0; i < N; ++i) {
      for (int j = i + 1; j < N; ++j) {
        const Vec3D r_ij =
            make_dual(ms.p_i.col(i) - ms.p_i.col(j), ms.v_i.col(i) - ms.v_i.col(j));
        const Vec3D rd_ij = make_dual(ref.p_di[i].col(0) - ref.p_di[j].col(0),
                                      ref.p_di[i].col(1) - ref.p_di[j].col(1));
        const Vec3D rd_dot_ij = make_dual(ref.p_di[i].col(1) - ref.p_di[j].col(1),
                                          ref.p_di[i].col(2) - ref.p_di[j].col(2));
        const Dual d_ij = sqrt(r_ij.squaredNorm());                  // Eq. (10)
        const Dual vartheta_ij = sqrt(rd_ij.squaredNorm());          // Eq. (9)
        const Dual vartheta_dot_ij = rd_ij.dot(rd_dot_ij) / vartheta_ij;
        const Dual d_eij = d_ij - vartheta_ij;
        const auto U = ubf::two_sided(d_eij, Omega_Hij, Omega_Wij);  // Eq. (15), eta_eij
        const double K = 0.5 * (prm.K_eij[i] + prm.K_eij[j]);
        const Dual x_des = (-K * U.eta - U.deta_dOmegaH * Omega_dot_Hij -
                            U.deta_dOmegaW * Omega_dot_Wij) / U.deta_dx;
        const Vec3D n_ij = r_ij / d_ij;
        const Dual given = n_ij.dot(rd_dot_ij) - vartheta_dot_ij;
        const Vec3D f = n_ij * (0.5 * (x_des - given));              // C4
        ws.f_sep.col(i) += value(f);
        ws.f_sep_dot.col(i) += deriv(f);
        ws.f_sep.col(j) -= value(f);
        ws.f_sep_dot.col(j) -= deriv(f);
        // Pair part of E_i: the gradient of eta_eij^2 / 2 with respect to p_i (and -p_j).
        const Vec3 grad = (U.eta.v * U.deta_dx.v) * value(n_ij);
        ws.E.col(i) += grad;
        ws.E.col(j) -= grad;
        const int k = pair_index(i, j, N);
        out.d_eij[k] = d_eij.v;
        out.eta_eij[k] = U.eta.v;
        out.theta_ij[k] = vartheta_ij.v;
        if (!ubf::inside_two_sided(d_eij.v, Omega_Hij.v, Omega_Wij.v))
          fail("inter-UAV safety constraint (13) crossed");
      }
    }
    out.alpha_pi += ws.f_sep;
    out.alpha_dot_pi += ws.f_sep_dot;
    out.deadlock_count = 0;
    for (int i = 0; i < N; ++i) {
      out.E_norm[i] = ws.E.col(i).norm();
      out.deadlock[static_cast<std::size_t>(i)] = 0;
    }
  } else {
    sf_printed_uav_kinematics(prm, ref, ms, ws, out);                   // Eqs. (37)-(38)
  }

  // ===== Steps 7-9 per UAV ================================================================
  out.rotor_clamped = 0;
  for (int i = 0; i < N; ++i) {
    const double m_i = mdl.m_i[i];
    const double eps_i = prm.eps_i[i];
    const double eps_i2 = eps_i * eps_i;
    const double delta_hat_i = est[est::uav(i, est::kDeltai)];
    const double rho_hat_mi_raw = est[est::uav(i, est::kRhomi)];
    const double rho_min = m_i, rho_max = prm.rho_mi_max_ratio[i] * m_i;
    const double rho_hat_mi = C3 ? std::clamp(rho_hat_mi_raw, rho_min, rho_max)  // C3
                                 : rho_hat_mi_raw;

    // --- Step 7: translational dynamics ---
    const Vec3 z_2i = ms.v_i.col(i) - out.alpha_pi.col(i);           // z_2i = p_dot_i - alpha_pi
    const double z_2i_sq = z_2i.squaredNorm();
    const Vec3 n_i = ms.n_i.col(i);                                  // R_L e_i, world
    const Vec3 e_i = R_L.transpose() * n_i;                          // payload-frame e_i
    const Vec3 t_i = ws.t.segment<3>(3 * i);                         // T_di e_di of (35)
    const double T_cmd = t_i.dot(e_i);                               // T_di e_di^T e_i of (42)
    Vec3 cable;
    if (C5) {
      // C5: the whole desired cable force R_L t_i, its component along the measured cable
      // floored smoothly at 0 (a cable cannot push). (42)'s projection onto e_i drops the
      // part of t_i across the cable, which is how the payload loop asks the UAVs to lead
      // the payload sideways; without it the payload's feedback reaches the UAVs only
      // through their tracking of p_di.
      // (The floor's width: a tenth of m_L g / N since the scale-free defaults, the one
      // change of the equations made to this copy; it was a fixed 0.5 N.)
      const Vec3 t_pos = t_i + (smooth_floor(T_cmd, 0.0, 0.1 * mdl.m_L * g / N) - T_cmd) * e_i;
      cable = (1.0 / m_i) * (R_L * t_pos);                           // C5, replaces (42)'s term
    } else {
      cable = (1.0 / m_i) * (R_L * (T_cmd * e_i));                   // (1/m_i) R_L (T_di e_di^T e_i) e_i
    }
    const double kappa_i = C2 ? prm.kappa_i[i] : 1.0;                // C2 (printed: 1)
    // C7: the velocity feedback K_2i z_2i smoothly capped at a_max_i.
    const Vec3 fb_i = C7 ? smooth_cap(Vec3(prm.K_2i[i] * z_2i), prm.a_max_i[i])
                         : Vec3(prm.K_2i[i] * z_2i);
    const Vec3 u_bar = kappa_i * ws.E.col(i) - out.alpha_dot_pi.col(i) + g * e_z  // Eq. (42)
                       + fb_i
                       + delta_hat_i * z_2i / std::sqrt(z_2i_sq + eps_i2) + cable;  // Eq. (42)
    Vec3 u_i;
    if (C1) {
      u_i = rho_hat_mi * u_bar;                                      // C1, replaces (41)
      // u_i3 > 0 (assumed by (85)-(87)): a smooth floor at u_min m_i g, then a smooth
      // cap of the horizontal part h at h_max = tan(tilt_max) u_i3,
      // h / (1 + (h / h_max)^8)^(1/8): the identity to within 0.2 % up to 0.6 h_max (a
      // milder cap, h / sqrt(1 + (h/h_max)^2), took 11 % off the formation's own tilt at
      // 0.57 h_max and left heavy payloads' UAVs inward of p_di).
      const double u_min = prm.u_min_i[i] * m_i * g;
      u_i.z() = smooth_floor(u_i.z(), u_min, 0.1 * u_min);
      const double h_max = std::tan(prm.tilt_max_i[i]) * u_i.z();
      const double x2 = (u_i.x() * u_i.x() + u_i.y() * u_i.y()) / (h_max * h_max);
      const double x8 = (x2 * x2) * (x2 * x2);
      const double shrink = 1.0 / std::pow(1.0 + x8, 0.125);
      u_i.x() *= shrink;
      u_i.y() *= shrink;
    } else {
      const double ub2_rho2 = u_bar.squaredNorm() * rho_hat_mi * rho_hat_mi;
      u_i = z_2i * ub2_rho2 / std::sqrt(z_2i_sq * ub2_rho2 + eps_i2);  // Eq. (41)
    }
    out.estimate_dot[est::uav(i, est::kDeltai)] =
        prm.n_deltai[i] * ubf::lemma1(z_2i_sq, eps_i) - prm.sigma_deltai[i] * delta_hat_i;  // (43)
    if (C3) {
      out.estimate_dot[est::uav(i, est::kRhomi)] = project(         // C3, (44) projected
          rho_hat_mi_raw,
          prm.n_rhomi[i] * z_2i.dot(u_bar) - prm.sigma_rhomi[i] * (rho_hat_mi_raw - m_i),
          rho_min, rho_max);
    } else {
      out.estimate_dot[est::uav(i, est::kRhomi)] =
          prm.n_rhomi[i] * z_2i.dot(u_bar) - prm.sigma_rhomi[i] * rho_hat_mi;  // Eq. (44)
    }
    out.z_2i.col(i) = z_2i;
    out.u_i.col(i) = u_i;

    // --- thrust and desired attitude, Appendix F ---
    const RefJet1& psi = ref.psi_di[static_cast<std::size_t>(sf_clamp_index(i, ref.psi_di.size()))];
    ThrustAttitude ta;
    if (C1) {
      ta.F = u_i.norm();                                             // Eq. (85)
      const double c = std::cos(psi(0)), s = std::sin(psi(0));
      ta.phi_d = std::asin(std::clamp((u_i.x() * s - u_i.y() * c) / ta.F, -1.0, 1.0));  // (86)
      ta.theta_d = std::atan2(u_i.x() * c + u_i.y() * s, u_i.z());  // (87), C1: atan2, u_i3 > 0
    } else {
      ta = sf_thrust_and_attitude(u_i, psi(0));                         // Eqs. (85)-(87)
    }
    out.F[i] = ta.F;
    const Vec3 Theta_di(ta.phi_d, ta.theta_d, psi(0));
    out.Theta_di.col(i) = Theta_di;

    // --- C6: command filter phi_f'' = w^2 (phi_d - phi_f) - 2 zeta w phi_f' (and theta) ---
    const int iF = est::filter(i, est::kPhiF, N), iT = est::filter(i, est::kThetaF, N);
    const int iFd = est::filter(i, est::kPhiDotF, N), iTd = est::filter(i, est::kThetaDotF, N);
    const double wf = prm.omega_fi[i], zf = prm.zeta_fi[i];
    const double phi_ddot_f = wf * wf * (ta.phi_d - est[iF]) - 2.0 * zf * wf * est[iFd];
    const double theta_ddot_f = wf * wf * (ta.theta_d - est[iT]) - 2.0 * zf * wf * est[iTd];
    out.estimate_dot[iF] = est[iFd];
    out.estimate_dot[iT] = est[iTd];
    out.estimate_dot[iFd] = phi_ddot_f;
    out.estimate_dot[iTd] = theta_ddot_f;
    const Vec3 Theta_c(est[iF], est[iT], psi(0));
    out.Theta_ci.col(i) = Theta_c;

    // --- Steps 8-9: attitude ---
    Vec3 tau_i;
    if (C6) {
      const double rho_raw = est[est::uav(i, est::kRhoJi)];
      const double rho_hat_Ji = std::clamp(rho_raw, prm.rho_Ji_min[i], prm.rho_Ji_max[i]);
      const EulerKinematics kin_i = sf_euler_kinematics(ms.Theta_i.col(i));
      const AttitudeCE a = attitude_ce(kin_i, ms.Theta_i.col(i), ms.w_i.col(i), Theta_c,
                                       Vec3(est[iFd], est[iTd], psi(1)),
                                       Vec3(phi_ddot_f, theta_ddot_f, psi(2)), prm.K_3i[i],
                                       prm.K_4i[i], rho_hat_Ji);
      tau_i = a.tau;                                                 // C6, replaces (58)
      out.estimate_dot[est::uav(i, est::kRhoJi)] = project(         // C6, replaces (60)
          rho_raw,
          prm.n_rhoJi[i] * a.rho_dot_gradient -
              prm.sigma_rhoJi[i] * (rho_raw - prm.rho_hat_Ji0[i]),
          prm.rho_Ji_min[i], prm.rho_Ji_max[i]);
      out.estimate_dot[est::uav(i, est::kZetai)] =                   // (61) has no term left
          -prm.sigma_zetai[i] * est[est::uav(i, est::kZetai)];
      out.z_3i.col(i) = a.z_3;
      out.z_4i.col(i) = a.z_4;
      out.Xi_i[i] = 0.0;
    } else {
      tau_i = sf_printed_uav_attitude(prm, i, Theta_di, ms, est, out);  // Eqs. (56)-(61)
    }
    out.tau.col(i) = tau_i;

    if (mdl.rotor_level) sf_rotor_level_output(mdl, i, ta.F, tau_i, out);  // Remark 8
  }
  sf_check_finite(out);
}


/// controller_step as it was: dispatch on the variant.
inline void sf_controller_step(const ControllerParams& params, const ControllerModel& model,
                               const ReferenceSample& ref, const Measurement& meas,
                               const Eigen::VectorXd& estimates, ControllerWorkspace& ws,
                               ControllerOutput& out) {
  if (params.variant == ControllerVariant::kPrinted)
    sf_printed_step(params, model, ref, meas, estimates, ws, out);
  else
    sf_corrected_step(params, model, ref, meas, estimates, ws, out);
}
// NOLINTEND

}  // namespace cotrans::testing::straightforward
