// The tables of the scenario file format (scenario_schema.h). Each accessor is a captureless
// generic lambda `(auto& s, int i) -> auto&`, instantiated once for writing (Scenario&) and
// once for reading (const Scenario&).
#include "io/scenario_schema.h"

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <type_traits>

#include <fmt/format.h>

namespace cotrans::io {
namespace {

template <class V, class F>
SchemaAccess member(F) {
  return SchemaMember<V>{F{}, F{}};
}

// An enum member whose values are numbered as `options`.
template <class F>
SchemaAccess choice(std::vector<std::string> options, F) {
  using E = std::remove_cvref_t<decltype(F{}(std::declval<Scenario&>(), 0))>;
  return SchemaChoice{std::move(options),
                      [](const Scenario& s, int i) { return static_cast<int>(F{}(s, i)); },
                      [](Scenario& s, int i, int option) { F{}(s, i) = static_cast<E>(option); }};
}

template <const SchemaTable& (*T)()>
SchemaAccess nested() {
  return SchemaNested{T};
}

std::optional<std::pair<std::string, std::string>> whole_filter_order(double m) {
  if (m != std::floor(m) || m < 1 || m > kMaxFilterOrder)
    return std::pair{fmt::format("must be a whole number from 1 to {} (got {})", kMaxFilterOrder, m),
                     std::string("give the order m of the low-pass filter (lambda / (s + lambda))^m, "
                                 "e.g. 4")};
  return std::nullopt;
}

// One family of Omega(t) = (start - end) exp(-rate t) + end.
template <BoundSpec ConstraintSpec::*B>
const SchemaTable& bound_of() {
  static const SchemaTable t = {
      {.key = "start",
       .access = member<double>([](auto& s, int) -> auto& { return (s.constraints.*B).start; }),
       .doc = "Omega(0) [m]"},
      {.key = "end",
       .access = member<double>([](auto& s, int) -> auto& { return (s.constraints.*B).end; }),
       .doc = "Omega as t -> infinity [m]"},
      {.key = "rate",
       .access = member<double>([](auto& s, int) -> auto& { return (s.constraints.*B).rate; }),
       .doc = "decay rate [1/s]"},
  };
  return t;
}

std::string num(double v) { return fmt::format("{}", v); }
std::string vec(const Vec3& v) { return fmt::format("[{}, {}, {}]", num(v.x()), num(v.y()), num(v.z())); }

std::string inertia_flow(const Mat3& J) {
  Mat3 off = J;
  off.diagonal().setZero();
  if (off.isZero(0.0)) return vec(J.diagonal());
  return fmt::format("[{}, {}, {}]", vec(J.row(0).transpose()), vec(J.row(1).transpose()),
                     vec(J.row(2).transpose()));
}

}  // namespace

namespace schema {

const SchemaTable& top() {
  static const SchemaTable t = {
      {.key = "gravity", .access = member<double>([](auto& s, int) -> auto& { return s.model.gravity; }),
       .doc = "g [m/s^2], along +z (down)"},
      {.key = "duration", .access = member<double>([](auto& s, int) -> auto& { return s.duration; }),
       .doc = "simulated time [s]"},
      {.key = "payload", .access = nested<payload>(), .required = "the payload's mass and inertia"},
      {.key = "quadrotor_defaults", .access = SchemaCustom{},
       .doc = "every vehicle unless its entry says otherwise"},
      {.key = "quadrotors", .access = SchemaCustom{}, .required = "a list with one entry per vehicle"},
      {.key = "cables", .access = nested<cables>()},
      {.key = "simulation", .access = nested<simulation>()},
      {.key = "reference", .access = nested<reference>()},
      {.key = "constraints", .access = nested<constraints>(),
       .doc = "Omega(t) = (start - end) exp(-rate t) + end [m]"},
      {.key = "controller", .access = SchemaCustom{},
       .doc = "every gain at the variant's defaults (docs/scenario.md)"},
      {.key = "obstacles", .access = SchemaCustom{}},
      {.key = "disturbance_seed",
       .access = member<std::uint64_t>([](auto& s, int) -> auto& { return s.disturbance_seed; }),
       .doc = "the key of every random stream of the run"},
      // Written when the wind blows or the air is not the default air.
      {.key = "environment", .access = nested<environment>(),
       .written = [](const Scenario& s, int) {
         return s.environment.wind.enabled || s.model.air_density != Model{}.air_density;
       }},
      {.key = "sensing", .access = nested<sensing>(),
       .written = [](const Scenario& s, int) { return s.sensing.enabled(); }},
      {.key = "actuators", .access = nested<actuators>(),
       .written = [](const Scenario& s, int) { return s.actuators.enabled(); }},
      {.key = "events", .access = SchemaCustom{},
       .written = [](const Scenario& s, int) { return !s.events.empty(); }},
  };
  return t;
}

const SchemaTable& payload() {
  static const SchemaTable t = {
      {.key = "mass", .access = member<double>([](auto& s, int) -> auto& { return s.model.payload.mass; }),
       .doc = "m_L [kg]", .required = "the payload mass in kg"},
      {.key = "inertia",
       .access = member<Mat3>([](auto& s, int) -> auto& { return s.model.payload.inertia; }),
       .doc = "J_L [kg m^2], payload frame",
       .required = "the payload inertia [Jxx, Jyy, Jzz] in kg m^2"},
      {.key = "position",
       .access = member<Vec3>([](auto& s, int) -> auto& { return s.initial.payload_position; }),
       .doc = "p_L(0) [m]"},
      {.key = "euler", .access = member<Vec3>([](auto& s, int) -> auto& { return s.initial.payload_euler; }),
       .doc = "Theta_L(0) [rad]"},
      {.key = "velocity",
       .access = member<Vec3>([](auto& s, int) -> auto& { return s.initial.payload_velocity; }),
       .doc = "p_L'(0) [m/s]"},
      {.key = "angular_velocity",
       .access = member<Vec3>([](auto& s, int) -> auto& { return s.initial.payload_angular_velocity; }),
       .doc = "w_L(0) [rad/s], body frame"},
      {.key = "shape", .access = SchemaCustom{}, .doc = "drawing only"},
      {.key = "drag", .access = SchemaCustom{}, .doc = "C_d A per payload body axis [m^2]"},
  };
  return t;
}

const SchemaTable& payload_drag() {
  static const SchemaTable t = {{.key = "coefficient", .access = SchemaCustom{}}};
  return t;
}

const SchemaTable& shape() {
  static const SchemaTable t = {{.key = "box", .access = SchemaCustom{}},
                                {.key = "prism", .access = SchemaCustom{}}};
  return t;
}

const SchemaTable& prism() {
  static const SchemaTable t = {{.key = "vertices", .access = SchemaCustom{}},
                                {.key = "height", .access = SchemaCustom{}}};
  return t;
}

const SchemaTable& quadrotor() {
  static const SchemaTable t = {
      {.key = "mass", .access = member<double>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].mass; }),
       .doc = "m_i [kg]", .required = "the vehicle mass in kg"},
      {.key = "inertia",
       .access = member<Mat3>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].inertia; }),
       .doc = "J_i [kg m^2]", .required = "the vehicle inertia [Jxx, Jyy, Jzz] in kg m^2"},
      {.key = "max_thrust",
       .access = member<double>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].max_thrust; }),
       .doc = "F_Mi [N]", .required = "the thrust limit F_M in N"},
      {.key = "cable_length",
       .access = member<double>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].cable_length; }),
       .doc = "l_i [m]", .required = "the cable length l_i in m"},
      {.key = "attachment",
       .access = member<Vec3>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].attachment; }),
       .doc = "r_i [m], payload frame",
       .required = "r_i, the attachment point in the payload body frame, in m"},
      {.key = "cable_direction",
       .access = member<Vec3>([](auto& s, int i) -> auto& { return s.initial.cable_direction[i]; }),
       .doc = "e_i(0), world frame, UAV -> attachment point",
       .required = "e_i(0), the world-frame unit vector from the UAV to its attachment point"},
      {.key = "euler", .access = member<Vec3>([](auto& s, int i) -> auto& { return s.initial.uav_euler[i]; }),
       .doc = "Theta_i(0) [rad]"},
      {.key = "velocity",
       .access = member<Vec3>([](auto& s, int i) -> auto& { return s.initial.uav_velocity[i]; }),
       .doc = "p_i'(0) [m/s]"},
      {.key = "angular_velocity",
       .access = member<Vec3>([](auto& s, int i) -> auto& { return s.initial.uav_angular_velocity[i]; }),
       .doc = "w_i(0) [rad/s], body frame"},
      {.key = "rotor", .access = nested<rotor>(),
       .written = [](const Scenario& s, int i) { return s.model.quadrotors[i].rotor.has_value(); }},
      {.key = "drag",
       .access = member<Vec3>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].drag_area; }),
       .doc = "C_d A per vehicle body axis [m^2]",
       .written = [](const Scenario& s, int i) { return s.model.quadrotors[i].drag_area != Vec3::Zero(); }},
      {.key = "rotor_drag",
       .access = member<double>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].rotor_drag; }),
       .doc = "k_d [N s/m]",
       .written = [](const Scenario& s, int i) { return s.model.quadrotors[i].rotor_drag != 0.0; }},
  };
  return t;
}

