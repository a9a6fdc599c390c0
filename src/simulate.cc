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
#include "cotrans/simulate.h"

#include <algorithm>
#include <array>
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
  std::vector<std::string> c = {"t", "xL", "yL", "zL", "phiL", "thetaL", "psiL",
                                "vxL", "vyL", "vzL", "wxL", "wyL", "wzL"};
  for (int i = 1; i <= N; ++i)
    for (const char* s : {"x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "wx", "wy",
                          "wz", "T"})
      c.push_back(fmt::format("{}{}", s, i));
  for (const char* s : {"xdL", "ydL", "zdL", "phidL", "thetadL", "psidL"}) c.push_back(s);
  for (int i = 1; i <= N; ++i)
    for (const char* s : {"xd", "yd", "zd", "F", "Fsat", "taux", "tauy", "tauz", "Td", "phid",
                          "thetad", "psid"})
      c.push_back(fmt::format("{}{}", s, i));
  c.push_back("deL");
  c.push_back("OmegaL");
  for (int i = 1; i <= N; ++i) {
    c.push_back(fmt::format("de{}", i));
    c.push_back(fmt::format("Omega{}", i));
  }
  for (int i = 1; i <= N; ++i)
    for (int j = i + 1; j <= N; ++j) {
      c.push_back(fmt::format("de{}_{}", i, j));
      c.push_back(fmt::format("OmegaH{}_{}", i, j));
      c.push_back(fmt::format("OmegaW{}_{}", i, j));
    }
  for (const auto& n : estimate_names(params, N)) c.push_back(n);
  c.push_back("slack_count");
  c.push_back("deadlock_count");
  return c;
}

