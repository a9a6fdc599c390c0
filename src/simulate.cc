// The closed loop of cotrans: plant (eqs. (1)-(2)) <-> controller (Section IV), with the
// constraint monitor for (11)-(13) evaluated at every accepted integration step.
//
// Zero-order hold (default): at each control instant t_k = k / control_rate the controller
// sees the measurement and the reference at t_k; its thrusts and torques are held on
// [t_k, t_k+1) while the plant is integrated (landing on cable events). The adaptive
// estimates are integrated by the forward Euler rule over the same period (the discrete-time
// implementation a flight computer would run).
//
// Continuous (simulation.mode: continuous, the setting of the paper's analysis): the
// controller is evaluated inside every plant derivative evaluation (every RK4 / dopri5 stage)
// at the stage's state and time, with the reference sampled at that time, and the adaptive
// estimates are integrated with the plant as the integrator's auxiliary state
// (Integrator::advance_feedback). The loop still advances in control periods, only to sample
// the statistics, log rows at output_rate (the controller re-evaluated at the logged state)
// and advance the formation filter; the monitor is the same. Beyond a crossed constraint the
// barriers (15), and so the law, are undefined: a stage outside (11)-(13) gets the input and
// estimate rates of the last evaluation inside them (held, as ZOH holds over its last period),
// and the run stops at the end of that step like the ZOH run does. Next to a bound the
// barriers make the law unbounded, and an adaptive step (dopri5) can shrink to nothing before
// the state reaches it: a step-size collapse within kBoundaryBand of a bound is recorded as
// that constraint's crossing at the last accepted step (Violation::step_collapse).
//
// simulate() composes named stages (simulate_stages.h: the reference track with the
// formation filter clock, the constraint monitor, the trajectory log table, the flight's
// failures, the wind) around one of two steppers below, ZohStepper or ContinuousStepper,
// both driven by the same loop over control instants, fly().
#include "cotrans/simulate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "cotrans/actuators.h"
#include "cotrans/control/allocation.h"
#include "cotrans/control/controller.h"
#include "cotrans/control/simulator_bridge.h"
#include "cotrans/environment.h"
#include "cotrans/feasibility.h"
#include "cotrans/filter_clock.h"
#include "cotrans/integrate.h"
#include "cotrans/plant.h"
#include "cotrans/reference.h"
#include "cotrans/sensing.h"
#include "simulate_stages.h"