const SchemaTable& rotor() {
  static const SchemaTable t = {
      {.key = "arm_length",
       .access = member<double>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].rotor->arm_length; }),
       .doc = "[m]"},
      {.key = "thrust_factor",
       .access = member<double>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].rotor->thrust_factor; }),
       .doc = "[N s^2]"},
      {.key = "drag_factor",
       .access = member<double>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].rotor->drag_factor; }),
       .doc = "[N m s^2]"},
      {.key = "max_speed",
       .access = member<double>([](auto& s, int i) -> auto& { return s.model.quadrotors[i].rotor->max_speed; }),
       .doc = "[rad/s]"},
  };
  return t;
}

const SchemaTable& cables() {
  static const SchemaTable t = {
      {.key = "model",
       .access = choice({"rigid", "elastic"}, [](auto& s, int) -> auto& { return s.model.cables.kind; })},
      {.key = "stiffness",
       .access = member<double>([](auto& s, int) -> auto& { return s.model.cables.stiffness; }),
       .doc = "k [N/m]"},
      {.key = "damping", .access = member<double>([](auto& s, int) -> auto& { return s.model.cables.damping; }),
       .doc = "c [N s/m]"},
      {.key = "baumgarte_rate",
       .access = member<double>([](auto& s, int) -> auto& { return s.model.cables.baumgarte_rate; }),
       .doc = "[1/s]"},
      {.key = "slack_threshold",
       .access = member<double>([](auto& s, int) -> auto& { return s.model.cables.slack_threshold; }),
       .doc = "[m]"},
  };
  return t;
}

