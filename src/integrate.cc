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
//  - Feedback (advance_feedback): the same loop on the stacked vector y = (x, aux) with
//    y' = (f(x, u), a), (u, a) = feedback(t, x, aux) at every stage; the quaternion
//    re-normalisation and the events act on the x part only. Each of the two stacked sizes
//    has its own buffers and dopri5 stepper ("lanes"), so nothing is resized in between.
#include "cotrans/integrate.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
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
      if (std::isnan(r)) return r;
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
  // min_dt is internal (never read from a scenario): say what the user can change, dt.
  if (!(s.min_dt > 0.0 && std::isfinite(s.min_dt))) return "min_dt must be > 0";
  if (!(s.min_dt <= s.dt))
    return fmt::format("dt = {:.3g} s is below the smallest step the integrator takes ({:.3g} s)",
                       s.dt, s.min_dt);
  if (!(s.event_tol > 0.0 && std::isfinite(s.event_tol))) return "event_tol must be > 0";
  if (s.max_steps < 0) return "max_steps must be >= 0";
  return {};
}

namespace {

/// The buffers of one integration lane: the plant state alone (advance(), size n) or the plant
/// state with the auxiliary state stacked below it (advance_feedback(), size n + aux_size).
/// Each lane has its own dopri5 stepper, so its step-size controller and buffers never resize.
struct Lane {
  Eigen::VectorXd x0, k1, k2, k3, k4, x_new, x_try, x_stage, dxdt_new;
  Controlled controlled;
  double dt_next;
  Lane(Eigen::Index size, const IntegratorSettings& s)
      : controlled(MaxRelativeError{s.atol, s.rtol}, Controlled::step_adjuster_type(), Dopri5()),
        dt_next(s.dt) {
    for (Eigen::VectorXd* v : {&x0, &k1, &k2, &k3, &k4, &x_new, &x_try, &x_stage, &dxdt_new})
      *v = Eigen::VectorXd::Zero(size);
    controlled.adjust_size(x0);
    controlled.stepper().adjust_size(x0);
  }
};

/// What went wrong in a feedback evaluation (the first one of a step attempt is kept).
struct FeedbackFault {
  enum Kind { kNone, kFailed, kThrust, kTorque, kRotor, kAuxDot, kAuxSize };
  Kind kind = kNone;
  int uav = 0, axis = 0;  ///< 0-based quadrotor and component; aux index for kAuxDot
  double t = 0.0;         ///< stage time [s]
};

}  // namespace

struct Integrator::Impl {
  Model model;
  IntegratorSettings settings;
  IntegrationStats* stats;
  std::string* error;
  IntegrationStatus* status;
  int N;
  Eigen::Index n;  ///< plant state size 13 (N + 1)
  int na;          ///< auxiliary state size
  bool rigid;

  PlantWorkspace ws;
  PlantOutput out;  ///< last derivative evaluation (end of the last step after a step)
  State stage;      ///< stage point handed to plant_derivative (and to the feedback)
  const PlantInput* input = nullptr;     ///< held input of the current advance()
  const FeedbackFn* feedback = nullptr;  ///< feedback of the current call; null: held input
  bool lcp_failed = false;

  // Feedback mode.
  PlantInput fb_input;            ///< written by the feedback at every stage
  Eigen::VectorXd aux_stage;      ///< aux part of the stage point (na)
  Eigen::VectorXd aux_dot;        ///< written by the feedback (na)
  Eigen::VectorXd x_part;         ///< plant part of a stacked vector (n)
  FeedbackFault fault;

  Lane zoh;  ///< held input: size n
  Lane fbl;  ///< feedback: size n + na
  Lane* lane = &zoh;

  Eigen::VectorXd g, g_dot;  ///< cable length excess and rate (N)
  std::vector<char> taut_before;

  // First-stage cache: out / lane k1 belong to (cache_x, cache_taut, cache_input), or, for a
  // feedback evaluation, to (cache_t, cache_x, cache_taut, cache_aux, cache_feedback).
  bool cache_valid = false;
  const FeedbackFn* cache_feedback = nullptr;  ///< null: a held-input evaluation
  double cache_t = 0.0;
  Eigen::VectorXd cache_x, cache_aux;
  std::vector<char> cache_taut;
  PlantInput cache_input;