namespace cotrans {

const char* family_name(ConstraintFamily f) {
  switch (f) {
    case ConstraintFamily::kPayload: return "payload";
    case ConstraintFamily::kUav: return "uav";
    case ConstraintFamily::kSeparation: return "separation";
  }
  return "?";
}

std::vector<std::string> trajectory_columns(int N) {
  return trajectory_columns(N, default_params(ControllerVariant::kPrinted, N));
}

std::vector<std::string> trajectory_columns(int N, const ControllerParams& params) {
  sim::LogLayout layout;
  layout.num_uavs = N;
  layout.estimate_names = estimate_names(params, N);
  return sim::TrajectoryLog::names(layout);
}

std::vector<std::string> measured_columns(int N) {
  sim::LogLayout layout;
  layout.num_uavs = N;
  layout.base = false;
  layout.measured = true;
  return sim::TrajectoryLog::names(layout);
}

namespace {

using sim::ConstraintMonitor;
using sim::Ratios;
using sim::constraint_ratios;

/// Everything the closed loop needs before its first step that can refuse a scenario, built
/// in one place for preflight() and simulate(): the model validated, the controller
/// parameters resolved, the allocation (35) factorised (rank(P), Assumption 4), the
/// reference generator created. `error` names the cause when the loop cannot start.
struct LoopSetup {
  explicit LoopSetup(const Scenario& s);
  ControllerModel known;
  ControllerParams params;
  std::optional<ControllerWorkspace> cws;
  std::optional<ReferenceGenerator> gen;
  std::optional<std::string> error;
};

LoopSetup::LoopSetup(const Scenario& s) : params(s.controller) {
  if (auto e = validate(s.model); !e.empty()) {
    error = std::move(e);
    return;
  }
  known = known_parameters(s.model, s.known);  // controller.known (default: the plant's)
  std::string err;
  if (!resolve_controller_params(params, known, &err)) {
    error = fmt::format("controller: {}", err);
    return;
  }
  cws.emplace(known);
  if (cws->rank_P < 6) {
    error = fmt::format(
        "rank(P) = {} < 6 (Assumption 4): the attachment points r_i cannot produce every "
        "payload force and moment; move them so that not all lie on one line",
        cws->rank_P);
    return;
  }
  gen = ReferenceGenerator::create(s.reference, formation_geometry(s.model), s.constraints, &err);
  if (!gen) error = std::move(err);
}

}  // namespace

std::optional<std::string> preflight(const Scenario& s) {
  const LoopSetup setup(s);
  if (setup.error) return setup.error;
  {
    Scenario resolved = s;  // the checks read the resolved (derived) gains
    resolved.controller = setup.params;
    if (auto e = numerics_check(resolved)) return e;
  }
  const Model& model = s.model;
  State state = make_initial_state(model, s.initial);
  Measurement meas(model.num_uavs());
  measure(model, state, meas);
  const double half_pi = M_PI / 2;
  auto check_att = [&](const Vec3& th, const std::string& who) -> std::optional<std::string> {
    if (std::abs(th.x()) >= half_pi || std::abs(th.y()) >= half_pi)
      return fmt::format("{} roll/pitch ({:.3f}, {:.3f}) rad is outside (-pi/2, pi/2) "
                         "(Assumption 5)", who, th.x(), th.y());
    return std::nullopt;
  };
  if (auto e = check_att(meas.Theta_L, "payload")) return e;
  for (int i = 0; i < model.num_uavs(); ++i)
    if (auto e = check_att(meas.Theta_i.col(i), fmt::format("quadrotor {}", i + 1))) return e;
  const ReferenceGenerator& gen = *setup.gen;
  ReferenceSample ref = gen.make_sample();
  FilterClock filter(gen);
  ReferenceFault fault;
  if (!filter.start(0.0, &fault) || !gen.sample(0.0, ref, &fault, filter.state_at(0.0)))
    return gen.describe(fault);
  Eigen::Matrix3Xd p_scratch(3, model.num_uavs());
  const Ratios r = constraint_ratios(model, state.x, ref, p_scratch, {});
  if (r.payload >= 1.0)
    return fmt::format("the initial payload error d_eL = {:.4g} m already violates (11): "
                       "Omega_dHL(0) = {:.4g} m; start closer to the reference or widen "
                       "constraints.payload.start",
                       r.payload * ref.Omega_dHL(0), ref.Omega_dHL(0));
  if (r.uav >= 1.0)
    return fmt::format("the initial error of quadrotor {} d_e{} = {:.4g} m already violates "
                       "(12): Omega_dHi(0) = {:.4g} m; widen constraints.uav.start",
                       r.uav_index + 1, r.uav_index + 1, r.uav * ref.Omega_dHi(0),
                       ref.Omega_dHi(0));
  if (r.separation >= 1.0)
    return fmt::format("the initial distance error of quadrotors {} and {} already violates "
                       "(13) (ratio {:.3f}); widen constraints.separation_upper/lower.start",
                       r.pair_i + 1, r.pair_j + 1, r.separation);
  return std::nullopt;
}

namespace {

/// The closed loop's stages and data, sized once from the scenario (see the top of the file):
/// the plant and its integrator, the controller's data, the reference track, the monitor, the
/// log, the flight's failures and the wind. The steppers below drive it.
struct ClosedLoop {
  ClosedLoop(const Scenario& s, LoopSetup& setup, std::optional<WindModel>& wind_model,
             TrajectorySink* sink, Summary& sum);
  ClosedLoop(const ClosedLoop&) = delete;
  ClosedLoop& operator=(const ClosedLoop&) = delete;

  /// A numerical failure at t: the run stops.
  void fail(double t, std::string what) {
    sum.numerical_failure = std::move(what);
    sum.numerical_failure_time = t;
    failed = true;
  }
  bool stopped() const { return failed || monitor.crossed(); }
  /// The constraints at t = 0 count too (preflight refuses a start outside them); the
  /// zero inputs there give no flight tensions.
  void check_start();
  /// At control instant t, before the controller: the C14 load, the reference, the wind
  /// and the failures due. False: failed.
  bool prepare_instant(double t);
  /// The trajectory row of the current state, plant output po there.
  void log_row(const PlantOutput& po) {
    log.write(sim::LogRow{state, po, track.ref(), control, estimates, input.wind,
                          sensing ? &sensing->held : nullptr});
  }
  /// The controller's result is usable (ok and finite).
  bool control_ok() const {
    return control.ok && control.F.allFinite() && control.tau.allFinite() &&
           control.estimate_dot.allFinite();
  }
  /// Summary fields of the stages once the loop ended.
  void report();

