#pragma once
// The bridge from cotrans' simulator to its controller: what the team knows of a simulated
// Model, and what it measures of a simulated State. A controller on a robot or in another
// simulator fills ControllerModel and Measurement itself (controller.h) and needs none of
// this.
#include "cotrans/control/controller.h"
#include "cotrans/model.h"
#include "cotrans/state.h"

namespace cotrans {

/// What the team knows of `model` (Assumption 3): masses, geometry, thrust limits, rotor
/// constants; never the true inertias J_L, J_i.
ControllerModel known_parameters(const Model& model);

/// Measurement from the plant state (Euler angles from the quaternions; n_i from the
/// attachment points). No allocation.
void measure(const Model& model, const State& state, Measurement& out);

}  // namespace cotrans
