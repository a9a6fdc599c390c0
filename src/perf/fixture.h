#pragma once
// Shared set-up of the performance measurements (docs/benchmarks.md): the Google Benchmark suite in
// bench/ and the `cotrans bench` subcommand (apps/cotrans/bench.cc) build the same teams and
// time the same calls, so their figures agree.
//
//   N, formation kind => Team (scenario from the formation generator, reference generator,
//   initial state, the thrust that holds the team on its reference at t = 0)
//   Team, variant     => ControlFixture (everything one controller_step needs, sized once)
//   Team              => ClosedLoop (one zero-order-hold control period at a time: reference,
//                        measurement, controller, RK4 over the period with the constraint
//                        monitor's reference sample at every step, forward-Euler estimates)
//
// Where it lives: the product's `cotrans bench` needs it, so it is not in bench/ (the CLI must
// not reach into the benchmark folder), and it is not part of cotrans::core or cotrans::io
// (it is measurement set-up, not library API, and is not installed). It is the header-only
// internal target cotrans_perf (top CMakeLists.txt), which the CLI and bench/ both link.
// Everything here uses the library's public API only, and whatever controller variant and
// gains the generated scenario carries (formation.h: the corrected design's defaults).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <time.h>

#include <Eigen/Core>

#include "cotrans/control/controller.h"
#include "cotrans/control/simulator_bridge.h"
#include "cotrans/formation.h"
#include "cotrans/integrate.h"
#include "cotrans/plant.h"
#include "cotrans/reference.h"
#include "cotrans/scenario.h"
#include "cotrans/simulate.h"
#include "cotrans/state.h"

namespace cotrans::bench {

/// Team sizes every N-sweep uses.
inline const std::vector<int>& team_sizes() {
  static const std::vector<int> sizes = {3, 4, 8, 16, 32, 64};
  return sizes;
}

/// How the desired formation is made (reference.h, FormationRule).
enum class FormationKind {
  kBalanced,          ///< the generator's default: balanced rule, no filter
  kBalancedFiltered,  ///< balanced rule with the 4th-order low-pass filter on p_dL (2 rad/s)
  kLookahead,         ///< Section V's look-ahead rule
};
inline const char* formation_kind_name(FormationKind k) {
  switch (k) {
    case FormationKind::kBalanced: return "balanced";
    case FormationKind::kBalancedFiltered: return "balanced+filter";
    case FormationKind::kLookahead: return "lookahead";
  }
  return "?";
}

/// A team from the formation generator (`cotrans init N`'s scenario) and what every
/// measurement needs from it.
struct Team {
  Scenario scenario;
  std::optional<ReferenceGenerator> gen;
  State state0;                      ///< initial state, cable velocities made consistent
  PlantInput hover;                  ///< thrusts of pose_on_reference at t = 0, zero torques
  std::vector<double> filter_state;  ///< filter state at t = 0 (empty: no filter)
  std::string payload;               ///< the payload the generator was given, e.g. "box"
  explicit Team(int N) : state0(N), hover(N) {}
};

/// The filter state pointer ReferenceGenerator::sample wants (nullptr without a filter).
inline const double* filter_state_or_null(const Team& team) {
  return team.filter_state.empty() ? nullptr : team.filter_state.data();
}

/// Builds the team of N; throws std::runtime_error with the generator's message on failure.
/// `duration` overrides the generated scenario's (40 s) when > 0.
inline Team make_team(int N, FormationKind kind = FormationKind::kBalanced,
                      double duration = 0.0) {
  TeamSpec spec;
  spec.num_uavs = N;
  if (kind == FormationKind::kBalancedFiltered) {
    spec.formation.filter_bandwidth = 2.0;
    spec.formation.filter_order = 4;
  } else if (kind == FormationKind::kLookahead) {
    spec.formation.rule = FormationRule::kLookahead;
  }
  // `cotrans init N`'s team: N > 8 gets its larger prism payload (formation.h).
  scale_payload_to_team(spec);
  std::string err;
  std::optional<Scenario> sc = generate_scenario(spec, &err);
  if (!sc) throw std::runtime_error("generate_scenario(N = " + std::to_string(N) + "): " + err);
  Team team(N);
  team.scenario = std::move(*sc);
  team.payload = spec.shape == TeamSpec::Shape::kBox
                     ? std::string("box 1 x 0.8 x 0.4 m")
                     : "prism, circumradius " + std::to_string(spec.prism_radius).substr(0, 5) +
                           " m, " + std::to_string(spec.payload_mass).substr(0, 4) + " kg";
  if (duration > 0.0) team.scenario.duration = duration;
  const Scenario& s = team.scenario;
  team.gen = ReferenceGenerator::create(s.reference, formation_geometry(s.model), s.constraints,
                                        &err);
  if (!team.gen) throw std::runtime_error("ReferenceGenerator::create: " + err);
  if (const ReferenceFilter* f = team.gen->filter()) {
    team.filter_state.assign(static_cast<size_t>(f->state_size()), 0.0);
    if (f->initial_state(0.0, team.filter_state.data()) == ReferenceFilter::Start::kFailed)
      throw std::runtime_error("filter start failed");
  }
  ReferenceSample ref = team.gen->make_sample();
  if (!team.gen->sample(0.0, ref, nullptr, filter_state_or_null(team)))
    throw std::runtime_error("reference sample at t = 0 failed");
  const FormationPose pose = pose_on_reference(s.model, ref);
  for (int i = 0; i < N; ++i) team.hover.thrust[i] = pose.thrust[static_cast<size_t>(i)];
  team.state0 = make_initial_state(s.model, s.initial);
  PlantWorkspace pws(s.model);
  resolve_cable_impulses(s.model, team.state0, pws);
  return team;
}

/// `state` with every position moved by up to `dp` [m] and every velocity by up to `dv`
/// [m/s] (uniform, per component), deterministic in `seed`: a state off the reference, as
/// the controller sees in flight, still well inside the generator's funnels.
inline State perturbed(const State& state, std::uint32_t seed, double dp = 0.02,
                       double dv = 0.02) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  State s = state;
  for (int k = 0; k <= s.num_uavs(); ++k) {
    for (int a = 0; a < 3; ++a) {
      s.x[kBodyStateSize * k + a] += dp * u(rng);
      s.x[kBodyStateSize * k + 3 + a] += dv * u(rng);
    }
  }
  return s;
}