  Impl(const Model& m, const IntegratorSettings& s, int aux_size, IntegrationStats* st,
       IntegrationStatus* status_out,
       std::string* err)
      : model(m),
        settings(s),
        stats(st),
        error(err),
        status(status_out),
        N(m.num_uavs()),
        n(kBodyStateSize * (m.num_uavs() + 1)),
        na(aux_size),
        rigid(m.cables.kind == CableKind::kRigid),
        ws(m),
        out(m.num_uavs()),
        stage(m.num_uavs()),
        fb_input(m.num_uavs()),
        aux_stage(Eigen::VectorXd::Zero(aux_size)),
        aux_dot(Eigen::VectorXd::Zero(aux_size)),
        x_part(Eigen::VectorXd::Zero(n)),
        zoh(n, s),
        fbl(n + aux_size, s),
        cache_x(Eigen::VectorXd::Zero(n)),
        cache_aux(Eigen::VectorXd::Zero(aux_size)),
        cache_input(m.num_uavs()) {
    g = g_dot = Eigen::VectorXd::Zero(N);
    taut_before.assign(N, 1);
    cache_taut.assign(N, 1);
  }

  bool fail(IntegrationStatus kind, std::string message) {
    *status = kind;
    *error = std::move(message);
    cache_valid = false;
    return false;
  }

  void note_fault(FeedbackFault::Kind kind, int uav, int axis, double t) {
    if (fault.kind == FeedbackFault::kNone) fault = FeedbackFault{kind, uav, axis, t};
  }

  /// Checks what the feedback wrote; notes the first non-finite entry.
  bool feedback_output_ok(double t) {
    if (aux_dot.size() != na) {
      note_fault(FeedbackFault::kAuxSize, 0, static_cast<int>(aux_dot.size()), t);
      return false;
    }
    const bool rotor = model.rotor_level();
    for (int i = 0; i < N; ++i) {
      if (!rotor && !std::isfinite(fb_input.thrust[i]))
        return note_fault(FeedbackFault::kThrust, i, 0, t), false;
      for (int a = 0; a < 3; ++a)
        if (!rotor && !std::isfinite(fb_input.torque(a, i)))
          return note_fault(FeedbackFault::kTorque, i, a, t), false;
      for (int a = 0; a < 4; ++a)
        if (rotor && !std::isfinite(fb_input.rotor_speed(a, i)))
          return note_fault(FeedbackFault::kRotor, i, a, t), false;
    }
    if (const int j = first_non_finite(aux_dot); j >= 0)
      return note_fault(FeedbackFault::kAuxDot, 0, j, t), false;
    return true;
  }

  std::string describe_fault() const {
    const FeedbackFault& f = fault;
    switch (f.kind) {
      case FeedbackFault::kNone: break;
      case FeedbackFault::kFailed: return fmt::format("feedback failed at t = {} s", f.t);
      case FeedbackFault::kThrust:
        return fmt::format("non-finite feedback input at t = {} s: thrust F_{}", f.t, f.uav + 1);
      case FeedbackFault::kTorque:
        return fmt::format("non-finite feedback input at t = {} s: torque tau_{}[{}]", f.t,
                           f.uav + 1, f.axis);
      case FeedbackFault::kRotor:
        return fmt::format("non-finite feedback input at t = {} s: rotor speed {} of quadrotor {}",
                           f.t, f.axis + 1, f.uav + 1);
      case FeedbackFault::kAuxDot:
        return fmt::format("non-finite feedback aux_dot[{}] at t = {} s", f.axis, f.t);
      case FeedbackFault::kAuxSize:
        return fmt::format("feedback resized aux_dot to {} (aux_size is {}) at t = {} s", f.axis,
                           na, f.t);
    }
    return "feedback failed";
  }

