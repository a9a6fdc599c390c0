// Scenario defaults and validation of values (no files, no YAML: see src/io/scenario_yaml.cc).
#include "cotrans/scenario.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "cotrans/control/simulator_bridge.h"
#include "cotrans/expression.h"
#include "cotrans/rotation.h"
#include "cotrans/state.h"
#include "text.h"

namespace cotrans {

namespace {

// Largest departure of |cable_direction| from 1 that is normalised silently.
constexpr double kUnitTolerance = 1e-3;
// Smallest distance between two vehicles' centres at t = 0 without a rotor model (with one:
// twice the larger arm length, if that is more). docs/scenario.md, "Rules that apply everywhere".
constexpr double kMinVehicleClearance = 0.1;

ScenarioError err(std::string key, std::string message, std::string fix) {
  return ScenarioError{std::move(key), std::move(message), std::move(fix)};
}

std::string num(double v) { return fmt::format("{}", v); }

bool positive(double v) { return std::isfinite(v) && v > 0.0; }

std::optional<ScenarioError> check_positive(double v, const std::string& key,
                                            const std::string& what) {
  if (!positive(v))
    return err(key, fmt::format("must be a finite number > 0 (got {})", num(v)),
               fmt::format("give {}", what));
  return std::nullopt;
}

std::string vehicle(int i) { return fmt::format("quadrotors[{}]", i); }

// Symmetric, positive definite; the triangle inequality is a warning only.
std::optional<ScenarioError> check_inertia(const Mat3& J, const std::string& key,
                                           std::vector<std::string>& warnings) {
  if (!J.allFinite())
    return err(key, "has a non-finite entry", "give finite moments of inertia in kg m^2");
  const double scale = 1.0 + J.cwiseAbs().maxCoeff();
  if ((J - J.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
    return err(key, "is not symmetric",
               "give a symmetric 3x3 matrix (J[i][j] == J[j][i]) or the diagonal [Jxx, Jyy, Jzz]");
  const Vec3 m = principal_moments(J);
  if (!(m[0] > 0.0))
    return err(key,
               fmt::format("is not positive definite (principal moments {}, {}, {})", num(m[0]),
                           num(m[1]), num(m[2])),
               "every principal moment of inertia must be > 0; check signs and units (kg m^2)");
  if (!satisfies_triangle_inequality(J))
    warnings.push_back(fmt::format(
        "{}: principal moments ({}, {}, {}) break the triangle inequality J1 + J2 >= J3 "
        "({} + {} = {} < {}); no real rigid body has this inertia; it is simulated as given",
        key, num(m[0]), num(m[1]), num(m[2]), num(m[0]), num(m[1]), fmt::format("{:.6g}", m[0] + m[1]),
        num(m[2])));
  return std::nullopt;
}

// Assumption 5: -pi/2 < phi, theta < pi/2; psi is free but finite.
std::optional<ScenarioError> check_attitude(const Vec3& euler, const std::string& key) {
  if (!euler.allFinite()) return err(key, "has a non-finite angle", "give finite angles in rad");
  constexpr double half_pi = std::numbers::pi / 2.0;
  for (int k = 0; k < 2; ++k) {
    if (!(std::abs(euler[k]) < half_pi))
      return err(fmt::format("{}[{}]", key, k),
                 fmt::format("{} = {} rad is outside (-pi/2, pi/2) (Assumption 5)",
                             k == 0 ? "phi" : "theta", num(euler[k])),
                 "roll and pitch must lie strictly between -1.5708 and 1.5708 rad "
                 "(angles are in radians, ZYX order [phi, theta, psi])");
  }
  return std::nullopt;
}

std::optional<ScenarioError> check_bound(const BoundSpec& b, const std::string& key) {
  if (auto e = check_positive(b.start, key + ".start", "the bound at t = 0, in m")) return e;
  if (auto e = check_positive(b.end, key + ".end", "the bound as t -> infinity, in m")) return e;
  if (!(std::isfinite(b.rate) && b.rate >= 0.0))
    return err(key + ".rate", fmt::format("must be a finite number >= 0 (got {})", num(b.rate)),
               "give the decay rate of the bound in 1/s");
  return std::nullopt;
}

std::optional<ScenarioError> check_expression(const std::string& text, const std::string& key) {
  std::string error;
  if (!Expression::parse(text, &error))
    return err(key, fmt::format("expression \"{}\" does not parse: {}", clip_echo(text),
                                clip_echo(error, 160)),
               "write a function of t with + - * / ^, sin cos tan exp log sqrt tanh, pi "
               "and numbers, e.g. \"0.2*t - 0.35\"");
  return std::nullopt;
}

std::optional<ScenarioError> check_nonnegative(const Vec3& v, const std::string& key,
                                               const char* fix) {
  for (int k = 0; k < 3; ++k)
    if (!(std::isfinite(v[k]) && v[k] >= 0.0))
      return err(fmt::format("{}[{}]", key, k),
                 fmt::format("must be a finite number >= 0 (got {})", num(v[k])), fix);
  return std::nullopt;
}

// The drag terms and the air density (before validate(), which would name no key).
std::optional<ScenarioError> check_drag(const Scenario& s) {
  const Model& m = s.model;
  if (auto e = check_positive(m.air_density, "environment.air_density",
                              "the air density rho in kg/m^3, e.g. 1.225 (sea level)"))
    return e;
  const char* drag_fix = "give C_d A per body axis [x, y, z] in m^2, each >= 0";
  if (auto e = check_nonnegative(m.payload.drag_area, "payload.drag", drag_fix)) return e;
  for (int i = 0; i < m.num_uavs(); ++i) {
    const QuadrotorModel& q = m.quadrotors[i];
    if (auto e = check_nonnegative(q.drag_area, vehicle(i) + ".drag", drag_fix)) return e;
    if (!(std::isfinite(q.rotor_drag) && q.rotor_drag >= 0.0))
      return err(vehicle(i) + ".rotor_drag",
                 fmt::format("must be a finite number >= 0 (got {})", num(q.rotor_drag)),
                 "give the linear rotor drag coefficient k_d in N s/m");
  }
  return std::nullopt;
}

std::optional<ScenarioError> check_environment(Scenario& s) {
  const Model& m = s.model;
  const WindSpec& w = s.environment.wind;
  if (!w.enabled) return std::nullopt;
  for (std::size_t k = 0; k < w.gusts.size(); ++k) {
    const GustSpec& g = w.gusts[k];
    const std::string key = fmt::format("environment.wind.gusts[{}]", k);
    if (!(std::isfinite(g.time) && g.time >= 0.0))
      return err(key + ".time", fmt::format("must be a finite number >= 0 (got {})", num(g.time)),
                 "give the time in s when the gust front reaches the payload");
    if (!(std::isfinite(g.amplitude) && g.amplitude >= 0.0))
      return err(key + ".amplitude",
                 fmt::format("must be a finite number >= 0 (got {})", num(g.amplitude)),
                 "give the peak gust speed in m/s; reverse `direction` for the other sense");
  }
  ScenarioError e;
  if (!make_scenario_wind(s, &e)) return e;
  if (!m.has_drag())
    s.warnings.push_back(
        "environment.wind is configured but no body has drag, so the wind has no effect on "
        "the flight: give payload.drag (or payload.shape), quadrotors[*].drag or rotor_drag");
  return std::nullopt;
}

// Vehicle i's mass, inertia, thrust limit, cable and (when given) rotor model.
std::optional<ScenarioError> check_vehicle(const QuadrotorModel& q, int i, std::vector<std::string>& warnings) {
  const std::string v = vehicle(i);
  if (auto e = check_positive(q.mass, v + ".mass", "the vehicle mass in kg")) return e;
  if (auto e = check_inertia(q.inertia, v + ".inertia", warnings)) return e;
  if (auto e = check_positive(q.max_thrust, v + ".max_thrust", "the thrust limit F_M in N"))
    return e;
  if (auto e = check_positive(q.cable_length, v + ".cable_length", "the cable length in m"))
    return e;
  if (!q.attachment.allFinite())
    return err(v + ".attachment", "has a non-finite entry",
               "give r_i in the payload body frame, in m");
  if (!q.rotor) return std::nullopt;
  const RotorModel& r = *q.rotor;
  if (auto e = check_positive(r.arm_length, v + ".rotor.arm_length", "the arm length in m"))
    return e;
  if (auto e = check_positive(r.thrust_factor, v + ".rotor.thrust_factor",
                              "the thrust factor in N s^2 (F = thrust_factor * omega^2)"))
    return e;
  if (auto e = check_positive(r.drag_factor, v + ".rotor.drag_factor",
                              "the yaw drag factor in N m s^2"))
    return e;
  if (auto e = check_positive(r.max_speed, v + ".rotor.max_speed",
                              "the rotor speed limit in rad/s"))
    return e;
  return std::nullopt;
}

std::optional<ScenarioError> check_cables(const CableSettings& c) {
  if (auto e = check_positive(c.baumgarte_rate, "cables.baumgarte_rate",
                              "the constraint stabilisation rate in 1/s"))
    return e;
  if (auto e = check_positive(c.slack_threshold, "cables.slack_threshold",
                              "the slack hysteresis in m, e.g. 1e-6"))
    return e;
  if (auto e = check_positive(c.stiffness, "cables.stiffness", "the cable stiffness in N/m"))
    return e;
  if (!(std::isfinite(c.damping) && c.damping >= 0.0))
    return err("cables.damping", fmt::format("must be a finite number >= 0 (got {})", num(c.damping)),
               "give the cable damping in N s/m");
  return std::nullopt;
}

// The team must at least hold its own weight and the payload's (this also refuses masses
// whose weight overflows, e.g. 1.8e308 kg, before any of it reaches the controller).
std::optional<ScenarioError> check_team_weight(const Model& m) {
  double weight = m.payload.mass, thrust = 0.0;
  for (const QuadrotorModel& q : m.quadrotors) {
    weight += q.mass;
    thrust += q.max_thrust;
  }
  weight *= m.gravity;
  if (!std::isfinite(weight) || !std::isfinite(thrust) || !(weight < thrust))
    return err(std::isfinite(m.payload.mass * m.gravity) ? "quadrotors" : "payload.mass",
               fmt::format("the team cannot hold its weight: (m_L + sum m_i) g = {:.6g} N, but the "
                           "thrust limits add up to sum F_Mi = {:.6g} N",
                           weight, thrust),
               "check the masses (kg) and max_thrust (N): the vehicles together must be able to "
               "lift the payload and themselves");
  return std::nullopt;
}

std::optional<ScenarioError> check_model(Scenario& s) {
  Model& m = s.model;
  const int N = m.num_uavs();
  if (!(std::isfinite(m.gravity) && m.gravity >= 0.0))
    return err("gravity", fmt::format("must be a finite number >= 0 (got {})", num(m.gravity)),
               "give g in m/s^2 along +z (z points down), e.g. 9.81");
  if (N < 3)
    return err("quadrotors",
               fmt::format("lists {} vehicle{}; at least 3 are needed (N >= 3: rank(P) = 6, "
                           "Assumption 4 and Remark 2)",
                           N, N == 1 ? "" : "s"),
               "add entries to the quadrotors list");
  if (auto e = check_positive(m.payload.mass, "payload.mass", "the payload mass in kg")) return e;
  if (auto e = check_inertia(m.payload.inertia, "payload.inertia", s.warnings)) return e;
  int rotor_count = 0;
  for (int i = 0; i < N; ++i) {
    if (auto e = check_vehicle(m.quadrotors[i], i, s.warnings)) return e;
    if (m.quadrotors[i].rotor) ++rotor_count;
  }
  if (rotor_count != 0 && rotor_count != N)
    return err("quadrotors",
               fmt::format("{} of {} vehicles have a rotor block; rotor-level actuation is on "
                           "for all vehicles or none",
                           rotor_count, N),
               "give rotor: {...} in quadrotor_defaults or in every entry, or in none");
  if (auto e = check_cables(m.cables)) return e;
  if (auto e = check_team_weight(m)) return e;
  if (auto e = check_drag(s)) return e;
  // Anything the model's own check knows beyond the above.
  if (const std::string e = validate(m); !e.empty())
    return err("quadrotors", e, "see docs/scenario.md");
  return std::nullopt;
}

std::optional<ScenarioError> check_initial(Scenario& s) {
  InitialCondition& ic = s.initial;
  const int N = s.model.num_uavs();
  if (!ic.payload_position.allFinite())
    return err("payload.position", "has a non-finite entry", "give p_L(0) in m, world frame");
  if (auto e = check_attitude(ic.payload_euler, "payload.euler")) return e;
  if (!ic.payload_velocity.allFinite())
    return err("payload.velocity", "has a non-finite entry", "give m/s, world frame");
  if (!ic.payload_angular_velocity.allFinite())
    return err("payload.angular_velocity", "has a non-finite entry", "give rad/s, body frame");
  if (static_cast<int>(ic.cable_direction.size()) != N)
    return err("quadrotors",
               fmt::format("{} cable directions for {} vehicles", ic.cable_direction.size(), N),
               "give cable_direction for every vehicle");
  ic.uav_euler.resize(N, Vec3::Zero());
  ic.uav_velocity.resize(N, Vec3::Zero());
  ic.uav_angular_velocity.resize(N, Vec3::Zero());
  for (int i = 0; i < N; ++i) {
    const std::string v = vehicle(i);
    Vec3& e_i = ic.cable_direction[i];
    const double n = e_i.norm();
    if (!e_i.allFinite() || !(std::abs(n - 1.0) <= kUnitTolerance))
      return err(v + ".cable_direction",
                 fmt::format("has length {}; it must be a unit vector (within {} of 1)", num(n),
                             num(kUnitTolerance)),
                 "give e_i(0), the world-frame unit vector from the UAV towards its attachment "
                 "point, e.g. [0, 0, 1] for a UAV straight above it");
    // Idempotent: a vector already unit to rounding (e.g. a resolved dump) is kept bit for bit.
    if (std::abs(n - 1.0) > 4.0 * std::numeric_limits<double>::epsilon()) e_i /= n;
    if (auto e = check_attitude(ic.uav_euler[i], v + ".euler")) return e;
    if (!ic.uav_velocity[i].allFinite())
      return err(v + ".velocity", "has a non-finite entry", "give m/s, world frame");
    if (!ic.uav_angular_velocity[i].allFinite())
      return err(v + ".angular_velocity", "has a non-finite entry", "give rad/s, body frame");
  }
  return std::nullopt;
}

// The start the controller can fly from: every UAV above its attachment point (the cable
// hangs from it; z points down) and no two vehicles closer than a clearance (the separation
// barriers of (13) divide by their distance).
std::optional<ScenarioError> check_start_geometry(const Scenario& s) {
  const Model& m = s.model;
  const InitialCondition& ic = s.initial;
  const int N = m.num_uavs();
  const Mat3 R_WL = quaternion_from_euler(ic.payload_euler).toRotationMatrix();
  std::vector<Vec3> p(N);
  double clearance = kMinVehicleClearance;
  for (int i = 0; i < N; ++i) {
    const QuadrotorModel& q = m.quadrotors[i];
    if (!(ic.cable_direction[i].z() > 0.0))
      return err(vehicle(i) + ".cable_direction",
                 fmt::format("has z = {}: {} would start level with or below its "
                             "attachment point (z points down)",
                             num(ic.cable_direction[i].z()), vehicle(i)),
                 "give e_i(0) with a positive z component, e.g. [0, 0, 1] for a UAV straight "
                 "above its attachment point");
    p[i] = ic.payload_position + R_WL * q.attachment - q.cable_length * ic.cable_direction[i];
    if (q.rotor) clearance = std::max(clearance, 2.0 * q.rotor->arm_length);
  }
  for (int i = 0; i < N; ++i)
    for (int j = i + 1; j < N; ++j)
      if (const double d = (p[i] - p[j]).norm(); !(d >= clearance))
        return err(vehicle(j),
                   fmt::format("{} and {} would start {:.4g} m apart, closer than the "
                               "clearance of {} m",
                               vehicle(i), vehicle(j), d, num(clearance)),
                   "move their attachment points or cable directions apart");
  return std::nullopt;
}

std::optional<ScenarioError> check_settings(const Scenario& s) {
  if (auto e = check_positive(s.duration, "duration", "the simulated time in s")) return e;
  const IntegratorSettings& g = s.integrator;
  if (auto e = check_positive(g.dt, "simulation.dt", "the integration step in s, e.g. 1e-3"))
    return e;
  if (auto e = check_positive(g.rtol, "simulation.rtol", "the dopri5 relative tolerance"))
    return e;
  if (auto e = check_positive(g.atol, "simulation.atol", "the dopri5 absolute tolerance"))
    return e;
  if (const std::string e = validate(g); !e.empty())
    return err("simulation", e, "see the simulation keys in docs/scenario.md");
  if (auto e = check_positive(s.simulation.control_rate, "simulation.control_rate",
                              "the controller rate in Hz, e.g. 1000"))
    return e;
  if (auto e = check_positive(s.simulation.output_rate, "simulation.output_rate",
                              "the output rate in Hz, e.g. 100"))
    return e;
  return std::nullopt;
}

std::optional<ScenarioError> check_reference(const Scenario& s) {
  const ReferenceSpec& r = s.reference;
  const int N = s.model.num_uavs();
  for (int k = 0; k < 3; ++k) {
    if (auto e = check_expression(r.payload_position[k],
                                  fmt::format("reference.payload_position[{}]", k)))
      return e;
    if (auto e = check_expression(r.payload_euler[k], fmt::format("reference.payload_euler[{}]", k)))
      return e;
  }
  const int n_yaw = static_cast<int>(r.uav_yaw.size());
  if (n_yaw != 1 && n_yaw != N)
    return err("reference.uav_yaw",
               fmt::format("has {} entries for {} vehicles", n_yaw, N),
               "give one expression for all vehicles or a list with one per vehicle");
  for (int i = 0; i < n_yaw; ++i)
    if (auto e = check_expression(r.uav_yaw[i], n_yaw == 1 ? std::string("reference.uav_yaw")
                                                           : fmt::format("reference.uav_yaw[{}]", i)))
      return e;
  const FormationSpec& f = r.formation;
  if (!(std::isfinite(f.phi) && f.phi >= 0.0 && f.phi <= 1.0))
    return err("reference.formation.phi", fmt::format("must lie in [0, 1] (got {})", num(f.phi)),
               "phi is the horizontal share of the unit vector e_di (Section V uses 0.35)");
  if (auto e = check_positive(f.lookahead, "reference.formation.lookahead",
                              "the look-ahead time in s (Section V uses 2)"))
    return e;
  if (!(std::isfinite(f.spread) && f.spread >= 0.0))
    return err("reference.formation.spread",
               fmt::format("must be a finite number >= 0 (got {})", num(f.spread)),
               "give the internal force as a fraction of m_L g / N");
  const ConstraintSpec& c = s.constraints;
  if (auto e = check_bound(c.payload, "constraints.payload")) return e;
  if (auto e = check_bound(c.uav, "constraints.uav")) return e;
  if (auto e = check_bound(c.separation_upper, "constraints.separation_upper")) return e;
  if (auto e = check_bound(c.separation_lower, "constraints.separation_lower")) return e;
  // Everything else the reference generator checks against the geometry (filter settings,
  // rule combinations, rank(P) for the balanced rule, ...). Its messages start with the key.
  std::string error;
  if (!ReferenceGenerator::create(r, formation_geometry(s.model), c, &error)) {
    std::string key = "reference";
    std::string message = error;
    const std::size_t colon = error.find(": ");
    if (colon != std::string::npos && error.compare(0, 10, "reference.") == 0 &&
        error.find(' ') > colon) {
      key = error.substr(0, colon);
      message = error.substr(colon + 2);
    }
    return err(key, message, "see the reference keys in docs/scenario.md");
  }
  return std::nullopt;
}

// The uniform solid of a drawing shape (centred on the centre of mass), payload frame: the
// team's prior of J_L when it knows the payload's shape (zero without a shape).
Mat3 shape_inertia(const PayloadShape& p, double m) {
  if (p.kind == PayloadShape::Kind::kBox) {
    const Vec3 s2 = p.box_sides.cwiseProduct(p.box_sides);
    return Vec3(m / 12 * (s2.y() + s2.z()), m / 12 * (s2.x() + s2.z()), m / 12 * (s2.x() + s2.y()))
        .asDiagonal();
  }
  if (p.kind != PayloadShape::Kind::kPrism || p.vertices.size() < 3) return Mat3::Zero();
  double A = 0.0, Sxx = 0.0, Syy = 0.0;  // area, int x^2 dA, int y^2 dA (shoelace)
  for (size_t k = 0; k < p.vertices.size(); ++k) {
    const Eigen::Vector2d& a = p.vertices[k];
    const Eigen::Vector2d& b = p.vertices[(k + 1) % p.vertices.size()];
    const double cr = a.x() * b.y() - b.x() * a.y();
    A += 0.5 * cr;
    Sxx += cr * (a.x() * a.x() + a.x() * b.x() + b.x() * b.x()) / 12.0;
    Syy += cr * (a.y() * a.y() + a.y() * b.y() + b.y() * b.y()) / 12.0;
  }
  if (!(std::abs(A) > 0.0)) return Mat3::Zero();
  const double h2 = p.height * p.height / 12.0;
  return Vec3(m * (Syy / A + h2), m * (Sxx / A + h2), m * (Sxx + Syy) / A).asDiagonal();
}

// Parameters left unset (an empty per-vehicle vector, a NaN payload value: a code-built
// ControllerParams holds no gains) take the variant's defaults; then the controller's own
// resolution (NaN rho_hat_mi0 -> m_i, single values replicated, positivity) runs.
std::optional<ScenarioError> check_controller(Scenario& s) {
  const int N = s.model.num_uavs();
  // Derived defaults are derived again from the model as it is now (a scenario edited after
  // a first finalize, e.g. by a sweep, must not keep the old team's numbers).
  const std::vector<std::string> was_derived = std::move(s.controller.derived);
  s.controller.derived.clear();
  for (const std::string& key : was_derived)
    set_controller_param(s.controller, key, {std::numeric_limits<double>::quiet_NaN()}, N,
                         nullptr);
  const ControllerParams defaults = default_params(s.controller.variant, N);
  std::vector<std::string> empty_keys;
  for_each_controller_param(s.controller, [&](std::string_view key, const std::vector<double>& v) {
    if (v.empty() || (v.size() == 1 && std::isnan(v[0]))) empty_keys.emplace_back(key);  // unset
  });
  for (const std::string& key : empty_keys)
    for_each_controller_param(defaults, [&](std::string_view k, const std::vector<double>& v) {
      if (k == key) set_controller_param(s.controller, k, v, N, nullptr);
    });
  std::string error;
  ControllerModel known = known_parameters(s.model, s.known);  // controller.known
  known.J_L_prior = shape_inertia(s.payload_shape, known.m_L);  // zero: no shape
  if (!resolve_controller_params(s.controller, known, &error)) {
    // The message starts with the parameter's key ("K_2i: expects ...", "K_1L must be ...").
    std::string key = "controller";
    const std::size_t cut = error.find_first_of(" :");
    if (cut != std::string::npos) {
      const std::string name = error.substr(0, cut);
      bool known = false;
      for_each_controller_param(s.controller, [&](std::string_view k, const std::vector<double>&) {
        known = known || k == name;
      });
      if (known) key += "." + name;
    }
    return err(key, error,
               "give a finite number (> 0 for gains), or one per vehicle for per-vehicle "
               "parameters; see docs/scenario.md");
  }
  return std::nullopt;
}

// controller.known: the told masses, lengths and limits, as the plant's would be checked.
std::optional<ScenarioError> check_known(const Scenario& s) {
  const KnownModel& k = s.known;
  const std::size_t N = static_cast<std::size_t>(s.model.num_uavs());
  if (k.payload_mass)
    if (auto e = check_positive(*k.payload_mass, "controller.known.payload_mass",
                                "the payload mass the controller is told, in kg"))
      return e;
  const std::pair<const std::vector<double>*, const char*> vectors[] = {
      {&k.mass, "mass"}, {&k.cable_length, "cable_length"}, {&k.max_thrust, "max_thrust"}};
  for (const auto& [v, name] : vectors) {
    const std::string key = fmt::format("controller.known.{}", name);
    if (!v->empty() && v->size() != 1 && v->size() != N)
      return err(key, fmt::format("has {} values for {} vehicles", v->size(), N),
                 "give one number for every vehicle or a list with one per vehicle");
    for (std::size_t i = 0; i < v->size(); ++i)
      if (auto e = check_positive((*v)[i], v->size() == 1 ? key : fmt::format("{}[{}]", key, i),
                                  "a positive value in SI units"))
        return e;
  }
  if (!k.attachment.empty() && k.attachment.size() != N)
    return err("controller.known.attachment",
               fmt::format("has {} points for {} vehicles", k.attachment.size(), N),
               "give one [x, y, z] per vehicle, payload frame, in m");
  for (std::size_t i = 0; i < k.attachment.size(); ++i)
    if (!k.attachment[i].allFinite())
      return err(fmt::format("controller.known.attachment[{}]", i), "has a non-finite entry",
                 "give [x, y, z] in m, payload frame");
  return std::nullopt;
}

std::optional<ScenarioError> check_noise(const QuantityNoise& n, const std::string& key,
                                         const char* unit) {
  if (!(std::isfinite(n.sigma) && n.sigma >= 0.0))
    return err(key + ".sigma", fmt::format("must be a finite number >= 0 (got {})", num(n.sigma)),
               fmt::format("give the white-noise standard deviation in {}, or 0 for none", unit));
  if (!n.bias.allFinite())
    return err(key + ".bias", "has a non-finite entry",
               fmt::format("give the constant bias in {}, one number or [x, y, z]", unit));
  if (!(std::isfinite(n.bias_walk) && n.bias_walk >= 0.0))
    return err(key + ".bias_walk",
               fmt::format("must be a finite number >= 0 (got {})", num(n.bias_walk)),
               fmt::format("give the bias random-walk intensity in {}/sqrt(s), or 0 for none", unit));
  return std::nullopt;
}

std::optional<ScenarioError> check_sensing(const Scenario& s) {
  const SensingSpec& g = s.sensing;
  const std::pair<const BodyNoise*, const char*> bodies[] = {{&g.payload, "payload"},
                                                             {&g.vehicles, "vehicles"}};
  for (const auto& [b, name] : bodies) {
    const std::string k = fmt::format("sensing.{}", name);
    if (auto e = check_noise(b->position, k + ".position", "m")) return e;
    if (auto e = check_noise(b->velocity, k + ".velocity", "m/s")) return e;
    if (auto e = check_noise(b->attitude, k + ".attitude", "rad")) return e;
    if (auto e = check_noise(b->angular_rate, k + ".angular_rate", "rad/s")) return e;
  }
  if (auto e = check_noise(g.cable_direction, "sensing.cable_direction", "(unit vector)")) return e;
  if (!(std::isfinite(g.delay) && g.delay >= 0.0))
    return err("sensing.delay", fmt::format("must be a finite number >= 0 (got {})", num(g.delay)),
               "give the measurement delay in s, or 0 for none");
  if (!(std::isfinite(g.rate) && g.rate >= 0.0 && g.rate <= s.simulation.control_rate))
    return err("sensing.rate",
               fmt::format("must be >= 0 and at most simulation.control_rate = {} Hz (got {})",
                           num(s.simulation.control_rate), num(g.rate)),
               "give the sample-and-hold rate in Hz (below the control rate), or 0 for a sample "
               "at every control instant");
  if (g.enabled() && s.simulation.mode != ControlMode::kZoh)
    return err("sensing", "needs simulation.mode: zoh (the controller samples a sensor)",
               "remove the sensing block or set simulation.mode: zoh");
  return std::nullopt;
}

// Per-vehicle actuator vectors: size 0, 1 or N, each value checked by ok(); resolved to N.
std::optional<ScenarioError> resolve_per_vehicle(std::vector<double>& v, int N,
                                                 const std::string& key, bool positive,
                                                 const char* what) {
  if (!v.empty() && v.size() != 1 && v.size() != static_cast<std::size_t>(N))
    return err(key, fmt::format("has {} values for {} vehicles", v.size(), N),
               "give one number for every vehicle or a list with one per vehicle");
  for (std::size_t i = 0; i < v.size(); ++i) {
    const bool ok = std::isfinite(v[i]) && (positive ? v[i] > 0.0 : v[i] >= 0.0);
    if (!ok)
      return err(v.size() == 1 ? key : fmt::format("{}[{}]", key, i),
                 fmt::format("must be a finite number {} 0 (got {})", positive ? ">" : ">=",
                             num(v[i])),
                 fmt::format("give {}", what));
  }
  if (v.size() == 1) v.assign(static_cast<std::size_t>(N), v[0]);
  return std::nullopt;
}

std::optional<ScenarioError> check_actuators(Scenario& s) {
  ActuatorSpec& a = s.actuators;
  const int N = s.model.num_uavs();
  if (auto e = resolve_per_vehicle(a.thrust_time_constant, N, "actuators.thrust_time_constant",
                                   false, "the thrust lag time constant in s, or 0 for none"))
    return e;
  if (auto e = resolve_per_vehicle(a.torque_time_constant, N, "actuators.torque_time_constant",
                                   false, "the torque lag time constant in s, or 0 for none"))
    return e;
  if (auto e = resolve_per_vehicle(a.thrust_rate_limit, N, "actuators.thrust_rate_limit", true,
                                   "the largest thrust rate in N/s (leave the key out for none)"))
    return e;
  for (std::size_t i = 0; i < a.thrust_rate_limit.size(); ++i)
    if (a.thrust_time_constant.empty() || !(a.thrust_time_constant[i] > 0.0))
      return err("actuators.thrust_rate_limit",
                 fmt::format("needs a thrust lag: thrust_time_constant of vehicle {} is 0", i + 1),
                 "give actuators.thrust_time_constant > 0 (the rate limit acts on the lag)");
  if (!(std::isfinite(a.computation_delay) && a.computation_delay >= 0.0))
    return err("actuators.computation_delay",
               fmt::format("must be a finite number >= 0 (got {})", num(a.computation_delay)),
               "give the delay between measurement and command in s, or 0 for none");
  if (a.enabled() && s.simulation.mode != ControlMode::kZoh)
    return err("actuators", "needs simulation.mode: zoh (commands computed at control instants)",
               "remove the actuators block or set simulation.mode: zoh");
  if (a.enabled() && s.model.rotor_level())
    return err("actuators", "is not available with rotor-level (Remark 8) vehicles",
               "remove the actuators block or the vehicles' rotor blocks");
  return std::nullopt;
}

std::optional<ScenarioError> check_events(const Scenario& s) {
  double last = -std::numeric_limits<double>::infinity();
  std::vector<char> broken(static_cast<std::size_t>(s.model.num_uavs()), 0);
  for (std::size_t j = 0; j < s.events.size(); ++j) {
    const Event& e = s.events[j];
    const std::string k = fmt::format("events[{}]", j);
    if (!(std::isfinite(e.time) && e.time >= 0.0))
      return err(k + ".time", fmt::format("must be a finite time >= 0 (got {})", num(e.time)),
                 "give the time of the failure in s");
    if (e.time < last)
      return err(k + ".time", fmt::format("is before the previous event's {} s", num(last)),
                 "list the events in time order");
    last = e.time;
    if (e.uav < 0 || e.uav >= s.model.num_uavs())
      return err(k + ".uav",
                 fmt::format("must name a vehicle from 1 to {} (got {})", s.model.num_uavs(),
                             e.uav + 1),
                 "give the 1-based vehicle number, as in the trajectory columns");
    if (e.kind == Event::Kind::kThrustLoss && !(e.fraction > 0.0 && e.fraction <= 1.0))
      return err(k + ".fraction", fmt::format("must be in (0, 1] (got {})", num(e.fraction)),
                 "give the share of the thrust limit lost, e.g. 0.3");
    if (e.kind == Event::Kind::kCableBreak) {
      if (broken[static_cast<std::size_t>(e.uav)])
        return err(k + ".uav", fmt::format("cable {} is already broken", e.uav + 1),
                   "break each cable at most once");
      broken[static_cast<std::size_t>(e.uav)] = 1;
    }
  }
  return std::nullopt;
}

std::optional<ScenarioError> check_drawing(const Scenario& s) {
  const PayloadShape& p = s.payload_shape;
  if (p.kind == PayloadShape::Kind::kBox) {
    for (int k = 0; k < 3; ++k)
      if (auto e = check_positive(p.box_sides[k], fmt::format("payload.shape.box[{}]", k),
                                  "the box side length in m"))
        return e;
  } else if (p.kind == PayloadShape::Kind::kPrism) {
    if (p.vertices.size() < 3)
      return err("payload.shape.prism.vertices",
                 fmt::format("has {} vertices; a polygon needs at least 3", p.vertices.size()),
                 "list the polygon's corners [[x, y], ...] in the payload frame, in m");
    for (std::size_t j = 0; j < p.vertices.size(); ++j)
      if (!p.vertices[j].allFinite())
        return err(fmt::format("payload.shape.prism.vertices[{}]", j), "has a non-finite entry",
                   "give finite coordinates in m");
    if (auto e = check_positive(p.height, "payload.shape.prism.height", "the prism height in m"))
      return e;
  }
  for (std::size_t j = 0; j < s.obstacles.size(); ++j) {
    const Obstacle& o = s.obstacles[j];
    const std::string k = fmt::format("obstacles[{}]", j);
    if (!o.center.allFinite())
      return err(k + ".center", "has a non-finite entry", "give [x, y] in m, world frame");
    if (auto e = check_positive(o.radius, k + ".radius", "the cylinder radius in m")) return e;
    if (!(std::isfinite(o.z_min) && std::isfinite(o.z_max) && o.z_min < o.z_max))
      return err(k + ".z", fmt::format("must be [zmin, zmax] with zmin < zmax (got [{}, {}])",
                                       num(o.z_min), num(o.z_max)),
                 "give the axis range in m, world frame (z points down)");
  }
  return std::nullopt;
}

}  // namespace

Vec3 principal_moments(const Mat3& J) {
  Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (J + J.transpose()), Eigen::EigenvaluesOnly);
  return es.eigenvalues();  // ascending
}

Vec3 shape_drag_areas(const PayloadShape& shape, double cd) {
  if (shape.kind == PayloadShape::Kind::kBox) {
    const Vec3& b = shape.box_sides;
    return cd * Vec3(b.y() * b.z(), b.x() * b.z(), b.x() * b.y());
  }
  if (shape.kind == PayloadShape::Kind::kPrism && !shape.vertices.empty()) {
    Eigen::Vector2d lo = shape.vertices[0], hi = shape.vertices[0];
    double area2 = 0.0;  // shoelace
    for (std::size_t j = 0; j < shape.vertices.size(); ++j) {
      const auto& a = shape.vertices[j];
      const auto& b = shape.vertices[(j + 1) % shape.vertices.size()];
      lo = lo.cwiseMin(a);
      hi = hi.cwiseMax(a);
      area2 += a.x() * b.y() - b.x() * a.y();
    }
    return cd * Vec3((hi.y() - lo.y()) * shape.height, (hi.x() - lo.x()) * shape.height,
                     0.5 * std::abs(area2));
  }
  return Vec3::Zero();
}

std::optional<WindModel> make_scenario_wind(const Scenario& s, ScenarioError* error) {
  const Model& m = s.model;
  const State x0 = make_initial_state(m, s.initial);
  Eigen::Matrix3Xd p0(3, m.num_uavs() + 1);
  double reach = 0.0;  // a vehicle stays within l_i + |r_i| of the payload's centre
  for (int k = 0; k <= m.num_uavs(); ++k) p0.col(k) = body(x0.x, k).p;
  for (const auto& q : m.quadrotors) reach = std::max(reach, q.cable_length + q.attachment.norm());
  SpecError e;
  auto w = make_wind_model(s.environment.wind, 1.0 / s.simulation.control_rate, p0,
                           2.0 * reach + 10.0, s.disturbance_seed, &e);
  if (!w && error) *error = err("environment.wind." + e.key, e.message, e.fix);
  return w;
}

bool satisfies_triangle_inequality(const Mat3& J) {
  const Vec3 m = principal_moments(J);
  // Ascending order: the binding inequality is m0 + m1 >= m2.
  return m[0] + m[1] >= m[2] * (1.0 - 1e-9);
}

std::optional<ScenarioError> finalize_scenario(Scenario& s) {
  if (auto e = check_model(s)) return e;
  if (auto e = check_initial(s)) return e;
  if (auto e = check_start_geometry(s)) return e;
  // The formation starts where the team is (FormationSpec::Start::kInitial): the generator
  // is given the initial configuration.
  FormationSpec& f = s.reference.formation;
  if (f.start == FormationSpec::Start::kInitial) {
    f.start_cable_direction = s.initial.cable_direction;
    f.start_payload_euler = s.initial.payload_euler;
  } else {
    f.start_cable_direction.clear();
  }
  if (!(std::isfinite(f.start_blend_time) && f.start_blend_time >= 0.0))
    return err("reference.formation.start_blend_time",
               fmt::format("must be a finite number >= 0 (got {})", num(f.start_blend_time)),
               "give the blend from the initial configuration into the balanced formation in "
               "s, or 0 to derive it from the team");
  if (auto e = check_settings(s)) return e;
  if (auto e = check_reference(s)) return e;
  if (auto e = check_known(s)) return e;
  if (auto e = check_sensing(s)) return e;
  if (auto e = check_actuators(s)) return e;
  if (auto e = check_events(s)) return e;
  if (auto e = check_controller(s)) return e;
  if (auto e = check_drawing(s)) return e;
  if (auto e = check_environment(s)) return e;
  return std::nullopt;
}

}  // namespace cotrans