// --- The controller's estimate layout depends on the variant. These resolve at compile time
// to the variant-aware API (estimate_count, initial_estimates with the first measurement,
// ControllerOutput(N, count)) when the library has it, else to the printed layout, so the
// benchmarks build on either side of the controller's interface change.
namespace compat {
template <class P>
auto estimate_count_of(const P& p, int n, int) -> decltype(estimate_count(p, n)) {
  return estimate_count(p, n);
}
template <class P>
int estimate_count_of(const P&, int n, long) {
  return est::size(n);
}
template <class P, class K, class M>
auto initial_estimates_of(const P& p, const K& k, const M& m, int)
    -> decltype(initial_estimates(p, k, m)) {
  return initial_estimates(p, k, m);
}
template <class P, class K, class M>
Eigen::VectorXd initial_estimates_of(const P& p, const K& k, const M&, long) {
  return initial_estimates(p, k);
}
template <class Out>
Out make_output(int n, int count) {
  if constexpr (std::is_constructible_v<Out, int, int>) {
    return Out(n, count);
  } else {
    (void)count;
    return Out(n);
  }
}
}  // namespace compat

/// Everything one controller_step needs, sized once, at one instant of the team's flight.
struct ControlFixture {
  ControllerParams params;
  ControllerModel known;
  ControllerWorkspace ws;
  ControllerOutput out;
  Measurement meas;
  ReferenceSample ref;
  Eigen::VectorXd estimates;

  /// The scenario's controller with `variant` set (the gains stay the scenario's), the
  /// measurement of `state` and the reference at state.t.
  ControlFixture(const Team& team, ControllerVariant variant, const State& state)
      : params(with_variant(team.scenario.controller, variant)),
        known(known_parameters(team.scenario.model)),
        ws(known),
        out(compat::make_output<ControllerOutput>(
            team.scenario.model.num_uavs(),
            compat::estimate_count_of(params, team.scenario.model.num_uavs(), 0))),
        meas(team.scenario.model.num_uavs()),
        ref(team.gen->make_sample()) {
    std::string err;
    if (!resolve_controller_params(params, known, &err))
      throw std::runtime_error("resolve_controller_params: " + err);
    measure(team.scenario.model, state, meas);
    estimates = compat::initial_estimates_of(params, known, meas, 0);
    if (!team.gen->sample(state.t, ref, nullptr, filter_state_or_null(team)))
      throw std::runtime_error("reference sample failed");
  }
  void step() { controller_step(params, known, ref, meas, estimates, ws, out); }

