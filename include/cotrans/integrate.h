#pragma once
// Time integration of the hybrid plant: fixed-step RK4 and adaptive Dormand-Prince 5(4)
// (Boost.Odeint), both landing on every slack -> taut cable event and applying the
// inelastic impulse there, and switching taut -> slack at the hysteresis threshold.
//
// Hybrid events (rigid cables), each cable its own guard:
//  - slack -> taut: a slack cable's length excess g_i = L_i - l_i crosses 0 from below. The
//    step is cut back to the crossing (RK4: the step is re-taken with the shortened h found
//    by a bracketing root finder on g_i(h); dopri5: the root of g_i on the dense output), so
//    |g_i| <= event_tol there; then resolve_cable_impulses applies one joint inelastic
//    impulse to every cable at full length, and every slack cable with g_i >= -event_tol is
//    made taut. Several crossings in one step: the earliest is landed on (the root of the
//    largest g_i over the slack cables).
//  - taut -> slack: after every step, a taut cable with g_i < -slack_threshold (the model's
//    CableSettings) becomes slack. One threshold, so the band [-slack_threshold, 0] is the
//    hysteresis: no chattering at the switching surface.
//  - Every step advances time by at least min_dt (except the final step onto t_end), so a
//    cable at the switching surface cannot stall time (no Zeno).
// Elastic cables have no events: the tension switches off inside the derivative; State::taut
// then only reports g_i > 0 (transitions counted in the stats, no impulse).
//
// Feedback (the "continuous" control mode): advance_feedback() integrates the plant state
// together with an auxiliary state z (the controller's adaptive estimates) as one ODE,
//   x' = f(x, u),  z' = a,  (u, a) = feedback(t, x, z),
// with the feedback evaluated at every derivative evaluation (every RK4 / dopri5 stage, every
// re-taken step of an event landing), so the input is a function of the state and not held.
// Events, impulses and hysteresis are those of advance(); z is continuous across an impulse;
// dopri5's error control covers z too (same atol/rtol).
//
// Allocation: everything is sized in the constructor; advance(), advance_feedback() and the
// evaluate() overloads do not touch the heap (a test counts malloc around them).
#include <functional>
#include <string>

#include <Eigen/Core>

#include "cotrans/plant.h"

namespace cotrans {

enum class IntegratorKind { kRk4, kDopri5 };

struct IntegratorSettings {
  IntegratorKind kind = IntegratorKind::kRk4;
  double dt = 1e-3;     ///< RK4 step; initial step for dopri5 [s]
  double rtol = 1e-8;   ///< dopri5 relative tolerance
  double atol = 1e-9;   ///< dopri5 absolute tolerance
  double min_dt = 1e-12;  ///< smallest step taken at an event (time always advances) [s]
  double event_tol = 1e-12;  ///< |g_i| at a landed slack -> taut event [m]
  /// Most steps (accepted + rejected) one advance() call may take; 0 = no limit. Exceeding
  /// it fails the call (a stall guard for tests and batch runs).
  long max_steps = 0;
};

/// Empty if the settings are usable, else a message naming the field.
std::string validate(const IntegratorSettings& settings);

/// Why the last advance(), advance_feedback() or evaluate() failed (kOk: it did not), for a
/// program to branch on; error() has the message for a person.
enum class IntegrationStatus {
  kOk = 0,
  kBadArgument,      ///< state, input or aux of the wrong size; t_end before the state time
  kNonFiniteInput,   ///< a non-finite thrust, torque, rotor speed or aux
  kNonFiniteState,   ///< the state became non-finite
  kLcpFailed,        ///< the tension or cable-impulse LCP had no solution
  kStepCollapse,     ///< dopri5's step size fell below min_dt
  kStepBudget,       ///< settings.max_steps exceeded
  kFeedbackFailed,   ///< the feedback function failed or returned a non-finite input
};
const char* to_string(IntegrationStatus status);

/// Counters of what happened while integrating (cumulative over advance() calls).
struct IntegrationStats {
  long steps = 0;              ///< accepted steps
  long rejected = 0;           ///< rejected dopri5 steps
  long derivative_calls = 0;
  long slack_events = 0;       ///< taut -> slack transitions
  long taut_events = 0;        ///< slack -> taut transitions (impulses)
  long event_iterations = 0;   ///< root-finder evaluations spent landing on events
  double last_event_time = -1.0;  ///< time of the last slack -> taut landing [s], -1: none
};

/// Called after every accepted step with the state at its end and the last plant output
/// (tensions at the end of the step). Used by the constraint monitor.
using StepObserver = std::function<void(const State&, const PlantOutput&)>;

/// The plant input and the auxiliary derivative as functions of the stage point:
///   (t, state (x, taut at the stage), aux (size aux_size)) => (input, aux_dot).
/// [out] input: sized PlantInput(N), every field the model uses must be written (thrust and
///   torque, or rotor_speed when model.rotor_level()); [out] aux_dot: size aux_size.
/// Returns false on a failure (the integrator then fails, naming the time; the callable keeps
/// its own reason). Must be a pure function of its arguments: an evaluation at the same
/// (t, state, aux) is reused instead of repeated (Integrator::forget_evaluation() when data
/// it reads from elsewhere, such as the held wind, changes). Built once outside the loop (std::function
/// may allocate when constructed, never when called).
using FeedbackFn = std::function<bool(double t, const State& state, const Eigen::VectorXd& aux,
                                      PlantInput& input, Eigen::VectorXd& aux_dot)>;

/// Owns the integrator scratch, sized once from the model (the model is copied).
class Integrator {
 public:
  /// aux_size: size of the auxiliary state of advance_feedback() (0: none), sized once here.
  Integrator(const Model& model, const IntegratorSettings& settings, int aux_size = 0);
  ~Integrator();
  Integrator(const Integrator&) = delete;
  Integrator& operator=(const Integrator&) = delete;

