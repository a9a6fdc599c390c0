#pragma once
// The stages simulate() is composed of (internal to the library: not installed). Each owns
// its own state, sized once before the first step; none allocates inside a step.
//
//   ReferenceTrack     the formation filter clock (filter_clock.h), the reference sample of
//                      the monitor and the log, and the C14 formation load it leans into
//   ConstraintMonitor  the ratios of (11)-(13) at every accepted step: worst ratio per
//                      family, the first crossing, the smallest taut tension
//   TrajectoryLog      one table of (column name, value) that gives both the CSV header and
//                      each row, so the two cannot disagree
//   FlightEvents       failures during the flight (events.h) and the freed vehicles
//   WindTracker        the wind at the control instants and its statistics
// The steppers (zero-order hold, continuous) and their composition are in simulate.cc.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cotrans/control/controller.h"
#include "cotrans/environment.h"
#include "cotrans/events.h"
#include "cotrans/filter_clock.h"
#include "cotrans/integrate.h"
#include "cotrans/reference.h"
#include "cotrans/sensing.h"
#include "cotrans/simulate.h"

namespace cotrans::sim {

/// A continuous-mode step failure counts as the crossing of a constraint when the state at
/// the last accepted step is within this of the bound (d/Omega >= 1 - kBoundaryBand) and the
/// integrator's step size collapsed (docs/paper-notes.md, "Control modes").
constexpr double kBoundaryBand = 1e-6;

/// Constraint ratios of (11)-(13) at one instant: d/Omega (pairs: the larger of
/// d_eij/Omega_H and -d_eij/Omega_W). Below 1 means held.
struct Ratios {
  double payload = 0.0, uav = 0.0, separation = 0.0;
  int uav_index = -1, pair_i = -1, pair_j = -1;
  /// The errors the ratios are made of: d_eL (7), the largest d_ei (8) and the largest
  /// |d_eij| (13) over the judged vehicles and pairs (0 when there are none).
  double d_eL = 0.0, d_ei_max = 0.0, d_eij_abs_max = 0.0;
  double worst() const;
  /// The family of worst() (payload before UAV before separation on a tie).
  ConstraintFamily worst_family() const;
};

/// `p` is scratch for the N UAV positions (3 x N, sized once by the caller): the O(N^2) pair
/// loop reads them from there, and divides by no bound. `dropped` (empty, or one flag per
/// vehicle): a vehicle whose cable broke is judged by neither (12) nor (13) (events.h).
Ratios constraint_ratios(const Model& model, const Eigen::VectorXd& x, const ReferenceSample& ref,
                         Eigen::Matrix3Xd& p, const std::vector<char>& dropped);

/// The reference the loop, the monitor and the log read, with the state of the formation's
/// low-pass filter (FilterClock) and the C14 formation load: taken from the estimates at
/// each control instant, and held over the period (monitor samples inside it).
class ReferenceTrack {
 public:
  ReferenceTrack(const ReferenceGenerator& gen, const ControllerParams& params, int num_uavs);
  /// The filter at t0 (false: fault() says why).
  bool start(double t0) { return filter_.start(t0, &fault_); }
  /// At control instant t: the C14 load from the estimates at t (not the last period's).
  void at_control_instant(double t, const Eigen::VectorXd& estimates);
  /// The reference at t into ref(), reused when ref() already holds the sample at the same
  /// time from the same filter state (the monitor's sample at the end of a period is the
  /// next control instant's).
  bool sample(double t);
  /// The filter to the next control instant.
  bool advance(double t_next) { return filter_.advance(t_next, &fault_); }
  /// Continuous mode: the reference at a stage time t with the C14 load of the stage's
  /// estimates into `out` (the stage's own sample; ref() is not touched).
  bool sample_stage(double t, const Eigen::VectorXd& stage_estimates, ReferenceSample& out,
                    ReferenceFault* fault);
  const ReferenceSample& ref() const { return ref_; }
  ReferenceSample make_sample() const { return gen_.make_sample(); }
  std::string describe() const { return gen_.describe(fault_); }
  std::string describe(const ReferenceFault& f) const { return gen_.describe(f); }

