#pragma once
// Sensing: what the controller is given instead of the true state (docs/paper-notes.md,
// "Sensing, actuators, mismatch and failures"). The paper's controller measures every state
// perfectly and instantly; this component puts between the plant and the controller
//
//   true state x(t)  --delay d-->  x(t_s - d)  --noise, bias, bias walk-->  held until the
//                                                                           next sample
//
//  - delay d >= 0 (any time, not only a multiple of the control period): the true history is
//    kept in a ring buffer of the states at the control instants, sized once from d and the
//    rates, and read between two instants by interpolation (positions: cubic Hermite with the
//    velocities; velocities and angular rates: linear; attitudes: quaternion slerp). Before
//    t = 0 the history is the initial state.
//  - sample-and-hold at `rate` (lower than the control rate, 0 = every control instant): a
//    new sample is taken at the first control instant at or after each t_s = j / rate, and
//    the controller sees it until the next one.
//  - per quantity (position, velocity, attitude as ZYX Euler angles, angular rate; payload
//    and vehicles separately; and the cable directions): white noise of standard deviation
//    sigma per axis, a constant bias, and a bias random walk whose increments over a sample
//    period dt have standard deviation bias_walk * sqrt(dt). Cable directions get the noise
//    and are re-normalised.
//
// Noise comes from the scenario's disturbance seed through cotrans/random.h: body k
// (0 payload, i vehicle i) draws its white noise from stream (seed, kSensing, k) and its bias
// walk from (seed, kSensingBias, k), always 15 normals per sample in a fixed order (position,
// velocity, attitude, angular rate, cable direction; x, y, z), whichever are switched on. A run
// is reproducible bit for bit, switching one quantity's noise on leaves the others' draws
// unchanged, and no other component's streams move.
//
//   const SensingSpec spec (the scenario)  +  SensingData (sized once)
//   measure(spec, data, model, true_state) => const Measurement&   (no allocation)
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "cotrans/control/controller.h"
#include "cotrans/model.h"
#include "cotrans/random.h"
#include "cotrans/state.h"

namespace cotrans {

/// Errors of one measured quantity, the same on each of its three axes (bias per axis).
struct QuantityNoise {
  double sigma = 0.0;             ///< white noise standard deviation [unit]
  Vec3 bias = Vec3::Zero();       ///< constant bias [unit]
  double bias_walk = 0.0;         ///< bias random walk intensity [unit / sqrt(s)]
  bool active() const { return sigma != 0.0 || !bias.isZero() || bias_walk != 0.0; }
};

/// The four measured quantities of one body.
struct BodyNoise {
  QuantityNoise position;      ///< [m]
  QuantityNoise velocity;      ///< world frame [m/s]
  QuantityNoise attitude;      ///< ZYX Euler angles [rad]
  QuantityNoise angular_rate;  ///< body frame [rad/s]
  bool active() const {
    return position.active() || velocity.active() || attitude.active() || angular_rate.active();
  }
};

struct SensingSpec {
  BodyNoise payload;                ///< errors of the payload's measurement
  BodyNoise vehicles;               ///< errors of every vehicle's measurement (each its own draws)
  QuantityNoise cable_direction;    ///< errors of the measured n_i before re-normalisation [1]
  double delay = 0.0;               ///< measurement delay d >= 0 [s]
  double rate = 0.0;                ///< sample-and-hold rate [Hz]; 0 = every control instant
  /// False: the controller is given the true state (measure(model, state, out)), as today.
  bool enabled() const {
    return payload.active() || vehicles.active() || cable_direction.active() || delay != 0.0 ||
           rate != 0.0;
  }
};

/// The mutable part: the true history, the bias states, the held sample. Sized once.
struct SensingData {
  /// control_rate: the rate at which measure() is called (its instants fill the history).
  SensingData(const SensingSpec& spec, const Model& model, double control_rate,
              std::uint64_t seed);

  std::uint64_t seed = 0;
  double control_period = 0.0;
  // True history: column c holds the state at time hist_t[c] (ring, newest at head).
  Eigen::MatrixXd hist_x;
  Eigen::VectorXd hist_t;
  int head = -1, count = 0;
  State interp;                    ///< the delayed true state handed to measure(model, ...)
  Eigen::Matrix3Xd bias_walk;      ///< walk state, column 5 k + q: body k, quantity q
  long sample_index = -1;          ///< index j of the held sample (hold: t_s = j / rate)
  std::vector<RandomStream> white, walk;  ///< per body (N + 1)
  Eigen::Matrix<double, 3, 5> w_draw, b_draw;  ///< one sample's draws of one body
  Measurement held;                ///< the measurement the controller is given
};

/// The measurement the controller is given at true_state.t, which must be the next control
/// instant (times strictly increasing, one call per instant). Records true_state in the
/// history; takes a new sample when the hold period has elapsed (always when rate = 0).
/// No heap allocation.
const Measurement& measure(const SensingSpec& spec, SensingData& data, const Model& model,
                           const State& true_state);

/// The true state at time t (within the history) by the interpolation described above,
/// into out (sized for the model). Exposed for tests.
void delayed_state(const SensingData& data, double t, State& out);

}  // namespace cotrans
