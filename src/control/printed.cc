// Section IV of the paper ("Adaptive Cooperative Load Transportation by a Team of
// Quadrotors With Multiple Constraint Requirements"), exactly as
// printed: Steps 1-9, eqs. (15)-(61) with Appendices A-H. Every line that implements the
// paper cites its equation.
//
// Where the code interprets or departs from the printed text (also in
// docs/paper-notes.md, "Controller — printed variant"):
//  1. (29) is printed as a vector law for the scalar rho_hat_JL; it is implemented as
//     n_rhoJL z_4L^T Psi_L^T mu_bar_L - sigma_rhoJL rho_hat_JL, by analogy with (60).
//  2. In (37)-(38), zeta_i and zeta_eij stand for the time-derivative terms printed as
//     zeta_dot_i of (80) and zeta_dot_eij of (82).
//  3. (82) prints x_dot_j in both halves (they would cancel); the derivative of d_ij is
//     (p_i - p_j)^T (p_dot_i - p_dot_j) / d_ij, which gives the factor 2 of E_i in (37).
//  4. e_i in (42) is the payload-frame measured cable direction R_L^T n_i; T_di e_di is the
//     payload-frame vector of (35); so the cable term is (1/m_i)(T_di e_di . e_i) R_L e_i.
//  5. Removable 0/0 points are simplified analytically (ubf.h): alpha_pL - p_dot_dL =
//     (p_L - p_dL)(d Omega_dot / Omega^2 - K_1L (Omega - d)/Omega), eta deta/dd E =
//     Omega^3 (p - p_d)/(Omega - d)^3, eta_ei zeta_i = Omega^3 e.p_dot_di/(Omega-d)^3 +
//     Omega d^3 Omega_dot/(Omega - d)^3.
//  6. Remark 4's E_i = 0 deadlock: 1/(E_i^T E_i) is replaced by
//     1/max(E_i^T E_i, deadlock_threshold^2) (continuous); ||E_i|| < threshold while
//     |bracket| > deadlock_bracket_tol is reported as a deadlock.
//  7. (89): the parenthesis of the inequality is misplaced; Xi_i is implemented as its
//     printed definition, ||Psi_i|| times the sum of all four norms. Matrix norms are
//     induced 2-norms; ||S(v)|| = ||v||.
//  8. Yaw errors (third components of z_3L and z_3i) are wrapped to (-pi, pi].
//  9. (86)-(87) literally (arctan, not atan2); u_i = 0 gives phi_di = theta_di = 0.
// 10. Exact derivatives: alpha_dot_pL and alpha_dot_pi by forward-mode dual numbers seeded
//     with measured velocities, reference derivatives and Omega_dot; alpha_dot_ThetaL
//     analytically. The printed law needs no Theta_dot_di ((89) bounds it by an unknown).
#include "cotrans/control/printed.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "control/dual.h"
#include "control/printed_parts.h"
#include "cotrans/control/allocation.h"
#include "cotrans/control/ubf.h"

