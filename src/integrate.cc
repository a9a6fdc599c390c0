// Hybrid integrators of the plant, eqs. (1)-(2) with cables that go slack and taut again.
//
// Not from the paper: the paper simulates taut cables only and names no integrator. What is
// here (see docs/paper-notes.md, "Plant — integration and events"):
//  - RK4: classical fixed-step Runge-Kutta over State::x, quaternions re-normalised after
//    every step (a projection back onto the unit sphere; the rotation the plant uses is that
//    of the normalised quaternion anyway).
//  - dopri5: Boost.Odeint's runge_kutta_dopri5 inside controlled_runge_kutta (FSAL, error
//    per component |err_i| <= atol + rtol (|x_i| + h |x_dot_i|), the norm of odeint's
//    default_error_checker in an allocation-free loop), with its continuous
//    extension (calc_state) used to locate cable events inside an accepted step.
//    Quaternions are re-normalised after each accepted step; the FSAL derivative is kept
//    (the normalisation changes the state by less than the error tolerance).
//  - Events: see integrate.h. The event function of one step is
//      G(s) = max over the cables slack at the start of the step of g_i(x(s)),
//    negative at the start (every slack cable has g_i < -event_tol there), so the earliest
//    crossing of any cable is the first root of G. The root is found by TOMS 748
//    (Boost.Math) on x(s) = RK4 step of size s (RK4) or on the dense output (dopri5).
#include "cotrans/integrate.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <fmt/format.h>

#include <boost/math/tools/toms748_solve.hpp>
#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>
#include <boost/numeric/odeint/external/eigen/eigen.hpp>

namespace cotrans {

namespace odeint = boost::numeric::odeint;

namespace {

using Dopri5 = odeint::runge_kutta_dopri5<Eigen::VectorXd, double, Eigen::VectorXd, double,
                                          odeint::vector_space_algebra>;

/// Error norm of the controlled stepper: max_i |err_i| / (atol + rtol (|x_i| + h |x_dot_i|)),
/// the formula of odeint's default_error_checker (a_x = a_dxdt = 1) written as one loop, as
/// the default one builds Eigen temporaries (heap) on every step. A NaN error is passed on.
struct MaxRelativeError {
  double atol, rtol;
  template <class Algebra>
  double error(Algebra& /*algebra*/, const Eigen::VectorXd& x_old, const Eigen::VectorXd& dxdt_old,
               const Eigen::VectorXd& x_err, double dt) const {
    double e = 0.0;
    const double h = std::abs(dt);
    for (Eigen::Index j = 0; j < x_err.size(); ++j) {
      const double r =
          std::abs(x_err[j]) / (atol + rtol * (std::abs(x_old[j]) + h * std::abs(dxdt_old[j])));
      if (!(r <= e)) e = r;
    }
    return e;
  }
};

using Controlled = odeint::controlled_runge_kutta<
    Dopri5, MaxRelativeError, odeint::default_step_adjuster<double, double>>;

/// Name of entry j of State::x, e.g. "quadrotor 2 v_W.z" (docs/notation.md).
std::string state_signal_name(int j) {
  static const char* const kField[kBodyStateSize] = {
      "p_W.x", "p_W.y", "p_W.z", "v_W.x", "v_W.y", "v_W.z", "q_WB.w",
      "q_WB.x", "q_WB.y", "q_WB.z", "w_B.x", "w_B.y", "w_B.z"};
  const int k = j / kBodyStateSize;
  const std::string body = k == 0 ? std::string("payload") : fmt::format("quadrotor {}", k);
  return body + " " + kField[j % kBodyStateSize];
}

int first_non_finite(const Eigen::VectorXd& v) {
  for (Eigen::Index j = 0; j < v.size(); ++j)
    if (!std::isfinite(v[j])) return static_cast<int>(j);
  return -1;
}

}  // namespace

std::string validate(const IntegratorSettings& s) {
  if (!(s.dt > 0.0 && std::isfinite(s.dt))) return "dt must be > 0";
  if (!(s.rtol > 0.0 && std::isfinite(s.rtol))) return "rtol must be > 0";
  if (!(s.atol > 0.0 && std::isfinite(s.atol))) return "atol must be > 0";
  if (!(s.min_dt > 0.0 && s.min_dt <= s.dt)) return "min_dt must be > 0 and <= dt";
  if (!(s.event_tol > 0.0 && std::isfinite(s.event_tol))) return "event_tol must be > 0";
  if (s.max_steps < 0) return "max_steps must be >= 0";
  return {};
}

struct Integrator::Impl {
  Model model;
  IntegratorSettings settings;
  IntegrationStats* stats;
  int N;
  bool rigid;

