#pragma once
// Time integration of the hybrid plant: fixed-step RK4 and adaptive Dormand-Prince 5(4)
// (Boost.Odeint), both landing on every slack -> taut cable event and applying the
// inelastic impulse there, and switching taut -> slack at the hysteresis threshold.
#include <functional>
#include <string>

#include "cotrans/plant.h"

namespace cotrans {

enum class IntegratorKind { kRk4, kDopri5 };

struct IntegratorSettings {
  IntegratorKind kind = IntegratorKind::kRk4;
  double dt = 1e-3;     ///< RK4 step; initial step for dopri5 [s]
  double rtol = 1e-8;   ///< dopri5 relative tolerance
  double atol = 1e-9;   ///< dopri5 absolute tolerance
  double min_dt = 1e-12;  ///< smallest step taken at an event (time always advances) [s]
};

/// Counters of what happened while integrating.
struct IntegrationStats {
  long steps = 0;              ///< accepted steps
  long rejected = 0;           ///< rejected dopri5 steps
  long derivative_calls = 0;
  long slack_events = 0;       ///< taut -> slack transitions
  long taut_events = 0;        ///< slack -> taut transitions (impulses)
};

/// Called after every accepted step with the state at its end and the last plant output
/// (tensions at the end of the step). Used by the constraint monitor.
using StepObserver = std::function<void(const State&, const PlantOutput&)>;

/// Owns the integrator scratch, sized once from the model.
class Integrator {
 public:
  Integrator(const Model& model, const IntegratorSettings& settings);
  ~Integrator();
  Integrator(const Integrator&) = delete;
  Integrator& operator=(const Integrator&) = delete;

  /// Advances `state` from state.t to exactly t_end with `input` held constant.
  /// Returns false (with a message in error()) on a numerical failure (non-finite state).
  bool advance(State& state, const PlantInput& input, double t_end,
               const StepObserver& observer = {});

  /// Plant output (tensions, applied thrust) at the current state, for logging.
  const PlantOutput& evaluate(const State& state, const PlantInput& input);

  const IntegrationStats& stats() const { return stats_; }
  const std::string& error() const { return error_; }
  const IntegratorSettings& settings() const { return settings_; }

 private:
  struct Impl;
  Impl* impl_;
  IntegratorSettings settings_;
  IntegrationStats stats_;
  std::string error_;
};

}  // namespace cotrans