 private:
  static ControllerParams with_variant(ControllerParams p, ControllerVariant v) {
    p.variant = v;
    return p;
  }
};

/// The zero-order-hold closed loop of simulate(), one control period per call, built from the
/// same library calls: reference at t_k, measure, controller_step, the plant over
/// [t_k, t_k + 1/control_rate] by the scenario's integrator with the reference sampled at
/// every accepted step (the constraint monitor's cost), forward-Euler estimates. A period
/// whose controller reports a failure (a crossed barrier) restarts the flight from the
/// initial state, so any number of periods can be timed. Allocation-free after construction.
/// (The formation filter is held at its t = 0 state: its cost, one RK4 step of 3 m states
/// per period, is not part of this loop; simulate() includes it.)
class ClosedLoop {
 public:
  explicit ClosedLoop(const Team& team)
      : team_(team),
        model_(team.scenario.model),
        ctl_(team, team.scenario.controller.variant, team.state0),
        integrator_(model_, team.scenario.integrator),
        input_(model_.num_uavs()),
        state_(team.state0),
        monitor_ref_(team.gen->make_sample()),
        Tc_(1.0 / team.scenario.simulation.control_rate) {
    estimates0_ = ctl_.estimates;
    observer_ = [this](const State& st, const PlantOutput&) {
      team_.gen->sample(st.t, monitor_ref_, nullptr, filter_state_or_null(team_));
      ++monitor_samples_;
    };
  }
  /// One control period; returns false when it restarted the flight instead.
  bool period() {
    const double t = static_cast<double>(k_) * Tc_;
    state_.t = t;
    bool ok = team_.gen->sample(t, ctl_.ref, nullptr, filter_state_or_null(team_));
    measure(model_, state_, ctl_.meas);
    ctl_.step();
    ok = ok && ctl_.out.ok && ctl_.out.F.allFinite();
    if (ok) {
      input_.thrust = ctl_.out.F;
      input_.torque = ctl_.out.tau;
      if (model_.rotor_level()) input_.rotor_speed = ctl_.out.rotor_speed;
      ok = integrator_.advance(state_, input_, t + Tc_, observer_);
      ctl_.estimates.noalias() += Tc_ * ctl_.out.estimate_dot;
    }
    if (!ok || state_.t >= team_.scenario.duration) {
      restart();
      return false;
    }
    ++k_;
    return true;
  }
  void restart() {
    state_ = team_.state0;
    ctl_.estimates = estimates0_;
    k_ = 0;
    ++restarts_;
  }
  long restarts() const { return restarts_; }
  long monitor_samples() const { return monitor_samples_; }
  double control_period() const { return Tc_; }

 private:
  const Team& team_;
  const Model& model_;
  ControlFixture ctl_;
  Integrator integrator_;
  PlantInput input_;
  State state_;
  ReferenceSample monitor_ref_;
  StepObserver observer_;
  Eigen::VectorXd estimates0_;
  double Tc_;
  long k_ = 0, restarts_ = 0, monitor_samples_ = 0;
};

/// CPU time of the calling thread [s] (other processes on a shared machine do not add to it).
inline double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// Wall and CPU time of a whole simulate() call (no trajectory sink: summary only).
struct FlightTiming {
  double simulated = 0.0;  ///< simulated seconds actually flown (a crossing stops the run)
  double wall = 0.0;       ///< seconds, the whole simulate() call, set-up included
  double cpu = 0.0;        ///< the calling thread's CPU seconds over the same span
  long control_steps = 0, integration_steps = 0;
  bool completed = false, constraints_held = false;
  bool numerical_failure = false;  ///< the run stopped on a numerical failure
  double real_time_factor() const { return wall > 0.0 ? simulated / wall : 0.0; }
  double cpu_real_time_factor() const { return cpu > 0.0 ? simulated / cpu : 0.0; }
};
inline FlightTiming time_flight(const Scenario& s) {
  const double c0 = thread_cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  const Summary sum = simulate(s, nullptr);
  const auto t1 = std::chrono::steady_clock::now();
  FlightTiming f;
  f.cpu = thread_cpu_seconds() - c0;
  f.simulated = sum.simulated_time;
  f.wall = std::chrono::duration<double>(t1 - t0).count();
  f.control_steps = sum.control_steps;
  f.integration_steps = sum.integration_steps;
  f.completed = sum.completed;
  f.constraints_held = sum.constraints_held;
  f.numerical_failure = sum.numerical_failure.has_value();
  return f;
}

}  // namespace cotrans::bench
