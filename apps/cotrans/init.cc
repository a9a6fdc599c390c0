// `cotrans init N [--out FILE]`: writes a ready, commented scenario for a team of N
// quadrotors, made by the formation generator (include/cotrans/formation.h). The file maps
// back onto exactly the generated Scenario (io::load_scenario_file; tested in
// src/formation_test.cc): numbers are written in their shortest round-trip form.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "cotrans/formation.h"
#include "cotrans/version.h"
#include "io/atomic_file.h"
#include "io/scenario_schema.h"

namespace cotrans::cli {
namespace {

using io::SchemaField;
using io::SchemaNested;
using io::SchemaTable;
namespace schema = io::schema;

std::string num(double v) { return fmt::format("{}", v); }
// A YAML double-quoted scalar (JSON string syntax is valid YAML).
std::string quoted(const std::string& s) { return nlohmann::json(s).dump(); }

// The keys, values and comments come from the file format's tables (io/scenario_schema.h);
// which keys are written, in which order and with which extra remarks is this file's choice.
const std::string& doc(const SchemaTable& table, std::string_view key) {
  return schema::field(table, key).doc;
}
// "key: value" of vehicle i.
std::string entry(const SchemaTable& table, std::string_view key, const Scenario& s, int i = 0) {
  return fmt::format("{}: {}", key, schema::flow_value(schema::field(table, key), s, i));
}
// "{key: value, ...}" of the given keys.
std::string flow(const SchemaTable& table, const std::vector<std::string>& keys, const Scenario& s) {
  std::string out;
  for (const std::string& k : keys) out += (out.empty() ? "" : ", ") + entry(table, k, s);
  return "{" + out + "}";
}
const SchemaTable& nested_table(const SchemaTable& table, std::string_view key) {
  return std::get<SchemaNested>(schema::field(table, key).access).table();
}

// The text of the file, a section at a time.
class YamlText {
 public:
  explicit YamlText(const Scenario& s) : s_(s) {}
  void header(const TeamSpec& spec, const FormationSurvey& survey);
  void payload();
  void quadrotors();
  void simulation();
  void reference();
  void constraints_and_controller();
  const std::string& text() const { return y_; }

 private:
  void line(const std::string& text) { y_ += text + "\n"; }
  // "text   # comment" with the comment at column 40 (or one space after a long text).
  void note(const std::string& text, const std::string& comment) {
    const size_t pad = text.size() < 38 ? 38 - text.size() : 1;
    line(text + std::string(pad, ' ') + "# " + comment);
  }
  // "  key: value   # its doc" of a table's entry (vehicle i).
  void documented(const SchemaTable& table, std::string_view key, const std::string& indent,
                  const std::string& extra = "", int i = 0) {
    note(indent + entry(table, key, s_, i), doc(table, key) + extra);
  }