const SchemaTable& simulation() {
  static const SchemaTable t = {
      {.key = "integrator",
       .access = choice({"rk4", "dopri5"}, [](auto& s, int) -> auto& { return s.integrator.kind; })},
      {.key = "dt", .access = member<double>([](auto& s, int) -> auto& { return s.integrator.dt; }),
       .doc = "[s]"},
      {.key = "rtol", .access = member<double>([](auto& s, int) -> auto& { return s.integrator.rtol; })},
      {.key = "atol", .access = member<double>([](auto& s, int) -> auto& { return s.integrator.atol; })},
      {.key = "control_rate",
       .access = member<double>([](auto& s, int) -> auto& { return s.simulation.control_rate; }),
       .doc = "[Hz]"},
      {.key = "mode",
       .access = choice({"zoh", "continuous"}, [](auto& s, int) -> auto& { return s.simulation.mode; })},
      {.key = "output_rate",
       .access = member<double>([](auto& s, int) -> auto& { return s.simulation.output_rate; }),
       .doc = "[Hz]"},
  };
  return t;
}

const SchemaTable& reference() {
  static const SchemaTable t = {
      {.key = "payload_position", .access = SchemaCustom{}, .doc = "p_dL(t) [m]"},
      {.key = "payload_euler", .access = SchemaCustom{}, .doc = "Theta_dL(t) [rad]"},
      {.key = "uav_yaw", .access = SchemaCustom{}, .doc = "psi_di(t)"},
      {.key = "formation", .access = nested<formation>()},
  };
  return t;
}