std::vector<std::string> measured_columns(int N) {
  std::vector<std::string> c;
  for (const char* s : {"xL", "yL", "zL", "phiL", "thetaL", "psiL", "vxL", "vyL", "vzL", "wxL",
                        "wyL", "wzL"})
    c.push_back(fmt::format("{}_meas", s));
  for (int i = 1; i <= N; ++i)
    for (const char* s : {"x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "wx", "wy", "wz"})
      c.push_back(fmt::format("{}{}_meas", s, i));
  return c;
}

namespace {

/// Writes the measured state (measured_columns' order) into row from column c; returns the
/// next column.
int log_measured(const Measurement& m, std::vector<double>& row, int c) {
  auto put = [&](const auto& v) {
    for (int a = 0; a < 3; ++a) row[c++] = v[a];
  };
  put(m.p_L);
  put(m.Theta_L);
  put(m.v_L);
  put(m.w_L);
  for (int i = 0; i < m.p_i.cols(); ++i) {
    put(m.p_i.col(i));
    put(m.Theta_i.col(i));
    put(m.v_i.col(i));
    put(m.w_i.col(i));
  }
  return c;
}

/// Constraint ratios of (11)-(13) at one instant: d/Omega (pairs: the larger of
/// d_eij/Omega_H and -d_eij/Omega_W). Below 1 means held.
struct Ratios {
  double payload = 0.0, uav = 0.0, separation = 0.0;
  int uav_index = -1, pair_i = -1, pair_j = -1;
};

/// `p` is scratch for the N UAV positions (3 x N, sized once by the caller): the O(N^2) pair
/// loop reads them from there, and divides by no bound. `dropped` (empty, or one flag per
/// vehicle): a vehicle whose cable broke is judged by neither (12) nor (13) (events.h).
Ratios constraint_ratios(const Model& model, const Eigen::VectorXd& x, const ReferenceSample& ref,
                         Eigen::Matrix3Xd& p, const std::vector<char>& dropped) {
  const int N = model.num_uavs();
  Ratios r;
  const auto L = body(x, 0);
  r.payload = (L.p - ref.p_dL.col(0)).norm() / ref.Omega_dHL(0);       // (7), (11)
  for (int i = 0; i < N; ++i) {
    p.col(i) = body(x, i + 1).p;
    if (!dropped.empty() && dropped[i]) continue;
    const double d = (p.col(i) - ref.p_di[i].col(0)).norm();            // (8)
    const double ratio = d / ref.Omega_dHi(0);                          // (12)
    if (ratio > r.uav || r.uav_index < 0) { r.uav = ratio; r.uav_index = i; }
  }
  const double inv_H = 1.0 / ref.Omega_Hij(0), inv_W = 1.0 / ref.Omega_Wij(0);
  for (int i = 0; i < N; ++i)
    for (int j = i + 1; j < N; ++j) {
      if (!dropped.empty() && (dropped[i] || dropped[j])) continue;
      const double d_ij = (p.col(i) - p.col(j)).norm();                              // (10)
      const double th = (ref.p_di[i].col(0) - ref.p_di[j].col(0)).norm();            // (9)
      const double d_eij = d_ij - th;
      const double ratio = std::max(d_eij * inv_H, -d_eij * inv_W);                 // (13)
      if (ratio > r.separation || r.pair_i < 0) { r.separation = ratio; r.pair_i = i; r.pair_j = j; }
    }
  return r;
}

void update_tail(TailStats& s, double value, double t, double tail_start) {
  s.final_value = value;
  s.max = std::max(s.max, value);
  if (t >= tail_start) s.last_10s_max = std::max(s.last_10s_max.value_or(0.0), value);
}

double attitude_error_norm(const Vec3& z) {
  return Vec3(wrap_angle(z.x()), wrap_angle(z.y()), wrap_angle(z.z())).norm();
}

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

/// A continuous-mode step failure counts as the crossing of a constraint when the state at
/// the last accepted step is within this of the bound (d/Omega >= 1 - kBoundaryBand) and the
/// integrator's step size collapsed (docs/paper-notes.md, "Control modes").
constexpr double kBoundaryBand = 1e-6;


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

Summary simulate(const Scenario& s, TrajectorySink* sink, const SimulateOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  Model plant = s.model;  // the plant: failures (events) change its limits during the flight
  const Model& model = plant;
  const int N = model.num_uavs();
  Summary sum;
  auto wall_time = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  };

  // --- set up, everything sized once ---
  // A scenario preflight() would refuse (bad controller parameters, rank(P) < 6, a reference
  // that cannot be built) never runs: it is reported as a numerical failure at t = 0 with
  // preflight's message, and nothing is written to the sink.
  LoopSetup setup(s);
  if (setup.error) {
    sum.numerical_failure = fmt::format("cannot start: {}", *setup.error);
    sum.numerical_failure_time = 0.0;
    sum.wall_time = wall_time();
    return sum;
  }
  const ControllerModel& known = setup.known;
  const ControllerParams& params = setup.params;
  ControllerWorkspace& cws = *setup.cws;
  const ReferenceGenerator& gen = *setup.gen;
  ControllerOutput cout_(N, estimate_count(params, N));
  Measurement meas(N);
  ReferenceSample ref = gen.make_sample();
  FilterClock filter(gen);
  ReferenceFault fault;
  // aux: the estimates (continuous), or the actuators' lag and commands (actuators.h).
  const bool sensed = s.sensing.enabled(), actuated = s.actuators.enabled();
  Integrator integrator(model, s.integrator,
                        actuated && s.actuators.lagged() ? actuator_aux_size(N)
                                                         : estimate_count(params, N));
  PlantInput input(N);
  State state = make_initial_state(model, s.initial);
  PlantWorkspace pws(model);
  resolve_cable_impulses(model, state, pws);  // consistent initial velocities
  measure(model, state, meas);
  Eigen::VectorXd estimates = initial_estimates(params, known, meas);
  // Sensing and actuators (zoh only; finalize_scenario refuses them in continuous mode).
  std::optional<SensingData> sensing;
  if (sensed) sensing.emplace(s.sensing, model, s.simulation.control_rate, s.disturbance_seed);
  std::optional<ActuatorData> actuators;
  if (actuated) actuators.emplace(s.actuators, N, s.simulation.control_rate);
  std::vector<char> dropped;  // per vehicle: its cable broke (events.h); empty: none
  if (!s.events.empty()) dropped.assign(N, 0);
  sum.events.reserve(s.events.size());  // recorded as they happen, without allocating
  std::size_t next_event = 0;
  bool any_dropped = false;
  Measurement team_view(N);          // what the team law is fed once a vehicle is freed
  Eigen::Matrix3Xd hold_p(3, N);     // a freed vehicle's hold point and yaw
  Eigen::VectorXd hold_psi(N);

  const bool zoh = s.simulation.mode == ControlMode::kZoh;
  const double Tc = 1.0 / s.simulation.control_rate;
  const long n_control = std::lround(s.duration * s.simulation.control_rate);
  const long out_every = std::max<long>(1, std::lround(s.simulation.control_rate /
                                                       s.simulation.output_rate));
  const double tail_start = s.duration - 10.0;
  // The wind (docs/paper-notes.md, "Disturbance models"): sampled at each control instant at
  // the true positions, held over the period in input.wind. Off: input.wind stays zero.
  std::optional<WindModel> wind_model;
  if (s.environment.wind.enabled) {
    ScenarioError we;
    wind_model = make_scenario_wind(s, &we);
    if (!wind_model) {
      sum.numerical_failure = fmt::format("cannot start: {}: {}", we.key, we.message);
      sum.wall_time = wall_time();
      return sum;
    }
  }
  std::optional<WindState> wind_state;
  if (wind_model) wind_state.emplace(*wind_model);
  Eigen::Matrix3Xd body_p(3, N + 1);
  WindSummary wind_sum;
  long wind_samples = 0;
  Vec3 wind_sq = Vec3::Zero();
  auto columns = trajectory_columns(N, params);
  if (wind_model)
    for (const char* c : {"wind_x", "wind_y", "wind_z"}) columns.emplace_back(c);
  if (sensed)
    for (auto& c : measured_columns(N)) columns.push_back(std::move(c));
  std::vector<double> row(columns.size(), 0.0);
  if (sink) sink->begin(columns);

  sum.min_tension = std::numeric_limits<double>::infinity();
  sum.min_commanded_thrust = std::numeric_limits<double>::infinity();
  bool stop = false;
  double last_ratio_t = 0.0;
  Ratios last_ratios;
  bool have_last = false;

  auto family_stats = [&](ConstraintFamily fam) -> FamilyStats& {
    return fam == ConstraintFamily::kPayload ? sum.payload
           : fam == ConstraintFamily::kUav   ? sum.uav
                                             : sum.separation;
  };
  // Records a family's ratio; the first crossing ends the run. `idx` holds n_idx 1-based
  // vehicle indices (none for the payload), copied into worst_indices' own storage (reserved
  // here for a pair), so a new worst vehicle or pair allocates nothing; a vector is made only
  // for the first crossing.
  for (FamilyStats* f : {&sum.payload, &sum.uav, &sum.separation}) f->worst_indices.reserve(2);
  auto record = [&](ConstraintFamily fam, double ratio, double t, std::array<int, 2> idx_arr,
                    int n_idx, double prev_ratio, double prev_t, bool have_prev) {
    FamilyStats& f = family_stats(fam);
    auto idx_vector = [&] { return std::vector<int>(idx_arr.begin(), idx_arr.begin() + n_idx); };
    if (ratio > f.worst_ratio) {
      f.worst_ratio = ratio;
      f.worst_time = t;
      if (static_cast<int>(f.worst_indices.size()) != n_idx ||
          !std::equal(f.worst_indices.begin(), f.worst_indices.end(), idx_arr.begin()))
        f.worst_indices.assign(idx_arr.begin(), idx_arr.begin() + n_idx);
    }
    if (ratio >= 1.0) {
      f.held = false;
      if (!sum.first_violation) {
        // Crossing time by linear interpolation of the ratio over the step.
        double tc = t;
        if (have_prev && prev_ratio < 1.0 && ratio > prev_ratio)
          tc = prev_t + (1.0 - prev_ratio) / (ratio - prev_ratio) * (t - prev_t);
        sum.first_violation = Violation{tc, fam, idx_vector(), ratio};
        sum.constraints_held = false;
      }
      stop = true;
    }
  };
  // The reference at time t into ref, reused when ref already holds the sample at the same
  // time from the same filter state (the monitor's sample at the end of a period is the next
  // control instant's).
  // C14: the steady load the formation leans into, taken from the estimates at each control
  // instant and extrapolated over its period (monitor samples inside it).
  const bool lean = leans_formation(params);
  FormationLoad load;
  FilterClock::Key ref_key;
  bool ref_valid = false;
  auto sample_ref = [&](double t) {
    const FilterClock::Key k = filter.key_at(t);
    if (ref_valid && ref_key == k) return true;
    ref_valid = gen.sample(t, ref, &fault, filter.state_at(t), lean ? &load : nullptr);
    ref_key = k;
    return ref_valid;
  };
  // The t = 0 check below runs before the first control instant (zero inputs), so its
  // tensions are not the flight's: only the constraints are recorded there.
  bool record_tension = true;
  Eigen::Matrix3Xd p_uav(3, N);  // constraint_ratios' scratch
  auto monitor = [&](const State& st, const PlantOutput& po) {
    ++sum.integration_steps;
    if (!sample_ref(st.t)) return;
    const Ratios r = constraint_ratios(model, st.x, ref, p_uav, dropped);
    record(ConstraintFamily::kPayload, r.payload, st.t, {0, 0}, 0, last_ratios.payload,
           last_ratio_t, have_last);
    record(ConstraintFamily::kUav, r.uav, st.t, {r.uav_index + 1, 0}, 1, last_ratios.uav,
           last_ratio_t, have_last);
    record(ConstraintFamily::kSeparation, r.separation, st.t, {r.pair_i + 1, r.pair_j + 1}, 2,
           last_ratios.separation, last_ratio_t, have_last);
    last_ratios = r;
    last_ratio_t = st.t;
    have_last = true;
    if (!record_tension) return;
    for (int i = 0; i < N; ++i)
      if (st.taut[i]) sum.min_tension = std::min(sum.min_tension, po.tension[i]);
  };
  StepObserver observer = monitor;

  auto fail = [&](double t, std::string what) {
    sum.numerical_failure = std::move(what);
    sum.numerical_failure_time = t;
    stop = true;
  };

  double last_row_t = -std::numeric_limits<double>::infinity();
  auto log_row = [&](const PlantOutput& po) {
    last_row_t = state.t;
    if (!sink) return;  // --summary-only: no row to fill
    int c = 0;
    row[c++] = state.t;
    for (int k = 0; k <= N; ++k) {
      const auto b = body(state.x, k);
      const Vec3 eul = euler_from_rotation(b.R());
      for (int a = 0; a < 3; ++a) row[c++] = b.p[a];
      for (int a = 0; a < 3; ++a) row[c++] = eul[a];
      for (int a = 0; a < 3; ++a) row[c++] = b.v[a];
      for (int a = 0; a < 3; ++a) row[c++] = b.w[a];
      if (k > 0) row[c++] = po.tension[k - 1];
    }
    for (int a = 0; a < 3; ++a) row[c++] = ref.p_dL(a, 0);
    for (int a = 0; a < 3; ++a) row[c++] = ref.Theta_dL(a, 0);
    for (int i = 0; i < N; ++i) {
      for (int a = 0; a < 3; ++a) row[c++] = ref.p_di[i](a, 0);
      row[c++] = cout_.F[i];
      row[c++] = po.thrust_applied[i];
      for (int a = 0; a < 3; ++a) row[c++] = cout_.tau(a, i);
      row[c++] = cout_.T_d_norm[i];
      for (int a = 0; a < 3; ++a) row[c++] = cout_.Theta_di(a, i);
    }
    // Constraint signals (7)-(10), from the plant state (not from the controller).
    row[c++] = (body(state.x, 0).p - ref.p_dL.col(0)).norm();
    row[c++] = ref.Omega_dHL(0);
    for (int i = 0; i < N; ++i) {
      row[c++] = (body(state.x, i + 1).p - ref.p_di[i].col(0)).norm();
      row[c++] = ref.Omega_dHi(0);
    }
    for (int i = 0; i < N; ++i)
      for (int j = i + 1; j < N; ++j) {
        row[c++] = (body(state.x, i + 1).p - body(state.x, j + 1).p).norm() -
                   (ref.p_di[i].col(0) - ref.p_di[j].col(0)).norm();
        row[c++] = ref.Omega_Hij(0);
        row[c++] = ref.Omega_Wij(0);
      }
    for (int k = 0; k < estimates.size(); ++k) row[c++] = estimates[k];
    int slack = 0;
    for (int i = 0; i < N; ++i) slack += state.taut[i] ? 0 : 1;
    row[c++] = slack;
    row[c++] = cout_.deadlock_count;
    if (wind_model)
      for (int a = 0; a < 3; ++a) row[c++] = input.wind(a, 0);
    if (sensed) c = log_measured(sensing->held, row, c);
    sink->row(row.data(), c);
  };

  // Failures due by the control instant t act on the plant (events.h) and are recorded; a
  // freed vehicle holds the position and yaw it had when its cable broke.
  auto apply_due_events = [&](double t) {
    while (next_event < s.events.size() && s.events[next_event].time <= t + 1e-9 * Tc) {
      const Event& e = s.events[next_event++];
      apply_event(e, plant, state);
      integrator.set_limits(plant);
      if (e.kind == Event::Kind::kCableBreak) {
        dropped[e.uav] = 1;
        any_dropped = true;
        const BodyView b = body(state.x, e.uav + 1);
        hold_p.col(e.uav) = b.p;
        hold_psi[e.uav] = euler_from_rotation(b.R()).z();
      }
      sum.events.push_back(EventRecord{e, t});
    }
  };
  // The team law's view: a freed vehicle's slot is fed its own reference (events.h).
  auto team_measurement = [&](const Measurement& m, const ReferenceSample& r) -> const Measurement& {
    if (!any_dropped) return m;
    team_view = m;
    for (int i = 0; i < N; ++i)
      if (dropped[i]) {
        team_view.p_i.col(i) = r.p_di[i].col(0);
        team_view.v_i.col(i) = r.p_di[i].col(1);
      }
    return team_view;
  };
  // A freed vehicle's commands: its own position hold, from its own measurement m.
  auto fly_freed = [&](const Measurement& m) {
    if (!any_dropped) return;
    for (int i = 0; i < N; ++i)
      if (dropped[i]) {
        const HoldCommand c = free_flight_hold(known.m_i[i], known.g, hold_p.col(i), hold_psi[i],
                                               m.p_i.col(i), m.v_i.col(i), m.Theta_i.col(i),
                                               m.w_i.col(i));
        cout_.F[i] = c.F;
        cout_.tau.col(i) = c.tau;
      }
  };

  // Statistics at a control instant t, the same in both modes: from the controller output
  // (cout_) and the measurement (meas) of the evaluation at the state logged at t, and the
  // plant output po there. Returns whether some thrust command lies outside [0, F_Mi].
  auto sample_statistics = [&](double t, const PlantOutput& po) {
    update_tail(sum.d_eL, cout_.d_eL, t, tail_start);
    update_tail(sum.d_ei, cout_.d_ei.maxCoeff(), t, tail_start);
    update_tail(sum.d_eij_abs, cout_.d_eij.size() ? cout_.d_eij.cwiseAbs().maxCoeff() : 0.0, t,
                tail_start);
    update_tail(sum.payload_attitude_error, attitude_error_norm(cout_.z_3L), t, tail_start);
    double worst_att = 0.0;
    for (int i = 0; i < N; ++i) worst_att = std::max(worst_att, attitude_error_norm(cout_.z_3i.col(i)));
    update_tail(sum.uav_attitude_error, worst_att, t, tail_start);
    sum.max_commanded_thrust = std::max(sum.max_commanded_thrust, cout_.F.maxCoeff());
    sum.min_commanded_thrust = std::min(sum.min_commanded_thrust, cout_.F.minCoeff());
    sum.max_applied_thrust = std::max(sum.max_applied_thrust, po.thrust_applied.maxCoeff());
    bool saturated = false;
    for (int i = 0; i < N; ++i)
      saturated = saturated || cout_.F[i] >= model.quadrotors[i].max_thrust || cout_.F[i] < 0.0;
    if (cout_.deadlock_count > 0) ++sum.deadlock_events;
    bool upright = std::abs(meas.Theta_L.x()) < M_PI / 2 && std::abs(meas.Theta_L.y()) < M_PI / 2;
    for (int i = 0; i < N; ++i)
      upright = upright && std::abs(meas.Theta_i(0, i)) < M_PI / 2 &&
                std::abs(meas.Theta_i(1, i)) < M_PI / 2;
    if (!upright) {
      ++sum.attitude_assumption_samples;
      if (!sum.attitude_assumption_first_time) sum.attitude_assumption_first_time = t;
    }
    sum.rotor_clamped += cout_.rotor_clamped;
    return saturated;
  };

  // The constraints at t = 0 count too (preflight refuses a start outside them).
  if (filter.start(0.0, &fault) && sample_ref(0.0)) {
    --sum.integration_steps;
    record_tension = false;
    monitor(state, integrator.evaluate(state, input));
    record_tension = true;
  }

  // --- continuous mode: the controller inside every derivative evaluation (see the top) ---
  ReferenceSample ref_fb = gen.make_sample();  // the reference at the stage time
  ReferenceFault fb_fault;
  PlantInput held_input(N);  // input of the last evaluation inside (11)-(13)
  Eigen::VectorXd held_estimate_dot = Eigen::VectorXd::Zero(estimates.size());
  bool have_held = false, fb_reference_failed = false;
  const char* fb_failure = nullptr;
  // (t, x, estimates) => (F_i, tau_i, estimate_dot): Section IV at the stage point.
  const FeedbackFn feedback = [&](double t, const State& st, const Eigen::VectorXd& est_,
                                  PlantInput& in, Eigen::VectorXd& est_dot) {
    const FormationLoad stage_load = formation_load(params, est_, N, t);  // C14
    if (!gen.sample(t, ref_fb, &fb_fault, filter.state_at(t), lean ? &stage_load : nullptr)) {
      fb_reference_failed = true;
      return false;
    }
    if (wind_model) in.wind = input.wind;  // the wind of the period, held
    const Ratios r = constraint_ratios(model, st.x, ref_fb, p_uav, dropped);
    const double worst = std::max({r.payload, r.uav, r.separation});
    if (worst < 1.0) {
      measure(model, st, meas);
      controller_step(params, known, ref_fb, team_measurement(meas, ref_fb), est_, cws, cout_);
      fly_freed(meas);
      ++sum.control_steps;
      if (cout_.ok && cout_.F.allFinite() && cout_.tau.allFinite() &&
          cout_.estimate_dot.allFinite()) {
        in.thrust = cout_.F;
        in.torque = cout_.tau;
        if (model.rotor_level()) in.rotor_speed = cout_.rotor_speed;
        est_dot = cout_.estimate_dot;
        held_input.thrust = in.thrust;
        held_input.torque = in.torque;
        held_input.rotor_speed = in.rotor_speed;
        held_input.wind = in.wind;
        held_estimate_dot = est_dot;
        have_held = true;
        return true;
      }
      // The controller's own constraint test may differ from d/Omega < 1 in the last bit.
      if (cout_.ok || worst < 1.0 - 1e-9) {
        fb_failure = cout_.ok ? "non-finite command" : cout_.failure;
        return false;
      }
    }
    if (!have_held) {
      fb_failure = "the state is outside a constraint before the first control evaluation";
      return false;
    }
    // Beyond a constraint: the last input and estimate rates inside it, held.
    in.thrust = held_input.thrust;
    in.torque = held_input.torque;
    in.rotor_speed = held_input.rotor_speed;
    est_dot = held_estimate_dot;
    return true;
  };
  auto feedback_error = [&] {
    std::string why = integrator.error();
    if (fb_reference_failed) why += ": " + gen.describe(fb_fault);
    else if (fb_failure) why += fmt::format(": controller: {}", fb_failure);
    const double worst = std::max({last_ratios.payload, last_ratios.uav, last_ratios.separation});
    if (have_last && worst >= 1.0 - kBoundaryBand) {
      const char* which = worst == last_ratios.payload ? "payload (11)"
                          : worst == last_ratios.uav   ? "UAV (12)"
                                                       : "separation (13)";
      why += fmt::format("; the state is at the {} constraint boundary (d/Omega = 1 - {:.2g}), "
                         "where the barrier makes the continuous closed loop singular",
                         which, 1.0 - worst);
    }
    return why;
  };
  // A failed continuous-mode step. Next to a bound the barrier terms of (15), and so the law,
  // grow without limit and an adaptive step shrinks to nothing there: a step-size collapse
  // with the last accepted state within kBoundaryBand of a bound is that constraint's
  // crossing (family, indices, the time of that state), not a numerical failure. Anything
  // else (a reference or controller fault, a collapse away from the bounds) is one.
  auto continuous_step_failed = [&] {
    const double worst = std::max({last_ratios.payload, last_ratios.uav, last_ratios.separation});
    if (!have_last || worst < 1.0 - kBoundaryBand || fb_reference_failed || fb_failure ||
        integrator.status() != IntegrationStatus::kStepCollapse) {
      fail(state.t, feedback_error());
      return;
    }
    const ConstraintFamily fam = worst == last_ratios.payload ? ConstraintFamily::kPayload
                                 : worst == last_ratios.uav   ? ConstraintFamily::kUav
                                                              : ConstraintFamily::kSeparation;
    std::vector<int> idx;
    if (fam == ConstraintFamily::kUav) idx = {last_ratios.uav_index + 1};
    if (fam == ConstraintFamily::kSeparation) idx = {last_ratios.pair_i + 1, last_ratios.pair_j + 1};
    family_stats(fam).held = false;
    Violation v{last_ratio_t, fam, std::move(idx), worst};
    v.step_collapse = true;
    sum.first_violation = std::move(v);
    sum.constraints_held = false;
    stop = true;
    // The last accepted state, where the law is still defined, ends the trajectory.
    if (state.t > last_row_t && sample_ref(state.t) &&
        integrator.evaluate(state, estimates, feedback))
      log_row(integrator.output());
  };

  // The wind at the true positions at control instant t into input.wind, and its statistics.
  auto update_wind = [&](double t) {
    for (int k = 0; k <= N; ++k) body_p.col(k) = body(state.x, k).p;
    Expression::EvalStatus st;
    int axis = 0;
    if (!wind_sample(*wind_model, *wind_state, t, body_p, input.wind, &st, &axis)) {
      fail(t, fmt::format("environment.wind.mean[{}]: {}", axis, wind_model->mean[axis].describe(st)));
      return false;
    }
    const Vec3 w = input.wind.col(0);
    ++wind_samples;
    wind_sum.mean += w;
    wind_sq += w.cwiseProduct(w);
    wind_sum.mean_speed += w.norm();
    wind_sum.max_speed = std::max(wind_sum.max_speed, w.norm());
    return true;
  };

  // --- the loop over control instants t_k = k Tc, both modes ---
  // ZOH: the controller at t_k, its commands held over [t_k, t_k+1), the estimates by
  // forward Euler. Continuous: the controller inside every stage, at t_k only re-evaluated
  // at the logged state (that evaluation is the first stage of the next step).
  double next_progress = 0.0;
  for (long k = 0; k <= n_control && !stop; ++k) {
    const double t = static_cast<double>(k) * Tc;
    state.t = t;  // exact control instants (advance() and advance_feedback() end on them)
    if (lean) {  // C14: the load from the estimates at t_k (not the last period's extrapolation)
      load = formation_load(params, estimates, N, t);
      ref_valid = false;
    }
    if (!sample_ref(t)) { fail(t, gen.describe(fault)); break; }
    if (wind_model) {
      if (!update_wind(t)) break;
      if (actuated) hold_wind(*actuators, integrator, input.wind);
      // The continuous law's feedback reads the held wind: no reuse of the last evaluation.
      if (!zoh) integrator.forget_evaluation();
    }
    apply_due_events(t);
    const PlantOutput* po = nullptr;
    if (zoh) {
      measure(model, state, meas);
      // What the controller is given: the true state, or the sensed one (sensing.h).
      const Measurement& seen = sensed ? measure(s.sensing, *sensing, model, state) : meas;
      controller_step(params, known, ref, team_measurement(seen, ref), estimates, cws, cout_);
      fly_freed(seen);
      if (!cout_.ok || !cout_.F.allFinite() || !cout_.tau.allFinite() ||
          !cout_.estimate_dot.allFinite()) {
        fail(t, fmt::format("controller: {}", cout_.ok ? "non-finite command" : cout_.failure));
        break;
      }
      ++sum.control_steps;
      if (actuated) {  // the commands on their way through the actuators (actuators.h)
        command(*actuators, t, cout_.F, cout_.tau);
        po = evaluate(*actuators, integrator, state);
        if (!po) { fail(t, integrator.error()); break; }
      } else {  // hold the commands
        input.thrust = cout_.F;
        input.torque = cout_.tau;
        if (model.rotor_level()) input.rotor_speed = cout_.rotor_speed;
        po = &integrator.evaluate(state, input);
      }
    } else {
      // The controller at the logged state: cout_ and meas for the statistics and the row.
      if (!integrator.evaluate(state, estimates, feedback)) { fail(t, feedback_error()); break; }
      po = &integrator.output();
    }

    const bool saturated = sample_statistics(t, *po);
    if (k % out_every == 0) log_row(*po);
    if (k == n_control) { sum.completed = true; break; }
    if (options.progress && t >= next_progress) {
      options.progress(t, s.duration);
      next_progress += options.progress_interval;
    }

    // Integrate over the control period: commands held (ZOH) or the controller at every
    // stage with the estimates as auxiliary state (continuous).
    // The period ends on the exact next instant (k + 1) Tc in both modes (not t + Tc, which
    // differs from it in the last bit for about a third of the periods at Tc = 1 ms): the
    // monitor's reference sample at the period's end is then always the next instant's.
    const double t_next = static_cast<double>(k + 1) * Tc;
    if (zoh) {
      if (!(actuated ? advance(*actuators, integrator, state, t_next, observer)
                     : integrator.advance(state, input, t_next, observer))) {
        fail(state.t, integrator.error());
        break;
      }
    } else if (!integrator.advance_feedback(state, estimates, feedback, t_next, observer)) {
      continuous_step_failed();
      break;
    }
    if (!filter.advance(t_next, &fault)) { fail(t, gen.describe(fault)); break; }
    if (saturated) sum.time_saturated += Tc;
    if (zoh) estimates.noalias() += Tc * cout_.estimate_dot;  // forward Euler over the period
    if (stop) {
      // Log the state at the end of the period in which the constraint was crossed, with
      // the plant input held from the last evaluation inside the constraints (the barriers,
      // and so the law, are undefined beyond the crossing).
      if (sample_ref(state.t)) {
        const PlantOutput* end = actuated ? evaluate(*actuators, integrator, state)
                                          : &integrator.evaluate(state, zoh ? input : held_input);
        if (end) log_row(*end);
      }
    }
  }
  if (wind_model && wind_samples > 0) {
    const double n = static_cast<double>(wind_samples);
    wind_sum.mean /= n;
    wind_sum.mean_speed /= n;
    wind_sum.std = (wind_sq / n - wind_sum.mean.cwiseProduct(wind_sum.mean)).cwiseMax(0.0).cwiseSqrt();
    wind_sum.window_clamped = wind_state->clamped;
    sum.wind = wind_sum;
  }
  const auto& st = integrator.stats();
  sum.slack_events = st.slack_events;
  sum.taut_events = st.taut_events;
  sum.simulated_time = state.t;
  if (!std::isfinite(sum.min_tension)) sum.min_tension = 0.0;
  if (!std::isfinite(sum.min_commanded_thrust)) sum.min_commanded_thrust = 0.0;
  sum.wall_time = wall_time();
  if (options.progress) options.progress(state.t, s.duration);
  return sum;
}

}  // namespace cotrans
