#pragma once
// Pieces of the printed law (printed.cc) that the corrected variant reuses unchanged when
// one of its corrections is switched off for the ablation study (corrected.cc). Private to
// src/control/. Each piece is exactly the printed step it names; printed_step calls them
// in order, so the printed law is one code path for both uses.
#include <algorithm>
#include <cmath>
#include <cstddef>

#include <Eigen/Core>

#include "cotrans/control/controller.h"
#include "cotrans/control/printed.h"
#include "cotrans/reference.h"
#include "cotrans/rotation.h"

namespace cotrans {

/// a - b with the third (yaw) component wrapped to (-pi, pi].
inline Vec3 attitude_error(const Vec3& a, const Vec3& b) {
  Vec3 e = a - b;
  e.z() = wrap_angle(e.z());
  return e;
}

/// Index i, or the last one for a shorter (one-for-all) list.
inline int clamp_index(int i, std::size_t size) {
  return std::min(i, static_cast<int>(size) - 1);
}

/// Starts a step: no failure yet.
inline void begin_step(ControllerOutput& out) {
  out.ok = true;
  out.failure = "";
  out.failure_code = StatusCode::kOk;
}

/// Marks the step failed with its kind and a static message (the first failure is kept).
inline void set_failure(ControllerOutput& out, StatusCode code, const char* why) {
  if (out.ok) {
    out.ok = false;
    out.failure = why;
    out.failure_code = code;
  }
}

/// Geometry of the pair (i, j), i < j, for the separation terms of (37)-(38), with exact
/// time derivatives, in plain doubles (the lean form of the dual-number evaluation, which is
/// O(N^2) per step): r = p_i - p_j, d_ij = ||r|| (10), vartheta_ij = ||p_di - p_dj|| (9),
/// x = d_eij = d_ij - vartheta_ij (13), n = r / d_ij.
struct PairGeometry {
  Vec3 r, r_dot;           ///< p_i - p_j and its rate (measured)
  Vec3 q_dot, q_ddot;      ///< d/dt and d2/dt2 of p_di - p_dj
  double d = 0.0, d_dot = 0.0, inv_d = 0.0;  ///< d_ij (10), its rate, 1 / d_ij
  double vt = 0.0;         ///< vartheta_ij (9)
  double vt_dot = 0.0;     ///< vartheta_dot_ij = (q . q_dot) / vartheta_ij
  double vt_ddot = 0.0;    ///< its rate
  Vec3 n, n_dot;           ///< r / d_ij and its rate
  double x() const { return d - vt; }           ///< d_eij
  double x_dot() const { return d_dot - vt_dot; }

  PairGeometry(const Measurement& ms, const ReferenceSample& ref, int i, int j) {
    const auto& Pi = ref.p_di[static_cast<std::size_t>(i)];
    const auto& Pj = ref.p_di[static_cast<std::size_t>(j)];
    r = ms.p_i.col(i) - ms.p_i.col(j);
    r_dot = ms.v_i.col(i) - ms.v_i.col(j);
    const Vec3 q = Pi.col(0) - Pj.col(0);
    q_dot = Pi.col(1) - Pj.col(1);
    q_ddot = Pi.col(2) - Pj.col(2);
    // Sums in the order of Eigen's unrolled squaredNorm of a dual 3-vector,
    // x^2 + (y^2 + z^2) (d_eij = d_ij - vartheta_ij may cancel: same rounding, same d_eij).
    d = std::sqrt(r.x() * r.x() + (r.y() * r.y() + r.z() * r.z()));          // Eq. (10)
    vt = std::sqrt(q.x() * q.x() + (q.y() * q.y() + q.z() * q.z()));         // Eq. (9)
    // 1/d_ij and 1/vartheta_ij from one division.
    const double inv_prod = 1.0 / (d * vt);
    inv_d = vt * inv_prod;
    const double inv_vt = d * inv_prod;
    d_dot = (r.x() * r_dot.x() + r.y() * r_dot.y() + r.z() * r_dot.z()) * inv_d;
    vt_dot = (q.x() * q_dot.x() + q.y() * q_dot.y() + q.z() * q_dot.z()) * inv_vt;
    vt_ddot = (q_dot.squaredNorm() + q.dot(q_ddot) - vt_dot * vt_dot) * inv_vt;
    n = r * inv_d;
    n_dot = (r_dot - n * d_dot) * inv_d;
  }
};

/// Steps 3-4 as printed: z_3L, z_4L, Xi_L (77), M_dL (27)-(28) and the laws (29)-(31)
/// (writes their estimate_dot entries). Returns M_dL (payload frame).
Vec3 printed_payload_attitude(const ControllerParams& prm, const ReferenceSample& ref,
                              const Measurement& ms, const Eigen::VectorXd& est,
                              const EulerKinematics& kin_L, ControllerOutput& out);

/// Step 6 as printed: E_i (37) and alpha_pi (38) with exact derivatives, the constraint
/// diagnostics of (12)-(13) and Remark 4's deadlock handling.
void printed_uav_kinematics(const ControllerParams& prm, const ReferenceSample& ref,
                            const Measurement& ms, ControllerWorkspace& ws,
                            ControllerOutput& out);

/// Steps 8-9 as printed for vehicle i towards Theta_di: alpha_Thetai (56), tau_i (58)-(59),
/// Xi_i (89) and the laws (60)-(61) (writes their estimate_dot entries). Returns tau_i.
Vec3 printed_uav_attitude(const ControllerParams& prm, int i, const Vec3& Theta_di,
                          const Measurement& ms, const Eigen::VectorXd& est,
                          ControllerOutput& out);

/// Remark 8 for vehicle i: rotor speeds from (F, tau) into out.rotor_speed, counting the
/// rotors whose squared speed came out negative (set to 0) in out.rotor_clamped.
void rotor_level_output(const ControllerModel& mdl, int i, double F, const Vec3& tau,
                        ControllerOutput& out);

/// Step 5's diagnostics: out.T_d and out.T_d_norm from ws.t (T_di e_di of (35), payload frame).
void store_tensions(const ControllerWorkspace& ws, ControllerOutput& out);

/// Fails the step if a command or an estimate derivative is not finite.
void check_finite(ControllerOutput& out);

}  // namespace cotrans