  const Scenario& s;
  Summary& sum;
  Model plant;  ///< the plant: failures (events) change its limits during the flight
  const Model& model = plant;
  const int N;
  const ControllerModel& known;
  const ControllerParams& params;
  ControllerWorkspace& cws;
  const bool zoh, sensed, actuated;
  const double Tc;
  const long n_control, out_every;
  const double tail_start;

  sim::ReferenceTrack track;
  ControllerOutput control;
  Measurement meas;
  Integrator integrator;
  PlantInput input;
  State state;
  Eigen::VectorXd estimates;
  std::optional<SensingData> sensing;     ///< zoh only (finalize_scenario refuses it else)
  std::optional<ActuatorData> actuators;  ///< zoh only
  sim::FlightEvents events;
  ConstraintMonitor monitor;
  StepObserver observer;  ///< the monitor at every accepted step
  std::optional<sim::WindTracker> wind;
  sim::TrajectoryLog log;
  bool failed = false;
};

// aux: the estimates (continuous), or the actuators' lag and commands (actuators.h).
int integrator_aux_size(const Scenario& s, const ControllerParams& params) {
  const int N = s.model.num_uavs();
  return s.actuators.enabled() && s.actuators.lagged() ? actuator_aux_size(N)
                                                       : estimate_count(params, N);
}

sim::LogLayout log_layout(const Scenario& s, const ControllerParams& params, bool wind) {
  sim::LogLayout layout;
  layout.num_uavs = s.model.num_uavs();
  layout.estimate_names = estimate_names(params, layout.num_uavs);
  layout.wind = wind;
  layout.measured = s.sensing.enabled();
  return layout;
}

ClosedLoop::ClosedLoop(const Scenario& s_, LoopSetup& setup, std::optional<WindModel>& wind_model,
                       TrajectorySink* sink, Summary& sum_)
    : s(s_), sum(sum_), plant(s_.model), N(plant.num_uavs()), known(setup.known),
      params(setup.params), cws(*setup.cws), zoh(s_.simulation.mode == ControlMode::kZoh),
      sensed(s_.sensing.enabled()), actuated(s_.actuators.enabled()),
      Tc(1.0 / s_.simulation.control_rate),
      n_control(std::lround(s_.duration * s_.simulation.control_rate)),
      out_every(std::max<long>(1, std::lround(s_.simulation.control_rate /
                                              s_.simulation.output_rate))),
      tail_start(s_.duration - 10.0), track(*setup.gen, setup.params, N),
      control(N, estimate_count(setup.params, N)), meas(N),
      integrator(plant, s_.integrator, integrator_aux_size(s_, setup.params)), input(N),
      state(make_initial_state(plant, s_.initial)), events(s_.events, N, Tc),
      monitor(plant, events.dropped()), log(log_layout(s_, setup.params, wind_model.has_value()), sink) {
  PlantWorkspace pws(model);
  resolve_cable_impulses(model, state, pws);  // consistent initial velocities
  measure(model, state, meas);
  estimates = initial_estimates(params, known, meas);
  if (sensed) sensing.emplace(s.sensing, model, s.simulation.control_rate, s.disturbance_seed);
  if (actuated) actuators.emplace(s.actuators, N, s.simulation.control_rate);
  sum.events.reserve(s.events.size());  // recorded as they happen, without allocating
  if (wind_model) wind.emplace(*wind_model, N);
  observer = [this](const State& st, const PlantOutput& po) {
    monitor.count_step();
    if (track.sample(st.t)) monitor.observe(st, po, track.ref());
  };
  sum.min_commanded_thrust = std::numeric_limits<double>::infinity();
}

void ClosedLoop::check_start() {
  if (track.start(0.0) && track.sample(0.0))
    monitor.observe(state, integrator.evaluate(state, input), track.ref(), false);
}

bool ClosedLoop::prepare_instant(double t) {
  track.at_control_instant(t, estimates);
  if (!track.sample(t)) {
    fail(t, track.describe());
    return false;
  }
  if (wind) {
    std::string why;
    if (!wind->update(t, state, input.wind, &why)) {
      fail(t, std::move(why));
      return false;
    }
    if (actuated) hold_wind(*actuators, integrator, input.wind);
    // The continuous law's feedback reads the held wind: no reuse of the last evaluation.
    if (!zoh) integrator.forget_evaluation();
  }
  events.apply_due(t, plant, state, integrator, sum.events);
  return true;
}

void ClosedLoop::report() {
  monitor.report(sum);
  if (wind) wind->report(sum);
  const auto& st = integrator.stats();
  sum.slack_events = st.slack_events;
  sum.taut_events = st.taut_events;
  sum.simulated_time = state.t;
  if (!std::isfinite(sum.min_commanded_thrust)) sum.min_commanded_thrust = 0.0;
}

/// Zero-order hold: the controller at t_k on the (sensed) measurement, its commands held over
/// [t_k, t_k+1) (through the actuators when they are on), the estimates by forward Euler.
class ZohStepper {
 public:
  explicit ZohStepper(ClosedLoop& l) : l_(l) {}
  /// The controller at control instant t; the plant output at the state, or null (failed).
  const PlantOutput* control_at(double t);
  /// Integrates over the period to t_next with the commands held. False: failed.
  bool step_period(double t_next);
  /// After the period: forward Euler of the estimates over it.
  void end_period() { l_.estimates.noalias() += l_.Tc * l_.control.estimate_dot; }
  /// The plant output at the end of the period in which a constraint was crossed, the input
  /// held from the last evaluation inside it (null: not evaluable).
  const PlantOutput* at_crossing() {
    return l_.actuated ? evaluate(*l_.actuators, l_.integrator, l_.state)
                       : &l_.integrator.evaluate(l_.state, l_.input);
  }