namespace cotrans {


ThrustAttitude thrust_and_attitude(const Vec3& u, double psi_d) {
  ThrustAttitude r;
  r.F = u.norm();  // Eq. (85)
  if (r.F == 0.0) return r;
  const double c = std::cos(psi_d), s = std::sin(psi_d);
  const double arg = std::clamp((u.x() * s - u.y() * c) / r.F, -1.0, 1.0);
  r.phi_d = std::asin(arg);                               // Eq. (86)
  r.theta_d = std::atan((u.x() * c + u.y() * s) / u.z()); // Eq. (87), arctan as printed
  return r;
}

Eigen::Vector4d rotor_speeds_squared(double F, const Vec3& tau, double l, double v,
                                     double drag) {
  // Remark 8: [F; tau_phi; tau_theta; tau_psi] = A [w1^2; w2^2; w3^2; w4^2], inverted.
  const double A = F / v;                 // w1^2 + w2^2 + w3^2 + w4^2
  const double B = tau.x() / (l * v);     // w4^2 - w2^2
  const double C = tau.y() / (l * v);     // w3^2 - w1^2
  const double D = tau.z() / drag;        // w1^2 - w2^2 + w3^2 - w4^2
  const double s13 = 0.5 * (A + D), s24 = 0.5 * (A - D);
  return {0.5 * (s13 - C), 0.5 * (s24 - B), 0.5 * (s13 + C), 0.5 * (s24 + B)};
}

EulerKinematics euler_kinematics(const Vec3& Theta) {
  EulerKinematics k;
  // Angles in locals: one sincos each (std::sin may write errno, which would make the
  // compiler reload Theta and call sin and cos separately).
  const double phi = Theta.x(), theta = Theta.y();
  k.sf = std::sin(phi);
  k.cf = std::cos(phi);
  k.st = std::sin(theta);
  k.ct = std::cos(theta);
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

Mat3 EulerKinematics::Psi_dot(const Vec3& Theta_dot) const {
  const double fd = Theta_dot.x(), td = Theta_dot.y();
  Mat3 P;
  P << 0.0, 0.0, -ct * td,
       0.0, -sf * fd, cf * ct * fd - sf * st * td,
       0.0, -cf * fd, -sf * ct * fd - cf * st * td;
  return P;
}

Mat3 EulerKinematics::R(double psi) const {
  const double sp = std::sin(psi), cp = std::cos(psi);
  Mat3 R;
  R << ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp,   // Eq. (3)
       ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp,
       -st, sf * ct, cf * ct;
  return R;
}

double spectral_norm(const Mat3& A) {
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(A.transpose() * A, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff()));
}

Vec3 printed_payload_attitude(const ControllerParams& prm, const ReferenceSample& ref,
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
  const Vec3 z_3L = attitude_error(ms.Theta_L, Theta_dL);            // z_3L = Theta_L - Theta_dL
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

namespace {

/// Step 6, own-tracking terms: E_i of (37) and the bracket of (38) (with their rates) start
/// from vehicle i's own barrier; d_ei (8), eta_ei (15) and the constraint (12).
void own_tracking_terms(const ControllerParams& prm, const ReferenceSample& ref,
                        const Measurement& ms, ControllerWorkspace& ws, ControllerOutput& out) {
  const Dual Omega_dHi(ref.Omega_dHi(0), ref.Omega_dHi(1));
  const Dual Omega_dot_dHi(ref.Omega_dHi(1), ref.Omega_dHi(2));
  for (int i = 0; i < ws.num_uavs; ++i) {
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
    if (!ubf::inside_upper(d_ei.v, Omega_dHi.v))
      set_failure(out, StatusCode::kOutsideConstraint, "UAV tracking constraint (12) crossed");
  }
}

/// Step 6, separation terms of E_i (37) and of the bracket of (38), each pair once
/// (eta_eij = eta_eji); d_eij (13), eta_eij (15), vartheta_ij (9) and the constraint (13).
/// The O(N^2) loop in lean form: the geometry in plain doubles (PairGeometry), the barrier
/// (15) and its partials through 1/((Omega_H - x)(Omega_W + x)) (the same expressions as
/// ubf::two_sided, with one division instead of eight).
void pair_terms(const ControllerParams& prm, const ReferenceSample& ref, const Measurement& ms,
                ControllerWorkspace& ws, ControllerOutput& out) {
  const int N = ws.num_uavs;
  const Dual Omega_Hij(ref.Omega_Hij(0), ref.Omega_Hij(1));
  const Dual Omega_dot_Hij(ref.Omega_Hij(1), ref.Omega_Hij(2));
  const Dual Omega_Wij(ref.Omega_Wij(0), ref.Omega_Wij(1));
  const Dual Omega_dot_Wij(ref.Omega_Wij(1), ref.Omega_Wij(2));
  const Dual HW = Omega_Hij * Omega_Wij;
  for (int i = 0; i < N; ++i) {
    for (int j = i + 1; j < N; ++j) {
      const PairGeometry pg(ms, ref, i, j);
      const Dual d_eij(pg.x(), pg.x_dot());                          // d_eij = d_ij - vartheta_ij
      const Dual vartheta_dot_ij(pg.vt_dot, pg.vt_ddot);             // (82), vartheta_dot
      const Dual a = Omega_Hij - d_eij, b = Omega_Wij + d_eij;
      const Dual iD = reciprocal(a * b);                             // 1 / ((Omega_H - x)(Omega_W + x))
      const Dual ia = b * iD;                                        // 1 / (Omega_H - x)
      const Dual ib = a * iD;                                        // 1 / (Omega_W + x)
      const Dual x2 = d_eij * d_eij;
      const Dual eta = HW * d_eij * iD;                              // Eq. (15), eta_eij
      const Dual deta_dx = HW * (HW + x2) * (iD * iD);               // d eta_eij / d d_eij
      const Dual deta_dOmegaH = -(Omega_Wij * x2 * ia * iD);         // d eta_eij / d Omega_Hij
      const Dual deta_dOmegaW = Omega_Hij * x2 * ib * iD;            // d eta_eij / d Omega_Wij
      const Dual zeta_eij = deta_dx * vartheta_dot_ij
                            - (deta_dOmegaH * Omega_dot_Hij + deta_dOmegaW * Omega_dot_Wij);  // (82)
      const Dual inv_d(pg.inv_d, -pg.d_dot * pg.inv_d * pg.inv_d);
      const Dual c = scaled(2.0, eta * deta_dx * inv_d);             // Eq. (37), 2 eta deta/dd / d_ij
      const Vec3 E_pair = pg.r * c.v;                                // (x_i - x_j, ...) term
      const Vec3 E_pair_dot = pg.r_dot * c.v + pg.r * c.d;
      const Dual eta2 = eta * eta;
      const Dual eta_zeta = eta * zeta_eij;
      const Dual br_i = scaled(-prm.K_eij[i], eta2) + eta_zeta;      // Eq. (38), pair terms
      const Dual br_j = scaled(-prm.K_eij[j], eta2) + eta_zeta;      // Eq. (38), pair terms
      ws.E.col(i) += E_pair;
      ws.E_dot.col(i) += E_pair_dot;
      ws.E.col(j) -= E_pair;                                         // (x_j - x_i) = -(x_i - x_j)
      ws.E_dot.col(j) -= E_pair_dot;
      ws.bracket[i] += br_i.v;
      ws.bracket_dot[i] += br_i.d;
      ws.bracket[j] += br_j.v;
      ws.bracket_dot[j] += br_j.d;
      const int k = pair_index(i, j, N);
      out.d_eij[k] = d_eij.v;
      out.eta_eij[k] = eta.v;
      out.theta_ij[k] = pg.vt;
      if (!ubf::inside_two_sided(d_eij.v, Omega_Hij.v, Omega_Wij.v))
        set_failure(out, StatusCode::kOutsideConstraint, "inter-UAV safety constraint (13) crossed");
    }
  }
}

/// Step 6, Eq. (38): alpha_pi = E_i bracket_i / (E_i^T E_i) and its exact rate, with
/// Remark 4's saturated inverse 1/max(E^T E, threshold^2) and its deadlock report.
void kinematic_laws(const ControllerParams& prm, const ControllerWorkspace& ws,
                    ControllerOutput& out) {
  out.deadlock_count = 0;
  const double thr2 = prm.deadlock_threshold * prm.deadlock_threshold;
  for (int i = 0; i < ws.num_uavs; ++i) {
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

}  // namespace

void printed_uav_kinematics(const ControllerParams& prm, const ReferenceSample& ref,
                            const Measurement& ms, ControllerWorkspace& ws,
                            ControllerOutput& out) {
  own_tracking_terms(prm, ref, ms, ws, out);                         // (37)-(38), own terms
  pair_terms(prm, ref, ms, ws, out);                                 // (37)-(38), pairs
  kinematic_laws(prm, ws, out);                                      // Eq. (38)
}

Vec3 printed_uav_attitude(const ControllerParams& prm, int i, const Vec3& Theta_di,
                          const Measurement& ms, const Eigen::VectorXd& est,
                          ControllerOutput& out) {
  const double eps_i = prm.eps_i[i];
  const double eps_i2 = eps_i * eps_i;
  const double rho_hat_Ji = est[est::uav(i, est::kRhoJi)];
  const double zeta_hat_i = est[est::uav(i, est::kZetai)];

  // --- Step 8: attitude kinematics ---
  const Vec3 Theta_i = ms.Theta_i.col(i);
  const EulerKinematics kin_i = euler_kinematics(Theta_i);
  const Mat3& Gamma_i = kin_i.Gamma;                               // Eq. (4)
  const Mat3& Psi_i = kin_i.Psi;                                   // Eq. (66)
  const Vec3 Theta_dot_i = Gamma_i * ms.w_i.col(i);                // Eq. (1), Theta_dot_i
  const Vec3 z_3i = attitude_error(Theta_i, Theta_di);             // z_3i = Theta_i - Theta_di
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

void rotor_level_output(const ControllerModel& mdl, int i, double F, const Vec3& tau,
                        ControllerOutput& out) {
  const Eigen::Vector4d w2 = rotor_speeds_squared(F, tau, mdl.rotor_arm[i],
                                                  mdl.rotor_thrust_factor[i],
                                                  mdl.rotor_drag_factor[i]);  // Remark 8
  for (int k = 0; k < 4; ++k) {
    if (w2[k] < 0.0) ++out.rotor_clamped;
    out.rotor_speed(k, i) = std::sqrt(std::max(0.0, w2[k]));
  }
}

void check_finite(ControllerOutput& out) {
  if (!out.F.allFinite() || !out.tau.allFinite() || !out.estimate_dot.allFinite())
    set_failure(out, StatusCode::kNumericalFailure, "non-finite controller output");
}

void store_tensions(const ControllerWorkspace& ws, ControllerOutput& out) {
  for (int i = 0; i < ws.num_uavs; ++i) {
    out.T_d.col(i) = ws.t.segment<3>(3 * i);                         // T_di e_di, payload frame
    out.T_d_norm[i] = out.T_d.col(i).norm();
  }
}

namespace {

/// Step 1's results Step 2 uses.
struct PrintedPayloadTracking {
  Vec3 e_L;                     ///< p_L - p_dL
  double d_eL = 0.0;            ///< (7)
  Vec3 alpha_pL, alpha_dot_pL;  ///< (18) and its exact rate
};

/// Step 1, payload position kinematics: d_eL (7), eta_eL (15), alpha_pL (18) and its exact
/// rate; the constraint (11). Dual numbers carry (value, time derivative): p_L' = v_L, ...
PrintedPayloadTracking payload_position_kinematics(const ControllerParams& prm,
                                                   const ReferenceSample& ref,
                                                   const Measurement& ms, ControllerOutput& out) {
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
  if (!ubf::inside_upper(d_eL.v, Omega_dHL.v))
    set_failure(out, StatusCode::kOutsideConstraint, "payload tracking constraint (11) crossed");
  out.d_eL = d_eL.v;
  out.eta_eL = U_L.eta;
  out.alpha_pL = alpha_pL;
  out.alpha_dot_pL = alpha_dot_pL;
  return {value(e_L), d_eL.v, alpha_pL, alpha_dot_pL};
}

/// Step 2, payload translational dynamics: F_dL of Eq. (21) and the law (22). Returns F_dL
/// (world frame).
Vec3 payload_force(const ControllerParams& prm, const ControllerModel& mdl,
                   const ReferenceSample& ref, const Measurement& ms, const Eigen::VectorXd& est,
                   const PrintedPayloadTracking& pt, ControllerOutput& out) {
  const double g = mdl.g;
  const Vec3 e_z = Vec3::UnitZ();
  const double delta_hat_1L = est[est::kDelta1L];
  const double eps_L = prm.eps_L;
  const double eps_L2 = eps_L * eps_L;
  const Vec3 z_2L = ms.v_L - pt.alpha_pL;                            // z_2L = p_dot_L - alpha_pL
  const double z_2L_sq = z_2L.squaredNorm();
  // eta_eL (d eta_eL/d d_eL) E_L = Omega^3 (p_L - p_dL)/(Omega - d)^3 (removable form)
  const Vec3 eta_deta_E_L = ubf::eta_deta_dd_over_d(pt.d_eL, ref.Omega_dHL(0)) * pt.e_L;
  const Vec3 F_dL = mdl.m_L * g * e_z - mdl.m_L * pt.alpha_dot_pL + prm.K_2L * z_2L  // (21)
                    + eta_deta_E_L                                                // Eq. (21)
                    + delta_hat_1L * z_2L / std::sqrt(z_2L_sq + eps_L2);          // Eq. (21)
  out.estimate_dot[est::kDelta1L] =
      prm.n_delta1L * ubf::lemma1(z_2L_sq, eps_L) - prm.sigma_delta1L * delta_hat_1L;  // Eq. (22)
  out.z_2L = z_2L;
  out.F_dL = F_dL;
  return F_dL;
}

/// Step 5, desired cable tensions: t = P^+ (R_dL^T F_dL; M_dL) of Eq. (35) into ws.t,
/// out.T_d, out.T_d_norm.
void desired_cable_tensions(const ReferenceSample& ref, const Vec3& F_dL, const Vec3& M_dL,
                            ControllerWorkspace& ws, ControllerOutput& out) {
  const Mat3 R_dL = rotation_zyx(ref.Theta_dL.col(0));              // R_dL = R(Theta_dL), (3)
  Vector6d w;
  w.head<3>() = R_dL.transpose() * F_dL;                             // Eq. (35), R_dL^T F_dL
  w.tail<3>() = M_dL;                                                // Eq. (35), M_dL
  if (ws.rank_P != 6) set_failure(out, StatusCode::kFailedPrecondition, "rank(P) < 6 (Assumption 4)");
  // P^+ (3N x 6) seen with its fixed column count (Eigen's fixed-size kernel; the same
  // product as corrected.cc's, so that the corrected law with C5 off is this one bit for bit).
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 6>> P_pinv(
      ws.P_pinv.data(), 3 * ws.num_uavs, 6);
  ws.t.noalias() = P_pinv * w;                                       // Eq. (35)
  store_tensions(ws, out);
}

/// Step 7 for vehicle i, translational dynamics: z_2i, u_bar of Eq. (42), u_i of (41) and
/// the laws (43), (44). Returns u_i.
Vec3 uav_thrust_vector(const ControllerParams& prm, const ControllerModel& mdl,
                       const Measurement& ms, const Eigen::VectorXd& est,
                       const ControllerWorkspace& ws, const Mat3& R_L, int i,
                       ControllerOutput& out) {
  const double g = mdl.g;
  const Vec3 e_z = Vec3::UnitZ();
  const double m_i = mdl.m_i[i];
  const double eps_i = prm.eps_i[i];
  const double eps_i2 = eps_i * eps_i;
  const double delta_hat_i = est[est::uav(i, est::kDeltai)];
  const double rho_hat_mi = est[est::uav(i, est::kRhomi)];
  const Vec3 z_2i = ms.v_i.col(i) - out.alpha_pi.col(i);             // z_2i = p_dot_i - alpha_pi
  const double z_2i_sq = z_2i.squaredNorm();
  const Vec3 e_i = R_L.transpose() * ms.n_i.col(i);                  // payload-frame e_i
  const Vec3 Td_e_di = ws.t.segment<3>(3 * i);                       // T_di e_di of (35)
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
  return u_i;
}

}  // namespace

void printed_step(const ControllerParams& prm, const ControllerModel& mdl,
                  const ReferenceSample& ref, const Measurement& ms,
                  const Eigen::VectorXd& est, ControllerWorkspace& ws, ControllerOutput& out) {
  begin_step(out);
  const PrintedPayloadTracking pt = payload_position_kinematics(prm, ref, ms, out);  // Step 1
  const Vec3 F_dL = payload_force(prm, mdl, ref, ms, est, pt, out);  // Step 2, (21)-(22)
  const EulerKinematics kin_L = euler_kinematics(ms.Theta_L);
  const Vec3 M_dL = printed_payload_attitude(prm, ref, ms, est, kin_L, out);  // Steps 3-4, (27)
  desired_cable_tensions(ref, F_dL, M_dL, ws, out);                  // Step 5, (35)
  printed_uav_kinematics(prm, ref, ms, ws, out);                     // Step 6, (37)-(38)
  // Steps 7-9 per UAV
  const Mat3 R_L = kin_L.R(ms.Theta_L.z());                          // R_L = R(Theta_L), (3)
  out.rotor_clamped = 0;
  for (int i = 0; i < mdl.num_uavs; ++i) {
    const Vec3 u_i = uav_thrust_vector(prm, mdl, ms, est, ws, R_L, i, out);  // Step 7
    // Appendix F: thrust and desired attitude
    const double psi_di = ref.psi_di[clamp_index(i, ref.psi_di.size())](0);
    const ThrustAttitude ta = thrust_and_attitude(u_i, psi_di);      // Eqs. (85)-(87)
    out.F[i] = ta.F;                                                 // Eq. (85)
    const Vec3 Theta_di(ta.phi_d, ta.theta_d, psi_di);
    out.Theta_di.col(i) = Theta_di;
    const Vec3 tau_i = printed_uav_attitude(prm, i, Theta_di, ms, est, out);  // Steps 8-9, (58)
    if (mdl.rotor_level) rotor_level_output(mdl, i, ta.F, tau_i, out);  // Remark 8
  }
  check_finite(out);
}

}  // namespace cotrans