  /// Held input: d/dt of the state at (t, stage.x) into dxdt; fills `out`.
  void stage_derivative(double t, Eigen::VectorXd& dxdt) {
    stage.t = t;
    plant_derivative(model, stage, *input, ws, out);
    ++stats->derivative_calls;
    if (!out.lcp_ok) lcp_failed = true;
    dxdt = out.x_dot;
  }

  /// d/dt of the lane vector y at t into dydt (stage.taut is set per step); fills `out`.
  /// Held input: y = x. Feedback: y = (x, aux), (input, aux') = feedback(t, x, aux) first; a
  /// failed or non-finite feedback is noted in `fault` and makes dydt NaN.
  void derivative(const Eigen::VectorXd& y, double t, Eigen::VectorXd& dydt) {
    if (!feedback) {
      stage.x = y;
      stage_derivative(t, dydt);
      return;
    }
    stage.x = y.head(n);
    stage.t = t;
    aux_stage = y.tail(na);
    if (!(*feedback)(t, stage, aux_stage, fb_input, aux_dot)) {
      note_fault(FeedbackFault::kFailed, 0, 0, t);
      dydt.setConstant(std::numeric_limits<double>::quiet_NaN());
      return;
    }
    if (!feedback_output_ok(t)) {
      dydt.setConstant(std::numeric_limits<double>::quiet_NaN());
      return;
    }
    plant_derivative(model, stage, fb_input, ws, out);
    ++stats->derivative_calls;
    if (!out.lcp_ok) lcp_failed = true;
    dydt.head(n) = out.x_dot;
    dydt.tail(na) = aux_dot;
  }

  /// Lane vector of (state, aux): x alone (aux null) or x stacked over aux.
  void pack(const State& s, const Eigen::VectorXd* aux, Eigen::VectorXd& y) const {
    if (!aux) {
      y = s.x;
      return;
    }
    y.head(n) = s.x;
    y.tail(na) = *aux;
  }

  /// The plant part of a lane vector (a copy into x_part for a stacked one).
  const Eigen::VectorXd& plant_part(const Eigen::VectorXd& y) {
    if (y.size() == n) return y;
    x_part = y.head(n);
    return x_part;
  }

  /// Classical RK4 from (x0, k1 = f(x0)) over h into y_out; k2..k4, x_stage are scratch.
  void rk4(double t, double h, Eigen::VectorXd& y_out) {
    Lane& L = *lane;
    if (!feedback) {  // held input: the stage points are formed in stage.x (no extra copy)
      stage.x = L.x0 + (0.5 * h) * L.k1;
      stage_derivative(t + 0.5 * h, L.k2);
      stage.x = L.x0 + (0.5 * h) * L.k2;
      stage_derivative(t + 0.5 * h, L.k3);
      stage.x = L.x0 + h * L.k3;
      stage_derivative(t + h, L.k4);
      y_out = L.x0 + (h / 6.0) * (L.k1 + 2.0 * L.k2 + 2.0 * L.k3 + L.k4);
      return;
    }
    L.x_stage = L.x0 + (0.5 * h) * L.k1;
    derivative(L.x_stage, t + 0.5 * h, L.k2);
    L.x_stage = L.x0 + (0.5 * h) * L.k2;
    derivative(L.x_stage, t + 0.5 * h, L.k3);
    L.x_stage = L.x0 + h * L.k3;
    derivative(L.x_stage, t + h, L.k4);
    y_out = L.x0 + (h / 6.0) * (L.k1 + 2.0 * L.k2 + 2.0 * L.k3 + L.k4);
  }