const SchemaTable& formation() {
  static const SchemaTable t = {
      {.key = "rule",
       .access = choice({"lookahead", "balanced"},
                        [](auto& s, int) -> auto& { return s.reference.formation.rule; }),
       .doc = "lookahead (Section V) or balanced (cables from the reference wrench)"},
      {.key = "phi", .access = member<double>([](auto& s, int) -> auto& { return s.reference.formation.phi; })},
      {.key = "lookahead",
       .access = member<double>([](auto& s, int) -> auto& { return s.reference.formation.lookahead; })},
      {.key = "spread",
       .access = member<double>([](auto& s, int) -> auto& { return s.reference.formation.spread; }),
       .doc = "internal force, fraction of m_L g / N"},
      {.key = "internal_force",
       .access = choice({"projected", "horizontal"},
                        [](auto& s, int) -> auto& { return s.reference.formation.internal_force; }),
       .doc = "projected (all of null(P)) or horizontal (no vertical part: moves no weight)"},
      {.key = "nominal_inertia",
       .access = member<Mat3>([](auto& s, int) -> auto& { return s.reference.formation.nominal_inertia; })},
      {.key = "hover_distance",
       .access = member<double>([](auto& s, int) -> auto& { return s.reference.formation.hover_distance; })},
      {.key = "filter_bandwidth",
       .access = member<double>([](auto& s, int) -> auto& { return s.reference.formation.filter_bandwidth; }),
       .doc = "low-pass of p_dL for the formation [rad/s], 0 = none"},
      {.key = "filter_order",
       .access = member<int>([](auto& s, int) -> auto& { return s.reference.formation.filter_order; }),
       .check = whole_filter_order, .read_last = true},
      {.key = "start",
       .access = choice({"initial", "balanced"},
                        [](auto& s, int) -> auto& { return s.reference.formation.start; })},
      {.key = "start_blend_time",
       .access = member<double>([](auto& s, int) -> auto& { return s.reference.formation.start_blend_time; })},
  };
  return t;
}

const SchemaTable& constraints() {
  static const SchemaTable t = {
      {.key = "payload", .access = nested<bound_of<&ConstraintSpec::payload>>(), .doc = "Omega_dHL of (11)"},
      {.key = "uav", .access = nested<bound_of<&ConstraintSpec::uav>>(), .doc = "Omega_dHi of (12)"},
      {.key = "separation_upper", .access = nested<bound_of<&ConstraintSpec::separation_upper>>(),
       .doc = "Omega_Hij of (13)"},
      {.key = "separation_lower", .access = nested<bound_of<&ConstraintSpec::separation_lower>>(),
       .doc = "Omega_Wij of (13)"},
  };
  return t;
}

const SchemaTable& controller() {
  static const SchemaTable t = {
      {.key = "variant",
       .access = choice({"printed", "corrected"}, [](auto& s, int) -> auto& { return s.controller.variant; })},
      {.key = "known", .access = nested<known>(),
       .written = [](const Scenario& s, int) { return !s.known.empty(); }},
  };
  return t;
}

const SchemaTable& known() {
  static const SchemaTable t = {
      {.key = "payload_mass",
       .access = member<std::optional<double>>([](auto& s, int) -> auto& { return s.known.payload_mass; }),
       .doc = "m_L [kg]"},
      {.key = "mass", .access = member<std::vector<double>>([](auto& s, int) -> auto& { return s.known.mass; }),
       .doc = "m_i [kg]", .written = [](const Scenario& s, int) { return !s.known.mass.empty(); }},
      {.key = "cable_length",
       .access = member<std::vector<double>>([](auto& s, int) -> auto& { return s.known.cable_length; }),
       .doc = "l_i [m]", .written = [](const Scenario& s, int) { return !s.known.cable_length.empty(); }},
      {.key = "max_thrust",
       .access = member<std::vector<double>>([](auto& s, int) -> auto& { return s.known.max_thrust; }),
       .doc = "F_Mi [N]", .written = [](const Scenario& s, int) { return !s.known.max_thrust.empty(); }},
      {.key = "attachment", .access = SchemaCustom{}, .doc = "r_i [m], payload frame",
       .written = [](const Scenario& s, int) { return !s.known.attachment.empty(); }},
  };
  return t;
}

