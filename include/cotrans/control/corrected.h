#pragma once
// The corrected design (controller variant kCorrected; docs/paper-notes.md, "Corrected design"):
// the structure of Section IV of the paper (UBF backstepping, cable tensions as virtual controls,
// the allocation (35), adaptive estimates) with the smallest set of corrections that makes it
// meet its objectives on Section V. Each correction Ck replaces one printed equation, can
// be switched off (ControllerParams::corrections, scenario key use_Ck: 0, runs the printed
// equation instead) and is justified, with its ablation, in docs/paper-notes.md, "Corrected
// design":
//
//  C1 (41), (86)-(87): certainty-equivalence thrust u_i = rho_hat_mi u_bar_i (the law the
//     adaptive update (44) is the gradient of), with u_i3 >= u_min m_i g and a tilt limit
//     (restores u_i3 > 0, which (85)-(87) assume), and atan2 in (87).
//  C2 (21), (42): the barrier cross-terms weighted by kappa (Lyapunov function
//     V_1 + V_2 / kappa instead of V_1 + V_2): the same cancellation, a kappa-times smaller
//     start demand.
//  C3 (44): rho_hat_mi projected onto [m_i, rho_mi_max_ratio m_i] (the interval (40)'s
//     tanh model implies for 0 <= F_i <= F_Mi), its leak towards m_i instead of 0.
//  C4 (38): the whole p_dot_di fed forward; every barrier's own rate law superposed
//     (own tracking and each pair) instead of the joint minimum-norm inverse 1/(E^T E),
//     which is singular where the gradients cancel (Remark 4).
//  C5 (35), (42): tensions t_ref + P^+ (w - P t_ref) around the formation's own tensions
//     (same wrench, the formation's internal force kept); the UAV feeds forward the whole
//     desired cable force R_L t_i, not its projection on the measured cable, with the
//     along-cable part kept positive (a cable cannot push).
//  C6 (56)-(61): attitude commands through a second-order command filter (Theta_ci and
//     its exact derivatives from the filter state, so Theta_dot_di needs no p_ddot_i) and a
//     certainty-equivalence backstepping torque tau_i = rho_hat_Ji (a_ri - K_4i s_i -
//     Gamma_i^T z_3i) with a projected gradient law for rho_hat_Ji; no robust zeta term.
//  C7 (18), (38): a smooth cap min(v_max, sqrt(2 a_br d)) on the convergence part of the
//     kinematic laws (their funnel-following part is kept whole, so each barrier still
//     shrinks with Omega).
//  C8 (27)-(31): the certainty-equivalence payload torque of C6 with a projected rho_hat_JL
//     (entering (35) as M_dL = -tau_L: the cables' moment on the payload is -M_dL by (2)).
//  C9 (38), not in the paper: swing damping alpha_pi += k_sw g (n_i - e_di) from the
//     measured cable direction (and its exact rate), which damps the payload's pendulum mode.
//  C10 (60), not in the paper: the rho_hat_Ji update is a prediction-error law on the
//     filtered rigid-body equation, in place of C6's gradient.
//  C11 (18), (21), (38), (42), not in the paper: the path's velocity and acceleration fed
//     forward through a critically damped filter at omega_ffL (state in the estimate
//     vector); the errors and constraints keep the true reference.
//  C12 (21), (42), not in the paper: adaptive estimates of a steady force on the payload and
//     on each vehicle (integral action on z_2L, z_2i), projected onto a ball.
//  C13 (15), not in the paper: a measured error beyond (1 - barrier_margin) of its funnel is
//     projected onto that inner edge, so the law stays defined under sensing noise.
//  C14 (35) via the reference, not in the paper: the balanced formation leans into C12's
//     filtered payload estimate (formation_load()), so the cables carry a steady force.
//  C15 (38) via C9, not in the paper: C9's cable-direction difference less its own low-pass
//     (a washout at omega_sw_i), so a steady difference does not drive a vehicle's drift.
//  C16 (35) via C5, not in the paper: C5's correction allocated with a force across a
//     formation cable costing beta_across times one along it, so the payload's feedback
//     becomes tension differences, which the vehicles deliver at once.
//  C17 (38) via C9, not in the paper, an option (off by default): C9's command moves the slot
//     the vehicle tracks (a state leaking back at omega_slot_i, faster past kSlotFraction of
//     the funnel) instead of adding a velocity that the tracking law e_i g_i pulls back from.
//  The C7 caps also bound the velocity feedback K_2 z_2 of (21), (42) at a_max.
#include <Eigen/Core>

#include "cotrans/control/controller.h"

namespace cotrans {

/// C17: the slot offset's leak grows past this fraction of the UAV funnel's radius Omega_dHi,
/// which holds the slot a vehicle tracks back towards the funnel's centre (12).
inline constexpr double kSlotFraction = 0.5;

/// The corrected law. Same contract as controller_step; estimates in the
/// est::size_corrected layout (the printed estimates, the command filters, C11's filter,
/// C12's estimates, C14's filter, C15's washout, C17's slot offsets).
void corrected_step(const ControllerParams& params, const ControllerModel& model,
                    const ReferenceSample& ref, const Measurement& meas,
                    const Eigen::VectorXd& estimates, ControllerWorkspace& ws,
                    ControllerOutput& out);

}  // namespace cotrans
