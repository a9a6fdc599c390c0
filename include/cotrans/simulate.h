#pragma once
// The closed loop: plant <-> controller, the constraint monitor and the assumption monitor.
//
//   Scenario => (trajectory rows streamed to a sink, Summary)
//
// The controller runs at control_rate with zero-order hold (default) or inside every
// plant derivative ("continuous"). Constraints (11)-(13) are checked at every accepted
// integration step, not only at output samples; the first crossing ends the run (the
// barriers are undefined beyond it) with the output complete up to that time.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "cotrans/scenario.h"

namespace cotrans {

/// Receives the trajectory, one row per output sample, in the order of `columns`.
class TrajectorySink {
 public:
  virtual ~TrajectorySink() = default;
  virtual void begin(const std::vector<std::string>& columns) = 0;
  virtual void row(const double* values, int count) = 0;
};

/// Column names of trajectory.csv for a team of N (docs/scenario.md lists them).
/// (Printed variant's estimate columns; the overload below follows the variant's layout.)
std::vector<std::string> trajectory_columns(int num_uavs);
std::vector<std::string> trajectory_columns(int num_uavs, const ControllerParams& params);

/// The measured-state columns appended when sensing is on: the true state's names with the
/// suffix `_meas` (xL_meas ... wzL_meas, then x1_meas ... wz1_meas per vehicle; no tension).
std::vector<std::string> measured_columns(int num_uavs);

enum class ConstraintFamily { kPayload, kUav, kSeparation };
const char* family_name(ConstraintFamily f);

struct FamilyStats {
  double worst_ratio = 0.0;  ///< max of d/Omega (pairs: max(d_eij/Omega_H, -d_eij/Omega_W))
  double worst_time = 0.0;
  std::vector<int> worst_indices;  ///< 1-based vehicle indices
  bool held = true;
};

struct Violation {
  double time = 0.0;
  ConstraintFamily family = ConstraintFamily::kPayload;
  std::vector<int> indices;  ///< 1-based: {i} or {i, j}; empty for the payload
  double ratio = 0.0;
  /// Continuous mode only: the integrator's step size collapsed (below min_dt) with the
  /// state within 1e-6 of this bound, where the barriers make the law unbounded; the
  /// crossing is recorded at that last accepted state, so `ratio` is then in [1 - 1e-6, 1).
  bool step_collapse = false;
};

/// Max of a signal over the whole run and over its last 10 s (nullopt where the run ended
/// before duration - 10 s), and its final value.
struct TailStats {
  double final_value = 0.0;
  std::optional<double> last_10s_max;
  double max = 0.0;
};

/// The wind seen at the payload, over the control instants (when environment.wind is on).
struct WindSummary {
  Vec3 mean = Vec3::Zero();  ///< time average, world [m/s]
  Vec3 std = Vec3::Zero();   ///< standard deviation per world axis [m/s]
  double mean_speed = 0.0, max_speed = 0.0;  ///< of |wind| [m/s]
  /// Turbulence lookups beyond the generated window (a body further along the wind from the
  /// rest of the team than the window holds; served by the window's edge). Normally 0.
  long window_clamped = 0;
};

struct Summary {
  int schema_version = 1;
  bool constraints_held = true;
  bool completed = false;           ///< reached the scenario's duration
  std::optional<Violation> first_violation;
  FamilyStats payload, uav, separation;
  /// What the controller measured, at the control instants: d_eL (7), the largest d_ei (8),
  /// the largest |d_eij| (13) and the attitude errors. With sensing on these are the noisy
  /// measurement's errors, which may exceed a funnel the true state keeps.
  TailStats d_eL, d_ei, d_eij_abs, payload_attitude_error, uav_attitude_error;
  /// The same tracking errors of the true plant state, at the same control instants and
  /// against the same reference sample: ||p_L - p_dL||, the largest ||p_i - p_di|| and the
  /// largest |d_ij - vartheta_ij|, evaluated as the constraint monitor evaluates (11)-(13)
  /// (a vehicle whose cable broke is left out, as the monitor leaves it out). Without sensing
  /// they equal d_eL, d_ei, d_eij_abs.
  TailStats true_d_eL, true_d_ei, true_d_eij_abs;
  double max_commanded_thrust = 0.0, max_applied_thrust = 0.0, min_commanded_thrust = 0.0;
  double time_saturated = 0.0;      ///< total vehicle-seconds with a thrust clamped (any UAV)
  double min_tension = 0.0;         ///< min over taut cables and integration steps [N]
  long slack_events = 0, taut_events = 0;
  long deadlock_events = 0;         ///< control samples with a Remark 4 deadlock
  long rotor_clamped = 0;
  /// Control samples at which some roll or pitch was outside (-pi/2, pi/2) (Assumption 5:
  /// Gamma of eq. (4) is singular there), and the first such time.
  long attitude_assumption_samples = 0;
  std::optional<double> attitude_assumption_first_time;
  /// C13 (corrected variant): control samples at which the controller projected some measured
  /// error onto a funnel's inner edge (ControllerOutput::barrier_clipped > 0), the sum of those
  /// projections over the samples (one per payload, vehicle or pair error projected), and the
  /// first such time. Always 0 for the printed variant.
  long barrier_clipped_samples = 0;
  long barrier_clipped_projections = 0;
  std::optional<double> barrier_clipped_first_time;
  double simulated_time = 0.0, wall_time = 0.0;
  long control_steps = 0, integration_steps = 0;
  std::optional<WindSummary> wind;  ///< set when environment.wind is on
  std::vector<EventRecord> events;  ///< failures that happened (cotrans/events.h), in order
  std::optional<std::string> numerical_failure;  ///< set: the run stopped on a NaN etc.
  /// The run never started (set-up refused: the message in numerical_failure begins with
  /// "cannot start: "). A program branches on this, not on the text.
  bool refused = false;
  double numerical_failure_time = 0.0;
};

/// Checks that the run may start: rank(P) = 6 (Assumption 4), attitudes in (-pi/2, pi/2)
/// (Assumption 5), references evaluable, and the initial state inside every constraint.
/// Returns a message naming the cause, or nothing.
std::optional<std::string> preflight(const Scenario& scenario);

struct SimulateOptions {
  /// Called about every `progress_interval` simulated seconds with (t, duration).
  std::function<void(double, double)> progress;
  double progress_interval = 0.5;
};

/// Runs the scenario's closed loop. `sink` may be null (summary only).
/// Meant to follow a preflight(scenario) that returned nothing. A scenario that cannot be
/// set up (invalid model, controller parameters resolve_controller_params rejects,
/// rank(P) < 6, a reference that cannot be built) does not run: the Summary then has
/// numerical_failure = "cannot start: " + preflight's message at t = 0, and the sink gets
/// nothing.
Summary simulate(const Scenario& scenario, TrajectorySink* sink,
                 const SimulateOptions& options = {});

}  // namespace cotrans
