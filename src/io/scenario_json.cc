#include "io/scenario_json.h"

#include <string>
#include <vector>

namespace cotrans::io {

namespace {

using json = nlohmann::ordered_json;

json vec(const Vec3& v) { return json::array({v[0], v[1], v[2]}); }
json vec2(const Eigen::Vector2d& v) { return json::array({v[0], v[1]}); }

json inertia(const Mat3& J) {
  Mat3 off = J;
  off.diagonal().setZero();
  if (off.isZero(0.0)) return vec(J.diagonal());
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(vec(J.row(r).transpose()));
  return rows;
}

json bound(const BoundSpec& b) { return json{{"start", b.start}, {"end", b.end}, {"rate", b.rate}}; }

json wind_json(const WindSpec& w) {
  json out;
  out["mean"] = json::array({w.mean[0], w.mean[1], w.mean[2]});
  if (w.turbulence) {
    const TurbulenceSpec& t = *w.turbulence;
    json tj = json::object();
    if (t.sigma) tj["sigma"] = vec(*t.sigma);
    if (t.wind_speed_6m) tj["wind_speed_6m"] = *t.wind_speed_6m;
    if (t.scale_length) tj["scale_length"] = vec(*t.scale_length);
    if (t.altitude) tj["altitude"] = *t.altitude;
    if (t.transport_speed) tj["transport_speed"] = *t.transport_speed;
    out["turbulence"] = tj;
  }
  json gusts = json::array();
  for (const GustSpec& g : w.gusts) {
    json gj{{"time", g.time}, {"amplitude", g.amplitude}};
    if (g.direction) gj["direction"] = vec(*g.direction);
    if (g.duration) gj["duration"] = *g.duration;
    if (g.length) gj["length"] = *g.length;
    gusts.push_back(gj);
  }
  out["gusts"] = gusts;
  return out;
}

// One value per vehicle: a number when one value stands for every vehicle.
json per_vehicle(const std::vector<double>& v) {
  if (v.size() == 1) return v[0];
  return v;
}

// A quantity's errors in their full form (sigma, bias, bias_walk), so that a sweep's scale
// of the block multiplies every one of them.
json noise_json(const QuantityNoise& q) {
  return json{{"sigma", q.sigma}, {"bias", vec(q.bias)}, {"bias_walk", q.bias_walk}};
}

json body_noise_json(const BodyNoise& b) {
  json out = json::object();
  if (b.position.active()) out["position"] = noise_json(b.position);
  if (b.velocity.active()) out["velocity"] = noise_json(b.velocity);
  if (b.attitude.active()) out["attitude"] = noise_json(b.attitude);
  if (b.angular_rate.active()) out["angular_rate"] = noise_json(b.angular_rate);
  return out;
}

json sensing_json(const SensingSpec& g) {
  json out = json::object();
  if (g.payload.active()) out["payload"] = body_noise_json(g.payload);
  if (g.vehicles.active()) out["vehicles"] = body_noise_json(g.vehicles);
  if (g.cable_direction.active()) out["cable_direction"] = noise_json(g.cable_direction);
  out["delay"] = g.delay;
  out["rate"] = g.rate;
  return out;
}

json actuators_json(const ActuatorSpec& a) {
  json out = json::object();
  if (!a.thrust_time_constant.empty()) out["thrust_time_constant"] = per_vehicle(a.thrust_time_constant);
  if (!a.torque_time_constant.empty()) out["torque_time_constant"] = per_vehicle(a.torque_time_constant);
  if (!a.thrust_rate_limit.empty()) out["thrust_rate_limit"] = per_vehicle(a.thrust_rate_limit);
  out["computation_delay"] = a.computation_delay;
  return out;
}

json events_json(const std::vector<Event>& events) {
  json out = json::array();
  for (const Event& e : events) {
    json ej{{"time", e.time}, {"kind", event_kind_name(e.kind)}, {"uav", e.uav + 1}};
    if (e.kind == Event::Kind::kThrustLoss) ej["fraction"] = e.fraction;
    out.push_back(ej);
  }
  return out;
}

json known_json(const KnownModel& k) {
  json out = json::object();
  if (k.payload_mass) out["payload_mass"] = *k.payload_mass;
  if (!k.mass.empty()) out["mass"] = per_vehicle(k.mass);
  if (!k.cable_length.empty()) out["cable_length"] = per_vehicle(k.cable_length);
  if (!k.max_thrust.empty()) out["max_thrust"] = per_vehicle(k.max_thrust);
  if (!k.attachment.empty()) {
    json a = json::array();
    for (const Vec3& r : k.attachment) a.push_back(vec(r));
    out["attachment"] = a;
  }
  return out;
}

}  // namespace

json scenario_to_json(const Scenario& s) {
  const Model& m = s.model;
  const InitialCondition& ic = s.initial;
  const int N = m.num_uavs();
  json j;
  j["gravity"] = m.gravity;
  j["duration"] = s.duration;

  json payload;
  payload["mass"] = m.payload.mass;
  payload["inertia"] = inertia(m.payload.inertia);
  payload["position"] = vec(ic.payload_position);
  payload["euler"] = vec(ic.payload_euler);
  payload["velocity"] = vec(ic.payload_velocity);
  payload["angular_velocity"] = vec(ic.payload_angular_velocity);
  const PayloadShape& shape = s.payload_shape;
  if (shape.kind == PayloadShape::Kind::kBox) {
    payload["shape"] = json{{"box", vec(shape.box_sides)}};
  } else if (shape.kind == PayloadShape::Kind::kPrism) {
    json vertices = json::array();
    for (const auto& v : shape.vertices) vertices.push_back(vec2(v));
    payload["shape"] = json{{"prism", json{{"vertices", vertices}, {"height", shape.height}}}};
  }
  // Drag and wind keys appear when they are on (the still-air file stays as it was); with
  // wind the payload's drag is always written, since its default depends on the shape.
  const bool wind = s.environment.wind.enabled;
  if (wind || m.payload.drag_area != Vec3::Zero()) payload["drag"] = vec(m.payload.drag_area);
  j["payload"] = payload;

  auto at = [](const std::vector<Vec3>& v, int i) {
    return i < static_cast<int>(v.size()) ? v[i] : Vec3::Zero().eval();
  };
  json quads = json::array();
  for (int i = 0; i < N; ++i) {
    const QuadrotorModel& q = m.quadrotors[i];
    json e;
    e["mass"] = q.mass;
    e["inertia"] = inertia(q.inertia);
    e["max_thrust"] = q.max_thrust;
    e["cable_length"] = q.cable_length;
    e["attachment"] = vec(q.attachment);
    e["cable_direction"] = vec(at(ic.cable_direction, i));
    e["euler"] = vec(at(ic.uav_euler, i));
    e["velocity"] = vec(at(ic.uav_velocity, i));
    e["angular_velocity"] = vec(at(ic.uav_angular_velocity, i));
    if (q.rotor)
      e["rotor"] = json{{"arm_length", q.rotor->arm_length},
                        {"thrust_factor", q.rotor->thrust_factor},
                        {"drag_factor", q.rotor->drag_factor},
                        {"max_speed", q.rotor->max_speed}};
    if (q.drag_area != Vec3::Zero()) e["drag"] = vec(q.drag_area);
    if (q.rotor_drag != 0.0) e["rotor_drag"] = q.rotor_drag;
    quads.push_back(e);
  }
  j["quadrotors"] = quads;

  const CableSettings& c = m.cables;
  j["cables"] = json{{"model", c.kind == CableKind::kRigid ? "rigid" : "elastic"},
                     {"stiffness", c.stiffness},
                     {"damping", c.damping},
                     {"baumgarte_rate", c.baumgarte_rate},
                     {"slack_threshold", c.slack_threshold}};

  const IntegratorSettings& g = s.integrator;
  j["simulation"] = json{{"integrator", g.kind == IntegratorKind::kRk4 ? "rk4" : "dopri5"},
                         {"dt", g.dt},
                         {"rtol", g.rtol},
                         {"atol", g.atol},
                         {"control_rate", s.simulation.control_rate},
                         {"mode", s.simulation.mode == ControlMode::kZoh ? "zoh" : "continuous"},
                         {"output_rate", s.simulation.output_rate}};

  const ReferenceSpec& r = s.reference;
  json ref;
  ref["payload_position"] = r.payload_position;
  ref["payload_euler"] = r.payload_euler;
  if (r.uav_yaw.size() == 1) ref["uav_yaw"] = r.uav_yaw[0];
  else ref["uav_yaw"] = r.uav_yaw;
  const FormationSpec& f = r.formation;
  ref["formation"] = json{{"rule", f.rule == FormationRule::kLookahead ? "lookahead" : "balanced"},
                          {"phi", f.phi},
                          {"lookahead", f.lookahead},
                          {"spread", f.spread},
                          {"nominal_inertia", inertia(f.nominal_inertia)},
                          {"hover_distance", f.hover_distance},
                          {"filter_bandwidth", f.filter_bandwidth},
                          {"filter_order", f.filter_order},
                          {"start", f.start == FormationSpec::Start::kInitial ? "initial" : "balanced"},
                          {"start_blend_time", f.start_blend_time}};
  j["reference"] = ref;

  const ConstraintSpec& k = s.constraints;
  j["constraints"] = json{{"payload", bound(k.payload)},
                          {"uav", bound(k.uav)},
                          {"separation_upper", bound(k.separation_upper)},
                          {"separation_lower", bound(k.separation_lower)}};

  json ctl;
  ctl["variant"] = s.controller.variant == ControllerVariant::kPrinted ? "printed" : "corrected";
  for_each_controller_param(s.controller, [&](std::string_view key, const std::vector<double>& v) {
    if (v.size() == 1) ctl[std::string(key)] = v[0];
    else ctl[std::string(key)] = v;
  });
  if (!s.known.empty()) ctl["known"] = known_json(s.known);
  j["controller"] = ctl;

  json obstacles = json::array();
  for (const Obstacle& o : s.obstacles)
    obstacles.push_back(json{{"center", vec2(o.center)},
                             {"radius", o.radius},
                             {"z", json::array({o.z_min, o.z_max})}});
  j["obstacles"] = obstacles;
  j["disturbance_seed"] = s.disturbance_seed;
  if (wind || m.air_density != Model{}.air_density) {
    json env;
    env["air_density"] = m.air_density;
    if (wind) env["wind"] = wind_json(s.environment.wind);
    j["environment"] = env;
  }
  // The disturbed world's other blocks, when on (still-air, ideal files stay as they were).
  if (s.sensing.enabled()) j["sensing"] = sensing_json(s.sensing);
  if (s.actuators.enabled()) j["actuators"] = actuators_json(s.actuators);
  if (!s.events.empty()) j["events"] = events_json(s.events);
  return j;
}

json scenario_provenance_json(const Scenario& s) {
  json j;
  j["name"] = s.name;
  j["source"] = s.source;
  j["warnings"] = s.warnings;
  j["scenario"] = scenario_to_json(s);
  return j;
}

}  // namespace cotrans::io