  const Scenario& s_;
  std::string y_;
};

void YamlText::header(const TeamSpec& spec, const FormationSurvey& survey) {
  const Scenario& s = s_;
  const int N = s.model.num_uavs();
  line(fmt::format("# {} quadrotors carrying one {} payload on {} m cables, made by `cotrans init {}`",
                   N, spec.shape == TeamSpec::Shape::kBox ? "box" : "prism", num(s.model.quadrotors[0].cable_length), N));
  line(fmt::format("# (cotrans {}, the formation generator of include/cotrans/formation.h).", kVersion));
  line("# Units SI, z points down (altitudes are negative z), ZYX Euler angles in rad.");
  line("# The format is described in docs/scenario.md; `cotrans run FILE` flies it.");
  line("#");
  line("# How it was made:");
  line("#  - attachment points: evenly spaced by arc length on the rim of the payload's top face,");
  line("#    the first on the +x axis; payload inertia: the uniform solid of the shape;");
  line("#  - team and cables: Section V's vehicles (1 kg, 75 N) and 2.5 m cables;");
  line(fmt::format("#  - formation: balanced, spread {} (cable directions from the allocation (35)",
                   num(s.reference.formation.spread)));
  line("#    of the reference wrench, leaned outward by an internal force). Along the reference");
  line(fmt::format("#    the cables lean at most {:.1f} deg from vertical, the smallest tension is "
                   "{:.2f} N,",
                   survey.max_cable_angle * 180.0 / M_PI, survey.min_tension));
  line(fmt::format("#    holding the formation takes at most {:.0f} % of the thrust limit, and the",
                   100.0 * survey.max_thrust_ratio));
  line(fmt::format("#    closest UAVs (quadrotors[{}] and [{}]) are {:.3f} m apart (t = {:.2f} s);",
                   survey.min_pair_i, survey.min_pair_j, survey.min_distance,
                   survey.min_distance_time));
  line("#  - initial state: every body exactly on its reference at t = 0, with the reference's");
  line("#    velocities, each UAV tilted so that its thrust holds the formation;");
  line("#  - funnels: tracking start 1 m (+ twice any initial offset), end 0.2 m, rate 0.4 1/s;");
  line("#    separation upper start 1 m, end 0.2 m, rate 0.1 1/s; separation lower start");
  line(fmt::format("#    min(1 m, closest distance - clearance {} m), end 0.2 m, rate 0.15 1/s, so two",
                   num(clearance_of(spec))));
  line("#    UAVs on the lower edge of their funnel stay at least the clearance apart.");
}

void YamlText::payload() {
  const SchemaTable& top = schema::top();
  const SchemaTable& p = schema::payload();
  line("");
  line(entry(top, "gravity", s_));
  documented(top, "duration", "");
  line("");
  line("payload:");
  documented(p, "mass", "  ");
  documented(p, "inertia", "  ");
  documented(p, "position", "  ", " = p_dL(0)");
  documented(p, "euler", "  ");
  documented(p, "velocity", "  ", " = p_dL'(0)");
  documented(p, "angular_velocity", "  ");
  const PayloadShape& shape = s_.payload_shape;
  if (shape.kind == PayloadShape::Kind::kBox) {
    note(fmt::format("  shape: {{box: [{}, {}, {}]}}", num(shape.box_sides.x()), num(shape.box_sides.y()),
                     num(shape.box_sides.z())), doc(p, "shape"));
  } else if (shape.kind == PayloadShape::Kind::kPrism) {
    std::string v;
    for (const Eigen::Vector2d& x : shape.vertices)
      v += fmt::format("{}[{}, {}]", v.empty() ? "" : ", ", num(x.x()), num(x.y()));
    note(fmt::format("  shape: {{prism: {{vertices: [{}], height: {}}}}}", v, num(shape.height)),
         doc(p, "shape"));
  }
}

// The shared values once in quadrotor_defaults (vehicle 0's), then each vehicle's own.
void YamlText::quadrotors() {
  const SchemaTable& q = schema::quadrotor();
  const std::vector<std::string> shared = {"mass", "inertia", "max_thrust", "cable_length"};
  line("");
  note("quadrotor_defaults:", doc(schema::top(), "quadrotor_defaults"));
  for (const std::string& k : shared) documented(q, k, "  ");
  line("");
  note("quadrotors:", "attachment = r_i (payload frame); cable_direction =");
  note("", "e_di(0) (world, UAV -> attachment point); euler,");
  note("", "velocity, angular_velocity: the UAV at t = 0");
  for (int i = 0; i < s_.model.num_uavs(); ++i) {
    line("  - " + entry(q, "attachment", s_, i));
    for (const std::string& k : shared)
      if (!schema::same_value(schema::field(q, k), s_, i, 0)) line("    " + entry(q, k, s_, i));
    for (const char* k : {"cable_direction", "euler", "velocity", "angular_velocity"})
      line("    " + entry(q, k, s_, i));
  }
}

void YamlText::reference() {
  const SchemaTable& r = schema::reference();
  const ReferenceSpec& ref = s_.reference;
  auto three = [](const std::array<std::string, 3>& e) {
    return fmt::format("[{}, {}, {}]", quoted(e[0]), quoted(e[1]), quoted(e[2]));
  };
  line("");
  line("reference:");
  note("  payload_position: " + three(ref.payload_position), doc(r, "payload_position"));
  note("  payload_euler: " + three(ref.payload_euler), doc(r, "payload_euler"));
  if (ref.uav_yaw.size() == 1) {
    note(fmt::format("  uav_yaw: {}", quoted(ref.uav_yaw[0])), doc(r, "uav_yaw") + ", every vehicle");
  } else {
    std::string v;
    for (const std::string& e : ref.uav_yaw) v += (v.empty() ? "" : ", ") + quoted(e);
    line(fmt::format("  uav_yaw: [{}]", v));
  }
  const SchemaTable& f = schema::formation();
  if (ref.formation.rule == FormationRule::kBalanced) {
    note("  formation:", "balanced: cables from the reference wrench");
    line("    " + entry(f, "rule", s_));
    documented(f, "spread", "    ");
    documented(f, "filter_bandwidth", "    ");
    line("    " + entry(f, "filter_order", s_));
    if (ref.formation.nominal_inertia != Mat3::Zero()) line("    " + entry(f, "nominal_inertia", s_));
  } else {
    line("  formation: " + flow(f, {"rule", "phi", "lookahead", "hover_distance"}, s_));
  }
}

void YamlText::simulation() {
  line("");
  line("simulation: " +
       flow(schema::simulation(), {"integrator", "dt", "control_rate", "mode", "output_rate"}, s_));
}

void YamlText::constraints_and_controller() {
  const SchemaTable& top = schema::top();
  line("");
  // The families aligned: "  payload:          {start: ..., end: ..., rate: ...}".
  const SchemaTable& c = schema::constraints();
  size_t width = 0;
  for (const SchemaField& family : c) width = std::max(width, family.key.size() + 2);
  note("constraints:", doc(top, "constraints"));
  for (const SchemaField& family : c) {
    const SchemaTable& bound = nested_table(c, family.key);
    note(fmt::format("  {:<{}}{}", family.key + ":", width, flow(bound, schema::keys(bound), s_)), family.doc);
  }
  line("");
  note("controller: " + flow(schema::controller(), {"variant"}, s_), doc(top, "controller"));
}

std::string scenario_yaml(const Scenario& s, const TeamSpec& spec, const FormationSurvey& survey) {
  YamlText y(s);
  y.header(spec, survey);
  y.payload();
  y.quadrotors();
  y.simulation();
  y.reference();
  y.constraints_and_controller();
  return y.text();
}

}  // namespace

int cmd_init(const InitOptions& options) {
  TeamSpec spec;
  spec.num_uavs = options.num_uavs;
  if (options.shape == "prism") spec.shape = TeamSpec::Shape::kPrism;
  if (options.spread) spec.formation.spread = *options.spread;
  scale_payload_to_team(spec);  // N > 8: a larger prism payload (formation.h)
  std::string error;
  const std::optional<Scenario> s = generate_scenario(spec, &error);
  if (!s) {
    fmt::print(stderr, "cotrans init: error: {}\n", error);
    return kExitBadInput;
  }
  FormationSurvey survey;
  if (!survey_formation(*s, survey, &error)) {
    fmt::print(stderr, "cotrans init: error: {}\n", error);
    return kExitBadInput;
  }
  for (const std::string& w : s->warnings) fmt::print(stderr, "cotrans init: warning: {}\n", w);
  const std::string text = scenario_yaml(*s, spec, survey);
  if (options.out.empty()) {
    fmt::print("{}", text);
    return kExitOk;
  }
  std::error_code ec;
  if (std::filesystem::exists(options.out, ec) && !options.force) {
    fmt::print(stderr, "cotrans init: error: {} exists; give --force to replace it\n", options.out);
    return kExitBadInput;
  }
  if (!io::write_file_atomic(options.out, text, &error)) {
    fmt::print(stderr, "cotrans init: error: {}: {}\n", options.out, error);
    return kExitBadInput;
  }
  return kExitOk;
}

}  // namespace cotrans::cli