  /// G(y) = max g_i over the cables slack in stage.taut; -inf when none is slack.
  double event_function(const Eigen::VectorXd& y) {
    cable_kinematics(model, plant_part(y), g, g_dot);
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

  /// Name of entry j of a lane vector: a State::x signal, or "aux[k]" below it.
  std::string signal_name(Eigen::Index j) const {
    return j < n ? state_signal_name(static_cast<int>(j))
                 : fmt::format("aux[{}]", static_cast<long>(j - n));
  }

  /// Failure path only (may allocate): walks the RK4 stages of the step (t0, h) from x0 and
  /// names the first stage state or rate that is non-finite, a failed feedback, or a failed
  /// tension LCP.
  std::string diagnose(double t0, double h) {
    Lane& L = *lane;
    auto largest = [](const Eigen::VectorXd& x) {
      Eigen::Index j = 0;
      x.cwiseAbs().maxCoeff(&j);
      return fmt::format(" (largest state entry: {} = {:g})",
                         state_signal_name(static_cast<int>(j)), x[j]);
    };
    const double c[4] = {0.0, 0.5, 0.5, 1.0};
    Eigen::VectorXd* k[4] = {&L.k1, &L.k2, &L.k3, &L.k4};
    for (int s = 0; s < 4; ++s) {
      if (s == 0)
        L.x_stage = L.x0;
      else
        L.x_stage = L.x0 + (c[s] * h) * (*k[s - 1]);
      if (const int j = first_non_finite(L.x_stage); j >= 0)
        return fmt::format("{} is non-finite at RK4 stage {}", signal_name(j), s + 1);
      fault = FeedbackFault{};
      derivative(L.x_stage, t0 + c[s] * h, *k[s]);
      if (fault.kind != FeedbackFault::kNone)
        return fmt::format("{} (RK4 stage {})", describe_fault(), s + 1) + largest(stage.x);
      if (!out.lcp_ok)
        return fmt::format("cable tension LCP failed at RK4 stage {}", s + 1) + largest(stage.x);
      if (const int j = first_non_finite(*k[s]); j >= 0)
        return fmt::format("d/dt {} is non-finite at RK4 stage {}", signal_name(j), s + 1) +
               largest(stage.x);
    }
    if (const int j = first_non_finite(L.x_new); j >= 0)
      return fmt::format("{} is non-finite", signal_name(j));
    return "cable tension LCP failed";
  }

  bool cache_matches(const State& s, const PlantInput& in) const {
    return cache_valid && !cache_feedback && s.taut == cache_taut &&
           s.x.cwiseEqual(cache_x).all() && in.thrust.cwiseEqual(cache_input.thrust).all() &&
           in.torque.cwiseEqual(cache_input.torque).all() &&
           in.rotor_speed.cwiseEqual(cache_input.rotor_speed).all() &&
           in.wind.cwiseEqual(cache_input.wind).all();
  }

  bool cache_matches(const State& s, const Eigen::VectorXd& aux, const FeedbackFn* fn) const {
    return cache_valid && cache_feedback == fn && s.t == cache_t && s.taut == cache_taut &&
           s.x.cwiseEqual(cache_x).all() && aux.cwiseEqual(cache_aux).all();
  }

  void store_cache(const State& s, const PlantInput& in) {
    cache_x = s.x;
    cache_taut = s.taut;
    cache_input.thrust = in.thrust;
    cache_input.torque = in.torque;
    cache_input.rotor_speed = in.rotor_speed;
    cache_input.wind = in.wind;
    cache_feedback = nullptr;
    cache_valid = true;
  }

  void store_cache(const State& s, const Eigen::VectorXd& aux, const FeedbackFn* fn) {
    cache_x = s.x;
    cache_taut = s.taut;
    cache_aux = aux;
    cache_t = s.t;
    cache_feedback = fn;
    cache_valid = true;
  }

  /// One step attempt from t0 = state.t: its size h, its end time t_new (exactly t_end for
  /// the last), and whether it was cut back to land on a slack -> taut event.
  struct Step {
    double t0 = 0.0, h = 0.0, t_new = 0.0;
    bool last = false, event = false;
  };
  enum class Attempt { kAccepted, kRejected, kFailed };

  /// The step size h limited to land on t_end (within a relative 1e-9 it is the last step).
  static void limit_to_end(Step& st, double h, double t_end) {
    st.h = h;
    const double remaining = t_end - st.t0;
    if (remaining <= h * (1.0 + 1e-9)) {
      st.h = remaining;
      st.last = true;
    }
  }

  /// RK4 step of size dt from (L.x0, L.k1) into L.x_new, the last one cut to land on t_end;
  /// a slack cable reaching its length inside the step cuts it back to that event (the root
  /// of G over re-taken RK4 steps).
  void rk4_step(Step& st, double t_end) {
    Lane& L = *lane;
    limit_to_end(st, settings.dt, t_end);
    const double t0 = st.t0;
    rk4(t0, st.h, L.x_new);
    if (first_non_finite(L.x_new) < 0 && rigid && any_slack()) {
      const double Gh = event_function(L.x_new);
      if (Gh > 0.0) {  // a slack cable reached its length inside the step
        const double G0 = event_function(L.x0);
        const double s = land(
            [&](double s_) {
              rk4(t0, s_, L.x_try);
              return event_function(L.x_try);
            },
            st.h, G0, Gh);
        if (s < st.h) {
          st.h = s;
          st.last = false;
          rk4(t0, st.h, L.x_new);
        }
        st.event = true;
      }
    }
    st.t_new = st.last ? t_end : t0 + st.h;
  }

  /// dopri5: one controlled attempt from (L.x0, L.k1) into (L.x_new, L.dxdt_new), the step
  /// size limited to land on t_end, then the event search on the accepted step. A rejected
  /// attempt shrinks L.dt_next (kRejected) unless the step size collapsed below min_dt or
  /// the state became non-finite (kFailed, status and error set).
  Attempt dopri5_step(Step& st, double t_end) {
    Lane& L = *lane;
    limit_to_end(st, L.dt_next, t_end);
    const double t0 = st.t0;
    double t_try = t0, h_try = st.h;
    auto sys = [this](const Eigen::VectorXd& x, Eigen::VectorXd& dxdt, double t) {
      derivative(x, t, dxdt);
    };
    const odeint::controlled_step_result res =
        L.controlled.try_step(sys, L.x0, L.k1, t_try, L.x_new, L.dxdt_new, h_try);
    if (res == odeint::fail) {
      ++stats->rejected;
      if (fault.kind != FeedbackFault::kNone) {
        fail(IntegrationStatus::kFeedbackFailed, describe_fault());
        return Attempt::kFailed;
      }
      if (!std::isfinite(h_try) || h_try < settings.min_dt || lcp_failed) {
        if (lcp_failed || first_non_finite(L.x_new) >= 0)
          fail(IntegrationStatus::kNonFiniteState,
               fmt::format("non-finite state at t = {} s (step from t = {} s): {}", t0 + st.h, t0,
                           diagnose(t0, st.h)));
        else
          fail(IntegrationStatus::kStepCollapse,
               fmt::format("dopri5 step size {} s below min_dt at t = {} s", h_try, t0));
        return Attempt::kFailed;
      }
      L.dt_next = h_try;
      return Attempt::kRejected;
    }
    L.dt_next = h_try;  // suggested next step
    st.t_new = st.last ? t_end : t0 + st.h;
    if (first_non_finite(L.x_new) < 0 && rigid && any_slack()) dopri5_land_event(st);
    return Attempt::kAccepted;
  }

  /// Event search on dopri5's continuous extension over the accepted step: samples at
  /// s = h/4, h/2, 3h/4, h, then the root inside the first sub-interval where G turns
  /// positive; the step is cut back to it (L.x_new the dense state there).
  void dopri5_land_event(Step& st) {
    Lane& L = *lane;
    const double t0 = st.t0, h = st.h;
    const Dopri5& stepper = L.controlled.stepper();
    auto dense_G = [&](double s_) {
      stepper.calc_state(t0 + s_, L.x_try, L.x0, L.k1, t0, L.x_new, L.dxdt_new, t0 + h);
      return event_function(L.x_try);
    };
    double s_lo = 0.0, G_lo = event_function(L.x0);
    for (int q = 1; q <= 4; ++q) {
      const double s_hi = q == 4 ? h : 0.25 * q * h;
      const double G_hi = q == 4 ? event_function(L.x_new) : dense_G(s_hi);
      if (!(G_hi > 0.0)) {
        s_lo = s_hi;
        G_lo = G_hi;
        continue;
      }
      const double s =
          s_lo + land([&](double u) { return dense_G(s_lo + u); }, s_hi - s_lo, G_lo, G_hi);
      if (s < h) {
        stepper.calc_state(t0 + s, L.x_try, L.x0, L.k1, t0, L.x_new, L.dxdt_new, t0 + h);
        L.x_new = L.x_try;
        st.h = s;
        st.last = false;
        st.t_new = t0 + s;
      }
      st.event = true;
      return;
    }
  }

  /// The attempt's end L.x_new becomes (state, aux): checked finite, quaternions
  /// re-normalised, impulses and taut flags settled, then the end-of-step evaluation (the
  /// observer's tensions and the next step's first stage; dopri5 reuses its FSAL derivative
  /// when nothing was cut or settled) and the observer. `have_end_eval`: out / L.k1 are
  /// f(state) afterwards.
  bool accept_step(const Step& st, State& state, Eigen::VectorXd* aux,
                   const StepObserver& observer, bool& have_end_eval) {
    Lane& L = *lane;
    if (fault.kind != FeedbackFault::kNone)
      return fail(IntegrationStatus::kFeedbackFailed, describe_fault());
    if (lcp_failed || first_non_finite(L.x_new) >= 0)
      return fail(IntegrationStatus::kNonFiniteState,
                  fmt::format("non-finite state at t = {} s (step from t = {} s): {}", st.t_new,
                              st.t0, diagnose(st.t0, st.h)));
    if (aux) {
      state.x = L.x_new.head(n);
      *aux = L.x_new.tail(na);
    } else {
      state.x = L.x_new;
    }
    normalize_quaternions(state.x);
    state.t = st.t_new;
    ++stats->steps;
    if (st.event) stats->last_event_time = st.t_new;
    const int settled = settle(state);
    if (settled < 0)
      return fail(IntegrationStatus::kLcpFailed,
                  fmt::format("cable impulse LCP failed at t = {} s", st.t_new));
    stage.taut = state.taut;
    if (settings.kind == IntegratorKind::kDopri5 && !st.event && settled == 0) {
      L.k1 = L.dxdt_new;  // FSAL: out is the evaluation at the step's end
      have_end_eval = true;
    } else if (observer || !st.last) {
      pack(state, aux, L.x0);
      derivative(L.x0, state.t, L.k1);
      if (fault.kind != FeedbackFault::kNone)
        return fail(IntegrationStatus::kFeedbackFailed, describe_fault());
      have_end_eval = true;
    } else {
      have_end_eval = false;
    }
    if (observer) observer(state, out);
    return true;
  }

  /// Settles the start state and evaluates the first stage into L.k1, reusing the last
  /// evaluation when it was made at this state and input.
  bool first_stage(State& state, Eigen::VectorXd* aux) {
    Lane& L = *lane;
    if (settle(state) < 0)
      return fail(IntegrationStatus::kLcpFailed,
                  fmt::format("cable impulse LCP failed at t = {} s", state.t));
    stage.taut = state.taut;
    pack(state, aux, L.x0);
    const bool cached = aux ? cache_matches(state, *aux, feedback) : cache_matches(state, *input);
    if (!cached) {
      fault = FeedbackFault{};
      derivative(L.x0, state.t, L.k1);
      if (fault.kind != FeedbackFault::kNone)
        return fail(IntegrationStatus::kFeedbackFailed, describe_fault());
    }
    cache_valid = false;
    return true;
  }

  /// The stepping loop of advance() (aux null, `input` held) and advance_feedback() (aux
  /// stacked below x, `feedback` set): from state.t to exactly t_end on the current lane.
  bool run(State& state, Eigen::VectorXd* aux, double t_end, const StepObserver& observer) {
    if (!first_stage(state, aux)) return false;
    const bool dopri = settings.kind == IntegratorKind::kDopri5;
    bool have_end_eval = true;  // out / L.k1 are f(state)
    long attempts = 0;
    while (state.t < t_end) {
      if (settings.max_steps > 0 && ++attempts > settings.max_steps)
        return fail(IntegrationStatus::kStepBudget,
                    fmt::format("step budget of {} steps exceeded at t = {} s (before t_end = {} s)",
                                settings.max_steps, state.t, t_end));
      lcp_failed = false;
      fault = FeedbackFault{};
      stage.taut = state.taut;
      pack(state, aux, lane->x0);
      Step st;
      st.t0 = state.t;
      if (!dopri) {
        rk4_step(st, t_end);
      } else {
        const Attempt a = dopri5_step(st, t_end);
        if (a == Attempt::kFailed) return false;
        if (a == Attempt::kRejected) continue;
      }
      if (!accept_step(st, state, aux, observer, have_end_eval)) return false;
    }
    if (have_end_eval) {
      if (aux)
        store_cache(state, *aux, feedback);
      else
        store_cache(state, *input);
    }
    return true;
  }
};

Integrator::Integrator(const Model& model, const IntegratorSettings& settings, int aux_size)
    : impl_(new Impl(model, settings, std::max(aux_size, 0), &stats_, &status_, &error_)),
      settings_(settings) {
  error_.reserve(256);
}

Integrator::~Integrator() { delete impl_; }

const char* to_string(IntegrationStatus status) {
  switch (status) {
    case IntegrationStatus::kOk: return "ok";
    case IntegrationStatus::kBadArgument: return "bad argument";
    case IntegrationStatus::kNonFiniteInput: return "non-finite input";
    case IntegrationStatus::kNonFiniteState: return "non-finite state";
    case IntegrationStatus::kLcpFailed: return "LCP failed";
    case IntegrationStatus::kStepCollapse: return "step-size collapse";
    case IntegrationStatus::kStepBudget: return "step budget exceeded";
    case IntegrationStatus::kFeedbackFailed: return "feedback failed";
  }
  return "unknown";
}

const PlantOutput& Integrator::evaluate(const State& state, const PlantInput& input) {
  Impl& m = *impl_;
  m.lane = &m.zoh;
  m.feedback = nullptr;
  m.input = &input;
  m.stage.taut = state.taut;
  m.derivative(state.x, state.t, m.zoh.k1);
  m.store_cache(state, input);
  return m.out;
}

bool Integrator::evaluate(const State& state, const Eigen::VectorXd& aux,
                          const FeedbackFn& feedback) {
  Impl& m = *impl_;
  status_ = IntegrationStatus::kOk;
  if (state.x.size() != m.n || state.num_uavs() != m.N)
    return m.fail(IntegrationStatus::kBadArgument, fmt::format("state is sized for {} quadrotors, the model has {}",
                              state.num_uavs(), m.N));
  if (aux.size() != m.na)
    return m.fail(IntegrationStatus::kBadArgument, fmt::format("aux has size {}, the integrator was built for {}", aux.size(),
                              m.na));
  // Already evaluated there (the end of the last advance_feedback()): out, fb_input and the
  // feedback's own side effects are those of that evaluation.
  if (m.cache_matches(state, aux, &feedback)) return true;
  m.lane = &m.fbl;
  m.feedback = &feedback;
  m.input = nullptr;
  m.stage.taut = state.taut;
  m.fault = FeedbackFault{};
  m.pack(state, &aux, m.fbl.x0);
  m.derivative(m.fbl.x0, state.t, m.fbl.k1);
  m.feedback = nullptr;
  if (m.fault.kind != FeedbackFault::kNone) return m.fail(IntegrationStatus::kFeedbackFailed, m.describe_fault());
  m.store_cache(state, aux, &feedback);
  return true;
}

const PlantOutput& Integrator::output() const { return impl_->out; }
const PlantInput& Integrator::feedback_input() const { return impl_->fb_input; }
int Integrator::aux_size() const { return impl_->na; }

void Integrator::set_limits(const Model& model) {
  Impl& m = *impl_;
  for (int i = 0; i < m.N; ++i) {
    m.model.quadrotors[i].cable_length = model.quadrotors[i].cable_length;
    m.model.quadrotors[i].max_thrust = model.quadrotors[i].max_thrust;
  }
  m.cache_valid = false;
}

void Integrator::forget_evaluation() { impl_->cache_valid = false; }

bool Integrator::advance(State& state, const PlantInput& input, double t_end,
                         const StepObserver& observer) {
  Impl& m = *impl_;
  status_ = IntegrationStatus::kOk;
  const int N = m.N;
  auto fail = [&](IntegrationStatus kind, std::string message) {
    return m.fail(kind, std::move(message));
  };
  if (state.x.size() != kBodyStateSize * (N + 1) || state.num_uavs() != N)
    return fail(IntegrationStatus::kBadArgument, fmt::format("state is sized for {} quadrotors, the model has {}",
                            state.num_uavs(), N));
  if (input.thrust.size() != N || input.torque.cols() != N || input.rotor_speed.cols() != N)
    return fail(IntegrationStatus::kBadArgument, fmt::format("input is not sized for {} quadrotors", N));
  if (!(t_end >= state.t))
    return fail(IntegrationStatus::kBadArgument, fmt::format("t_end = {} s is before the state time {} s", t_end, state.t));
  // Non-finite inputs are reported by name, before they reach the state.
  const bool rotor = m.model.rotor_level();
  for (int i = 0; i < N; ++i) {
    if (!rotor && !std::isfinite(input.thrust[i]))
      return fail(IntegrationStatus::kNonFiniteInput, fmt::format("non-finite input at t = {} s: thrust F_{}", state.t, i + 1));
    for (int a = 0; a < 3; ++a)
      if (!rotor && !std::isfinite(input.torque(a, i)))
        return fail(IntegrationStatus::kNonFiniteInput, fmt::format("non-finite input at t = {} s: torque tau_{}[{}]", state.t,
                                i + 1, a));
    for (int a = 0; a < 4; ++a)
      if (rotor && !std::isfinite(input.rotor_speed(a, i)))
        return fail(IntegrationStatus::kNonFiniteInput, fmt::format("non-finite input at t = {} s: rotor speed {} of quadrotor {}",
                                state.t, a + 1, i + 1));
  }
  if (const int j = first_non_finite(state.x); j >= 0)
    return fail(IntegrationStatus::kNonFiniteState, fmt::format("non-finite state at t = {} s: {}", state.t, state_signal_name(j)));

  m.lane = &m.zoh;
  m.feedback = nullptr;
  m.input = &input;
  return m.run(state, nullptr, t_end, observer);
}

bool Integrator::advance_feedback(State& state, Eigen::VectorXd& aux, const FeedbackFn& feedback,
                                  double t_end, const StepObserver& observer) {
  Impl& m = *impl_;
  status_ = IntegrationStatus::kOk;
  const int N = m.N;
  if (state.x.size() != m.n || state.num_uavs() != N)
    return m.fail(IntegrationStatus::kBadArgument, fmt::format("state is sized for {} quadrotors, the model has {}",
                              state.num_uavs(), N));
  if (aux.size() != m.na)
    return m.fail(IntegrationStatus::kBadArgument, fmt::format("aux has size {}, the integrator was built for {}", aux.size(),
                              m.na));
  if (!feedback) return m.fail(IntegrationStatus::kBadArgument, "advance_feedback: empty feedback function");
  if (!(t_end >= state.t))
    return m.fail(IntegrationStatus::kBadArgument, fmt::format("t_end = {} s is before the state time {} s", t_end, state.t));
  if (const int j = first_non_finite(state.x); j >= 0)
    return m.fail(IntegrationStatus::kNonFiniteState,
        fmt::format("non-finite state at t = {} s: {}", state.t, state_signal_name(j)));
  if (const int j = first_non_finite(aux); j >= 0)
    return m.fail(IntegrationStatus::kNonFiniteInput, fmt::format("non-finite aux at t = {} s: aux[{}]", state.t, j));

  m.lane = &m.fbl;
  m.feedback = &feedback;
  m.input = nullptr;
  const bool ok = m.run(state, &aux, t_end, observer);
  m.feedback = nullptr;
  return ok;
}

}  // namespace cotrans