const SchemaTable& obstacle() {
  static const SchemaTable t = {{.key = "center", .access = SchemaCustom{}},
                                {.key = "radius", .access = SchemaCustom{}},
                                {.key = "z", .access = SchemaCustom{}}};
  return t;
}

const SchemaTable& environment() {
  static const SchemaTable t = {
      {.key = "air_density", .access = member<double>([](auto& s, int) -> auto& { return s.model.air_density; }),
       .doc = "[kg/m^3]"},
      {.key = "wind", .access = SchemaCustom{},
       .written = [](const Scenario& s, int) { return s.environment.wind.enabled; }},
  };
  return t;
}

const SchemaTable& wind() {
  static const SchemaTable t = {{.key = "mean", .access = SchemaCustom{}},
                                {.key = "turbulence", .access = SchemaCustom{}},
                                {.key = "gusts", .access = SchemaCustom{}}};
  return t;
}

const SchemaTable& turbulence() {
  static const SchemaTable t = {
      {.key = "intensity", .access = SchemaCustom{}},     {.key = "wind_speed_6m", .access = SchemaCustom{}},
      {.key = "sigma", .access = SchemaCustom{}},         {.key = "scale_length", .access = SchemaCustom{}},
      {.key = "altitude", .access = SchemaCustom{}},      {.key = "transport_speed", .access = SchemaCustom{}}};
  return t;
}

const SchemaTable& gust() {
  static const SchemaTable t = {
      {.key = "time", .access = SchemaCustom{}},      {.key = "amplitude", .access = SchemaCustom{}},
      {.key = "direction", .access = SchemaCustom{}}, {.key = "duration", .access = SchemaCustom{}},
      {.key = "length", .access = SchemaCustom{}}};
  return t;
}

const SchemaTable& sensing() {
  static const SchemaTable t = {
      {.key = "payload", .access = SchemaCustom{},
       .written = [](const Scenario& s, int) { return s.sensing.payload.active(); }},
      {.key = "vehicles", .access = SchemaCustom{},
       .written = [](const Scenario& s, int) { return s.sensing.vehicles.active(); }},
      {.key = "cable_direction", .access = SchemaCustom{},
       .written = [](const Scenario& s, int) { return s.sensing.cable_direction.active(); }},
      {.key = "delay", .access = member<double>([](auto& s, int) -> auto& { return s.sensing.delay; }),
       .doc = "d [s]"},
      {.key = "rate", .access = member<double>([](auto& s, int) -> auto& { return s.sensing.rate; }),
       .doc = "[Hz], 0 = every control instant"},
  };
  return t;
}

const SchemaTable& body_noise() {
  static const SchemaTable t = {
      {.key = "position", .access = SchemaCustom{}, .doc = "[m]"},
      {.key = "velocity", .access = SchemaCustom{}, .doc = "world frame [m/s]"},
      {.key = "attitude", .access = SchemaCustom{}, .doc = "ZYX Euler angles [rad]"},
      {.key = "angular_rate", .access = SchemaCustom{}, .doc = "body frame [rad/s]"}};
  return t;
}

const SchemaTable& noise() {
  static const SchemaTable t = {{.key = "sigma", .access = SchemaCustom{}},
                                {.key = "bias", .access = SchemaCustom{}},
                                {.key = "bias_walk", .access = SchemaCustom{}}};
  return t;
}