  PlantWorkspace ws;
  PlantOutput out;  ///< last derivative evaluation (end of the last step after a step)
  State stage;      ///< stage point handed to plant_derivative
  const PlantInput* input = nullptr;  ///< input of the current advance()
  bool lcp_failed = false;

  // RK4 / shared buffers, all 13 (N + 1).
  Eigen::VectorXd x0, k1, k2, k3, k4, x_new, x_try, dxdt_new;
  Eigen::VectorXd g, g_dot;  ///< cable length excess and rate (N)
  std::vector<char> taut_before;

  // dopri5.
  Controlled controlled;
  double dt_next;

  // First-stage cache: out / k1 belong to (cache_x, cache_taut, cache_input).
  bool cache_valid = false;
  Eigen::VectorXd cache_x;
  std::vector<char> cache_taut;
  PlantInput cache_input;

  Impl(const Model& m, const IntegratorSettings& s, IntegrationStats* st)
      : model(m),
        settings(s),
        stats(st),
        N(m.num_uavs()),
        rigid(m.cables.kind == CableKind::kRigid),
        ws(m),
        out(m.num_uavs()),
        stage(m.num_uavs()),
        controlled(MaxRelativeError{s.atol, s.rtol},
                   Controlled::step_adjuster_type(), Dopri5()),
        dt_next(s.dt),
        cache_input(m.num_uavs()) {
    const Eigen::Index n = kBodyStateSize * (N + 1);
    for (Eigen::VectorXd* v : {&x0, &k1, &k2, &k3, &k4, &x_new, &x_try, &dxdt_new, &cache_x})
      *v = Eigen::VectorXd::Zero(n);
    g = g_dot = Eigen::VectorXd::Zero(N);
    taut_before.assign(N, 1);
    cache_taut.assign(N, 1);
    controlled.adjust_size(x0);
    controlled.stepper().adjust_size(x0);
  }

  /// x_dot at (x, stage.taut) into dxdt; fills `out`. stage.taut is set per step.
  void derivative(const Eigen::VectorXd& x, double t, Eigen::VectorXd& dxdt) {
    stage.x = x;
    stage.t = t;
    plant_derivative(model, stage, *input, ws, out);
    ++stats->derivative_calls;
    if (!out.lcp_ok) lcp_failed = true;
    dxdt = out.x_dot;
  }

  /// Classical RK4 from (x0, k1 = f(x0)) over h into x_out; k2..k4 are scratch.
  void rk4(double t, double h, Eigen::VectorXd& x_out) {
    stage.x = x0 + (0.5 * h) * k1;
    stage.t = t + 0.5 * h;
    plant_derivative(model, stage, *input, ws, out);
    k2 = out.x_dot;
    stage.x = x0 + (0.5 * h) * k2;
    plant_derivative(model, stage, *input, ws, out);
    k3 = out.x_dot;
    stage.x = x0 + h * k3;
    stage.t = t + h;
    plant_derivative(model, stage, *input, ws, out);
    k4 = out.x_dot;
    stats->derivative_calls += 3;
    if (!out.lcp_ok) lcp_failed = true;
    x_out = x0 + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }

  /// G(x) = max g_i over the cables slack in stage.taut; -inf when none is slack.
  double event_function(const Eigen::VectorXd& x) {
    cable_kinematics(model, x, g, g_dot);
    double G = -HUGE_VAL;
    for (int i = 0; i < N; ++i)
      if (!stage.taut[i]) G = std::max(G, g[i]);
    return G;
  }

  bool any_slack() const {
    for (int i = 0; i < N; ++i)
      if (!stage.taut[i]) return true;
    return false;
  }

