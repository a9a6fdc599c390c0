#pragma once
// Scenario: everything one simulation needs, as plain structs with defaults.
//
// A scenario is the model (physics), the initial condition, the integrator and simulation
// settings, the references and constraint bounds, the controller parameters, and drawing-only
// data (payload shape, obstacles). The file format that maps onto it one to one is described
// in docs/scenario.md; the YAML loader lives in src/io/scenario_yaml.h. This header knows no
// files: scenarios built in code (tests, the formation generator) are checked by the same
// finalize_scenario() as loaded ones.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cotrans/actuators.h"
#include "cotrans/control/controller.h"
#include "cotrans/environment.h"
#include "cotrans/control/simulator_bridge.h"
#include "cotrans/events.h"
#include "cotrans/integrate.h"
#include "cotrans/status.h"
#include "cotrans/model.h"
#include "cotrans/reference.h"
#include "cotrans/sensing.h"
#include "cotrans/state.h"

namespace cotrans {

enum class ControlMode {
  kZoh,         ///< controller sampled at control_rate, inputs held between samples
  kContinuous,  ///< controller evaluated inside every plant derivative (the theory's setting)
};

struct SimulationSettings {
  double control_rate = 1000.0;  ///< controller sample rate in zoh mode [Hz]
  ControlMode mode = ControlMode::kZoh;
  double output_rate = 100.0;    ///< trajectory rows per simulated second [Hz]
};

/// Shape of the payload for drawing only (never used by the physics), payload body frame L,
/// centred on the payload's centre of mass.
struct PayloadShape {
  enum class Kind { kNone, kBox, kPrism };
  Kind kind = Kind::kNone;                ///< kNone: drawn as the hull of the attachment points
  Vec3 box_sides = Vec3::Zero();          ///< box: side lengths along x_L, y_L, z_L [m]
  std::vector<Eigen::Vector2d> vertices;  ///< prism: polygon in the x_L-y_L plane [m]
  double height = 0.0;                    ///< prism: extent along z_L [m]
};

/// A vertical cylinder, for drawing only (world frame W; z points down).
struct Obstacle {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  ///< (x, y) of the axis [m]
  double radius = 0.5;                               ///< [m]
  double z_min = 0.0;                                ///< lower z of the axis range [m]
  double z_max = 1.0;                                ///< upper z of the axis range [m]
};

/// The air around the team (docs/scenario.md, `environment`); the air density is
/// Model::air_density, the drag areas are in the payload and quadrotor models.
struct EnvironmentSpec {
  WindSpec wind;  ///< off unless wind.enabled
};

/// Drag coefficient of a box face-on (a flat-faced bluff body, ~1.05) used for the payload's
/// default drag areas from its shape.
inline constexpr double kBoxDragCoefficient = 1.05;

/// C_d A per payload body axis from the drawing shape: the area projected along each axis
/// times `drag_coefficient` (box: sy sz, sx sz, sx sy; prism: its y or x extent times the
/// height, and the polygon's area). Zero for Kind::kNone.
Vec3 shape_drag_areas(const PayloadShape& shape, double drag_coefficient = kBoxDragCoefficient);

struct Scenario {
  std::string name = "scenario";  ///< the file stem for a loaded file
  std::string source;             ///< path of the file it was loaded from, empty if built in code
  Model model;
  InitialCondition initial;       ///< per-vehicle vectors sized N by the loader
  double duration = 40.0;         ///< simulated time of `cotrans run` [s]
  IntegratorSettings integrator;
  SimulationSettings simulation;
  ReferenceSpec reference;
  ConstraintSpec constraints;
  ControllerParams controller;
  /// What the controller is told about the plant (default: the plant's own values).
  KnownModel known;
  SensingSpec sensing;        ///< what the controller is given instead of the true state
  ActuatorSpec actuators;     ///< between the command and the plant's input
  std::vector<Event> events;  ///< failures during the flight, in time order
  PayloadShape payload_shape;
  std::vector<Obstacle> obstacles;
  /// The key of every random stream of the run (wind turbulence, sensor noise, ...): each
  /// component draws from its own stream derived from it (cotrans/random.h), so the same
  /// scenario and seed give the same outputs bit for bit, on every platform.
  std::uint64_t disturbance_seed = 0;
  EnvironmentSpec environment;
  std::vector<std::string> warnings;  ///< filled by finalize_scenario (and the loader)
};

/// One problem with a scenario: a Status (status.h) whose key is the key path in the file
/// format ("quadrotors[2].mass", list indices from 0), its message what is wrong ("must be
/// > 0 (got -1)") and its fix what to do about it.
using ScenarioError = Status;

/// Brings a scenario into its checked form and validates every value:
///  - normalises each cable_direction whose length is within 1e-3 of 1 (further off: error);
///  - sizes the per-vehicle initial-condition vectors (uav_euler, uav_velocity,
///    uav_angular_velocity) to N, filling zeros;
///  - checks masses, inertias (symmetric, positive definite), N >= 3, thrust limits, cable
///    lengths, Assumption 5 (|phi|, |theta| < pi/2 initially), the integrator and simulation
///    settings, the constraint bounds, the formation, the reference expressions (parsed, then
///    the whole ReferenceSpec by ReferenceGenerator::create against the geometry), the
///    controller parameters (per-vehicle vectors left empty take default_params(variant, N);
///    then resolve_controller_params, which sets NaN rho_hat_mi0 to m_i) and the drawing data;
///  - appends warnings to s.warnings, e.g. an inertia whose principal moments break the
///    triangle inequality J1 + J2 >= J3 (positive definite, but no real rigid body has it).
/// Returns the first error found, or nothing when the scenario is valid.
std::optional<ScenarioError> finalize_scenario(Scenario& s);

/// The scenario's wind model (environment.wind), built for its control period, initial
/// positions and team size, keyed by disturbance_seed; nothing (and `error` set, its key a
/// full key path) when the spec is invalid. Only meaningful when environment.wind.enabled.
std::optional<WindModel> make_scenario_wind(const Scenario& s, ScenarioError* error);

/// Principal moments (ascending) of a symmetric inertia matrix.
Vec3 principal_moments(const Mat3& J);

/// True when the principal moments satisfy J1 + J2 >= J3 (with a relative slack of 1e-9).
bool satisfies_triangle_inequality(const Mat3& J);

}  // namespace cotrans