 private:
  const ReferenceGenerator& gen_;
  const ControllerParams& params_;
  int N_;
  bool lean_;  ///< C14 on (leans_formation)
  FilterClock filter_;
  ReferenceSample ref_;
  ReferenceFault fault_;
  FormationLoad load_;
  FilterClock::Key key_;
  bool valid_ = false;
};

/// The constraints (11)-(13) at every accepted step: per family the worst ratio (time and
/// vehicles) and whether it held, the first crossing (its time interpolated over the step),
/// and the smallest tension of a taut cable. The first crossing ends the run (crossed()).
class ConstraintMonitor {
 public:
  /// `model` and `dropped` (FlightEvents::dropped) are read at every step: they must outlive
  /// the monitor.
  ConstraintMonitor(const Model& model, const std::vector<char>& dropped);
  /// Counts an accepted integration step (Summary::integration_steps).
  void count_step() { ++steps_; }
  /// The state st (plant output po there) against the reference at st.t. `with_tension`:
  /// also record the taut cables' tensions (false for the check at t = 0 before the first
  /// control instant, whose zero inputs give no flight tensions).
  void observe(const State& st, const PlantOutput& po, const ReferenceSample& ref,
               bool with_tension = true);
  /// The state st against ref as observe() evaluates it (constraint_ratios, the dropped
  /// vehicles left out), recording nothing: the true-state errors of the statistics at a
  /// control instant, against the reference the controller was given there. (Not the last
  /// observe() at that time: C14 re-samples the reference at each control instant with the
  /// new estimates' load, and events due there drop vehicles after it.)
  Ratios evaluate(const State& st, const ReferenceSample& ref);
  /// A constraint was crossed (or a step collapse recorded as a crossing).
  bool crossed() const { return crossed_; }
  /// The last observed state lies within kBoundaryBand of a bound.
  bool near_bound() const;
  /// "; the state is at the ... constraint boundary ..." when near_bound(), else "".
  std::string boundary_note() const;
  /// A continuous-mode step collapse next to a bound: the crossing of the worst family at the
  /// last observed state (Violation::step_collapse), which replaces any earlier one.
  void record_collapse();
  const std::optional<Violation>& first_violation() const { return first_violation_; }
  const FamilyStats& stats(ConstraintFamily family) const;
  /// The monitor's part of the summary: families, first violation, integration steps, the
  /// smallest tension (0 when no cable was ever taut).
  void report(Summary& sum) const;

 private:
  FamilyStats& family(ConstraintFamily f);
  void record(ConstraintFamily fam, double ratio, double t, std::array<int, 2> idx, int n_idx,
              double prev_ratio);

  const Model& model_;
  const std::vector<char>& dropped_;
  Eigen::Matrix3Xd p_uav_;  ///< constraint_ratios' scratch
  FamilyStats payload_, uav_, separation_;
  std::optional<Violation> first_violation_;
  bool crossed_ = false;
  long steps_ = 0;
  double min_tension_;
  Ratios last_;
  double last_t_ = 0.0;
  bool have_last_ = false;
};

/// What one trajectory row is made of.
struct LogRow {
  const State& state;
  const PlantOutput& plant;
  const ReferenceSample& ref;
  const ControllerOutput& control;
  const Eigen::VectorXd& estimates;
  const Eigen::Matrix3Xd& wind;    ///< read when the log has wind columns
  const Measurement* measured;     ///< read when the log has measured columns
};

/// Which column sections a trajectory has: the base (trajectory_columns), then the wind at
/// the payload (environment.wind on), then the measured state (sensing on).
struct LogLayout {
  int num_uavs = 0;
  std::vector<std::string> estimate_names;  ///< estimate_names(params, N)
  bool wind = false;
  bool measured = false;
  bool base = true;  ///< false: the measured section alone (measured_columns)
};

/// The trajectory: one table of (name, value) pairs (simulate_stages.cc) gives the column
/// names and fills every row, in the same order by construction.
class TrajectoryLog {
 public:
  /// `sink` may be null (summary only); it gets begin(columns()) here.
  TrajectoryLog(LogLayout layout, TrajectorySink* sink);
  const std::vector<std::string>& columns() const { return columns_; }
  /// Writes the row's values into `values` (columns().size() of them); returns the count.
  int fill(const LogRow& r, double* values) const;
  /// The row at r.state.t to the sink (if any); remembers its time.
  void write(const LogRow& r);
  /// Time of the last row written (-inf: none).
  double last_time() const { return last_t_; }

