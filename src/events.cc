// Failures during a flight (include/cotrans/events.h).
#include "cotrans/events.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "cotrans/rotation.h"

namespace cotrans {

const char* event_kind_name(Event::Kind kind) {
  switch (kind) {
    case Event::Kind::kCableBreak: return "cable_break";
    case Event::Kind::kThrustLoss: return "thrust_loss";
  }
  return "?";
}

void apply_event(const Event& e, Model& plant, State& state) {
  QuadrotorModel& q = plant.quadrotors[static_cast<std::size_t>(e.uav)];
  switch (e.kind) {
    case Event::Kind::kCableBreak:
      // Never at full length again: no tension, no slack -> taut event, no impulse.
      q.cable_length = std::numeric_limits<double>::infinity();
      state.taut[static_cast<std::size_t>(e.uav)] = 0;
      break;
    case Event::Kind::kThrustLoss:
      q.max_thrust *= 1.0 - e.fraction;
      break;
  }
}

HoldCommand free_flight_hold(double m, double g, const Vec3& p_hold, double psi_hold,
                             const Vec3& p, const Vec3& v, const Vec3& Theta, const Vec3& w) {
  constexpr double kWn = 2.0, kZeta = 1.0, kAccelCap = 0.5, kR = 2.0, kW = 0.5;
  // Position PD: the acceleration wanted, capped.
  Vec3 a = -kWn * kWn * (p - p_hold) - 2.0 * kZeta * kWn * v;
  const double cap = kAccelCap * g;
  if (a.norm() > cap) a *= cap / a.norm();
  // -F R e_z = m a - m g e_z: the thrust axis R e_z along f = m (g e_z - a).
  const Vec3 f = m * (g * Vec3::UnitZ() - a);
  const double psi = Theta.z();
  const Vec3 fb(std::cos(psi) * f.x() + std::sin(psi) * f.y(),
                -std::sin(psi) * f.x() + std::cos(psi) * f.y(), f.z());  // R_z(psi)^T f
  const Vec3 u = fb / fb.norm();  // = (c_phi s_theta, -s_phi, c_phi c_theta)
  const double phi_d = std::asin(std::clamp(-u.y(), -1.0, 1.0));
  const double theta_d = std::atan2(u.x(), u.z());
  HoldCommand c;
  const Mat3 R = rotation_zyx(Theta);
  c.F = std::max(0.0, f.dot(R * Vec3::UnitZ()));
  const Vec3 e(Theta.x() - phi_d, Theta.y() - theta_d, wrap_angle(Theta.z() - psi_hold));
  c.tau = -kR * e - kW * w;
  return c;
}

}  // namespace cotrans
