// Actuators: computation delay, first-order thrust and torque lag, thrust rate limit
// (include/cotrans/actuators.h).
#include "cotrans/actuators.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cotrans {

namespace {

double at(const std::vector<double>& v, int i, double otherwise) {
  if (v.empty()) return otherwise;
  return v[v.size() == 1 ? 0 : static_cast<std::size_t>(i)];
}

// Offsets of the aux blocks [F (N), tau (3 N), F_c (N), tau_c (3 N)].
int off_F(int) { return 0; }
int off_tau(int N) { return N; }
int off_Fc(int N) { return 4 * N; }
int off_tauc(int N) { return 5 * N; }

// Puts queue column `c` in force: as the lag's target (lagged) or as the held input.
void put_in_force(ActuatorData& d, int c) {
  const int N = d.N;
  const auto u = d.queue_u.col(c);
  if (d.spec.lagged()) {
    d.aux.segment(off_Fc(N), N) = u.head(N);
    d.aux.segment(off_tauc(N), 3 * N) = u.segment(N, 3 * N);
    if (!d.started) {  // the lag starts at rest on the first command
      d.aux.segment(off_F(N), N) = u.head(N);
      d.aux.segment(off_tau(N), 3 * N) = u.segment(N, 3 * N);
    }
  } else {
    d.input.thrust = u.head(N);
    for (int i = 0; i < N; ++i) d.input.torque.col(i) = u.segment(N + 3 * i, 3);
  }
  d.started = true;
}

// Puts every command that has arrived by t in force, the latest last.
void arrive_until(ActuatorData& d, double t) {
  const int cap = static_cast<int>(d.queue_t.size());
  while (d.size > 0 && d.queue_t[d.front] <= t + d.tol) {
    put_in_force(d, d.front);
    d.front = (d.front + 1) % cap;
    --d.size;
  }
}

// (t, x, aux) => (input, aux'): the lag of eq. F' = sat_r((F_c - F) / tau_F), per vehicle,
// and the held wind (hold_wind()).
FeedbackFn make_feedback(const ActuatorSpec& spec, int N, const Eigen::Matrix3Xd& wind) {
  return [&spec, N, &wind](double, const State&, const Eigen::VectorXd& aux, PlantInput& in,
                           Eigen::VectorXd& aux_dot) {
    aux_dot.setZero();
    in.wind = wind;
    for (int i = 0; i < N; ++i) {
      const double tF = at(spec.thrust_time_constant, i, 0.0);
      const double r = at(spec.thrust_rate_limit, i, std::numeric_limits<double>::infinity());
      const double F = aux[off_F(N) + i], Fc = aux[off_Fc(N) + i];
      if (tF > 0.0) {
        in.thrust[i] = F;
        aux_dot[off_F(N) + i] = std::clamp((Fc - F) / tF, -r, r);
      } else {
        in.thrust[i] = Fc;
      }
      const double tT = at(spec.torque_time_constant, i, 0.0);
      for (int a = 0; a < 3; ++a) {
        const int k = 3 * i + a;
        const double tau = aux[off_tau(N) + k], tauc = aux[off_tauc(N) + k];
        if (tT > 0.0) {
          in.torque(a, i) = tau;
          aux_dot[off_tau(N) + k] = (tauc - tau) / tT;
        } else {
          in.torque(a, i) = tauc;
        }
      }
    }
    return true;
  };
}

}  // namespace

bool ActuatorSpec::lagged() const {
  auto any_positive = [](const std::vector<double>& v) {
    return std::any_of(v.begin(), v.end(), [](double x) { return x > 0.0; });
  };
  return any_positive(thrust_time_constant) || any_positive(torque_time_constant) ||
         !thrust_rate_limit.empty();
}

ActuatorData::ActuatorData(const ActuatorSpec& spec_, int num_uavs, double control_rate)
    : spec(spec_), N(num_uavs), input(num_uavs) {
  const double Tc = 1.0 / control_rate;
  tol = 1e-9 * Tc;
  const int cap = static_cast<int>(std::ceil(spec.computation_delay / Tc)) + 2;
  queue_t = Eigen::VectorXd::Zero(cap);
  queue_u = Eigen::MatrixXd::Zero(4 * N, cap);
  aux = Eigen::VectorXd::Zero(spec.lagged() ? actuator_aux_size(N) : 0);
  if (spec.lagged()) feedback = make_feedback(spec, N, input.wind);
}

void command(ActuatorData& d, double t, const Eigen::VectorXd& F, const Eigen::Matrix3Xd& tau) {
  const int cap = static_cast<int>(d.queue_t.size());
  const int c = (d.front + d.size) % cap;
  d.queue_t[c] = t + d.spec.computation_delay;
  d.queue_u.col(c).head(d.N) = F;
  for (int i = 0; i < d.N; ++i) d.queue_u.col(c).segment(d.N + 3 * i, 3) = tau.col(i);
  if (d.size == cap) {  // cannot happen with the capacity above; keep the newest
    d.front = (d.front + 1) % cap;
    --d.size;
  }
  ++d.size;
  if (!d.started) put_in_force(d, c);  // before the first arrival: the first command
  arrive_until(d, t);
}

void hold_wind(ActuatorData& d, Integrator& integrator, const Eigen::Matrix3Xd& wind) {
  d.input.wind = wind;
  // The lag's feedback reads the wind from here, not from its arguments.
  if (d.spec.lagged()) integrator.forget_evaluation();
}

bool advance(ActuatorData& d, Integrator& integrator, State& state, double t_end,
             const StepObserver& observer) {
  auto piece = [&](double t1) {
    return d.spec.lagged() ? integrator.advance_feedback(state, d.aux, d.feedback, t1, observer)
                           : integrator.advance(state, d.input, t1, observer);
  };
  // Integrate up to each arrival inside the period, put it in force, go on.
  while (d.size > 0 && d.queue_t[d.front] < t_end - d.tol) {
    const double t1 = d.queue_t[d.front];
    if (t1 > state.t && !piece(t1)) return false;
    arrive_until(d, t1);
  }
  if (!piece(t_end)) return false;
  arrive_until(d, t_end);
  return true;
}

const PlantOutput* evaluate(ActuatorData& d, Integrator& integrator, const State& state) {
  if (!d.spec.lagged()) return &integrator.evaluate(state, d.input);
  if (!integrator.evaluate(state, d.aux, d.feedback)) return nullptr;
  return &integrator.output();
}

}  // namespace cotrans
