#pragma once
// The critically damped second-order filter of the corrected design's feedforward (C11) and
// of the formation's lean (C14), docs/paper-notes.md: y'' = w^2 (u - y) - 2 w y', state
// (y, y') integrated with the estimates. One law for the controller and for the load that
// formation_load() hands the reference, so the two cannot drift apart.
#include "cotrans/rotation.h"

namespace cotrans {

/// y'' of the filter at bandwidth w [rad/s] for input u and state (y, y_dot).
inline Vec3 critically_damped_accel(const Vec3& u, const Vec3& y, const Vec3& y_dot, double w) {
  return w * w * (u - y) - 2.0 * w * y_dot;
}

}  // namespace cotrans
