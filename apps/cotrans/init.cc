// `cotrans init N [--out FILE]`: writes a ready, commented scenario for a team of N
// quadrotors, made by the formation generator (include/cotrans/formation.h). The file maps
// back onto exactly the generated Scenario (io::load_scenario_file; tested in
// src/formation_test.cc): numbers are written in their shortest round-trip form.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "cotrans/formation.h"
#include "cotrans/version.h"
#include "io/atomic_file.h"

namespace cotrans::cli {
namespace {

std::string num(double v) { return fmt::format("{}", v); }
std::string vec(const Vec3& v) { return fmt::format("[{}, {}, {}]", num(v.x()), num(v.y()), num(v.z())); }
// A YAML double-quoted scalar (JSON string syntax is valid YAML).
std::string quoted(const std::string& s) { return nlohmann::json(s).dump(); }

std::string inertia(const Mat3& J) {
  const bool diagonal = J(0, 1) == 0.0 && J(0, 2) == 0.0 && J(1, 2) == 0.0 && J(1, 0) == 0.0 &&
                        J(2, 0) == 0.0 && J(2, 1) == 0.0;
  if (diagonal) return vec(J.diagonal());
  return fmt::format("[{}, {}, {}]", vec(J.row(0).transpose()), vec(J.row(1).transpose()),
                     vec(J.row(2).transpose()));
}

std::string bound(const BoundSpec& b) {
  return fmt::format("{{start: {}, end: {}, rate: {}}}", num(b.start), num(b.end), num(b.rate));
}

std::string scenario_yaml(const Scenario& s, const TeamSpec& spec, const FormationSurvey& survey) {
  const int N = s.model.num_uavs();
  const QuadrotorModel& q0 = s.model.quadrotors[0];
  const InitialCondition& ic = s.initial;
  const FormationSpec& f = s.reference.formation;
  std::string y;
  auto line = [&](const std::string& text) { y += text + "\n"; };
  // "text   # comment" with the comment at column 40 (or one space after a long text).
  auto note = [&](const std::string& text, const std::string& comment) {
    const size_t pad = text.size() < 38 ? 38 - text.size() : 1;
    line(text + std::string(pad, ' ') + "# " + comment);
  };

  line(fmt::format("# {} quadrotors carrying one {} payload on {} m cables, made by `cotrans init {}`",
                   N, spec.shape == TeamSpec::Shape::kBox ? "box" : "prism", num(q0.cable_length), N));
  line(fmt::format("# (cotrans {}, the formation generator of include/cotrans/formation.h).", kVersion));
  line("# Units SI, z points down (altitudes are negative z), ZYX Euler angles in rad.");
  line("# The format is described in docs/scenario.md; `cotrans run FILE` flies it.");
  line("#");
  line("# How it was made:");
  line("#  - attachment points: evenly spaced by arc length on the rim of the payload's top face,");
  line("#    the first on the +x axis; payload inertia: the uniform solid of the shape;");
  line("#  - team and cables: Section V's vehicles (1 kg, 75 N) and 2.5 m cables;");
  line(fmt::format("#  - formation: balanced, spread {} (cable directions from the allocation (35)",
                   num(f.spread)));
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
                   num(spec.clearance)));
  line("#    UAVs on the lower edge of their funnel stay at least the clearance apart.");
  line("");
  line(fmt::format("gravity: {}", num(s.model.gravity)));
  note(fmt::format("duration: {}", num(s.duration)), "simulated time [s]");
  line("");
  line("payload:");
  note(fmt::format("  mass: {}", num(s.model.payload.mass)), "m_L [kg]");
  note(fmt::format("  inertia: {}", inertia(s.model.payload.inertia)), "J_L [kg m^2], payload frame");
  note(fmt::format("  position: {}", vec(ic.payload_position)), "p_L(0) [m] = p_dL(0)");
  note(fmt::format("  euler: {}", vec(ic.payload_euler)), "Theta_L(0) [rad]");
  note(fmt::format("  velocity: {}", vec(ic.payload_velocity)), "p_L'(0) [m/s] = p_dL'(0)");
  note(fmt::format("  angular_velocity: {}", vec(ic.payload_angular_velocity)), "w_L(0) [rad/s], body frame");
  const PayloadShape& shape = s.payload_shape;
  if (shape.kind == PayloadShape::Kind::kBox) {
    note(fmt::format("  shape: {{box: {}}}", vec(shape.box_sides)), "drawing only");
  } else if (shape.kind == PayloadShape::Kind::kPrism) {
    std::string v;
    for (const Eigen::Vector2d& p : shape.vertices)
      v += fmt::format("{}[{}, {}]", v.empty() ? "" : ", ", num(p.x()), num(p.y()));
    note(fmt::format("  shape: {{prism: {{vertices: [{}], height: {}}}}}", v,
                     num(shape.height)), "drawing only");
  }
  line("");
  note("quadrotor_defaults:", "every vehicle unless its entry says otherwise");
  note(fmt::format("  mass: {}", num(q0.mass)), "m_i [kg]");
  note(fmt::format("  inertia: {}", inertia(q0.inertia)), "J_i [kg m^2]");
  note(fmt::format("  max_thrust: {}", num(q0.max_thrust)), "F_Mi [N]");
  note(fmt::format("  cable_length: {}", num(q0.cable_length)), "l_i [m]");
  line("");
  note("quadrotors:", "attachment = r_i (payload frame); cable_direction =");
  note("", "e_di(0) (world, UAV -> attachment point); euler,");
  note("", "velocity, angular_velocity: the UAV at t = 0");
  for (int i = 0; i < N; ++i) {
    const size_t ui = static_cast<size_t>(i);
    const QuadrotorModel& q = s.model.quadrotors[ui];
    line(fmt::format("  - attachment: {}", vec(q.attachment)));
    if (q.mass != q0.mass) line(fmt::format("    mass: {}", num(q.mass)));
    if (q.inertia != q0.inertia) line(fmt::format("    inertia: {}", inertia(q.inertia)));
    if (q.max_thrust != q0.max_thrust) line(fmt::format("    max_thrust: {}", num(q.max_thrust)));
    if (q.cable_length != q0.cable_length) line(fmt::format("    cable_length: {}", num(q.cable_length)));
    line(fmt::format("    cable_direction: {}", vec(ic.cable_direction[ui])));
    line(fmt::format("    euler: {}", vec(ic.uav_euler[ui])));
    line(fmt::format("    velocity: {}", vec(ic.uav_velocity[ui])));
    line(fmt::format("    angular_velocity: {}", vec(ic.uav_angular_velocity[ui])));
  }
  line("");
  const IntegratorSettings& g = s.integrator;
  line(fmt::format("simulation: {{integrator: {}, dt: {}, control_rate: {}, mode: {}, output_rate: {}}}",
                   g.kind == IntegratorKind::kRk4 ? "rk4" : "dopri5", num(g.dt),
                   num(s.simulation.control_rate),
                   s.simulation.mode == ControlMode::kZoh ? "zoh" : "continuous",
                   num(s.simulation.output_rate)));
  line("");
  const ReferenceSpec& r = s.reference;
  line("reference:");
  note(fmt::format("  payload_position: [{}, {}, {}]", quoted(r.payload_position[0]),
                   quoted(r.payload_position[1]), quoted(r.payload_position[2])), "p_dL(t) [m]");
  note(fmt::format("  payload_euler: [{}, {}, {}]", quoted(r.payload_euler[0]),
                   quoted(r.payload_euler[1]), quoted(r.payload_euler[2])), "Theta_dL(t) [rad]");
  if (r.uav_yaw.size() == 1) {
    note(fmt::format("  uav_yaw: {}", quoted(r.uav_yaw[0])), "psi_di(t), every vehicle");
  } else {
    std::string v;
    for (const std::string& e : r.uav_yaw) v += (v.empty() ? "" : ", ") + quoted(e);
    line(fmt::format("  uav_yaw: [{}]", v));
  }
  if (f.rule == FormationRule::kBalanced) {
    note("  formation:", "balanced: cables from the reference wrench");
    line("    rule: balanced");
    note(fmt::format("    spread: {}", num(f.spread)), "internal force, fraction of m_L g / N");
    note(fmt::format("    filter_bandwidth: {}", num(f.filter_bandwidth)),
         "low-pass of p_dL for the formation [rad/s], 0 = none");
    line(fmt::format("    filter_order: {}", f.filter_order));
    if (f.nominal_inertia != Mat3::Zero())
      line(fmt::format("    nominal_inertia: {}", inertia(f.nominal_inertia)));
  } else {
    line(fmt::format("  formation: {{rule: lookahead, phi: {}, lookahead: {}, hover_distance: {}}}",
                     num(f.phi), num(f.lookahead), num(f.hover_distance)));
  }
  line("");
  const ConstraintSpec& c = s.constraints;
  note("constraints:", "Omega(t) = (start - end) exp(-rate t) + end [m]");
  note(fmt::format("  payload:          {}", bound(c.payload)), "Omega_dHL of (11)");
  note(fmt::format("  uav:              {}", bound(c.uav)), "Omega_dHi of (12)");
  note(fmt::format("  separation_upper: {}", bound(c.separation_upper)), "Omega_Hij of (13)");
  note(fmt::format("  separation_lower: {}", bound(c.separation_lower)), "Omega_Wij of (13)");
  line("");
  note(fmt::format("controller: {{variant: {}}}",
                   s.controller.variant == ControllerVariant::kPrinted ? "printed" : "corrected"),
       "every gain at the variant's defaults (docs/scenario.md)");
  return y;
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
