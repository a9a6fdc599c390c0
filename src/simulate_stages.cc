// The stages of the closed loop (simulate_stages.h): the reference track, the constraint
// monitor for (11)-(13), the trajectory log table, the flight's failures and the wind.
#include "simulate_stages.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "cotrans/rotation.h"

namespace cotrans::sim {

double Ratios::worst() const { return std::max({payload, uav, separation}); }

ConstraintFamily Ratios::worst_family() const {
  const double w = worst();
  return w == payload ? ConstraintFamily::kPayload
         : w == uav   ? ConstraintFamily::kUav
                      : ConstraintFamily::kSeparation;
}

Ratios constraint_ratios(const Model& model, const Eigen::VectorXd& x, const ReferenceSample& ref,
                         Eigen::Matrix3Xd& p, const std::vector<char>& dropped) {
  const int N = model.num_uavs();
  Ratios r;
  const auto L = body(x, 0);
  r.d_eL = (L.p - ref.p_dL.col(0)).norm();                             // (7)
  r.payload = r.d_eL / ref.Omega_dHL(0);                                // (11)
  for (int i = 0; i < N; ++i) {
    p.col(i) = body(x, i + 1).p;
    if (!dropped.empty() && dropped[i]) continue;
    const double d = (p.col(i) - ref.p_di[i].col(0)).norm();            // (8)
    r.d_ei_max = std::max(r.d_ei_max, d);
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
      r.d_eij_abs_max = std::max(r.d_eij_abs_max, std::abs(d_eij));
      const double ratio = std::max(d_eij * inv_H, -d_eij * inv_W);                 // (13)
      if (ratio > r.separation || r.pair_i < 0) { r.separation = ratio; r.pair_i = i; r.pair_j = j; }
    }
  return r;
}

// ---- ReferenceTrack

ReferenceTrack::ReferenceTrack(const ReferenceGenerator& gen, const ControllerParams& params,
                               int num_uavs)
    : gen_(gen), params_(params), N_(num_uavs), lean_(leans_formation(params)), filter_(gen),
      ref_(gen.make_sample()) {}

void ReferenceTrack::at_control_instant(double t, const Eigen::VectorXd& estimates) {
  if (!lean_) return;
  load_ = formation_load(params_, estimates, N_, t);  // C14
  valid_ = false;
}

bool ReferenceTrack::sample(double t) {
  const FilterClock::Key k = filter_.key_at(t);
  if (valid_ && key_ == k) return true;
  valid_ = gen_.sample(t, ref_, &fault_, filter_.state_at(t), lean_ ? &load_ : nullptr);
  key_ = k;
  return valid_;
}

bool ReferenceTrack::sample_stage(double t, const Eigen::VectorXd& stage_estimates,
                                  ReferenceSample& out, ReferenceFault* fault) {
  const FormationLoad stage_load = formation_load(params_, stage_estimates, N_, t);  // C14
  return gen_.sample(t, out, fault, filter_.state_at(t), lean_ ? &stage_load : nullptr);
}

// ---- ConstraintMonitor

ConstraintMonitor::ConstraintMonitor(const Model& model, const std::vector<char>& dropped)
    : model_(model), dropped_(dropped), p_uav_(3, model.num_uavs()),
      min_tension_(std::numeric_limits<double>::infinity()) {
  // A new worst vehicle or pair is copied into worst_indices' own storage: no allocation.
  for (FamilyStats* f : {&payload_, &uav_, &separation_}) f->worst_indices.reserve(2);
}

FamilyStats& ConstraintMonitor::family(ConstraintFamily f) {
  return f == ConstraintFamily::kPayload ? payload_
         : f == ConstraintFamily::kUav   ? uav_
                                         : separation_;
}

const FamilyStats& ConstraintMonitor::stats(ConstraintFamily f) const {
  return f == ConstraintFamily::kPayload ? payload_
         : f == ConstraintFamily::kUav   ? uav_
                                         : separation_;
}

// Records a family's ratio at t; `idx` holds n_idx 1-based vehicle indices (none for the
// payload). A vector is made only for the first crossing.
void ConstraintMonitor::record(ConstraintFamily fam, double ratio, double t,
                               std::array<int, 2> idx, int n_idx, double prev_ratio) {
  FamilyStats& f = family(fam);
  if (ratio > f.worst_ratio) {
    f.worst_ratio = ratio;
    f.worst_time = t;
    if (static_cast<int>(f.worst_indices.size()) != n_idx ||
        !std::equal(f.worst_indices.begin(), f.worst_indices.end(), idx.begin()))
      f.worst_indices.assign(idx.begin(), idx.begin() + n_idx);
  }
  if (ratio < 1.0) return;
  f.held = false;
  crossed_ = true;
  if (first_violation_) return;
  // Crossing time by linear interpolation of the ratio over the step.
  double tc = t;
  if (have_last_ && prev_ratio < 1.0 && ratio > prev_ratio)
    tc = last_t_ + (1.0 - prev_ratio) / (ratio - prev_ratio) * (t - last_t_);
  first_violation_ =
      Violation{tc, fam, std::vector<int>(idx.begin(), idx.begin() + n_idx), ratio};
}

void ConstraintMonitor::observe(const State& st, const PlantOutput& po,
                                const ReferenceSample& ref, bool with_tension) {
  const Ratios r = constraint_ratios(model_, st.x, ref, p_uav_, dropped_);
  record(ConstraintFamily::kPayload, r.payload, st.t, {0, 0}, 0, last_.payload);
  record(ConstraintFamily::kUav, r.uav, st.t, {r.uav_index + 1, 0}, 1, last_.uav);
  record(ConstraintFamily::kSeparation, r.separation, st.t, {r.pair_i + 1, r.pair_j + 1}, 2,
         last_.separation);
  last_ = r;
  last_t_ = st.t;
  have_last_ = true;
  if (!with_tension) return;
  for (int i = 0; i < model_.num_uavs(); ++i)
    if (st.taut[i]) min_tension_ = std::min(min_tension_, po.tension[i]);
}

Ratios ConstraintMonitor::evaluate(const State& st, const ReferenceSample& ref) {
  return constraint_ratios(model_, st.x, ref, p_uav_, dropped_);
}

bool ConstraintMonitor::near_bound() const {
  return have_last_ && last_.worst() >= 1.0 - kBoundaryBand;
}

std::string ConstraintMonitor::boundary_note() const {
  if (!near_bound()) return {};
  const ConstraintFamily fam = last_.worst_family();
  const char* which = fam == ConstraintFamily::kPayload ? "payload (11)"
                      : fam == ConstraintFamily::kUav   ? "UAV (12)"
                                                        : "separation (13)";
  return fmt::format("; the state is at the {} constraint boundary (d/Omega = 1 - {:.2g}), "
                     "where the barrier makes the continuous closed loop singular",
                     which, 1.0 - last_.worst());
}

void ConstraintMonitor::record_collapse() {
  const ConstraintFamily fam = last_.worst_family();
  std::vector<int> idx;
  if (fam == ConstraintFamily::kUav) idx = {last_.uav_index + 1};
  if (fam == ConstraintFamily::kSeparation) idx = {last_.pair_i + 1, last_.pair_j + 1};
  family(fam).held = false;
  Violation v{last_t_, fam, std::move(idx), last_.worst()};
  v.step_collapse = true;
  first_violation_ = std::move(v);
  crossed_ = true;
}

void ConstraintMonitor::report(Summary& sum) const {
  sum.payload = payload_;
  sum.uav = uav_;
  sum.separation = separation_;
  sum.first_violation = first_violation_;
  sum.constraints_held = !first_violation_.has_value();
  sum.integration_steps = steps_;
  sum.min_tension = std::isfinite(min_tension_) ? min_tension_ : 0.0;
}

// ---- TrajectoryLog: the table

namespace {

/// A column name: stem, then "L" (who = 0, the payload) or the 1-based vehicle who (> 0),
/// then "_j" (j > 0), then the suffix; or `full` when set.
struct Name {
  const char* stem;
  int who = -1;
  int j = 0;
  const char* suffix = "";
  const std::string* full = nullptr;
};
/// Three columns of one vector (x, y, z or roll, pitch, yaw), named as Name.
struct Name3 {
  std::array<const char*, 3> stems;
  int who = -1;
  const char* suffix = "";
};

std::string format_name(const char* stem, int who, int j, const char* suffix) {
  std::string s = stem;
  if (who == 0) s += "L";
  if (who > 0) s += std::to_string(who);
  if (j > 0) s += "_" + std::to_string(j);
  return s + suffix;
}

/// Collects the names (the values are not evaluated).
struct CollectNames {
  std::vector<std::string>& out;
  template <class F>
  void operator()(const Name& n, F&&) {
    out.push_back(n.full ? *n.full : format_name(n.stem, n.who, n.j, n.suffix));
  }
  template <class F>
  void operator()(const Name3& n, F&&) {
    for (const char* s : n.stems) out.push_back(format_name(s, n.who, 0, n.suffix));
  }
};

/// Writes the values of row r (the names are not formatted).
struct FillValues {
  const LogRow& r;
  double* out;
  int c = 0;
  template <class F>
  void operator()(const Name&, F&& value) {
    out[c++] = value(r);
  }
  template <class F>
  void operator()(const Name3&, F&& value) {
    const Vec3 v = value(r);
    for (int a = 0; a < 3; ++a) out[c++] = v[a];
  }
};

/// The state of the payload (k = 0) or vehicle k: p, Theta (ZYX Euler), v, w (and T_k).
template <class Col>
void body_columns(Col& col, int k) {
  col(Name3{{"x", "y", "z"}, k}, [k](const LogRow& r) -> Vec3 { return body(r.state.x, k).p; });
  col(Name3{{"phi", "theta", "psi"}, k},
      [k](const LogRow& r) { return euler_from_rotation(body(r.state.x, k).R()); });
  col(Name3{{"vx", "vy", "vz"}, k}, [k](const LogRow& r) -> Vec3 { return body(r.state.x, k).v; });
  col(Name3{{"wx", "wy", "wz"}, k}, [k](const LogRow& r) -> Vec3 { return body(r.state.x, k).w; });
  if (k > 0) col(Name{"T", k}, [k](const LogRow& r) { return r.plant.tension[k - 1]; });
}

/// Vehicle i's reference and commands: p_di, F_i, sat(F_i), tau_i, |T_di|, Theta_di.
template <class Col>
void command_columns(Col& col, int i) {
  const int v = i + 1;
  col(Name3{{"xd", "yd", "zd"}, v}, [i](const LogRow& r) -> Vec3 { return r.ref.p_di[i].col(0); });
  col(Name{"F", v}, [i](const LogRow& r) { return r.control.F[i]; });
  col(Name{"Fsat", v}, [i](const LogRow& r) { return r.plant.thrust_applied[i]; });
  col(Name3{{"taux", "tauy", "tauz"}, v}, [i](const LogRow& r) -> Vec3 { return r.control.tau.col(i); });
  col(Name{"Td", v}, [i](const LogRow& r) { return r.control.T_d_norm[i]; });
  col(Name3{{"phid", "thetad", "psid"}, v},
      [i](const LogRow& r) -> Vec3 { return r.control.Theta_di.col(i); });
}

/// Constraint signals (7)-(10) with their bounds, from the plant state (not the controller).
template <class Col>
void constraint_columns(Col& col, int N) {
  col(Name{"de", 0}, [](const LogRow& r) {
    return (body(r.state.x, 0).p - r.ref.p_dL.col(0)).norm();
  });
  col(Name{"Omega", 0}, [](const LogRow& r) { return r.ref.Omega_dHL(0); });
  for (int i = 0; i < N; ++i) {
    col(Name{"de", i + 1}, [i](const LogRow& r) {
      return (body(r.state.x, i + 1).p - r.ref.p_di[i].col(0)).norm();
    });
    col(Name{"Omega", i + 1}, [](const LogRow& r) { return r.ref.Omega_dHi(0); });
  }
  for (int i = 0; i < N; ++i)
    for (int j = i + 1; j < N; ++j) {
      col(Name{"de", i + 1, j + 1}, [i, j](const LogRow& r) {
        return (body(r.state.x, i + 1).p - body(r.state.x, j + 1).p).norm() -
               (r.ref.p_di[i].col(0) - r.ref.p_di[j].col(0)).norm();
      });
      col(Name{"OmegaH", i + 1, j + 1}, [](const LogRow& r) { return r.ref.Omega_Hij(0); });
      col(Name{"OmegaW", i + 1, j + 1}, [](const LogRow& r) { return r.ref.Omega_Wij(0); });
    }
}

/// trajectory_columns(N, params): state, reference, commands, constraints, estimates, counts.
template <class Col>
void base_table(Col& col, const LogLayout& layout) {
  const int N = layout.num_uavs;
  col(Name{"t"}, [](const LogRow& r) { return r.state.t; });
  for (int k = 0; k <= N; ++k) body_columns(col, k);
  col(Name3{{"xd", "yd", "zd"}, 0}, [](const LogRow& r) -> Vec3 { return r.ref.p_dL.col(0); });
  col(Name3{{"phid", "thetad", "psid"}, 0},
      [](const LogRow& r) -> Vec3 { return r.ref.Theta_dL.col(0); });
  for (int i = 0; i < N; ++i) command_columns(col, i);
  constraint_columns(col, N);
  for (std::size_t k = 0; k < layout.estimate_names.size(); ++k)
    col(Name{nullptr, -1, 0, "", &layout.estimate_names[k]},
        [k](const LogRow& r) { return r.estimates[static_cast<Eigen::Index>(k)]; });
  col(Name{"slack_count"}, [N](const LogRow& r) {
    int slack = 0;
    for (int i = 0; i < N; ++i) slack += r.state.taut[i] ? 0 : 1;
    return static_cast<double>(slack);
  });
  col(Name{"deadlock_count"},
      [](const LogRow& r) { return static_cast<double>(r.control.deadlock_count); });
}

/// measured_columns(N): the sensed state, with the suffix _meas (no tension).
template <class Col>
void measured_table(Col& col, int N) {
  col(Name3{{"x", "y", "z"}, 0, "_meas"}, [](const LogRow& r) -> Vec3 { return r.measured->p_L; });
  col(Name3{{"phi", "theta", "psi"}, 0, "_meas"},
      [](const LogRow& r) -> Vec3 { return r.measured->Theta_L; });
  col(Name3{{"vx", "vy", "vz"}, 0, "_meas"}, [](const LogRow& r) -> Vec3 { return r.measured->v_L; });
  col(Name3{{"wx", "wy", "wz"}, 0, "_meas"}, [](const LogRow& r) -> Vec3 { return r.measured->w_L; });
  for (int i = 0; i < N; ++i) {
    const int v = i + 1;
    col(Name3{{"x", "y", "z"}, v, "_meas"},
        [i](const LogRow& r) -> Vec3 { return r.measured->p_i.col(i); });
    col(Name3{{"phi", "theta", "psi"}, v, "_meas"},
        [i](const LogRow& r) -> Vec3 { return r.measured->Theta_i.col(i); });
    col(Name3{{"vx", "vy", "vz"}, v, "_meas"},
        [i](const LogRow& r) -> Vec3 { return r.measured->v_i.col(i); });
    col(Name3{{"wx", "wy", "wz"}, v, "_meas"},
        [i](const LogRow& r) -> Vec3 { return r.measured->w_i.col(i); });
  }
}

/// The whole table of a layout, section by section.
template <class Col>
void trajectory_table(Col& col, const LogLayout& layout) {
  if (layout.base) base_table(col, layout);
  if (layout.wind)
    col(Name3{{"wind_x", "wind_y", "wind_z"}}, [](const LogRow& r) -> Vec3 { return r.wind.col(0); });
  if (layout.measured) measured_table(col, layout.num_uavs);
}

}  // namespace

std::vector<std::string> TrajectoryLog::names(const LogLayout& layout) {
  std::vector<std::string> out;
  CollectNames collect{out};
  trajectory_table(collect, layout);
  return out;
}

TrajectoryLog::TrajectoryLog(LogLayout layout, TrajectorySink* sink)
    : layout_(std::move(layout)), sink_(sink), columns_(names(layout_)),
      row_(columns_.size(), 0.0), last_t_(-std::numeric_limits<double>::infinity()) {
  if (sink_) sink_->begin(columns_);
}

int TrajectoryLog::fill(const LogRow& r, double* values) const {
  FillValues fill{r, values};
  trajectory_table(fill, layout_);
  return fill.c;
}

void TrajectoryLog::write(const LogRow& r) {
  last_t_ = r.state.t;
  if (!sink_) return;  // --summary-only: no row to fill
  const int c = fill(r, row_.data());
  sink_->row(row_.data(), c);
}

// ---- FlightEvents

FlightEvents::FlightEvents(const std::vector<Event>& events, int num_uavs, double Tc)
    : events_(events), Tc_(Tc), team_view_(num_uavs), hold_p_(3, num_uavs), hold_psi_(num_uavs) {
  if (!events.empty()) dropped_.assign(num_uavs, 0);
}

void FlightEvents::apply_due(double t, Model& plant, State& state, Integrator& integrator,
                             std::vector<EventRecord>& applied) {
  while (next_ < events_.size() && events_[next_].time <= t + 1e-9 * Tc_) {
    const Event& e = events_[next_++];
    apply_event(e, plant, state);
    integrator.set_limits(plant);
    if (e.kind == Event::Kind::kCableBreak) {
      dropped_[e.uav] = 1;
      any_dropped_ = true;
      const BodyView b = body(state.x, e.uav + 1);
      hold_p_.col(e.uav) = b.p;
      hold_psi_[e.uav] = euler_from_rotation(b.R()).z();
    }
    applied.push_back(EventRecord{e, t});
  }
}

const Measurement& FlightEvents::team_measurement(const Measurement& m, const ReferenceSample& r) {
  if (!any_dropped_) return m;
  team_view_ = m;
  for (std::size_t i = 0; i < dropped_.size(); ++i)
    if (dropped_[i]) {
      team_view_.p_i.col(i) = r.p_di[i].col(0);
      team_view_.v_i.col(i) = r.p_di[i].col(1);
    }
  return team_view_;
}

void FlightEvents::fly_freed(const Measurement& m, const ControllerModel& known,
                             ControllerOutput& out) const {
  if (!any_dropped_) return;
  for (std::size_t i = 0; i < dropped_.size(); ++i)
    if (dropped_[i]) {
      const HoldCommand c = free_flight_hold(known.m_i[i], known.g, hold_p_.col(i), hold_psi_[i],
                                             m.p_i.col(i), m.v_i.col(i), m.Theta_i.col(i),
                                             m.w_i.col(i));
      out.F[i] = c.F;
      out.tau.col(i) = c.tau;
    }
}

// ---- WindTracker

WindTracker::WindTracker(const WindModel& model, int num_uavs)
    : model_(model), state_(model), body_p_(3, num_uavs + 1) {}

bool WindTracker::update(double t, const State& state, Eigen::Matrix3Xd& wind, std::string* why) {
  for (int k = 0; k < body_p_.cols(); ++k) body_p_.col(k) = body(state.x, k).p;
  Expression::EvalStatus st;
  int axis = 0;
  if (!wind_sample(model_, state_, t, body_p_, wind, &st, &axis)) {
    *why = fmt::format("environment.wind.mean[{}]: {}", axis, model_.mean[axis].describe(st));
    return false;
  }
  const Vec3 w = wind.col(0);
  ++samples_;
  sum_.mean += w;
  sq_ += w.cwiseProduct(w);
  sum_.mean_speed += w.norm();
  sum_.max_speed = std::max(sum_.max_speed, w.norm());
  return true;
}

void WindTracker::report(Summary& sum) const {
  if (samples_ <= 0) return;
  WindSummary w = sum_;
  const double n = static_cast<double>(samples_);
  w.mean /= n;
  w.mean_speed /= n;
  w.std = (sq_ / n - w.mean.cwiseProduct(w.mean)).cwiseMax(0.0).cwiseSqrt();
  w.window_clamped = state_.clamped;
  sum.wind = w;
}

// ---- Statistics at a control instant

namespace {

void update_tail(TailStats& s, double value, double t, double tail_start) {
  s.final_value = value;
  s.max = std::max(s.max, value);
  if (t >= tail_start) s.last_10s_max = std::max(s.last_10s_max.value_or(0.0), value);
}

double attitude_error_norm(const Vec3& z) {
  return Vec3(wrap_angle(z.x()), wrap_angle(z.y()), wrap_angle(z.z())).norm();
}

}  // namespace

bool sample_statistics(Summary& sum, const Model& model, const ControllerOutput& control,
                       const Measurement& meas, const Ratios& truth, const PlantOutput& po,
                       double t, double tail_start) {
  const int N = model.num_uavs();
  update_tail(sum.d_eL, control.d_eL, t, tail_start);
  update_tail(sum.d_ei, control.d_ei.maxCoeff(), t, tail_start);
  update_tail(sum.d_eij_abs, control.d_eij.size() ? control.d_eij.cwiseAbs().maxCoeff() : 0.0,
              t, tail_start);
  update_tail(sum.true_d_eL, truth.d_eL, t, tail_start);
  update_tail(sum.true_d_ei, truth.d_ei_max, t, tail_start);
  update_tail(sum.true_d_eij_abs, truth.d_eij_abs_max, t, tail_start);
  update_tail(sum.payload_attitude_error, attitude_error_norm(control.z_3L), t, tail_start);
  double worst_att = 0.0;
  for (int i = 0; i < N; ++i)
    worst_att = std::max(worst_att, attitude_error_norm(control.z_3i.col(i)));
  update_tail(sum.uav_attitude_error, worst_att, t, tail_start);
  sum.max_commanded_thrust = std::max(sum.max_commanded_thrust, control.F.maxCoeff());
  sum.min_commanded_thrust = std::min(sum.min_commanded_thrust, control.F.minCoeff());
  sum.max_applied_thrust = std::max(sum.max_applied_thrust, po.thrust_applied.maxCoeff());
  bool saturated = false;
  for (int i = 0; i < N; ++i)
    saturated = saturated || control.F[i] >= model.quadrotors[i].max_thrust || control.F[i] < 0.0;
  if (control.deadlock_count > 0) ++sum.deadlock_events;
  // Assumption 5: roll and pitch inside (-pi/2, pi/2), where Gamma of eq. (4) is regular.
  bool upright = std::abs(meas.Theta_L.x()) < M_PI / 2 && std::abs(meas.Theta_L.y()) < M_PI / 2;
  for (int i = 0; i < N; ++i)
    upright = upright && std::abs(meas.Theta_i(0, i)) < M_PI / 2 &&
              std::abs(meas.Theta_i(1, i)) < M_PI / 2;
  if (!upright) {
    ++sum.attitude_assumption_samples;
    if (!sum.attitude_assumption_first_time) sum.attitude_assumption_first_time = t;
  }
  sum.rotor_clamped += control.rotor_clamped;
  if (control.barrier_clipped > 0) {  // C13 projected some measured error at this sample
    ++sum.barrier_clipped_samples;
    sum.barrier_clipped_projections += control.barrier_clipped;
    if (!sum.barrier_clipped_first_time) sum.barrier_clipped_first_time = t;
  }
  return saturated;
}

}  // namespace cotrans::sim
