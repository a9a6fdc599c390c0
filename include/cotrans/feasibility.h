#pragma once
// Before a flight: can this team fly this scenario at all, and can the integrator resolve
// it? (docs/paper-notes.md, "Feasibility and numerics checks").
//
//  - feasibility(): physics. A scenario that fails it cannot be flown by any controller
//    within its constraints (not enough thrust for the payload and the team, a funnel that
//    closes faster than the team can accelerate, an initial error already outside a
//    funnel); a sweep counts such members as `infeasible`, apart from the flights that
//    were tried and crossed.
//  - numerics_check(): the integration step and the control period against the fastest
//    closed-loop modes (the attitude loop at its initial inertia estimate, the attitude
//    command filter, the elastic cable), with a safe value for each.
// Core library: no files, no CLI. Both are cheap (a reference survey every 0.05 s over the
// duration, no flight).
#include <optional>
#include <string>
#include <vector>

#include "cotrans/scenario.h"

namespace cotrans {

/// One named check and its outcome.
struct FeasibilityCheck {
  std::string name;    ///< "thrust", "formation_thrust", "payload_funnel", "uav_funnel", ...
  bool ok = true;
  double margin = 0.0;  ///< > 0: by how much it passes (dimensionless, check-specific)
  std::string detail;   ///< what was compared, in words and numbers
};

struct Feasibility {
  bool feasible = true;                  ///< every check passed
  std::vector<FeasibilityCheck> checks;  ///< every check, passed or not, in a fixed order
  /// The first failed check's detail, or nothing when feasible.
  std::optional<std::string> reason() const;
};

/// The documented physics checks of a finalized scenario (finalize_scenario()):
///  1. thrust: sum F_Mi >= 1.2 (m_L + sum m_i) g (hovering the payload and the team with a
///     20 % margin left to accelerate and tilt);
///  2. formation_thrust: along the reference (sampled every 0.05 s), the thrust that holds
///     each vehicle on its formation, ||m_i (g e_z - p''_di) + T_di e_di||, stays below
///     0.9 F_Mi;
///  3. payload_funnel / uav_funnel: the initial error d(0) lies inside Omega(0), and a team
///     that brakes the error at its available acceleration a (the thrust margin:
///     a = sum F_Mi / (m_L + sum m_i) - g for the payload, F_Mi / (m_i + m_L / N) - g for
///     vehicle i, times 0.5 for attitude and control authority) keeps d0 - a t^2 / 2 below
///     Omega(t) until the error is gone: a funnel that closes faster fails;
///  4. attitude_delay (corrected variant with sensing): against the feedback's age tau
///     (sensing.delay, half a sensing period, half a control period), the attitude loop's
///     rate gain at the start, k = K_3i + K_4i rho_hat_Ji(0) / J_i,min (the plant's smallest
///     principal moment), keeps k tau <= 2 (<= 1 with C10 off), and settled, with C10's
///     estimate at the inertia, (K_3i + K_4i) tau <= 1.2: an inertia estimate far above the
///     vehicle's makes the loop fast, and a loop too fast for late measurements oscillates
///     and loses its funnels.
Feasibility check_feasibility(const Scenario& scenario);

/// Shorthand: nothing when feasible, else the reason.
std::optional<std::string> feasibility(const Scenario& scenario);

/// The integrator step and the control period against the scenario's fastest modes: the
/// attitude loop's rate gain k = K_3i + K_4i rho_hat_Ji(0) / J_i,min (the plant's smallest
/// principal moment) needs k / control_rate <= 1; the command filter 2 zeta_fi omega_fi
/// and C10's regressor filter lambda_Ji the same; an elastic cable's mode
/// |lambda| = |c / (2 m) -+ sqrt((c / 2 m)^2 - k / m)| (m the lighter end) needs
/// |lambda| dt <= 2 with RK4 (its stability limit is 2.8). Returns a message naming the
/// mode, the vehicle and a safe value, or nothing.
std::optional<std::string> numerics_check(const Scenario& scenario);

}  // namespace cotrans