  /// The names of a layout (what the constructor gives the sink).
  static std::vector<std::string> names(const LogLayout& layout);

 private:
  LogLayout layout_;
  TrajectorySink* sink_;
  std::vector<std::string> columns_;
  std::vector<double> row_;
  double last_t_;
};

/// Failures during the flight (events.h): applied to the plant at the first control instant
/// at or after their time; a vehicle whose cable broke is freed, flies its own position hold
/// and is fed its own reference in the team law's view.
class FlightEvents {
 public:
  /// `events` in time order; Tc the control period.
  FlightEvents(const std::vector<Event>& events, int num_uavs, double Tc);
  /// Applies the events due by control instant t to the plant (and the integrator's copy of
  /// its limits), appending each to `applied`.
  void apply_due(double t, Model& plant, State& state, Integrator& integrator,
                 std::vector<EventRecord>& applied);
  /// The team law's view of the measurement m: a freed vehicle's slot fed its reference r.
  const Measurement& team_measurement(const Measurement& m, const ReferenceSample& r);
  /// A freed vehicle's commands into out: its own position hold, from its own measurement m.
  void fly_freed(const Measurement& m, const ControllerModel& known, ControllerOutput& out) const;
  /// Per vehicle: its cable broke (empty when the scenario has no events).
  const std::vector<char>& dropped() const { return dropped_; }

 private:
  const std::vector<Event>& events_;
  double Tc_;
  std::size_t next_ = 0;
  std::vector<char> dropped_;
  bool any_dropped_ = false;
  Measurement team_view_;
  Eigen::Matrix3Xd hold_p_;  ///< a freed vehicle's hold point
  Eigen::VectorXd hold_psi_;  ///< and yaw
};

/// The wind at the true positions at each control instant (docs/paper-notes.md,
/// "Disturbance models"), held over the period, and its statistics at the payload.
class WindTracker {
 public:
  WindTracker(const WindModel& model, int num_uavs);
  /// The wind at control instant t at the bodies of `state` into `wind` (3 x (N + 1)).
  /// False: `why` names the expression that failed.
  bool update(double t, const State& state, Eigen::Matrix3Xd& wind, std::string* why);
  /// The wind summary (nothing when no instant was sampled).
  void report(Summary& sum) const;

 private:
  const WindModel& model_;
  WindState state_;
  Eigen::Matrix3Xd body_p_;
  WindSummary sum_;
  long samples_ = 0;
  Vec3 sq_ = Vec3::Zero();
};

/// Statistics at a control instant t, the same in both modes: from the controller output
/// and the measurement of the evaluation at the state logged at t, the true state's errors
/// there (ConstraintMonitor::evaluate against the same reference) and the plant output po
/// there. Returns whether some thrust command lies outside [0, F_Mi].
bool sample_statistics(Summary& sum, const Model& model, const ControllerOutput& control,
                       const Measurement& meas, const Ratios& truth, const PlantOutput& po,
                       double t, double tail_start);

}  // namespace cotrans::sim