 private:
  ClosedLoop& l_;
};

const PlantOutput* ZohStepper::control_at(double t) {
  ClosedLoop& l = l_;
  measure(l.model, l.state, l.meas);
  // What the controller is given: the true state, or the sensed one (sensing.h).
  const Measurement& seen = l.sensed ? measure(l.s.sensing, *l.sensing, l.model, l.state) : l.meas;
  const ReferenceSample& ref = l.track.ref();
  controller_step(l.params, l.known, ref, l.events.team_measurement(seen, ref), l.estimates,
                  l.cws, l.control);
  l.events.fly_freed(seen, l.known, l.control);
  if (!l.control_ok()) {
    l.fail(t, fmt::format("controller: {}", l.control.ok ? "non-finite command" : l.control.failure));
    return nullptr;
  }
  ++l.sum.control_steps;
  if (l.actuated) {  // the commands on their way through the actuators (actuators.h)
    command(*l.actuators, t, l.control.F, l.control.tau);
    const PlantOutput* po = evaluate(*l.actuators, l.integrator, l.state);
    if (!po) l.fail(t, l.integrator.error());
    return po;
  }
  l.input.thrust = l.control.F;  // hold the commands
  l.input.torque = l.control.tau;
  if (l.model.rotor_level()) l.input.rotor_speed = l.control.rotor_speed;
  return &l.integrator.evaluate(l.state, l.input);
}

bool ZohStepper::step_period(double t_next) {
  ClosedLoop& l = l_;
  const bool ok = l.actuated ? advance(*l.actuators, l.integrator, l.state, t_next, l.observer)
                             : l.integrator.advance(l.state, l.input, t_next, l.observer);
  if (!ok) l.fail(l.state.t, l.integrator.error());
  return ok;
}

/// Continuous: the controller inside every derivative evaluation (every RK4 / dopri5 stage)
/// at the stage's state and time, the estimates integrated with the plant (see the top).
class ContinuousStepper {
 public:
  explicit ContinuousStepper(ClosedLoop& l);
  ContinuousStepper(const ContinuousStepper&) = delete;
  ContinuousStepper& operator=(const ContinuousStepper&) = delete;
  /// The controller at the logged state (control and meas for the statistics and the row);
  /// that evaluation is the first stage of the next step.
  const PlantOutput* control_at(double t) {
    if (!l_.integrator.evaluate(l_.state, l_.estimates, feedback_)) {
      l_.fail(t, error());
      return nullptr;
    }
    return &l_.integrator.output();
  }
  bool step_period(double t_next) {
    if (l_.integrator.advance_feedback(l_.state, l_.estimates, feedback_, t_next, l_.observer))
      return true;
    step_failed();
    return false;
  }
  void end_period() {}  // the estimates are integrated with the plant
  const PlantOutput* at_crossing() { return &l_.integrator.evaluate(l_.state, held_input_); }