const SchemaTable& actuators() {
  static const SchemaTable t = {
      {.key = "thrust_time_constant",
       .access = member<std::vector<double>>([](auto& s, int) -> auto& { return s.actuators.thrust_time_constant; }),
       .doc = "tau_F [s]",
       .written = [](const Scenario& s, int) { return !s.actuators.thrust_time_constant.empty(); }},
      {.key = "torque_time_constant",
       .access = member<std::vector<double>>([](auto& s, int) -> auto& { return s.actuators.torque_time_constant; }),
       .doc = "tau_tau [s]",
       .written = [](const Scenario& s, int) { return !s.actuators.torque_time_constant.empty(); }},
      {.key = "thrust_rate_limit",
       .access = member<std::vector<double>>([](auto& s, int) -> auto& { return s.actuators.thrust_rate_limit; }),
       .doc = "r [N/s]",
       .written = [](const Scenario& s, int) { return !s.actuators.thrust_rate_limit.empty(); }},
      {.key = "computation_delay",
       .access = member<double>([](auto& s, int) -> auto& { return s.actuators.computation_delay; }),
       .doc = "d_c [s]"},
  };
  return t;
}

const SchemaTable& event() {
  static const SchemaTable t = {
      {.key = "time", .access = SchemaCustom{}},
      {.key = "kind", .access = SchemaCustom{}},
      {.key = "uav", .access = SchemaCustom{}},
      {.key = "fraction", .access = SchemaCustom{}}};
  return t;
}

std::string_view retired(std::string_view path) {
  struct Retired {
    std::string_view path, why;
  };
  static constexpr Retired kRetired[] = {
      {"controller.a0_Ji",
       "C10's prediction-error law replaced C6's gradient, which a0_Ji normalised "
       "(docs/paper-notes.md, C10)"},
  };
  for (const Retired& r : kRetired)
    if (r.path == path) return r.why;
  return {};
}

std::vector<std::string> keys(const SchemaTable& table) {
  std::vector<std::string> out;
  out.reserve(table.size());
  for (const SchemaField& f : table) out.push_back(f.key);
  return out;
}

const SchemaField& field(const SchemaTable& table, std::string_view key) {
  for (const SchemaField& f : table)
    if (f.key == key) return f;
  throw std::logic_error(fmt::format("scenario schema: no key '{}'", key));
}

std::string flow_value(const SchemaField& f, const Scenario& s, int i) {
  struct Visitor {
    const Scenario& s;
    int i;
    std::string operator()(const SchemaCustom&) const { return {}; }
    std::string operator()(const SchemaNested&) const { return {}; }
    std::string operator()(const SchemaChoice& c) const {
      return c.options[static_cast<std::size_t>(c.read(s, i))];
    }
    std::string operator()(const SchemaMember<double>& m) const { return num(m.read(s, i)); }
    std::string operator()(const SchemaMember<int>& m) const { return fmt::format("{}", m.read(s, i)); }
    std::string operator()(const SchemaMember<std::uint64_t>& m) const {
      return fmt::format("{}", m.read(s, i));
    }
    std::string operator()(const SchemaMember<Vec3>& m) const { return vec(m.read(s, i)); }
    std::string operator()(const SchemaMember<Mat3>& m) const { return inertia_flow(m.read(s, i)); }
    std::string operator()(const SchemaMember<std::vector<double>>& m) const {
      const std::vector<double>& v = m.read(s, i);
      if (v.size() == 1) return num(v[0]);
      std::string out;
      for (double x : v) out += (out.empty() ? "" : ", ") + num(x);
      return "[" + out + "]";
    }
    std::string operator()(const SchemaMember<std::optional<double>>& m) const {
      const std::optional<double>& v = m.read(s, i);
      return v ? num(*v) : std::string();
    }
  };
  return std::visit(Visitor{s, i}, f.access);
}

bool same_value(const SchemaField& f, const Scenario& s, int i, int j) {
  return std::visit(
      [&](const auto& a) -> bool {
        using A = std::decay_t<decltype(a)>;
        if constexpr (std::is_same_v<A, SchemaCustom> || std::is_same_v<A, SchemaNested>) return true;
        else return a.read(s, i) == a.read(s, j);
      },
      f.access);
}

}  // namespace schema
}  // namespace cotrans::io
