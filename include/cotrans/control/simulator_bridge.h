#pragma once
// The bridge from cotrans' simulator to its controller: what the team knows of a simulated
// Model, and what it measures of a simulated State. A controller on a robot or in another
// simulator fills ControllerModel and Measurement itself (controller.h) and needs none of
// this.
#include <optional>
#include <vector>

#include "cotrans/control/controller.h"
#include "cotrans/model.h"
#include "cotrans/state.h"

namespace cotrans {

/// What the team knows of `model` (Assumption 3): masses, geometry, thrust limits, rotor
/// constants; never the true inertias J_L, J_i.
ControllerModel known_parameters(const Model& model);

/// What the team is TOLD about the plant where that differs from the plant (model mismatch,
/// docs/scenario.md, "controller.known"). Every field left unset is the plant's own value,
/// so a default KnownModel gives known_parameters(model) exactly. Per-vehicle vectors: empty
/// (the plant's), one value (every vehicle) or N values.
struct KnownModel {
  std::optional<double> payload_mass;  ///< m_L [kg]
  std::vector<double> mass;            ///< m_i [kg]
  std::vector<double> cable_length;    ///< l_i [m]
  std::vector<double> max_thrust;      ///< F_Mi [N]
  std::vector<Vec3> attachment;        ///< r_i, payload frame [m] (empty or N)
  bool empty() const {
    return !payload_mass && mass.empty() && cable_length.empty() && max_thrust.empty() &&
           attachment.empty();
  }
};
/// known_parameters(model) with the told values of `told` in place of the plant's.
/// Vectors must have size 0, 1 or N (attachment: 0 or N); finalize_scenario checks that.
ControllerModel known_parameters(const Model& model, const KnownModel& told);

/// Measurement from the plant state (Euler angles from the quaternions; n_i from the
/// attachment points). No allocation.
void measure(const Model& model, const State& state, Measurement& out);

}  // namespace cotrans
