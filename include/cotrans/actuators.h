#pragma once
// Actuators: what happens between the controller's command and the plant's input
// (docs/paper-notes.md, "Sensing, actuators, mismatch and failures"). The paper's plant
// applies the commanded thrust and torque instantly; this component adds, per vehicle,
//
//   computation delay  d_c: the command computed at t_k reaches the motors at t_k + d_c
//                           (any time >= 0; at most one command change inside a control
//                           period when d_c is not a multiple of it, and the period is then
//                           integrated in two pieces);
//   first-order lag    F' = sat_r((F_c - F) / tau_F),  tau' = (tau_c - tau) / tau_tau,
//                      with the thrust rate limit r (sat_r clamps to [-r, r]).
//
// The lag states are integrated WITH the plant (the integrator's auxiliary state, every
// RK4 / dopri5 stage), not sampled: the lag is as exact as the plant. The commands in force
// are part of the auxiliary state too (zero derivative), so the integrator's reuse of an
// evaluation at the same point never mixes two commands. A time constant of 0 is no lag (the
// command applied as it arrives); everything off is not this component at all (the closed
// loop holds the command as it always did). Before the first command reaches the motors
// (t < d_c) the motors apply the first command, and the lag starts at rest on it: the loop is
// taken to have run on the initial state before t = 0.
//
//   const ActuatorSpec (the scenario) + ActuatorData (sized once)
//   command() at each control instant, advance() over the period, evaluate() for a log row;
//   hold_wind() when the air moves (the wind reaches the plant beside the lagged commands).
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "cotrans/integrate.h"
#include "cotrans/plant.h"
#include "cotrans/state.h"

namespace cotrans {

struct ActuatorSpec {
  /// Per vehicle: empty (none), one value (every vehicle) or N values (finalize_scenario
  /// resolves them to N).
  std::vector<double> thrust_time_constant;  ///< tau_F >= 0 [s]
  std::vector<double> torque_time_constant;  ///< tau_tau >= 0 [s]
  std::vector<double> thrust_rate_limit;     ///< r > 0 [N/s]; needs tau_F > 0
  double computation_delay = 0.0;            ///< d_c >= 0 [s]

  /// Some time constant > 0 or a rate limit: the lag states are integrated with the plant.
  bool lagged() const;
  bool enabled() const { return lagged() || computation_delay != 0.0; }
};

/// Length of the integrator's auxiliary state for a lagged actuator set of N vehicles:
/// [F (N), tau (3 N), F_c (N), tau_c (3 N)].
inline constexpr int actuator_aux_size(int num_uavs) { return 8 * num_uavs; }

/// Mutable part: the commands on their way to the motors and the lag state. Sized once.
/// spec must be resolved (per-vehicle vectors of size N) and outlive the data.
struct ActuatorData {
  ActuatorData(const ActuatorSpec& spec, int num_uavs, double control_rate);
  ActuatorData(const ActuatorData&) = delete;
  ActuatorData& operator=(const ActuatorData&) = delete;

  const ActuatorSpec& spec;
  int N = 0;
  double tol = 0.0;            ///< times this close are equal (1e-9 of a control period)
  // Commands on their way: ring of capacity ceil(d_c / Tc) + 2.
  Eigen::VectorXd queue_t;     ///< arrival times
  Eigen::MatrixXd queue_u;     ///< column: [F (N), tau (3 N)]
  int front = 0, size = 0;
  bool started = false;
  Eigen::VectorXd aux;         ///< [F, tau, F_c, tau_c] (lagged), the integrator's aux state
  PlantInput input;            ///< unlagged: the command in force; both: the wind held
  FeedbackFn feedback;         ///< lagged: (t, x, aux) => (input, aux')
};

/// The controller's command at control instant t (F_i, tau_i). Commands already due
/// (arrival <= t) are put in force. No allocation.
void command(ActuatorData& data, double t, const Eigen::VectorXd& F, const Eigen::Matrix3Xd& tau);

/// The wind (PlantInput::wind, 3 x (N + 1)) held over the coming control period: the
/// actuators pass it to the plant with the commands. Call before advance() / evaluate()
/// whenever it changes.
void hold_wind(ActuatorData& data, Integrator& integrator, const Eigen::Matrix3Xd& wind);

/// Integrates the plant from state.t to t_end with the actuators between the commands and
/// the plant (see the top). integrator must have been built with aux size
/// actuator_aux_size(N) when spec.lagged(). false: integrator.error() says why.
bool advance(ActuatorData& data, Integrator& integrator, State& state, double t_end,
             const StepObserver& observer);

/// Plant output at state with the actuators' current input (for logging).
/// nullptr when the evaluation failed (integrator.error()).
const PlantOutput* evaluate(ActuatorData& data, Integrator& integrator, const State& state);

}  // namespace cotrans