 private:
  bool stage(double t, const State& st, const Eigen::VectorXd& est, PlantInput& in,
             Eigen::VectorXd& est_dot);
  void hold(const PlantInput& in, const Eigen::VectorXd& est_dot);
  std::string error() const;
  void step_failed();

  ClosedLoop& l_;
  ReferenceSample ref_;  ///< the reference at the stage time
  ReferenceFault fault_;
  PlantInput held_input_;  ///< input of the last evaluation inside (11)-(13)
  Eigen::VectorXd held_estimate_dot_;
  bool have_held_ = false, reference_failed_ = false;
  const char* failure_ = nullptr;
  Eigen::Matrix3Xd p_uav_;  ///< constraint_ratios' scratch
  const FeedbackFn feedback_;
};

ContinuousStepper::ContinuousStepper(ClosedLoop& l)
    : l_(l), ref_(l.track.make_sample()), held_input_(l.N),
      held_estimate_dot_(Eigen::VectorXd::Zero(l.estimates.size())), p_uav_(3, l.N),
      feedback_([this](double t, const State& st, const Eigen::VectorXd& est, PlantInput& in,
                       Eigen::VectorXd& est_dot) { return stage(t, st, est, in, est_dot); }) {}

void ContinuousStepper::hold(const PlantInput& in, const Eigen::VectorXd& est_dot) {
  held_input_.thrust = in.thrust;
  held_input_.torque = in.torque;
  held_input_.rotor_speed = in.rotor_speed;
  held_input_.wind = in.wind;
  held_estimate_dot_ = est_dot;
  have_held_ = true;
}

// (t, x, estimates) => (F_i, tau_i, estimate_dot): Section IV at the stage point.
bool ContinuousStepper::stage(double t, const State& st, const Eigen::VectorXd& est,
                              PlantInput& in, Eigen::VectorXd& est_dot) {
  ClosedLoop& l = l_;
  if (!l.track.sample_stage(t, est, ref_, &fault_)) {  // with the stage's C14 load
    reference_failed_ = true;
    return false;
  }
  if (l.wind) in.wind = l.input.wind;  // the wind of the period, held
  const Ratios r = constraint_ratios(l.model, st.x, ref_, p_uav_, l.events.dropped());
  const double worst = r.worst();
  if (worst < 1.0) {
    measure(l.model, st, l.meas);
    controller_step(l.params, l.known, ref_, l.events.team_measurement(l.meas, ref_), est, l.cws,
                    l.control);
    l.events.fly_freed(l.meas, l.known, l.control);
    ++l.sum.control_steps;
    if (l.control_ok()) {
      in.thrust = l.control.F;
      in.torque = l.control.tau;
      if (l.model.rotor_level()) in.rotor_speed = l.control.rotor_speed;
      est_dot = l.control.estimate_dot;
      hold(in, est_dot);
      return true;
    }
    // The controller's own constraint test may differ from d/Omega < 1 in the last bit.
    if (l.control.ok || worst < 1.0 - 1e-9) {
      failure_ = l.control.ok ? "non-finite command" : l.control.failure;
      return false;
    }
  }
  if (!have_held_) {
    failure_ = "the state is outside a constraint before the first control evaluation";
    return false;
  }
  // Beyond a constraint: the last input and estimate rates inside it, held.
  in.thrust = held_input_.thrust;
  in.torque = held_input_.torque;
  in.rotor_speed = held_input_.rotor_speed;
  est_dot = held_estimate_dot_;
  return true;
}

std::string ContinuousStepper::error() const {
  std::string why = l_.integrator.error();
  if (reference_failed_) why += ": " + l_.track.describe(fault_);
  else if (failure_) why += fmt::format(": controller: {}", failure_);
  return why + l_.monitor.boundary_note();
}

// A failed continuous-mode step. Next to a bound the barrier terms of (15), and so the law,
// grow without limit and an adaptive step shrinks to nothing there: a step-size collapse
// with the last accepted state within kBoundaryBand of a bound is that constraint's
// crossing (family, indices, the time of that state), not a numerical failure. Anything
// else (a reference or controller fault, a collapse away from the bounds) is one.
void ContinuousStepper::step_failed() {
  ClosedLoop& l = l_;
  if (!l.monitor.near_bound() || reference_failed_ || failure_ ||
      l.integrator.status() != IntegrationStatus::kStepCollapse) {
    l.fail(l.state.t, error());
    return;
  }
  l.monitor.record_collapse();
  // The last accepted state, where the law is still defined, ends the trajectory.
  if (l.state.t > l.log.last_time() && l.track.sample(l.state.t) &&
      l.integrator.evaluate(l.state, l.estimates, feedback_))
    l.log_row(l.integrator.output());
}

/// The loop over control instants t_k = k Tc, both modes: at t_k the controller (Stepper),
/// the statistics and the row; then the period to t_k+1 (Stepper), the filter clock.
/// The period ends on the exact next instant (k + 1) Tc in both modes (not t + Tc, which
/// differs from it in the last bit for about a third of the periods at Tc = 1 ms): the
/// monitor's reference sample at the period's end is then always the next instant's.
template <class Stepper>
void fly(ClosedLoop& l, Stepper& stepper, const SimulateOptions& options) {
  double next_progress = 0.0;
  for (long k = 0; k <= l.n_control && !l.stopped(); ++k) {
    const double t = static_cast<double>(k) * l.Tc;
    l.state.t = t;  // exact control instants (advance() and advance_feedback() end on them)
    if (!l.prepare_instant(t)) break;
    const PlantOutput* po = stepper.control_at(t);
    if (!po) break;
    // The true state at t against the reference the controller was given at t.
    const Ratios truth = l.monitor.evaluate(l.state, l.track.ref());
    const bool saturated = sim::sample_statistics(l.sum, l.model, l.control, l.meas, truth, *po,
                                                  t, l.tail_start);
    if (k % l.out_every == 0) l.log_row(*po);
    if (k == l.n_control) {
      l.sum.completed = true;
      break;
    }
    if (options.progress && t >= next_progress) {
      options.progress(t, l.s.duration);
      next_progress += options.progress_interval;
    }
    const double t_next = static_cast<double>(k + 1) * l.Tc;
    if (!stepper.step_period(t_next)) break;
    if (!l.track.advance(t_next)) {
      l.fail(t, l.track.describe());
      break;
    }
    if (saturated) l.sum.time_saturated += l.Tc;
    stepper.end_period();
    // Crossed in this period: log its end, the plant input held from the last evaluation
    // inside the constraints (the barriers, and so the law, are undefined beyond it).
    if (l.monitor.crossed() && l.track.sample(l.state.t))
      if (const PlantOutput* end = stepper.at_crossing()) l.log_row(*end);
  }
}

}  // namespace

Summary simulate(const Scenario& s, TrajectorySink* sink, const SimulateOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  Summary sum;
  auto wall_time = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  };
  // A scenario preflight() would refuse (bad controller parameters, rank(P) < 6, a reference
  // that cannot be built) never runs: it is reported as a numerical failure at t = 0 with
  // preflight's message, and nothing is written to the sink.
  LoopSetup setup(s);
  if (setup.error) {
    sum.numerical_failure = fmt::format("cannot start: {}", *setup.error);
    sum.refused = true;
    sum.numerical_failure_time = 0.0;
    sum.wall_time = wall_time();
    return sum;
  }
  // The wind (docs/paper-notes.md, "Disturbance models"): sampled at each control instant at
  // the true positions, held over the period in the input. Off: the input's wind stays zero.
  std::optional<WindModel> wind_model;
  if (s.environment.wind.enabled) {
    ScenarioError we;
    wind_model = make_scenario_wind(s, &we);
    if (!wind_model) {
      sum.numerical_failure = fmt::format("cannot start: {}: {}", we.key, we.message);
      sum.refused = true;
      sum.wall_time = wall_time();
      return sum;
    }
  }
  ClosedLoop loop(s, setup, wind_model, sink, sum);
  loop.check_start();
  if (loop.zoh) {
    ZohStepper stepper(loop);
    fly(loop, stepper, options);
  } else {
    ContinuousStepper stepper(loop);
    fly(loop, stepper, options);
  }
  loop.report();
  sum.wall_time = wall_time();
  if (options.progress) options.progress(loop.state.t, s.duration);
  return sum;
}

}  // namespace cotrans
