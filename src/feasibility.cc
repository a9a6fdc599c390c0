// Feasibility and numerics checks before a flight (include/cotrans/feasibility.h;
// docs/paper-notes.md, "Feasibility and numerics checks").
#include "cotrans/feasibility.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include <fmt/format.h>

#include "cotrans/control/controller.h"
#include "cotrans/formation.h"
#include "cotrans/reference.h"
#include "cotrans/state.h"

namespace cotrans {
namespace {

double omega_at(const BoundSpec& b, double t) { return (b.start - b.end) * std::exp(-b.rate * t) + b.end; }

/// The funnel check of one error: inside at t = 0, and d0 - a t^2 / 2 < Omega(t) while the
/// braked error is positive. margin: the smallest (Omega - d) / Omega over that time.
FeasibilityCheck funnel_check(const char* name, const std::string& who, double d0,
                              const BoundSpec& b, double a) {
  FeasibilityCheck c;
  c.name = name;
  const double O0 = omega_at(b, 0.0);
  if (!(d0 < O0)) {
    c.ok = false;
    c.margin = (O0 - d0) / O0;
    c.detail = fmt::format("the initial error of {} ({:.4g} m) is already outside its funnel "
                           "(Omega(0) = {:.4g} m)", who, d0, O0);
    return c;
  }
  const double t_star = a > 0.0 ? std::sqrt(2.0 * d0 / a) : 1e9;
  double worst = 1.0, t_worst = 0.0;
  constexpr int kSteps = 400;
  for (int k = 0; k <= kSteps; ++k) {
    const double t = t_star * k / kSteps;
    const double d = d0 - 0.5 * a * t * t;
    const double O = omega_at(b, t);
    const double m = (O - d) / O;
    if (m < worst) {
      worst = m;
      t_worst = t;
    }
  }
  c.margin = worst;
  c.ok = worst > 0.0;
  c.detail = fmt::format(
      "{}: initial error {:.4g} m braked at {:.3g} m/s^2 {} its funnel (closest at t = {:.3g} "
      "s, margin {:.3g})",
      who, d0, a, c.ok ? "stays inside" : "cannot stay inside: the funnel closes faster than "
                                           "the team can accelerate;",
      t_worst, worst);
  return c;
}

/// Vehicle i's attitude loop: its rate gain k = K_3i + K_4i rho_hat_Ji(0) / J_i,min (J_i,min
/// the plant's smallest principal moment, which the simulator knows and the controller does
/// not) and the ratio r = rho_hat_Ji(0) / J_i,min. Nothing for the printed variant or for
/// gains not sized for the team (resolve_controller_params reports those).
struct AttitudeGain {
  double k = 0.0, r = 0.0;
};
std::optional<AttitudeGain> attitude_rate_gain(const Scenario& s, int i) {
  const ControllerParams& p = s.controller;
  const std::size_t N = static_cast<std::size_t>(s.model.num_uavs()), ui = static_cast<std::size_t>(i);
  if (p.variant != ControllerVariant::kCorrected || p.K_3i.size() != N || p.K_4i.size() != N ||
      p.rho_hat_Ji0.size() != N)
    return std::nullopt;
  const double r = p.rho_hat_Ji0[ui] / principal_moments(s.model.quadrotors[ui].inertia).minCoeff();
  return AttitudeGain{p.K_3i[ui] + p.K_4i[ui] * r, r};
}

/// The attitude loop against the age tau of its feedback (the sensing delay, half a sensing
/// period, half a control period), for the fastest vehicle: at the start, k tau <= 2 with
/// the initial inertia estimate; settled, (K_3i + K_4i) tau <= 1.2 with C10's estimate at
/// the vehicle's inertia, where it converges (biased low by a delay: a slower loop). A rate
/// loop x' = -k x(t - tau) alone loses stability at k tau = pi/2. Delay scans of
/// paper-windy's violent start (docs/paper-notes.md, "Feasibility and numerics checks"):
/// held at a start k tau of 2.12 and 2.61, crossed from 2.55; settled, held at 1.10,
/// crossed from 1.46. With C10 off the start bound is 1: C6's gradient went non-finite from
/// k tau = 1.0-1.5. margin: 1 - the larger of the two ratios.
constexpr double kStartBound = 2.0, kSettledBound = 1.2;

FeasibilityCheck attitude_delay_check(const Scenario& s) {
  FeasibilityCheck c{"attitude_delay", true, 1.0, "no sensing: the feedback is not late"};
  if (!s.sensing.enabled()) return c;
  const bool C10 = s.controller.corrections.composite_inertia_adaptation;
  const double start_bound = C10 ? kStartBound : 1.0;
  int worst = -1;
  AttitudeGain g;
  double settled = 0.0, ratio = -1.0;  // the worst vehicle's settled gain and k tau / bound
  const double hold = (s.sensing.rate > 0.0 ? 0.5 / s.sensing.rate : 0.0) +
                      0.5 / s.simulation.control_rate;  // sample-and-hold ages
  const double tau = s.sensing.delay + hold;
  for (int i = 0; i < s.model.num_uavs(); ++i) {
    const auto gi = attitude_rate_gain(s, i);
    if (!gi) continue;
    const auto ui = static_cast<std::size_t>(i);
    const double k_settled = s.controller.K_3i[ui] + s.controller.K_4i[ui];
    const double r = std::max(gi->k * tau / start_bound, k_settled * tau / kSettledBound);
    if (r > ratio) {
      ratio = r;
      g = *gi;
      settled = k_settled;
      worst = i;
    }
  }
  if (worst < 0) {
    c.detail = "not checked: the printed variant";
    return c;
  }
  c.margin = 1.0 - ratio;
  c.ok = c.margin >= 0.0;
  // The largest delay that passes both bounds.
  const double delay_ok = std::min(start_bound / g.k, kSettledBound / settled) - hold;
  const std::string fix =
      delay_ok > 0.0 ? fmt::format("or a sensing.delay below {:.3g} ms", 1e3 * delay_ok)
                     : std::string("(no delay passes at these gains)");
  c.detail = fmt::format(
      "quadrotor {}: the attitude loop's rate gain k = K_3i + K_4i rho_hat_Ji0 / J_i = {:.4g} "
      "1/s at the start (the inertia estimate at {:.3g} x the smallest principal moment) and "
      "K_3i + K_4i = {:.4g} 1/s settled, fed back {:.3g} ms late: k tau = {:.3g} (at most "
      "{:.3g}) and {:.3g} (at most {:.3g}){}",
      worst + 1, g.k, g.r, settled, 1e3 * tau, g.k * tau, start_bound, settled * tau,
      kSettledBound,
      c.ok ? ""
           : fmt::format(": the loop would oscillate and lose its funnels; give "
                         "controller.rho_hat_Ji0 nearer the vehicle's inertia, smaller K_3i "
                         "and K_4i, {}",
                         fix));
  return c;
}

}  // namespace

std::optional<std::string> Feasibility::reason() const {
  for (const FeasibilityCheck& c : checks)
    if (!c.ok) return c.name + ": " + c.detail;
  return std::nullopt;
}

Feasibility check_feasibility(const Scenario& s) {
  Feasibility f;
  const Model& m = s.model;
  const int N = m.num_uavs();
  const double g = m.gravity;
  double F_sum = 0.0, m_sum = m.payload.mass;
  for (const QuadrotorModel& q : m.quadrotors) {
    F_sum += q.max_thrust;
    m_sum += q.mass;
  }
  auto add = [&f](FeasibilityCheck c) {
    f.feasible = f.feasible && c.ok;
    f.checks.push_back(std::move(c));
  };
  {  // 1. thrust
    FeasibilityCheck c;
    c.name = "thrust";
    const double need = 1.2 * m_sum * g;
    c.margin = F_sum / need - 1.0;
    c.ok = F_sum >= need;
    c.detail = fmt::format("total thrust {:.4g} N against 1.2 x the weight of payload and team "
                           "{:.4g} N (thrust-to-weight {:.3g})",
                           F_sum, need, g > 0.0 ? F_sum / (m_sum * g) : 0.0);
    add(std::move(c));
  }
  {  // 2. formation thrust along the reference
    FeasibilityCheck c;
    c.name = "formation_thrust";
    FormationSurvey survey;
    std::string error;
    if (!survey_formation(s, survey, &error)) {
      c.ok = false;
      c.detail = "the reference cannot be surveyed: " + error;
    } else {
      c.margin = 0.9 - survey.max_thrust_ratio;
      c.ok = survey.max_thrust_ratio <= 0.9;
      c.detail = fmt::format("holding the formation along the reference takes at most {:.0f} % "
                             "of a vehicle's thrust limit (at most 90 % allowed)",
                             100.0 * survey.max_thrust_ratio);
    }
    add(std::move(c));
  }
  // 3. funnels against the initial errors and the available acceleration.
  std::string error;
  auto gen = ReferenceGenerator::create(s.reference, formation_geometry(m), s.constraints, &error);
  if (!gen) {
    add(FeasibilityCheck{"reference", false, 0.0, error});
    return f;
  }
  ReferenceSample ref = gen->make_sample();
  std::vector<double> x(gen->filter() ? static_cast<size_t>(gen->filter()->state_size()) : 0);
  ReferenceFault fault;
  if ((gen->filter() &&
       gen->filter()->initial_state(0.0, x.data(), &fault) == ReferenceFilter::Start::kFailed) ||
      !gen->sample(0.0, ref, &fault, gen->filter() ? x.data() : nullptr)) {
    add(FeasibilityCheck{"reference", false, 0.0, gen->describe(fault)});
    return f;
  }
  const State state = make_initial_state(m, s.initial);
  constexpr double kAuthority = 0.5;  // share of the thrust margin left to correct errors
  const double a_L = kAuthority * std::max(F_sum / m_sum - g, 0.0);
  const double d_L = (body(state.x, 0).p - ref.p_dL.col(0)).norm();
  add(funnel_check("payload_funnel", "the payload", d_L, s.constraints.payload, a_L));
  FeasibilityCheck worst_uav;
  worst_uav.margin = 2.0;
  for (int i = 0; i < N; ++i) {
    const QuadrotorModel& q = m.quadrotors[static_cast<size_t>(i)];
    const double a_i =
        kAuthority * std::max(q.max_thrust / (q.mass + m.payload.mass / N) - g, 0.0);
    const double d_i = (body(state.x, i + 1).p - ref.p_di[static_cast<size_t>(i)].col(0)).norm();
    FeasibilityCheck c = funnel_check("uav_funnel", fmt::format("quadrotor {}", i + 1), d_i,
                                      s.constraints.uav, a_i);
    if (!c.ok || c.margin < worst_uav.margin) worst_uav = std::move(c);
    if (!worst_uav.ok) break;
  }
  add(std::move(worst_uav));
  add(attitude_delay_check(s));
  return f;
}

std::optional<std::string> feasibility(const Scenario& s) { return check_feasibility(s).reason(); }

std::optional<std::string> numerics_check(const Scenario& s) {
  const Model& m = s.model;
  const int N = m.num_uavs();
  const double rate = s.simulation.control_rate;
  const ControllerParams& p = s.controller;
  const bool corrected = p.variant == ControllerVariant::kCorrected;
  auto sized = [N](const std::vector<double>& v) { return static_cast<int>(v.size()) == N; };
  if (corrected && sized(p.omega_fi) && sized(p.zeta_fi) && sized(p.lambda_Ji)) {
    for (int i = 0; i < N; ++i) {
      const size_t ui = static_cast<size_t>(i);
      const auto att = attitude_rate_gain(s, i);
      if (!att) break;
      const double r = att->r, k_att = att->k;
      const double k_f = 2.0 * p.zeta_fi[ui] * p.omega_fi[ui];
      const double k_reg = p.lambda_Ji[ui];
      const double k = std::max({k_att, k_f, k_reg});
      if (k / rate > 1.0) {
        const char* mode = k == k_att ? "attitude loop (K_3i + K_4i rho_hat_Ji0 / J_i)"
                           : k == k_f ? "attitude command filter (2 zeta_fi omega_fi)"
                                      : "inertia regressor filter (lambda_Ji)";
        return fmt::format(
            "simulation.control_rate: {} Hz cannot resolve the {} of quadrotor {} ({:.4g} 1/s; "
            "the inertia estimate starts at {:.3g} x its smallest principal moment): give "
            "control_rate >= {:.0f} Hz{}",
            rate, mode, i + 1, k, r, std::ceil(k), k == k_att ? ", or a rho_hat_Ji0 nearer J_i" : "");
      }
    }
  }
  // C11's feedforward filter (critically damped, poles at -omega_ffL).
  if (corrected && p.corrections.filtered_path_feedforward && 2.0 * p.omega_ffL / rate > 1.0)
    return fmt::format(
        "simulation.control_rate: {} Hz cannot resolve the path feedforward filter (2 omega_ffL "
        "= {:.4g} 1/s): give control_rate >= {:.0f} Hz, or a smaller controller.omega_ffL",
        rate, 2.0 * p.omega_ffL, std::ceil(2.0 * p.omega_ffL));
  if (m.cables.kind == CableKind::kElastic && s.integrator.kind == IntegratorKind::kRk4) {
    double m_min = m.payload.mass;
    for (const QuadrotorModel& q : m.quadrotors) m_min = std::min(m_min, q.mass);
    const double a = m.cables.damping / (2.0 * m_min), w2 = m.cables.stiffness / m_min;
    const std::complex<double> root = std::sqrt(std::complex<double>(a * a - w2, 0.0));
    const double lam = std::max(std::abs(-a + root), std::abs(-a - root));
    if (lam * s.integrator.dt > 2.0)
      return fmt::format(
          "simulation.dt: {} s cannot resolve the elastic cable mode ({:.4g} 1/s with "
          "stiffness {} N/m, damping {} N s/m on a {} kg body; RK4 needs |lambda| dt <= 2): "
          "give dt <= {:.3g} s, or integrator: dopri5",
          s.integrator.dt, lam, m.cables.stiffness, m.cables.damping, m_min, 2.0 / lam);
  }
  return std::nullopt;
}

}  // namespace cotrans
