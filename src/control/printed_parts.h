#pragma once
// Pieces of the printed law (printed.cc) that the corrected variant reuses unchanged when
// one of its corrections is switched off for the ablation study (corrected.cc). Private to
// src/control/. Each piece is exactly the printed step it names; printed_step calls them
// in order, so the printed law is one code path for both uses.
#include <algorithm>
#include <cstddef>

#include <Eigen/Core>

#include "cotrans/control/controller.h"
#include "cotrans/control/printed.h"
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

/// Marks the step failed with a static message (the first failure is kept).
inline void set_failure(ControllerOutput& out, const char* why) {
  if (out.ok) {
    out.ok = false;
    out.failure = why;
  }
}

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

/// Fails the step if a command or an estimate derivative is not finite.
void check_finite(ControllerOutput& out);

}  // namespace cotrans
