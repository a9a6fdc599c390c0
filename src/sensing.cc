// Sensing: delay by interpolation of the true history, sample-and-hold, noise and biases
// (include/cotrans/sensing.h).
#include "cotrans/sensing.h"

#include <algorithm>
#include <cmath>

#include "cotrans/control/simulator_bridge.h"


namespace cotrans {

namespace {

int history_capacity(const SensingSpec& spec, double control_period) {
  // A sample at t_s (taken at the first instant t >= t_s, so t - t_s < Tc) reads the history
  // at t_s - d: back to t - Tc - d, plus the two instants bracketing it.
  return static_cast<int>(std::ceil(spec.delay / control_period)) + 3;
}

/// Column of the history entry `back` instants before the newest (0 = newest).
int column(const SensingData& d, int back) {
  const int cap = static_cast<int>(d.hist_t.size());
  return ((d.head - back) % cap + cap) % cap;
}

// One body's block of the state at s in [0, 1] between the states xa at ta and xb at tb:
// positions by cubic Hermite with the velocities, velocities and rates linearly, attitude
// by slerp.
void interpolate_body(const double* xa, const double* xb, double h, double s, double* out) {
  const double s2 = s * s, s3 = s2 * s;
  const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2,
               h11 = s3 - s2;
  for (int a = 0; a < 3; ++a) {
    out[a] = h00 * xa[a] + h10 * h * xa[3 + a] + h01 * xb[a] + h11 * h * xb[3 + a];
    out[3 + a] = (1 - s) * xa[3 + a] + s * xb[3 + a];
    out[10 + a] = (1 - s) * xa[10 + a] + s * xb[10 + a];
  }
  const Quat qa(xa[6], xa[7], xa[8], xa[9]), qb(xb[6], xb[7], xb[8], xb[9]);
  const Quat q = qa.normalized().slerp(s, qb.normalized());
  out[6] = q.w();
  out[7] = q.x();
  out[8] = q.y();
  out[9] = q.z();
}

constexpr int kDrawn = 5;  // quantities drawn per body: position, velocity, attitude, rate, cable

// Adds noise, bias and the bias walk of quantity q (0..4) of the body whose draws are in
// d.w_draw / d.b_draw to v.
void perturb(const QuantityNoise& n, SensingData& d, int body, int q, double dt, Vec3& v) {
  if (!n.active()) return;
  const int slot = kDrawn * body + q;
  if (n.bias_walk != 0.0)
    d.bias_walk.col(slot) += (n.bias_walk * std::sqrt(dt)) * d.b_draw.col(q);
  v += n.sigma * d.w_draw.col(q) + n.bias + d.bias_walk.col(slot);
}

// Draws one sample's 15 + 15 normals of body k (fixed count and order, see the header).
void draw(SensingData& d, int k) {
  for (int q = 0; q < kDrawn; ++q)
    for (int a = 0; a < 3; ++a) d.w_draw(a, q) = d.white[k].normal();
  for (int q = 0; q < kDrawn; ++q)
    for (int a = 0; a < 3; ++a) d.b_draw(a, q) = d.walk[k].normal();
}

void perturb_measurement(const SensingSpec& spec, SensingData& d, double dt, Measurement& m) {
  const int N = static_cast<int>(m.p_i.cols());
  const bool noisy = spec.payload.active() || spec.vehicles.active() || spec.cable_direction.active();
  if (!noisy) return;
  draw(d, 0);
  perturb(spec.payload.position, d, 0, 0, dt, m.p_L);
  perturb(spec.payload.velocity, d, 0, 1, dt, m.v_L);
  perturb(spec.payload.attitude, d, 0, 2, dt, m.Theta_L);
  perturb(spec.payload.angular_rate, d, 0, 3, dt, m.w_L);
  for (int i = 0; i < N; ++i) {
    draw(d, i + 1);
    Vec3 p = m.p_i.col(i), v = m.v_i.col(i), th = m.Theta_i.col(i), w = m.w_i.col(i);
    perturb(spec.vehicles.position, d, i + 1, 0, dt, p);
    perturb(spec.vehicles.velocity, d, i + 1, 1, dt, v);
    perturb(spec.vehicles.attitude, d, i + 1, 2, dt, th);
    perturb(spec.vehicles.angular_rate, d, i + 1, 3, dt, w);
    m.p_i.col(i) = p;
    m.v_i.col(i) = v;
    m.Theta_i.col(i) = th;
    m.w_i.col(i) = w;
    if (spec.cable_direction.active()) {
      Vec3 n = m.n_i.col(i);
      perturb(spec.cable_direction, d, i + 1, 4, dt, n);
      const double len = n.norm();
      if (len > 0.0) m.n_i.col(i) = n / len;
    }
  }
}

}  // namespace

SensingData::SensingData(const SensingSpec& spec, const Model& model, double control_rate,
                         std::uint64_t seed_)
    : seed(seed_),
      control_period(1.0 / control_rate),
      interp(model.num_uavs()),
      held(model.num_uavs()) {
  const int N = model.num_uavs();
  const int cap = history_capacity(spec, control_period);
  hist_x = Eigen::MatrixXd::Zero(kBodyStateSize * (N + 1), cap);
  hist_t = Eigen::VectorXd::Zero(cap);
  interp.x = Eigen::VectorXd::Zero(kBodyStateSize * (N + 1));
  bias_walk = Eigen::Matrix3Xd::Zero(3, kDrawn * (N + 1));
  white.reserve(static_cast<std::size_t>(N + 1));
  walk.reserve(static_cast<std::size_t>(N + 1));
  for (int k = 0; k <= N; ++k) {
    white.emplace_back(seed, StreamId::kSensing, static_cast<std::uint64_t>(k));
    walk.emplace_back(seed, StreamId::kSensingBias, static_cast<std::uint64_t>(k));
  }
}

void delayed_state(const SensingData& d, double t, State& out) {
  // The newest entry at or before t; t before the whole history: the oldest entry (before
  // the start the history is the initial state); t at or after the newest: the newest.
  // (Times within 1e-9 of a period of an instant are that instant: t - d for a delay that
  // is a multiple of the period reads the stored state, not an interpolation next to it.)
  const double tol = 1e-9 * d.control_period;
  int back = 0;
  while (back < d.count && d.hist_t[column(d, back)] > t + tol) ++back;
  out.t = t;
  if (back == d.count) {
    out.x = d.hist_x.col(column(d, d.count - 1));
    return;
  }
  const int ca = column(d, back);
  if (back == 0 || d.hist_t[ca] >= t - tol) {
    out.x = d.hist_x.col(ca);
    return;
  }
  const int cn = column(d, back - 1);  // t_a < t < t_n
  const double ta = d.hist_t[ca], h = d.hist_t[cn] - ta;
  const double s = (t - ta) / h;
  const int bodies = static_cast<int>(out.x.size()) / kBodyStateSize;
  for (int k = 0; k < bodies; ++k)
    interpolate_body(d.hist_x.col(ca).data() + kBodyStateSize * k,
                     d.hist_x.col(cn).data() + kBodyStateSize * k, h, s,
                     out.x.data() + kBodyStateSize * k);
}

const Measurement& measure(const SensingSpec& spec, SensingData& d, const Model& model,
                           const State& true_state) {
  const double t = true_state.t;
  // Record the true state.
  const int cap = static_cast<int>(d.hist_t.size());
  d.head = (d.head + 1) % cap;
  d.hist_x.col(d.head) = true_state.x;
  d.hist_t[d.head] = t;
  d.count = std::min(d.count + 1, cap);
  // Sample-and-hold: a new sample at the first instant at or after t_s = j / rate.
  double t_s = t, dt = d.control_period;
  if (spec.rate > 0.0) {
    const long j = static_cast<long>(std::floor(t * spec.rate + 1e-9));
    if (j == d.sample_index) return d.held;
    d.sample_index = j;
    t_s = static_cast<double>(j) / spec.rate;
    dt = 1.0 / spec.rate;
  }
  // The true state at t_s - d, measured as the team would, then the sensor errors.
  delayed_state(d, t_s - spec.delay, d.interp);
  d.interp.taut = true_state.taut;
  measure(model, d.interp, d.held);
  perturb_measurement(spec, d, dt, d.held);
  d.held.t = t;
  return d.held;
}

}  // namespace cotrans
