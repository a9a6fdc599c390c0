// The corrected design (docs/paper-notes.md, "Corrected design"): Section IV's structure with the
// corrections C1-C17 listed in include/cotrans/control/corrected.h and justified in
// docs/paper-notes.md, "Corrected design". Every line that keeps a printed equation cites it; every
// line that replaces one names the correction. With a correction off (Corrections; scenario key
// use_Ck: 0) the printed equation runs instead (the printed pieces are shared with printed.cc
// through control/printed_parts.h). corrected_step is the sequence of Steps 1-9, one function
// per step (or per correction within a step), below the helpers they share.
#include "cotrans/control/corrected.h"

#include <algorithm>
#include <cmath>

#include "control/dual.h"
#include "control/filters.h"
#include "control/printed_parts.h"
#include "cotrans/control/allocation.h"
#include "cotrans/control/printed.h"
#include "cotrans/control/ubf.h"

namespace cotrans {

namespace {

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
/// Evaluated in dual numbers with one division and one square root of its own:
/// inv_Omega = reciprocal(Omega) is passed in (shared by every vehicle of one family) and
/// 1/sqrt(1 + q) is formed once and multiplied.
Dual capped_gain(const Dual& d, const Dual& Omega, const Dual& inv_Omega, const Dual& Omega_dot,
                 double K, double v_max, double a_br) {
  const Dual funnel = d * Omega_dot * (inv_Omega * inv_Omega);
  const Dual k = scaled(K, (Omega - d) * inv_Omega);
  const double v2 = v_max * v_max;
  const Dual q = scaled(1.0 / (2.0 * a_br * v2), k * k * d * (v2 + scaled(2.0 * a_br, d)));
  // 1 / sqrt(1 + q) and its rate -q' / (2 (1 + q)^(3/2)).
  const double s = std::sqrt(1.0 + q.v);
  const double inv_s = 1.0 / s;
  const Dual inv_sqrt(inv_s, -0.5 * q.d * inv_s * inv_s * inv_s);
  return funnel - k * inv_sqrt;
}

/// C7: v / sqrt(1 + |v|^2 / c^2), a smooth cap of |v| at c that is ~v for |v| << c and
/// keeps v^T cap(v) > 0 (the Lyapunov decrease of a velocity loop stays negative).
Vec3 smooth_cap(const Vec3& v, double c) {
  return v / std::sqrt(1.0 + v.squaredNorm() / (c * c));
}

/// Projection of an adaptive law onto [lo, hi]: the derivative is zeroed where it would
/// leave the interval (the standard projection operator for a scalar estimate).
double project(double x, double x_dot, double lo, double hi) {
  if ((x >= hi && x_dot > 0.0) || (x <= lo && x_dot < 0.0)) return 0.0;
  return x_dot;
}

/// C12: the rate x_dot of a vector estimate kept in the ball |x| <= r: outside or on the
/// sphere, the outward radial part of x_dot is removed (the standard projection operator).
Vec3 project_ball(const Vec3& x, const Vec3& x_dot, double r) {
  const double n2 = x.squaredNorm();
  const double out = x.dot(x_dot);
  if (n2 < r * r || out <= 0.0) return x_dot;
  return x_dot - x * (out / n2);
}

/// Smooth max(x, lo): lo + ((x - lo) + sqrt((x - lo)^2 + w^2)) / 2 (C-infinity; exceeds
/// max(x, lo) by at most w / 2, at x = lo).
double smooth_floor(double x, double lo, double w) {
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
AttitudeCE attitude_ce(const EulerKinematics& kin, const Vec3& Theta, const Vec3& w_body,
                       const Vec3& Theta_c, const Vec3& Theta_dot_c, const Vec3& Theta_ddot_c,
                       double K_3, double K_4, double rho) {
  // The products with Gamma (4), Psi (66) and Psi_dot written out over their non-zero
  // entries (Gamma's first column is e_1, Psi's first row (1, 0, -s theta), Psi_dot's
  // first column 0): the same sums as the 3 x 3 products, without the terms that are 0.
  const Mat3& G = kin.Gamma;
  const double sf = kin.sf, cf = kin.cf, st = kin.st, ct = kin.ct;
  auto Psi_times = [&](const Vec3& v) {                            // Eq. (66), Psi v
    return Vec3(v.x() - st * v.z(), cf * v.y() + (sf * ct) * v.z(),
                -sf * v.y() + (cf * ct) * v.z());
  };
  AttitudeCE r;
  const Vec3 Theta_dot(w_body.x() + G(0, 1) * w_body.y() + G(0, 2) * w_body.z(),  // (1)-(2)
                       G(1, 1) * w_body.y() + G(1, 2) * w_body.z(),
                       G(2, 1) * w_body.y() + G(2, 2) * w_body.z());
  r.z_3 = attitude_error(Theta, Theta_c);                          // z_3 (yaw wrapped)
  const Vec3 alpha = Theta_dot_c - K_3 * r.z_3;                    // (25) / (56) + feedforward
  r.z_4 = Theta_dot - alpha;
  const Vec3 alpha_dot = Theta_ddot_c - K_3 * (Theta_dot - Theta_dot_c);  // exact
  r.s = Psi_times(r.z_4);                                          // Eq. (66): w - Psi alpha
  const double fd = Theta_dot.x(), td = Theta_dot.y();             // Psi_dot alpha:
  const Vec3 Psi_dot_alpha(-ct * td * alpha.z(),
                           -sf * fd * alpha.y() + (cf * ct * fd - sf * st * td) * alpha.z(),
                           -cf * fd * alpha.y() + (-sf * ct * fd - cf * st * td) * alpha.z());
  r.a_r = Psi_dot_alpha + Psi_times(alpha_dot);
  const Vec3 Gt_z_3(r.z_3.x(),                                     // Gamma^T z_3
                    G(0, 1) * r.z_3.x() + G(1, 1) * r.z_3.y() + G(2, 1) * r.z_3.z(),
                    G(0, 2) * r.z_3.x() + G(1, 2) * r.z_3.y() + G(2, 2) * r.z_3.z());
  r.tau = rho * (r.a_r - K_4 * r.s - Gt_z_3);
  r.rho_dot_gradient = -r.s.dot(r.a_r);
  return r;
}

/// C10: the prediction-error adaptation of rho_hat_Ji (an estimate of
/// the isotropic inertia j of J_i w' + w x J_i w = tau_i). Both sides low-passed by
/// lambda / (s + lambda) (filter states in the estimate vector, so no measurement is
/// differentiated): y = lambda (w - w_f) is the filtered angular acceleration and
/// j y = tau_f up to the gyroscopic term (zero for an isotropic J) and the filters' start
/// transient. The normalised gradient of |rho y - tau_f|^2 / 2,
///   rho_dot = -gamma (rho y - tau_f)^T y / (|y|^2 + y0^2) = -gamma (rho - j) |y|^2 / (|y|^2 + y0^2),
/// moves rho towards j whenever the attitude loop is excited, at a rate independent of the
/// vehicle's scale, and stops (no drift) when it is not. Writes the filters' derivatives
/// into estimate_dot; returns rho_dot (C10's law in place of C6's gradient; named composite
/// for its first form, which added it to that gradient).
double composite_inertia_rate(const ControllerParams& prm, int i, int N, const Vec3& w,
                              const Vec3& tau, double rho, const Eigen::VectorXd& est,
                              Eigen::VectorXd& estimate_dot) {
  const double lambda = prm.lambda_Ji[i];
  const int iw = est::filter(i, est::kWf, N), it = est::filter(i, est::kTauf, N);
  const Vec3 w_f(est[iw], est[iw + 1], est[iw + 2]);
  const Vec3 tau_f(est[it], est[it + 1], est[it + 2]);
  const Vec3 y = lambda * (w - w_f);                                 // filtered w'
  for (int a = 0; a < 3; ++a) {
    estimate_dot[iw + a] = y[a];                                     // w_f' = lambda (w - w_f)
    estimate_dot[it + a] = lambda * (tau[a] - tau_f[a]);             // tau_f'
  }
  const double y0 = prm.y0_Ji[i];
  return -prm.gamma_Ji[i] * (rho * y - tau_f).dot(y) / (y.squaredNorm() + y0 * y0);
}

/// What every step of one corrected_step reads, and the output it writes: the inputs, the
/// corrections under their labels C1-C13 (Corrections; C14 and C15 are read where they
/// act) and C13's inner edge. Built once per step; holds references only (no allocation).
struct StepContext {
  const ControllerParams& prm;
  const ControllerModel& mdl;
  const ReferenceSample& ref;
  const Measurement& ms;
  const Eigen::VectorXd& est;
  ControllerWorkspace& ws;
  ControllerOutput& out;
  int N;
  double g;
  double inner;  ///< C13: the fraction of each funnel at whose inner edge an error is held
  bool C1, C2, C3, C4, C5, C6, C7, C8, C9, C10, C11, C12, C13;
};

StepContext make_context(const ControllerParams& prm, const ControllerModel& mdl,
                         const ReferenceSample& ref, const Measurement& ms,
                         const Eigen::VectorXd& est, ControllerWorkspace& ws,
                         ControllerOutput& out) {
  const Corrections& on = prm.corrections;
  return {prm, mdl, ref, ms, est, ws, out, mdl.num_uavs, mdl.g,
          1.0 - prm.barrier_margin,
          on.certainty_equivalence_thrust, on.weighted_barrier_cross_terms,
          on.projected_mass_estimate, on.superposed_kinematic_laws, on.formation_tensions,
          on.attitude_command_filter, on.speed_caps, on.certainty_equivalence_payload_torque,
          on.swing_damping, on.composite_inertia_adaptation, on.filtered_path_feedforward,
          on.steady_force_estimates, on.funnel_projection};
}

/// What is fed forward in place of p_dot_dL, p_ddot_dL in (18), (21), (38), (42).
struct PathFeedforward {
  Vec3 v_ff, a_ff;
};

/// C11: the path velocity fed forward is v_f, the reference's passed through
/// v_f'' = w^2 (p_dot_dL - v_f) - 2 w v_f' (critically damped, state in the estimate
/// vector: no measurement is differentiated); its exact rate is the state a_f. The errors
/// e_L, e_i keep the true reference, so (11)-(13) are judged and enforced on it. Writes the
/// filter's law into estimate_dot; C11 off feeds the reference's own rates forward.
PathFeedforward path_feedforward(const StepContext& c) {
  const int N = c.N;
  const Vec3 v_f = c.est.segment<3>(est::feedforward(est::kVf, N));
  const Vec3 a_f = c.est.segment<3>(est::feedforward(est::kAf, N));
  const double w_ff = c.prm.omega_ffL;
  c.out.estimate_dot.segment<3>(est::feedforward(est::kVf, N)) = a_f;
  c.out.estimate_dot.segment<3>(est::feedforward(est::kAf, N)) =
      critically_damped_accel(c.ref.p_dL.col(1), v_f, a_f, w_ff);    // C11
  return {c.C11 ? v_f : Vec3(c.ref.p_dL.col(1)), c.C11 ? a_f : Vec3(c.ref.p_dL.col(2))};
}

/// Step 1's results the later steps use.
struct PayloadTracking {
  Vec3 e_L;          ///< p_L - p_dL (C13: projected onto the funnel's inner edge)
  double d_eL = 0.0;  ///< ||e_L|| (7) as the barriers see it
  Vec3 alpha_pL, alpha_dot_pL;  ///< (18) and its exact rate
};

/// Step 1, payload position kinematics: Eq. (7), (15), alpha_pL of (18) (C7's capped gain,
/// C11's feedforward, C13's projection) and its exact rate; the constraint (11).
PayloadTracking payload_position_kinematics(const StepContext& c, const PathFeedforward& ff) {
  const Measurement& ms = c.ms;
  const ReferenceSample& ref = c.ref;
  ControllerOutput& out = c.out;
  const Vec3D p_L = make_dual(ms.p_L, ms.v_L);
  const Vec3D p_dL = make_dual(ref.p_dL.col(0), ref.p_dL.col(1));
  const Vec3D p_dot_dL = make_dual(ff.v_ff, ff.a_ff);               // (18), C11
  const Dual Omega_dHL(ref.Omega_dHL(0), ref.Omega_dHL(1));
  const Dual Omega_dot_dHL(ref.Omega_dHL(1), ref.Omega_dHL(2));
  Vec3D e_L = p_L - p_dL;                                            // (x_L - x_dL, ...)
  Dual d_eL = sqrt(e_L.squaredNorm());                               // Eq. (7)
  out.d_eL = d_eL.v;
  if (c.C13 && d_eL.v >= c.inner * Omega_dHL.v) {
    // C13: a measured error at or past the funnel's inner edge is projected onto it (value
    // and rate of e_L r / d_eL with r = inner Omega_dHL), so (15)-(21) stay defined.
    const Dual r = scaled(c.inner, Omega_dHL);
    e_L = e_L * (r * reciprocal(d_eL));
    d_eL = r;
    ++out.barrier_clipped;
  }
  const Dual gain_L =
      c.C7 ? capped_gain(d_eL, Omega_dHL, reciprocal(Omega_dHL), Omega_dot_dHL, c.prm.K_1L,
                         c.prm.v_max_L, c.prm.a_br_L)                                      // C7
           : ubf::alpha_gain(d_eL, Omega_dHL, Omega_dot_dHL, c.prm.K_1L);                 // (18)
  const Vec3D alpha_pL_D = e_L * gain_L + p_dot_dL;                  // Eq. (18)
  const Vec3 alpha_pL = value(alpha_pL_D);
  const Vec3 alpha_dot_pL = deriv(alpha_pL_D);
  out.eta_eL = ubf::upper(d_eL.v, Omega_dHL.v).eta;                  // Eq. (15)
  if (!ubf::inside_upper(d_eL.v, Omega_dHL.v))
    set_failure(out, StatusCode::kOutsideConstraint, "payload tracking constraint (11) crossed");
  out.alpha_pL = alpha_pL;
  out.alpha_dot_pL = alpha_dot_pL;
  return {value(e_L), d_eL.v, alpha_pL, alpha_dot_pL};
}

/// C14: the formation's load f follows d_hat_L through the critically damped filter
/// f'' = w^2 (d_hat_L - f) - 2 w f' (formation_load() gives the reference the same law);
/// its state rests with C12 or C14 off.
void lean_filter(const StepContext& c, const Vec3& d_hat_L) {
  const int N = c.N;
  const int kf = est::lean(est::kLeanF, N), kd = est::lean(est::kLeanFDot, N);
  const Vec3 f = c.est.segment<3>(kf), f_dot = c.est.segment<3>(kd);
  const double w = c.prm.omega_lean;
  const bool C14 = c.C12 && c.prm.corrections.leaning_formation;
  c.out.estimate_dot.segment<3>(kf) = C14 ? f_dot : Vec3::Zero();
  c.out.estimate_dot.segment<3>(kd) =
      C14 ? critically_damped_accel(d_hat_L, f, f_dot, w) : Vec3::Zero();  // C14
}

/// C12: the steady force d_hat_L enters (21) as the feedback K_2L z_2L does and adapts
/// by d_hat_L' = omega_IL K_2L z_2L (the gradient that cancels its error's cross term
/// in V = m_L |z_2L|^2 / 2 + |d_hat_L - f|^2 / (2 omega_IL K_2L) for a constant force
/// f), projected onto the ball |d_hat_L| <= m_L g (no steady force is larger than the
/// payload's weight that a team could still carry). Adds it to F_dL; then C14's filter.
void payload_steady_force(const StepContext& c, const Vec3& z_2L, Vec3& F_dL) {
  const int k = est::disturbance_L(0, c.N);
  const Vec3 d_hat_L = c.est.segment<3>(k);
  if (c.C12) F_dL += d_hat_L;                                        // C12
  c.out.estimate_dot.segment<3>(k) =
      c.C12 ? project_ball(d_hat_L, Vec3(c.prm.omega_IL * c.prm.K_2L * z_2L), c.mdl.m_L * c.g)
            : Vec3::Zero();
  lean_filter(c, d_hat_L);
}

/// Step 2, payload translational dynamics: F_dL of Eq. (21) (C2's weight, C7's cap, C12's
/// steady force) and the law (22). Returns F_dL (world frame).
Vec3 payload_force(const StepContext& c, const PayloadTracking& pt) {
  const ControllerParams& prm = c.prm;
  const double m_L = c.mdl.m_L, g = c.g;
  const Vec3 e_z = Vec3::UnitZ();
  const double delta_hat_1L = c.est[est::kDelta1L];
  const double eps_L = prm.eps_L;
  const double eps_L2 = eps_L * eps_L;
  const Vec3 z_2L = c.ms.v_L - pt.alpha_pL;
  const double z_2L_sq = z_2L.squaredNorm();
  const double kappa_L = c.C2 ? prm.kappa_L : 1.0;                   // C2 (printed: 1)
  const Vec3 eta_deta_E_L = ubf::eta_deta_dd_over_d(pt.d_eL, c.ref.Omega_dHL(0)) * pt.e_L;
  // C7: the velocity feedback K_2L z_2L smoothly capped at m_L a_max_L.
  const Vec3 fb_L = c.C7 ? smooth_cap(Vec3(prm.K_2L * z_2L), m_L * prm.a_max_L)
                         : Vec3(prm.K_2L * z_2L);
  Vec3 F_dL = m_L * g * e_z - m_L * pt.alpha_dot_pL + fb_L                       // Eq. (21)
              + kappa_L * eta_deta_E_L                                            // (21), C2
              + delta_hat_1L * z_2L / std::sqrt(z_2L_sq + eps_L2);                // Eq. (21)
  c.out.estimate_dot[est::kDelta1L] =
      prm.n_delta1L * ubf::lemma1(z_2L_sq, eps_L) - prm.sigma_delta1L * delta_hat_1L;  // (22)
  payload_steady_force(c, z_2L, F_dL);                               // C12, C14
  c.out.z_2L = z_2L;
  c.out.F_dL = F_dL;
  return F_dL;
}

/// Steps 3-4 with C8: the certainty-equivalence payload torque (attitude_ce) with a
/// projected rho_hat_JL, replacing (27)-(31). Returns M_dL (payload frame).
Vec3 ce_payload_attitude(const StepContext& c, const EulerKinematics& kin_L) {
  const ControllerParams& prm = c.prm;
  const Eigen::VectorXd& est = c.est;
  ControllerOutput& out = c.out;
  const double rho_hat_JL = std::clamp(est[est::kRhoJL], prm.rho_JL_min, prm.rho_JL_max);
  const AttitudeCE a = attitude_ce(kin_L, c.ms.Theta_L, c.ms.w_L, c.ref.Theta_dL.col(0),
                                   c.ref.Theta_dL.col(1), c.ref.Theta_dL.col(2), prm.K_3L,
                                   prm.K_4L, rho_hat_JL);
  // (2), (27): the cables' moment on the payload is sum S(r_i)(-T_i e_i) = -M_dL, so the
  // certainty-equivalence moment enters the allocation with a minus sign.
  const Vec3 M_dL = -a.tau;                                          // C8, replaces (27)
  double rho_dot_JL =
      prm.n_rhoJL * a.rho_dot_gradient - prm.sigma_rhoJL * (est[est::kRhoJL] - prm.rho_hat_JL0);
  // C10: the relative rate bounded by K_3L (slower than the payload's attitude loop), so a
  // burst of the gradient during a transient cannot carry the estimate far in one period.
  if (c.C10) rho_dot_JL = std::clamp(rho_dot_JL, -prm.K_3L * rho_hat_JL, prm.K_3L * rho_hat_JL);
  out.estimate_dot[est::kRhoJL] = project(est[est::kRhoJL], rho_dot_JL, prm.rho_JL_min,
                                          prm.rho_JL_max);        // C8, replaces (29)
  // (30)-(31) have no term left in C8's law: their estimates only decay.
  out.estimate_dot[est::kZetaL] = -prm.sigma_zetaL * est[est::kZetaL];
  out.estimate_dot[est::kDelta2L] = -prm.sigma_delta2L * est[est::kDelta2L];
  out.z_3L = a.z_3;
  out.z_4L = a.z_4;
  out.M_dL = M_dL;
  out.Xi_L = 0.0;
  return M_dL;
}

/// Step 5, desired cable tensions: the wrench (R_dL^T F_dL, M_dL) of Eq. (35) allocated by
/// P^+, with C5 around the formation's tensions t_ref and C16's weighting along the
/// cables. Writes ws.t, out.T_d, out.T_d_norm.
void desired_cable_tensions(const StepContext& c, const Vec3& F_dL, const Vec3& M_dL) {
  const int N = c.N;
  ControllerWorkspace& ws = c.ws;
  const ReferenceSample& ref = c.ref;
  const Mat3 R_dL = rotation_zyx(ref.Theta_dL.col(0));              // R_dL = R(Theta_dL), (3)
  const Mat3 R_dL_T = R_dL.transpose();
  Vector6d w;
  w.head<3>() = R_dL.transpose() * F_dL;                             // Eq. (35), R_dL^T F_dL
  w.tail<3>() = M_dL;                                                // Eq. (35), M_dL
  if (ws.rank_P != 6) set_failure(c.out, StatusCode::kFailedPrecondition, "rank(P) < 6 (Assumption 4)");
  // P (6 x 3N) and P^+ (3N x 6) seen with their fixed dimension, for Eigen's fixed-size
  // product kernels.
  const Eigen::Map<const Eigen::Matrix<double, 6, Eigen::Dynamic>> P(ws.P.data(), 6, 3 * N);
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 6>> P_pinv(ws.P_pinv.data(),
                                                                           3 * N, 6);
  if (c.C5) {
    // C5: around the formation's tensions t_ref (payload frame): t = t_ref + P^+ (w - P t_ref),
    // the wrench of (35) with the formation's internal force.
    for (int i = 0; i < N; ++i) {
      const std::size_t ui = static_cast<std::size_t>(i);
      ws.u_ref.col(i) = R_dL_T * ref.e_di[ui].col(0);                // e_di, payload frame
      ws.t_ref.segment<3>(3 * i) = ref.T_ref[ui](0) * ws.u_ref.col(i);
    }
    Vector6d w_ref;
    w_ref.noalias() = P * ws.t_ref;
    const Vector6d dw = w - w_ref;
    if (c.prm.corrections.along_cable_allocation) {
      // C16: the same wrench, with as little force across each formation cable as it
      // allows (across costs beta_across times along).
      along_cable_allocation(ws.PPt, c.mdl.r_i, ws.u_ref, c.prm.beta_across, dw, ws.t);
    } else {
      ws.t.noalias() = P_pinv * dw;
    }
    ws.t += ws.t_ref;
  } else {
    ws.t.noalias() = P_pinv * w;                                     // Eq. (35)
  }
  store_tensions(ws, c.out);
}

/// C9: swing damping. The measured cable direction n_i (UAV -> attachment point
/// a_i = p_L + R_L r_i) and its exact rate from measured velocities
/// (a_i' = v_L + R_L (w_L x r_i)); moving the UAV at k_sw g (n_i - e_di) places it
/// at -k_sw times the swing velocity, which damps the pendulum mode of the payload
/// on its cables (zeta ~ k_sw sqrt(g / l_i) / 2). C15: the difference less its low-pass
/// m_i (m_i' = omega_sw (n_i - e_di - m_i), state in the estimate vector), so a steady
/// difference decays instead of driving the vehicle at a steady speed. Gives the command s
/// and its exact rate; writes m_i's law (at rest with C15 off).
void swing_damping(const StepContext& c, const Mat3& R_L, int i, Vec3& s_out, Vec3& s_dot_out) {
  const Measurement& ms = c.ms;
  const Vec3 r_i = c.mdl.r_i.col(i);
  const Vec3 c_i = ms.p_L + R_L * r_i - ms.p_i.col(i);
  const Vec3 c_dot_i = ms.v_L + R_L * ms.w_L.cross(r_i) - ms.v_i.col(i);
  const double inv_c = 1.0 / std::sqrt(c_i.squaredNorm());
  const Vec3 n_i = c_i * inv_c;
  const Vec3 n_dot_i = (c_dot_i - n_i * (n_i.dot(c_dot_i))) * inv_c;
  const auto& e_di = c.ref.e_di[static_cast<std::size_t>(i)];
  const double k_sw_g = c.prm.k_sw_i[i] * c.g;
  Vec3 swing = n_i - e_di.col(0);
  Vec3 swing_dot = n_dot_i - e_di.col(1);
  const int k = est::swing_mean(i, 0, c.N);
  if (c.prm.corrections.swing_washout) {
    const Vec3 washed = swing - c.est.segment<3>(k);                 // C15
    const Vec3 mean_dot = c.prm.omega_sw_i[i] * washed;
    c.out.estimate_dot.segment<3>(k) = mean_dot;
    swing = washed;
    swing_dot -= mean_dot;
  } else {
    c.out.estimate_dot.segment<3>(k).setZero();
  }
  s_out = swing * k_sw_g;                                            // C9
  s_dot_out = swing_dot * k_sw_g;
}

/// C9's command s (and its rate) added to vehicle i's kinematic law alpha = e g + ff. As C9
/// has it: alpha += s. With C17 it moves the slot the vehicle tracks instead, by a state q,
///   q_dot = s - omega_slot q (1 + |q|^2 / c^2),  c = kSlotFraction Omega_dHi,
/// whose leak grows past c, which holds the slot back near the funnel's centre (softly: a
/// steady s holds it where omega_slot |q| (1 + |q|^2 / c^2) = |s|): alpha += q_dot - g q,
/// so that the tracking law tracks p_di + q instead of pulling the vehicle back.
void add_swing_damping(const StepContext& c, const Mat3& R_L, int i, const Dual& gain,
                       const Dual& Omega, Vec3& alpha, Vec3& alpha_dot) {
  Vec3 s, s_dot;
  swing_damping(c, R_L, i, s, s_dot);
  const int k = est::swing_slot(i, 0, c.N);
  if (!c.prm.corrections.swing_moves_slot) {
    c.out.estimate_dot.segment<3>(k).setZero();
    alpha += s;
    alpha_dot += s_dot;
    return;
  }
  const double w = c.prm.omega_slot_i[i];                            // C17, in (38)'s alpha_pi
  const Dual inv_c = reciprocal(scaled(kSlotFraction, Omega));
  const Vec3 q = c.est.segment<3>(k);
  const double q2 = q.squaredNorm(), r = 1.0 + q2 * inv_c.v * inv_c.v;
  const Vec3 q_dot = s - w * r * q;
  const double r_dot = 2.0 * (q.dot(q_dot) * inv_c.v * inv_c.v + q2 * inv_c.v * inv_c.d);
  const Vec3 q_ddot = s_dot - w * (r * q_dot + r_dot * q);
  c.out.estimate_dot.segment<3>(k) = q_dot;
  alpha += q_dot - q * gain.v;
  alpha_dot += q_ddot - q_dot * gain.v - q * gain.d;
}

/// Step 6 with C4, own tracking: alpha_pi = p_dot_di + e_i g_i (the whole p_dot_di fed
/// forward; the own barrier's rate law is the same as the payload's (18)), with C7's cap,
/// C9's swing damping, C11's feedforward and C13's projection; the own part of E_i (37),
/// eta_ei (15) and the constraint (12). Values and rates in plain doubles (the dual-number
/// products written out).
void own_tracking_laws(const StepContext& c, const PathFeedforward& ff, const Mat3& R_L) {
  const ControllerParams& prm = c.prm;
  const Measurement& ms = c.ms;
  const ReferenceSample& ref = c.ref;
  ControllerOutput& out = c.out;
  const Dual Omega_dHi(ref.Omega_dHi(0), ref.Omega_dHi(1));
  const Dual Omega_dot_dHi(ref.Omega_dHi(1), ref.Omega_dHi(2));
  const double Om = Omega_dHi.v;
  const Dual inv_Omega_dHi = reciprocal(Omega_dHi);
  for (int i = 0; i < c.N; ++i) {
    const auto& P_di = ref.p_di[static_cast<std::size_t>(i)];
    Vec3 e_i = ms.p_i.col(i) - P_di.col(0);                         // (x_i - x_di, ...)
    Vec3 e_dot_i = ms.v_i.col(i) - P_di.col(1);
    double d =
        std::sqrt(e_i.x() * e_i.x() + (e_i.y() * e_i.y() + e_i.z() * e_i.z()));  // Eq. (8)
    Dual d_ei(d, d > 0.0 ? e_i.dot(e_dot_i) / d : 0.0);             // Eq. (8) and its rate
    out.d_ei[i] = d;
    if (c.C13 && d >= c.inner * Om) {
      // C13: projected onto the funnel's inner edge r = inner Omega_dHi, as for (11).
      const Dual s = scaled(c.inner, Omega_dHi) * reciprocal(d_ei);
      e_dot_i = e_dot_i * s.v + e_i * s.d;
      e_i *= s.v;
      d_ei = scaled(c.inner, Omega_dHi);
      d = d_ei.v;
      ++out.barrier_clipped;
    }
    const Dual gain =
        c.C7 ? capped_gain(d_ei, Omega_dHi, inv_Omega_dHi, Omega_dot_dHi, prm.K_ei[i],
                           prm.v_max_i[i], prm.a_br_i[i])            // C7
             : ubf::alpha_gain(d_ei, Omega_dHi, Omega_dot_dHi, prm.K_ei[i]);
    // C11: p_di's path part fed forward through the filter (p_di - p_dL is the formation).
    const Vec3 p_dot_di_ff = P_di.col(1) - ref.p_dL.col(1) + ff.v_ff;
    const Vec3 p_ddot_di_ff = P_di.col(2) - ref.p_dL.col(2) + ff.a_ff;
    Vec3 alpha = e_i * gain.v + p_dot_di_ff;                         // C4, replaces (38)
    Vec3 alpha_dot = e_dot_i * gain.v + e_i * gain.d + p_ddot_di_ff;
    if (c.C9) {
      add_swing_damping(c, R_L, i, gain, Omega_dHi, alpha, alpha_dot);  // C9, C15, C17
    } else {
      c.out.estimate_dot.segment<3>(est::swing_mean(i, 0, c.N)).setZero();
      c.out.estimate_dot.segment<3>(est::swing_slot(i, 0, c.N)).setZero();
    }
    out.alpha_pi.col(i) = alpha;
    out.alpha_dot_pi.col(i) = alpha_dot;
    // Own part of E_i (37): eta (d eta / d d) e / d, the gradient of eta_ei^2 / 2.
    const double gap = Om - d;
    const double ratio = Om / gap;
    c.ws.E.col(i) = (ratio * ratio * ratio) * e_i;                   // ubf::eta_deta_dd_over_d
    out.eta_ei[i] = Om * d / gap;                                    // Eq. (15)
    if (!ubf::inside_upper(d, Om)) set_failure(out, StatusCode::kOutsideConstraint, "UAV tracking constraint (12) crossed");
  }
}

// Step 6 with C4, each pair: the two-sided barrier's own rate law d_eij_dot = x_des, with
// eta_dot = -K_eij eta (from (15): x_des = (-K eta - deta/dOmega_H Omega_H_dot -
// deta/dOmega_W Omega_W_dot) / (deta/dx)), split half to each vehicle along n_ij after
// what the feedforward already gives (n_ij^T (p_dot_di - p_dot_dj) - vartheta_dot_ij).
// Three passes over the pairs (scratch in ws.pair_*; columns of ws.pair_scalar below):
// pass 1 evaluates each pair's geometry, pass 2 its barrier scalars (contiguous arrays, no
// dependence between pairs), pass 3 accumulates the vectors into f_sep, f_sep_dot and E in
// the same order as one loop would.
enum PairColumn { kX, kXDot, kGiven, kGivenDot, kGain, kH, kHDot, kGradScale };

/// Pass 1: d_eij = d_ij - vartheta_ij (13) and its rate (C13: held at the inner edges), what
/// the feedforward already gives, the pair gain (K_eij + K_eji) / 2, n_ij and its rate.
void pair_geometry(const StepContext& c) {
  ControllerWorkspace& ws = c.ws;
  ControllerOutput& out = c.out;
  const Dual Omega_Hij(c.ref.Omega_Hij(0), c.ref.Omega_Hij(1));
  const Dual Omega_Wij(c.ref.Omega_Wij(0), c.ref.Omega_Wij(1));
  double* const x_v = ws.pair_scalar.col(kX).data();                // d_eij and its rate
  double* const x_d = ws.pair_scalar.col(kXDot).data();
  double* const given_v = ws.pair_scalar.col(kGiven).data();        // feedforward's part
  double* const given_d = ws.pair_scalar.col(kGivenDot).data();
  double* const K_p = ws.pair_scalar.col(kGain).data();             // (K_eij + K_eji) / 2
  for (int i = 0, k = 0; i < c.N; ++i) {
    for (int j = i + 1; j < c.N; ++j, ++k) {
      const PairGeometry pg(c.ms, c.ref, i, j);
      x_v[k] = pg.x();                                               // d_ij - vartheta_ij
      x_d[k] = pg.x_dot();
      out.d_eij[k] = x_v[k];
      if (c.C13 && x_v[k] >= c.inner * Omega_Hij.v) {                // C13, as for (11)
        x_v[k] = c.inner * Omega_Hij.v;
        x_d[k] = c.inner * Omega_Hij.d;
        ++out.barrier_clipped;
      } else if (c.C13 && x_v[k] <= -c.inner * Omega_Wij.v) {
        x_v[k] = -c.inner * Omega_Wij.v;
        x_d[k] = -c.inner * Omega_Wij.d;
        ++out.barrier_clipped;
      }
      given_v[k] = pg.n.dot(pg.q_dot) - pg.vt_dot;
      given_d[k] = pg.n_dot.dot(pg.q_dot) + pg.n.dot(pg.q_ddot) - pg.vt_ddot;
      K_p[k] = 0.5 * (c.prm.K_eij[i] + c.prm.K_eij[j]);
      ws.pair_n.col(k) = pg.n;
      ws.pair_n_dot.col(k) = pg.n_dot;
      out.theta_ij[k] = pg.vt;
    }
  }
}

/// Pass 2: eta_eij (15) and each pair's half rate h = (x_des - given) / 2 of C4 with its
/// rate, and eta deta/dx for E_i (37); the constraint (13). Lean form: with a = Omega_H - x,
/// b = Omega_W + x, D = a b and HW = Omega_H Omega_W, (15) and its partials (ubf::two_sided)
/// give, multiplied through by D^2,
///   x_des = (-K HW x D + x^2 (Omega_W Omega_H_dot b - Omega_H Omega_W_dot a))
///           / (HW (HW + x^2)),
/// the same quotient with one division.
void pair_barriers(const StepContext& c) {
  ControllerWorkspace& ws = c.ws;
  const ReferenceSample& ref = c.ref;
  const Dual Omega_Hij(ref.Omega_Hij(0), ref.Omega_Hij(1));
  const Dual Omega_dot_Hij(ref.Omega_Hij(1), ref.Omega_Hij(2));
  const Dual Omega_Wij(ref.Omega_Wij(0), ref.Omega_Wij(1));
  const Dual Omega_dot_Wij(ref.Omega_Wij(1), ref.Omega_Wij(2));
  const Dual HW = Omega_Hij * Omega_Wij;
  const Dual W_Hdot = Omega_Wij * Omega_dot_Hij;
  const Dual H_Wdot = Omega_Hij * Omega_dot_Wij;
  const double* const x_v = ws.pair_scalar.col(kX).data();
  const double* const x_d = ws.pair_scalar.col(kXDot).data();
  const double* const given_v = ws.pair_scalar.col(kGiven).data();
  const double* const given_d = ws.pair_scalar.col(kGivenDot).data();
  const double* const K_p = ws.pair_scalar.col(kGain).data();
  double* const h_v = ws.pair_scalar.col(kH).data();                 // h and its rate
  double* const h_d = ws.pair_scalar.col(kHDot).data();
  double* const g_s = ws.pair_scalar.col(kGradScale).data();         // eta_eij deta_eij/dx
  double* const out_eta = c.out.eta_eij.data();
  bool outside = false;
  for (int k = 0; k < num_pairs(c.N); ++k) {
    const Dual d_eij(x_v[k], x_d[k]);                                // d_ij - vartheta_ij
    const Dual a = Omega_Hij - d_eij;
    const Dual b = Omega_Wij + d_eij;
    const Dual D = a * b;
    const Dual x2 = d_eij * d_eij;
    const Dual S = HW * (HW + x2);                                   // (d eta / d x) D^2
    const double inv_DS = 1.0 / (D.v * S.v);                         // 1/D and 1/S at once
    const double inv_D = S.v * inv_DS;
    const double inv_S = D.v * inv_DS;
    const double eta = HW.v * d_eij.v * inv_D;                       // Eq. (15), eta_eij
    const double deta_dx = S.v * (inv_D * inv_D);
    const Dual x_des = (scaled(-K_p[k], HW * d_eij * D) + x2 * (W_Hdot * b - H_Wdot * a))
                       * Dual(inv_S, -S.d * inv_S * inv_S);          // C4, the pair's rate law
    const Dual h = scaled(0.5, x_des - Dual(given_v[k], given_d[k]));
    h_v[k] = h.v;
    h_d[k] = h.d;
    g_s[k] = eta * deta_dx;
    out_eta[k] = eta;
    outside = outside | !ubf::inside_two_sided(d_eij.v, Omega_Hij.v, Omega_Wij.v);
  }
  if (outside) set_failure(c.out, StatusCode::kOutsideConstraint, "inter-UAV safety constraint (13) crossed");
}

/// Pass 3: f_sep_i = sum_j h_ij n_ij (C4) and its rate added to alpha_pi, and the pair part
/// of E_i (37), the gradient of eta_eij^2 / 2 with respect to p_i (and -p_j); ||E_i||, and no
/// Remark 4 deadlock (C4 has no 1/(E^T E)).
void accumulate_pair_terms(const StepContext& c) {
  ControllerWorkspace& ws = c.ws;
  ControllerOutput& out = c.out;
  const double* const h_v = ws.pair_scalar.col(kH).data();
  const double* const h_d = ws.pair_scalar.col(kHDot).data();
  const double* const g_s = ws.pair_scalar.col(kGradScale).data();
  ws.f_sep.setZero();
  ws.f_sep_dot.setZero();
  for (int i = 0, k = 0; i < c.N; ++i) {
    // Vehicle i's columns in registers over its row (pairs (i, j > i) touch no other
    // pair's column i, so the sums are the same as updating the columns in place).
    Vec3 f_i = ws.f_sep.col(i), f_dot_i = ws.f_sep_dot.col(i), E_i = ws.E.col(i);
    for (int j = i + 1; j < c.N; ++j, ++k) {
      const Vec3 n = ws.pair_n.col(k);
      const Vec3 n_dot = ws.pair_n_dot.col(k);
      const Vec3 f = n * h_v[k];                                     // C4
      const Vec3 f_dot = n_dot * h_v[k] + n * h_d[k];
      f_i += f;
      f_dot_i += f_dot;
      ws.f_sep.col(j) -= f;
      ws.f_sep_dot.col(j) -= f_dot;
      const Vec3 grad = g_s[k] * n;                                  // Eq. (37), pair part
      E_i += grad;
      ws.E.col(j) -= grad;
    }
    ws.f_sep.col(i) = f_i;
    ws.f_sep_dot.col(i) = f_dot_i;
    ws.E.col(i) = E_i;
  }
  out.alpha_pi += ws.f_sep;
  out.alpha_dot_pi += ws.f_sep_dot;
  out.deadlock_count = 0;
  for (int i = 0; i < c.N; ++i) {
    out.E_norm[i] = ws.E.col(i).norm();
    out.deadlock[static_cast<std::size_t>(i)] = 0;
  }
}

/// Step 6: alpha_pi of (38) and E_i of (37), C4's superposition or the printed law.
void uav_position_kinematics(const StepContext& c, const PathFeedforward& ff, const Mat3& R_L) {
  if (!c.C4) {
    printed_uav_kinematics(c.prm, c.ref, c.ms, c.ws, c.out);          // Eqs. (37)-(38)
    return;
  }
  own_tracking_laws(c, ff, R_L);
  pair_geometry(c);
  pair_barriers(c);
  accumulate_pair_terms(c);
}

/// Step 7's cable term of (42) for vehicle i, e_i the payload-frame measured cable direction.
/// C5: the whole desired cable force R_L t_i, its component along the measured cable
/// floored smoothly at 0 (a cable cannot push). (42)'s projection onto e_i drops the
/// part of t_i across the cable, which is how the payload loop asks the UAVs to lead
/// the payload sideways; without it the payload's feedback reaches the UAVs only
/// through their tracking of p_di.
Vec3 cable_term(const StepContext& c, const Mat3& R_L, int i, const Vec3& e_i) {
  const double m_i = c.mdl.m_i[i];
  const Vec3 t_i = c.ws.t.segment<3>(3 * i);                         // T_di e_di of (35)
  const double T_cmd = t_i.dot(e_i);                                 // T_di e_di^T e_i of (42)
  if (!c.C5) return (1.0 / m_i) * (R_L * (T_cmd * e_i));             // (1/m_i) R_L (T_di e_di^T e_i) e_i
  // The floor's width is a tenth of the mean cable's share m_L g / N (Section V: 0.5 N),
  // so that it bends only tensions near zero for any payload.
  const double width = 0.1 * c.mdl.m_L * c.g / c.N;
  const Vec3 t_pos = t_i + (smooth_floor(T_cmd, 0.0, width) - T_cmd) * e_i;
  return (1.0 / m_i) * (R_L * t_pos);                                // C5, replaces (42)'s term
}

/// C12: vehicle i's steady force per unit mass (its own drag in a mean wind), as the
/// payload's: d_hat_i' = omega_Ii K_2i z_2i, projected onto |d_hat_i| <= g / 2. Adds it to
/// u_bar.
void vehicle_steady_force(const StepContext& c, int i, const Vec3& z_2i, Vec3& u_bar) {
  const int k = est::disturbance_i(i, 0, c.N);
  const Vec3 d_hat_i = c.est.segment<3>(k);
  if (c.C12) u_bar += d_hat_i;                                       // C12
  c.out.estimate_dot.segment<3>(k) =
      c.C12 ? project_ball(d_hat_i, Vec3(c.prm.omega_Ii[i] * c.prm.K_2i[i] * z_2i), 0.5 * c.g)
            : Vec3::Zero();
}

/// C1 for vehicle i: u_i = rho_hat_mi u_bar (replaces (41)) with u_i3 > 0 (assumed by
/// (85)-(87)): a smooth floor at u_min m_i g, then a smooth cap of the horizontal part h at
/// h_max = tan(tilt_max) u_i3, h / (1 + (h / h_max)^8)^(1/8): the identity to within 0.2 %
/// up to 0.6 h_max (a milder cap, h / sqrt(1 + (h/h_max)^2), took 11 % off the formation's
/// own tilt at 0.57 h_max and left heavy payloads' UAVs inward of p_di).
Vec3 ce_thrust_vector(const StepContext& c, int i, const Vec3& u_bar, double rho_hat_mi) {
  const ControllerParams& prm = c.prm;
  ControllerWorkspace& ws = c.ws;
  Vec3 u_i = rho_hat_mi * u_bar;                                     // C1, replaces (41)
  const double u_min = prm.u_min_i[i] * c.mdl.m_i[i] * c.g;
  u_i.z() = smooth_floor(u_i.z(), u_min, 0.1 * u_min);
  if (!(ws.tilt_max_key[i] == prm.tilt_max_i[i])) {  // a parameter-only constant, cached
    ws.tilt_max_key[i] = prm.tilt_max_i[i];
    ws.tan_tilt_max[i] = std::tan(prm.tilt_max_i[i]);
  }
  const double h_max = ws.tan_tilt_max[i] * u_i.z();
  const double x2 = (u_i.x() * u_i.x() + u_i.y() * u_i.y()) / (h_max * h_max);
  const double x8 = (x2 * x2) * (x2 * x2);
  // (1 + x8)^(1/8) as three square roots (the same function as pow(., 0.125)).
  const double shrink = 1.0 / std::sqrt(std::sqrt(std::sqrt(1.0 + x8)));
  u_i.x() *= shrink;
  u_i.y() *= shrink;
  return u_i;
}

/// Step 7 for vehicle i, translational dynamics: z_2i, u_bar of Eq. (42) (C2's weight, C5's
/// cable term, C7's cap, C12's steady force), u_i of (41) or C1, and the laws (43), (44) (C3:
/// projected). Returns u_i.
Vec3 uav_thrust_vector(const StepContext& c, const Mat3& R_L, int i) {
  const ControllerParams& prm = c.prm;
  const Eigen::VectorXd& est = c.est;
  ControllerOutput& out = c.out;
  const double m_i = c.mdl.m_i[i];
  const double eps_i = prm.eps_i[i];
  const double eps_i2 = eps_i * eps_i;
  const double delta_hat_i = est[est::uav(i, est::kDeltai)];
  const double rho_hat_mi_raw = est[est::uav(i, est::kRhomi)];
  const double rho_min = m_i, rho_max = prm.rho_mi_max_ratio[i] * m_i;
  const double rho_hat_mi = c.C3 ? std::clamp(rho_hat_mi_raw, rho_min, rho_max)  // C3
                                 : rho_hat_mi_raw;
  const Vec3 z_2i = c.ms.v_i.col(i) - out.alpha_pi.col(i);           // z_2i = p_dot_i - alpha_pi
  const double z_2i_sq = z_2i.squaredNorm();
  const Vec3 n_i = c.ms.n_i.col(i);                                  // R_L e_i, world
  const Vec3 e_i = R_L.transpose() * n_i;                            // payload-frame e_i
  const Vec3 cable = cable_term(c, R_L, i, e_i);
  const double kappa_i = c.C2 ? prm.kappa_i[i] : 1.0;                // C2 (printed: 1)
  // C7: the velocity feedback K_2i z_2i smoothly capped at a_max_i.
  const Vec3 fb_i = c.C7 ? smooth_cap(Vec3(prm.K_2i[i] * z_2i), prm.a_max_i[i])
                         : Vec3(prm.K_2i[i] * z_2i);
  const Vec3 e_z = Vec3::UnitZ();
  Vec3 u_bar = kappa_i * c.ws.E.col(i) - out.alpha_dot_pi.col(i) + c.g * e_z    // Eq. (42)
               + fb_i
               + delta_hat_i * z_2i / std::sqrt(z_2i_sq + eps_i2) + cable;      // Eq. (42)
  vehicle_steady_force(c, i, z_2i, u_bar);                           // C12
  Vec3 u_i;
  if (c.C1) {
    u_i = ce_thrust_vector(c, i, u_bar, rho_hat_mi);                 // C1
  } else {
    const double ub2_rho2 = u_bar.squaredNorm() * rho_hat_mi * rho_hat_mi;
    u_i = z_2i * ub2_rho2 / std::sqrt(z_2i_sq * ub2_rho2 + eps_i2);  // Eq. (41)
  }
  out.estimate_dot[est::uav(i, est::kDeltai)] =
      prm.n_deltai[i] * ubf::lemma1(z_2i_sq, eps_i) - prm.sigma_deltai[i] * delta_hat_i;  // (43)
  if (c.C3) {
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
  return u_i;
}

/// Appendix F for vehicle i: F_i (85), phi_di (86), theta_di (87) (C1: atan2, u_i3 > 0).
ThrustAttitude uav_thrust_and_attitude(const StepContext& c, const Vec3& u_i, double psi_d) {
  if (!c.C1) return thrust_and_attitude(u_i, psi_d);                 // Eqs. (85)-(87)
  ThrustAttitude ta;
  ta.F = u_i.norm();                                                 // Eq. (85)
  const double cp = std::cos(psi_d), sp = std::sin(psi_d);  // psi_d a local: one sincos
  ta.phi_d = std::asin(std::clamp((u_i.x() * sp - u_i.y() * cp) / ta.F, -1.0, 1.0));  // (86)
  ta.theta_d = std::atan2(u_i.x() * cp + u_i.y() * sp, u_i.z());    // (87), C1: atan2
  return ta;
}

/// C6's filtered attitude command with its exact first and second derivatives.
struct AttitudeCommand {
  Vec3 Theta_c, Theta_dot_c, Theta_ddot_c;
};

/// C6: command filter phi_f'' = w^2 (phi_d - phi_f) - 2 zeta w phi_f' (and theta) of
/// vehicle i, its law into estimate_dot; the yaw command is psi_di's own jet.
AttitudeCommand attitude_command_filter(const StepContext& c, int i, const ThrustAttitude& ta,
                                        const RefJet1& psi) {
  const int N = c.N;
  const Eigen::VectorXd& est = c.est;
  Eigen::VectorXd& est_dot = c.out.estimate_dot;
  const int iF = est::filter(i, est::kPhiF, N), iT = est::filter(i, est::kThetaF, N);
  const int iFd = est::filter(i, est::kPhiDotF, N), iTd = est::filter(i, est::kThetaDotF, N);
  const double wf = c.prm.omega_fi[i], zf = c.prm.zeta_fi[i];
  const double phi_ddot_f = wf * wf * (ta.phi_d - est[iF]) - 2.0 * zf * wf * est[iFd];
  const double theta_ddot_f = wf * wf * (ta.theta_d - est[iT]) - 2.0 * zf * wf * est[iTd];
  est_dot[iF] = est[iFd];
  est_dot[iT] = est[iTd];
  est_dot[iFd] = phi_ddot_f;
  est_dot[iTd] = theta_ddot_f;
  return {Vec3(est[iF], est[iT], psi(0)), Vec3(est[iFd], est[iTd], psi(1)),
          Vec3(phi_ddot_f, theta_ddot_f, psi(2))};
}

/// Steps 8-9 with C6 for vehicle i: the certainty-equivalence torque towards the filtered
/// command (replaces (56)-(59)) and the projected law of rho_hat_Ji (replaces (60): C10's
/// prediction-error law and rate bound, else C6's gradient and leak); (61) only decays.
/// Returns tau_i.
Vec3 ce_uav_attitude(const StepContext& c, int i, const AttitudeCommand& cmd) {
  const ControllerParams& prm = c.prm;
  const Eigen::VectorXd& est = c.est;
  ControllerOutput& out = c.out;
  const double rho_raw = est[est::uav(i, est::kRhoJi)];
  const double rho_hat_Ji = std::clamp(rho_raw, prm.rho_Ji_min[i], prm.rho_Ji_max[i]);
  const EulerKinematics kin_i = euler_kinematics(c.ms.Theta_i.col(i));
  const AttitudeCE a = attitude_ce(kin_i, c.ms.Theta_i.col(i), c.ms.w_i.col(i), cmd.Theta_c,
                                   cmd.Theta_dot_c, cmd.Theta_ddot_c, prm.K_3i[i],
                                   prm.K_4i[i], rho_hat_Ji);
  const Vec3 tau_i = a.tau;                                          // C6, replaces (58)
  double rho_dot = 0.0;
  if (c.C10) {
    // C10 replaces C6's gradient by the prediction-error law alone. The gradient -n s^T a_r
    // rests on the sign of a correlation that a sensing delay corrupts: in a delayed,
    // lightly damped attitude loop it raised the estimate, and with it the loop's gain,
    // until the loop diverged (docs/paper-notes.md, C10, "The gradient under a delay").
    rho_dot = composite_inertia_rate(prm, i, c.N, c.ms.w_i.col(i), tau_i, rho_hat_Ji, est,
                                     out.estimate_dot);
    // C10: the relative rate |rho_dot| / rho bounded by 2 gamma_Ji, so that no burst of the
    // regressor moves the estimate by more than a few per cent per control period (it
    // converges in log space at up to that rate).
    const double cap = 2.0 * prm.gamma_Ji[i] * rho_hat_Ji;
    rho_dot = std::clamp(rho_dot, -cap, cap);
  } else {
    rho_dot = prm.n_rhoJi[i] * a.rho_dot_gradient                    // C6, replaces (60)
              - prm.sigma_rhoJi[i] * (rho_raw - prm.rho_hat_Ji0[i]);  // C6's leak
  }
  out.estimate_dot[est::uav(i, est::kRhoJi)] =
      project(rho_raw, rho_dot, prm.rho_Ji_min[i], prm.rho_Ji_max[i]);
  out.estimate_dot[est::uav(i, est::kZetai)] =                       // (61) has no term left
      -prm.sigma_zetai[i] * est[est::uav(i, est::kZetai)];
  out.z_3i.col(i) = a.z_3;
  out.z_4i.col(i) = a.z_4;
  out.Xi_i[i] = 0.0;
  return tau_i;
}

/// Steps 7-9 for vehicle i: thrust vector, thrust and desired attitude (Appendix F), C6's
/// command filter, the attitude torque, and Remark 8's rotor speeds.
void uav_loops(const StepContext& c, const Mat3& R_L, int i) {
  ControllerOutput& out = c.out;
  const Vec3 u_i = uav_thrust_vector(c, R_L, i);                     // Step 7
  const RefJet1& psi =
      c.ref.psi_di[static_cast<std::size_t>(clamp_index(i, c.ref.psi_di.size()))];
  const ThrustAttitude ta = uav_thrust_and_attitude(c, u_i, psi(0));  // Eqs. (85)-(87)
  out.F[i] = ta.F;
  const Vec3 Theta_di(ta.phi_d, ta.theta_d, psi(0));
  out.Theta_di.col(i) = Theta_di;
  const AttitudeCommand cmd = attitude_command_filter(c, i, ta, psi);  // C6
  out.Theta_ci.col(i) = cmd.Theta_c;
  for (int k = 0; k < 6; ++k) out.estimate_dot[est::filter(i, est::kWf + k, c.N)] = 0.0;  // C10
  const Vec3 tau_i = c.C6 ? ce_uav_attitude(c, i, cmd)               // Steps 8-9, C6
                          : printed_uav_attitude(c.prm, i, Theta_di, c.ms, c.est, out);  // (56)-(61)
  out.tau.col(i) = tau_i;
  if (c.mdl.rotor_level) rotor_level_output(c.mdl, i, ta.F, tau_i, out);  // Remark 8
}

}  // namespace

void corrected_step(const ControllerParams& prm, const ControllerModel& mdl,
                    const ReferenceSample& ref, const Measurement& ms,
                    const Eigen::VectorXd& est, ControllerWorkspace& ws, ControllerOutput& out) {
  begin_step(out);
  out.barrier_clipped = 0;
  const int N = mdl.num_uavs;
  if (est.size() != est::size_corrected(N) || out.estimate_dot.size() != est.size()) {
    set_failure(out, StatusCode::kSizeMismatch, "estimate vector of the wrong size for the corrected variant");
    return;
  }
  const StepContext c = make_context(prm, mdl, ref, ms, est, ws, out);
  const PathFeedforward ff = path_feedforward(c);                    // C11
  const PayloadTracking pt = payload_position_kinematics(c, ff);     // Step 1, (18)
  const Vec3 F_dL = payload_force(c, pt);                            // Step 2, (21)-(22)
  const EulerKinematics kin_L = euler_kinematics(ms.Theta_L);
  const Vec3 M_dL = c.C8 ? ce_payload_attitude(c, kin_L)             // Steps 3-4, C8
                         : printed_payload_attitude(prm, ref, ms, est, kin_L, out);  // (25)-(31)
  desired_cable_tensions(c, F_dL, M_dL);                             // Step 5, (35)
  const Mat3 R_L = kin_L.R(ms.Theta_L.z());                          // R_L = R(Theta_L), (3)
  uav_position_kinematics(c, ff, R_L);                               // Step 6, (37)-(38)
  out.rotor_clamped = 0;
  for (int i = 0; i < N; ++i) uav_loops(c, R_L, i);                  // Steps 7-9
  check_finite(out);
}

}  // namespace cotrans
