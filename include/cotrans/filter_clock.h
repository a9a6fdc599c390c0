#pragma once
// The clock of the formation's low-pass filter (ReferenceFilter, reference.h): the filter
// state a ReferenceGenerator::sample() needs when formation.filter_bandwidth > 0, kept and
// advanced by the caller's loop, as simulate() does it. Without a filter it is inert
// (state_at() returns nullptr, which sample() then ignores). Header-only.
//
//   FilterClock clock(generator);
//   clock.start(0.0, &fault);
//   for (k = 0, 1, ...) {
//     generator.sample(t_k, ref, &fault, clock.state_at(t_k));   // ... control at t_k ...
//     clock.advance(t_k+1, &fault);
//   }
#include <array>
#include <limits>

#include <Eigen/Core>

#include "cotrans/reference.h"

namespace cotrans {

/// The state of the formation's low-pass filter (reference.h), advanced by RK4 once per
/// control period; between control instants (monitor calls inside a period) it is brought to
/// the requested time by one RK4 step from the last instant. Inert without a filter.
///
/// Each state the clock hands out has a key (the id of the held state it was stepped from,
/// the time): the state at t_k+1 that the monitor asks for at the end of a period and the
/// held state after advance(t_k+1) are the same RK4 step from the same state, so they share
/// a key, and advance() reuses that step instead of computing it again (bit-identical).
class FilterClock {
 public:
  /// Identifies a filter state: equal keys, bit-identical states.
  struct Key {
    long parent = -1;  ///< id of the held state it was stepped from (negative: a start)
    double t = std::numeric_limits<double>::quiet_NaN();
    bool operator==(const Key& o) const { return parent == o.parent && t == o.t; }
  };

  explicit FilterClock(const ReferenceGenerator& gen)
      : f_(gen.filter()), n_(f_ ? f_->state_size() : 0), x_(n_), tmp_(n_), k1_(n_), k2_(n_),
        k3_(n_), k4_(n_), y_(n_) {}
  bool start(double t0, ReferenceFault* fault) {
    t_ = t0;
    id_ = ++ids_;
    x_key_ = Key{-id_, t0};
    y_ok_ = false;
    if (!f_) return true;
    return f_->initial_state(t0, x_.data(), fault) != ReferenceFilter::Start::kFailed;
  }
  /// Advances the held state to t (one RK4 step, or the step state_at(t) already took).
  bool advance(double t, ReferenceFault* fault) {
    const Key k{id_, t};
    if (f_) {
      if (y_ok_ && y_key_ == k) {
        x_.swap(y_);  // the same step from the same state: reuse it
      } else if (!rk4(t_, x_, t - t_, x_, fault)) {
        return false;
      }
    }
    y_ok_ = false;
    t_ = t;
    x_key_ = k;
    id_ = ++ids_;
    return true;
  }
  /// Filter state at t >= the last advance time, or nullptr without a filter.
  const double* state_at(double t) {
    if (!f_) return nullptr;
    if (t == t_) return x_.data();
    const Key k{id_, t};
    if (!(y_ok_ && y_key_ == k)) {
      y_ok_ = rk4(t_, x_, t - t_, y_, nullptr);
      y_key_ = k;
    }
    return y_.data();
  }
  /// The key of state_at(t).
  Key key_at(double t) const { return t == t_ ? x_key_ : Key{id_, t}; }

 private:
  // One RK4 step. The input p_dL is evaluated at t + h/2 once for both mid-point stages, and
  // kept at t + h, where the next step's first stage wants it (ReferenceFilter::input and
  // derivative_from_input give derivative()'s numbers bit for bit).
  bool rk4(double t, const Eigen::VectorXd& x, double h, Eigen::VectorXd& out,
           ReferenceFault* fault) {
    std::array<double, 3> u0{}, um{}, u1{};
    bool ok = true;
    if (u_ok_ && u_t_ == t) {
      u0 = u_;
    } else {
      ok = f_->input(t, u0.data(), fault);
    }
    ok = ok && f_->input(t + 0.5 * h, um.data(), fault);
    ok = ok && f_->input(t + h, u1.data(), fault);
    if (!ok) return false;
    u_ = u1;
    u_t_ = t + h;
    u_ok_ = true;
    f_->derivative_from_input(u0.data(), x.data(), k1_.data());
    tmp_ = x + 0.5 * h * k1_;
    f_->derivative_from_input(um.data(), tmp_.data(), k2_.data());
    tmp_ = x + 0.5 * h * k2_;
    f_->derivative_from_input(um.data(), tmp_.data(), k3_.data());
    tmp_ = x + h * k3_;
    f_->derivative_from_input(u1.data(), tmp_.data(), k4_.data());
    out = x + (h / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
    return true;
  }
  const ReferenceFilter* f_;
  int n_;
  double t_ = 0.0;
  long ids_ = 0;  ///< last id handed out
  long id_ = 0;   ///< id of the held state x_
  Key x_key_;     ///< key of x_
  Key y_key_;     ///< key of y_ (valid when y_ok_)
  bool y_ok_ = false;
  Eigen::VectorXd x_, tmp_, k1_, k2_, k3_, k4_, y_;
  std::array<double, 3> u_{};  ///< p_dL at u_t_ (valid when u_ok_)
  double u_t_ = 0.0;
  bool u_ok_ = false;
};

}  // namespace cotrans