  /// Root of G on (0, h] with G(0) = G0 < 0 < G(h) = Gh; `eval(s)` returns G at the point s
  /// into the step. Returns the landing point s*: the last evaluated point if |G| <=
  /// event_tol there, else the right end of the final bracket (G >= 0, bracket <= min_dt).
  template <class Eval>
  double land(Eval&& eval, double h, double G0, double Gh) {
    double s_last = h, G_last = Gh;
    auto f = [&](double s) {
      ++stats->event_iterations;
      G_last = eval(s);
      s_last = s;
      return G_last;
    };
    const double time_tol = settings.min_dt, len_tol = settings.event_tol;
    auto tol = [&](double a, double b) { return b - a <= time_tol || std::abs(G_last) <= len_tol; };
    std::uintmax_t max_iter = 100;
    const std::pair<double, double> ab =
        boost::math::tools::toms748_solve(f, 0.0, h, G0, Gh, tol, max_iter);
    double s = std::abs(G_last) <= len_tol ? s_last : ab.second;
    return std::clamp(s, std::min(settings.min_dt, h), h);
  }

  /// After a step (or at the start): impulses and taut flags. Returns -1 if the impulse LCP
  /// failed, 1 if the state or the flags changed, else 0.
  int settle(State& s) {
    cable_kinematics(model, s.x, g, g_dot);
    int changed = 0;
    if (!rigid) {  // elastic: flags only report g_i > 0
      for (int i = 0; i < N; ++i) {
        const char now = g[i] > 0.0 ? 1 : 0;
        if (now != s.taut[i]) (now ? stats->taut_events : stats->slack_events) += 1;
        s.taut[i] = now;
      }
      return 0;
    }
    const double tol = settings.event_tol, thr = model.cables.slack_threshold;
    bool at_full_length = false;
    for (int i = 0; i < N; ++i)
      if (!s.taut[i] && g[i] >= -tol) at_full_length = true;
    if (at_full_length) {
      // Slack -> taut: one joint inelastic impulse over every cable at full length.
      taut_before = s.taut;
      if (resolve_cable_impulses(model, s, ws) < 0) return -1;
      for (int i = 0; i < N; ++i) {
        if (!s.taut[i] && g[i] >= -tol) s.taut[i] = 1;  // at full length, not stretching
        if (s.taut[i] && !taut_before[i]) ++stats->taut_events;
      }
      changed = 1;
    }
    // Taut -> slack at the hysteresis threshold.
    for (int i = 0; i < N; ++i) {
      if (s.taut[i] && g[i] < -thr) {
        s.taut[i] = 0;
        ++stats->slack_events;
        changed = 1;
      }
    }
    return changed;
  }

  /// Failure path only (may allocate): walks the RK4 stages of the step (t0, h) from x0 and
  /// names the first stage state or rate that is non-finite, or a failed tension LCP.
  std::string diagnose(double t0, double h) {
    auto largest = [](const Eigen::VectorXd& x) {
      Eigen::Index j = 0;
      x.cwiseAbs().maxCoeff(&j);
      return fmt::format(" (largest state entry: {} = {:g})",
                         state_signal_name(static_cast<int>(j)), x[j]);
    };
    const double c[4] = {0.0, 0.5, 0.5, 1.0};
    Eigen::VectorXd* k[4] = {&k1, &k2, &k3, &k4};
    for (int s = 0; s < 4; ++s) {
      if (s == 0)
        stage.x = x0;
      else
        stage.x = x0 + (c[s] * h) * (*k[s - 1]);
      stage.t = t0 + c[s] * h;
      if (const int j = first_non_finite(stage.x); j >= 0)
        return fmt::format("{} is non-finite at RK4 stage {}", state_signal_name(j), s + 1);
      plant_derivative(model, stage, *input, ws, out);
      if (!out.lcp_ok)
        return fmt::format("cable tension LCP failed at RK4 stage {}", s + 1) + largest(stage.x);
      if (const int j = first_non_finite(out.x_dot); j >= 0)
        return fmt::format("d/dt {} is non-finite at RK4 stage {}", state_signal_name(j), s + 1) +
               largest(stage.x);
      *k[s] = out.x_dot;
    }
    if (const int j = first_non_finite(x_new); j >= 0)
      return fmt::format("{} is non-finite", state_signal_name(j));
    return "cable tension LCP failed";
  }

  bool cache_matches(const State& s, const PlantInput& in) const {
    return cache_valid && s.taut == cache_taut && s.x.cwiseEqual(cache_x).all() &&
           in.thrust.cwiseEqual(cache_input.thrust).all() &&
           in.torque.cwiseEqual(cache_input.torque).all() &&
           in.rotor_speed.cwiseEqual(cache_input.rotor_speed).all();
  }