  /// Advances `state` from state.t to exactly t_end with `input` held constant (ZOH).
  /// Returns false (with a message in error() naming the time and the signal) on a numerical
  /// failure: a non-finite input or state, a failed tension/impulse LCP, a dopri5 step below
  /// min_dt, or t_end < state.t. On failure `state` holds the last good step.
  /// `input` must be sized for the model's N (PlantInput(N)).
  bool advance(State& state, const PlantInput& input, double t_end,
               const StepObserver& observer = {});

  /// Plant output (tensions, applied thrust) at the current state, for logging. The reference
  /// stays valid until the next call to evaluate() or advance(). When advance() is then
  /// called with the same state and input, this evaluation is reused as its first stage.
  const PlantOutput& evaluate(const State& state, const PlantInput& input);

  /// Advances (state, aux) from state.t to exactly t_end, the input and aux' given by
  /// `feedback` at every stage (see FeedbackFn). aux must have size aux_size(). Returns false
  /// (message in error()) on the failures of advance(), on a failed feedback evaluation, or on
  /// a non-finite input or aux' from it; (state, aux) then hold the last good step.
  /// The observer sees the state at the end of every accepted step and the plant output there
  /// (evaluated with the feedback at that state).
  bool advance_feedback(State& state, Eigen::VectorXd& aux, const FeedbackFn& feedback,
                        double t_end, const StepObserver& observer = {});

  /// One feedback and plant evaluation at (state, aux), for logging: false (message in error())
  /// when the feedback fails or returns a non-finite input. The result is in output() and
  /// feedback_input(). Not repeated when the last evaluation was made at the same
  /// (state.t, state, aux) by the same feedback object (e.g. at the end of the last
  /// advance_feedback()); when advance_feedback() is then called there, it is reused as its
  /// first stage. Either way the feedback's last call was at this point (after a dopri5 step:
  /// at its end before the quaternions were re-normalised, a change below the tolerance).
  bool evaluate(const State& state, const Eigen::VectorXd& aux, const FeedbackFn& feedback);

  /// Plant output of the last derivative evaluation (valid as for evaluate()'s result).
  const PlantOutput& output() const;
  /// Input written by the last feedback evaluation.
  const PlantInput& feedback_input() const;
  int aux_size() const;

  /// Replaces the plant's cable lengths and thrust limits by those of `model` (a failure
  /// during the flight, cotrans/events.h). Everything else must be unchanged: same N,
  /// masses, inertias and cable settings (the workspace caches the inverse inertias).
  void set_limits(const Model& model);

  /// Something a FeedbackFn reads besides its arguments changed between two calls (the wind
  /// held over a control period): the next evaluation at the same point is made afresh
  /// instead of reused.
  void forget_evaluation();

  const IntegrationStats& stats() const { return stats_; }
  const std::string& error() const { return error_; }
  /// The kind of the last failure (kOk after a call that succeeded).
  IntegrationStatus status() const { return status_; }
  const IntegratorSettings& settings() const { return settings_; }

 private:
  struct Impl;
  Impl* impl_;
  IntegratorSettings settings_;
  IntegrationStats stats_;
  std::string error_;
  IntegrationStatus status_ = IntegrationStatus::kOk;
};

}  // namespace cotrans
