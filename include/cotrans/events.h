#pragma once
// Failures during a flight (docs/paper-notes.md, "Sensing, actuators, mismatch and
// failures"): at a given time a cable breaks or a vehicle loses part of its thrust.
//
// An event acts on the PLANT only, at the first control instant at or after its time: the
// team has no fault detection, so the controller goes on with what it was given. A broken
// cable is slack for good (its length is made infinite: it can never come taut again); the
// vehicle flies free under its own loop and the constraints it belonged to, (12) for it and
// (13) for its pairs, are no longer judged. A thrust loss scales the vehicle's thrust limit
// F_Mi by (1 - fraction); the controller still believes the old limit.
//
// The team law is not reconfigured (docs/paper-notes.md, "Sensing, actuators, mismatch and
// failures"): after a break the freed vehicle's slot in it is fed that vehicle's own
// reference (its barrier terms inert) and its commands are discarded; the vehicle flies a
// position hold of its own (free_flight_hold) where its cable broke.
#include <vector>

#include "cotrans/model.h"
#include "cotrans/state.h"

namespace cotrans {

struct Event {
  enum class Kind { kCableBreak, kThrustLoss };
  Kind kind = Kind::kCableBreak;
  double time = 0.0;      ///< [s]
  int uav = 0;            ///< vehicle index, 0-based (the file's `uav` is 1-based)
  double fraction = 0.0;  ///< thrust loss: share of F_Mi lost, in (0, 1]
};

const char* event_kind_name(Event::Kind kind);  ///< "cable_break" | "thrust_loss"

/// An event as it happened: the event and the control instant it acted at.
struct EventRecord {
  Event event;
  double applied_time = 0.0;  ///< [s]
};

/// Applies the event to the plant model (and the cable's taut flag in state).
void apply_event(const Event& event, Model& plant, State& state);

/// The freed vehicle's own flight after its cable broke: a position hold at p_hold and yaw
/// psi_hold, the vehicle's autopilot failsafe rather than the team law (which has no slot
/// for a vehicle without a cable). PD on the position (natural frequency 2 rad/s, damping 1,
/// commanded acceleration capped at 0.5 g), thrust from the told mass m along the body axis,
/// roll and pitch from the thrust direction, PD on the attitude (2 N m/rad, 0.5 N m s/rad).
/// Frames as everywhere: world z down, thrust -F R e_z, ZYX Euler angles Theta, body rates w.
struct HoldCommand {
  double F = 0.0;          ///< thrust [N]
  Vec3 tau = Vec3::Zero(); ///< body torque [N m]
};
HoldCommand free_flight_hold(double m, double g, const Vec3& p_hold, double psi_hold,
                             const Vec3& p, const Vec3& v, const Vec3& Theta, const Vec3& w);

}  // namespace cotrans