  void store_cache(const State& s, const PlantInput& in) {
    cache_x = s.x;
    cache_taut = s.taut;
    cache_input.thrust = in.thrust;
    cache_input.torque = in.torque;
    cache_input.rotor_speed = in.rotor_speed;
    cache_valid = true;
  }
};

Integrator::Integrator(const Model& model, const IntegratorSettings& settings)
    : impl_(new Impl(model, settings, &stats_)), settings_(settings) {
  error_.reserve(256);
}

Integrator::~Integrator() { delete impl_; }

const PlantOutput& Integrator::evaluate(const State& state, const PlantInput& input) {
  Impl& m = *impl_;
  m.input = &input;
  m.stage.taut = state.taut;
  m.derivative(state.x, state.t, m.k1);
  m.store_cache(state, input);
  return m.out;
}

bool Integrator::advance(State& state, const PlantInput& input, double t_end,
                         const StepObserver& observer) {
  Impl& m = *impl_;
  const int N = m.N;
  auto fail = [&](std::string message) {
    error_ = std::move(message);
    m.cache_valid = false;
    return false;
  };
  if (state.x.size() != kBodyStateSize * (N + 1) || state.num_uavs() != N)
    return fail(fmt::format("state is sized for {} quadrotors, the model has {}",
                            state.num_uavs(), N));
  if (input.thrust.size() != N || input.torque.cols() != N || input.rotor_speed.cols() != N)
    return fail(fmt::format("input is not sized for {} quadrotors", N));
  if (!(t_end >= state.t))
    return fail(fmt::format("t_end = {} s is before the state time {} s", t_end, state.t));
  // Non-finite inputs are reported by name, before they reach the state.
  const bool rotor = m.model.rotor_level();
  for (int i = 0; i < N; ++i) {
    if (!rotor && !std::isfinite(input.thrust[i]))
      return fail(fmt::format("non-finite input at t = {} s: thrust F_{}", state.t, i + 1));
    for (int a = 0; a < 3; ++a)
      if (!rotor && !std::isfinite(input.torque(a, i)))
        return fail(fmt::format("non-finite input at t = {} s: torque tau_{}[{}]", state.t,
                                i + 1, a));
    for (int a = 0; a < 4; ++a)
      if (rotor && !std::isfinite(input.rotor_speed(a, i)))
        return fail(fmt::format("non-finite input at t = {} s: rotor speed {} of quadrotor {}",
                                state.t, a + 1, i + 1));
  }
  if (const int j = first_non_finite(state.x); j >= 0)
    return fail(fmt::format("non-finite state at t = {} s: {}", state.t, state_signal_name(j)));

  m.input = &input;
  if (m.settle(state) < 0)
    return fail(fmt::format("cable impulse LCP failed at t = {} s", state.t));
  // First stage: reuse the last evaluation when it was made at this state and input.
  m.stage.taut = state.taut;
  if (!m.cache_matches(state, input)) m.derivative(state.x, state.t, m.k1);
  m.cache_valid = false;

  const IntegratorSettings& set = m.settings;
  const bool dopri = set.kind == IntegratorKind::kDopri5;
  bool have_end_eval = true;  // m.out / m.k1 are f(state)

  long attempts = 0;
  while (state.t < t_end) {
    if (set.max_steps > 0 && ++attempts > set.max_steps)
      return fail(fmt::format("step budget of {} steps exceeded at t = {} s (before t_end = {} s)",
                              set.max_steps, state.t, t_end));
    m.lcp_failed = false;
    m.stage.taut = state.taut;
    m.x0 = state.x;
    const double t0 = state.t;
    const double remaining = t_end - t0;
    double h = 0.0, t_new = 0.0;
    bool last = false, event = false;

    if (!dopri) {
      // ---- RK4 step of size dt, the last one cut to land on t_end.
      h = set.dt;
      if (remaining <= h * (1.0 + 1e-9)) {
        h = remaining;
        last = true;
      }
      m.rk4(t0, h, m.x_new);
      if (first_non_finite(m.x_new) < 0 && m.rigid && m.any_slack()) {
        const double Gh = m.event_function(m.x_new);
        if (Gh > 0.0) {  // a slack cable reached its length inside the step
          const double G0 = m.event_function(m.x0);
          const double s = m.land(
              [&](double s_) {
                m.rk4(t0, s_, m.x_try);
                return m.event_function(m.x_try);
              },
              h, G0, Gh);
          if (s < h) {
            h = s;
            last = false;
            m.rk4(t0, h, m.x_new);
          }
          event = true;
        }
      }
      t_new = last ? t_end : t0 + h;
    } else {
      // ---- dopri5: one controlled attempt, the step size limited to land on t_end.
      h = m.dt_next;
      if (remaining <= h * (1.0 + 1e-9)) {
        h = remaining;
        last = true;
      }
      double t_try = t0, h_try = h;
      auto sys = [&m](const Eigen::VectorXd& x, Eigen::VectorXd& dxdt, double t) {
        m.derivative(x, t, dxdt);
      };
      const odeint::controlled_step_result res =
          m.controlled.try_step(sys, m.x0, m.k1, t_try, m.x_new, m.dxdt_new, h_try);
      if (res == odeint::fail) {
        ++stats_.rejected;
        if (!std::isfinite(h_try) || h_try < set.min_dt || m.lcp_failed) {
          if (m.lcp_failed || first_non_finite(m.x_new) >= 0)
            return fail(fmt::format("non-finite state at t = {} s (step from t = {} s): {}",
                                    t0 + h, t0, m.diagnose(t0, h)));
          return fail(fmt::format("dopri5 step size {} s below min_dt at t = {} s", h_try, t0));
        }
        m.dt_next = h_try;
        continue;
      }
      m.dt_next = h_try;  // suggested next step
      t_new = last ? t_end : t0 + h;
      if (first_non_finite(m.x_new) < 0 && m.rigid && m.any_slack()) {
        // Event search on the continuous extension: samples at s = h/4, h/2, 3h/4, h, then
        // the root inside the first sub-interval where G turns positive.
        const Dopri5& stepper = m.controlled.stepper();
        auto dense_G = [&](double s_) {
          stepper.calc_state(t0 + s_, m.x_try, m.x0, m.k1, t0, m.x_new, m.dxdt_new, t0 + h);
          return m.event_function(m.x_try);
        };
        double s_lo = 0.0, G_lo = m.event_function(m.x0);
        for (int q = 1; q <= 4 && !event; ++q) {
          const double s_hi = q == 4 ? h : 0.25 * q * h;
          const double G_hi = q == 4 ? m.event_function(m.x_new) : dense_G(s_hi);
          if (G_hi > 0.0) {
            const double s = s_lo + m.land([&](double u) { return dense_G(s_lo + u); },
                                           s_hi - s_lo, G_lo, G_hi);
            if (s < h) {
              stepper.calc_state(t0 + s, m.x_try, m.x0, m.k1, t0, m.x_new, m.dxdt_new, t0 + h);
              m.x_new = m.x_try;
              h = s;
              last = false;
              t_new = t0 + h;
            }
            event = true;
          } else {
            s_lo = s_hi;
            G_lo = G_hi;
          }
        }
      }
    }

    if (m.lcp_failed || first_non_finite(m.x_new) >= 0)
      return fail(fmt::format("non-finite state at t = {} s (step from t = {} s): {}", t_new,
                              t0, m.diagnose(t0, h)));

    normalize_quaternions(m.x_new);
    state.x = m.x_new;
    state.t = t_new;
    ++stats_.steps;
    if (event) stats_.last_event_time = t_new;
    const int settled = m.settle(state);
    if (settled < 0) return fail(fmt::format("cable impulse LCP failed at t = {} s", t_new));

    // End-of-step evaluation: the observer's tensions and the next step's first stage.
    m.stage.taut = state.taut;
    if (dopri && !event && settled == 0) {
      m.k1 = m.dxdt_new;  // FSAL: m.out is the evaluation at the step's end
      have_end_eval = true;
    } else if (observer || !last) {
      m.derivative(state.x, state.t, m.k1);
      have_end_eval = true;
    } else {
      have_end_eval = false;
    }
    if (observer) observer(state, m.out);
  }
  if (have_end_eval) m.store_cache(state, input);
  return true;
}

}  // namespace cotrans
