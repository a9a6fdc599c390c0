// The resolved scenario as JSON: the tables of io/scenario_schema.h in order, structured
// values (shapes, wind, noise, events...) by their own rules below.
#include "io/scenario_json.h"

#include <cstddef>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "io/scenario_schema.h"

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

json events_json(const std::vector<Event>& events) {
  json out = json::array();
  for (const Event& e : events) {
    json ej{{"time", e.time}, {"kind", event_kind_name(e.kind)}, {"uav", e.uav + 1}};
    if (e.kind == Event::Kind::kThrustLoss) ej["fraction"] = e.fraction;
    out.push_back(ej);
  }
  return out;
}

// Writes a value of the schema (scenario_schema.h) as JSON.
struct ValueJson {
  const Scenario& s;
  int i;
  json operator()(const SchemaCustom&) const { return nullptr; }
  json operator()(const SchemaNested&) const { return nullptr; }
  json operator()(const SchemaChoice& c) const {
    return c.options[static_cast<std::size_t>(c.read(s, i))];
  }
  json operator()(const SchemaMember<Vec3>& m) const { return vec(m.read(s, i)); }
  json operator()(const SchemaMember<Mat3>& m) const { return inertia(m.read(s, i)); }
  json operator()(const SchemaMember<std::vector<double>>& m) const { return per_vehicle(m.read(s, i)); }
  json operator()(const SchemaMember<std::optional<double>>& m) const { return *m.read(s, i); }
  template <class V>
  json operator()(const SchemaMember<V>& m) const {
    return m.read(s, i);
  }
};

// The custom values (SchemaCustom), by key path; nothing for a key it does not write.
std::optional<json> custom_json(const std::string& path, const Scenario& s);

// A mapping of the schema in table order: the keys whose `written` holds, an unset optional
// left out, nested tables and custom values written by their own rules.
json table_json(const SchemaTable& table, const std::string& path, const Scenario& s, int i) {
  json out = json::object();
  for (const SchemaField& f : table) {
    if (f.written && !f.written(s, i)) continue;
    const std::string p = path.empty() ? f.key : path + "." + f.key;
    if (const auto* n = std::get_if<SchemaNested>(&f.access)) {
      out[f.key] = table_json(n->table(), p, s, i);
    } else if (std::holds_alternative<SchemaCustom>(f.access)) {
      if (auto v = custom_json(p, s)) out[f.key] = std::move(*v);
    } else if (const auto* o = std::get_if<SchemaMember<std::optional<double>>>(&f.access);
               o && !o->read(s, i)) {
      continue;
    } else {
      out[f.key] = std::visit(ValueJson{s, i}, f.access);
    }
  }
  return out;
}

json shape_json(const PayloadShape& shape) {
  if (shape.kind == PayloadShape::Kind::kBox) return json{{"box", vec(shape.box_sides)}};
  json vertices = json::array();
  for (const auto& v : shape.vertices) vertices.push_back(vec2(v));
  return json{{"prism", json{{"vertices", vertices}, {"height", shape.height}}}};
}

json quadrotors_json(const Scenario& s) {
  json quads = json::array();
  for (int i = 0; i < s.model.num_uavs(); ++i)
    quads.push_back(table_json(schema::quadrotor(), "quadrotors[]", s, i));
  return quads;
}

// The variant, then every gain (a number for payload keys, a list of N per vehicle), then
// what the controller is told.
json controller_json(const Scenario& s) {
  json ctl;
  ctl["variant"] = std::visit(ValueJson{s, 0}, schema::field(schema::controller(), "variant").access);
  for_each_controller_param(s.controller, [&](std::string_view key, const std::vector<double>& v) {
    if (v.size() == 1) ctl[std::string(key)] = v[0];
    else ctl[std::string(key)] = v;
  });
  const SchemaField& known = schema::field(schema::controller(), "known");
  if (known.written(s, 0)) ctl["known"] = table_json(schema::known(), "controller.known", s, 0);
  return ctl;
}

json obstacles_json(const std::vector<Obstacle>& obstacles) {
  json out = json::array();
  for (const Obstacle& o : obstacles)
    out.push_back(json{{"center", vec2(o.center)},
                       {"radius", o.radius},
                       {"z", json::array({o.z_min, o.z_max})}});
  return out;
}

std::optional<json> custom_json(const std::string& path, const Scenario& s) {
  const ReferenceSpec& r = s.reference;
  if (path == "payload.shape") {
    if (s.payload_shape.kind == PayloadShape::Kind::kNone) return std::nullopt;
    return shape_json(s.payload_shape);
  }
  // Drag appears when it is on (the still-air file stays as it was); with wind the payload's
  // drag is always written, since its default depends on the shape.
  if (path == "payload.drag") {
    if (!s.environment.wind.enabled && s.model.payload.drag_area == Vec3::Zero()) return std::nullopt;
    return vec(s.model.payload.drag_area);
  }
  if (path == "quadrotors") return quadrotors_json(s);
  if (path == "reference.payload_position") return r.payload_position;
  if (path == "reference.payload_euler") return r.payload_euler;
  if (path == "reference.uav_yaw") return r.uav_yaw.size() == 1 ? json(r.uav_yaw[0]) : json(r.uav_yaw);
  if (path == "controller") return controller_json(s);
  if (path == "controller.known.attachment") {
    json a = json::array();
    for (const Vec3& x : s.known.attachment) a.push_back(vec(x));
    return a;
  }
  if (path == "obstacles") return obstacles_json(s.obstacles);
  if (path == "environment.wind") return wind_json(s.environment.wind);
  if (path == "sensing.payload") return body_noise_json(s.sensing.payload);
  if (path == "sensing.vehicles") return body_noise_json(s.sensing.vehicles);
  if (path == "sensing.cable_direction") return noise_json(s.sensing.cable_direction);
  if (path == "events") return events_json(s.events);
  return std::nullopt;  // quadrotor_defaults: the dump writes every vehicle in full
}

}  // namespace

json scenario_to_json(const Scenario& s) { return table_json(schema::top(), "", s, 0); }

json scenario_provenance_json(const Scenario& s) {
  json j;
  j["name"] = s.name;
  j["source"] = s.source;
  j["warnings"] = s.warnings;
  j["scenario"] = scenario_to_json(s);
  return j;
}

}  // namespace cotrans::io
