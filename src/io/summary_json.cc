#include "io/summary_json.h"

#include "cotrans/version.h"
#include "io/scenario_json.h"

namespace cotrans::io {

namespace {
using json = nlohmann::ordered_json;

json family_json(const FamilyStats& f) {
  json j;
  j["held"] = f.held;
  j["worst_ratio"] = f.worst_ratio;
  j["worst_time"] = f.worst_time;
  j["worst_indices"] = f.worst_indices;
  return j;
}

json tail_json(const TailStats& s) {
  json j;
  j["final"] = s.final_value;
  j["max"] = s.max;
  j["last_10s_max"] = s.last_10s_max ? json(*s.last_10s_max) : json(nullptr);
  return j;
}
}  // namespace

json summary_to_json(const Summary& s, const Scenario& scenario, bool include_wall_time) {
  json j;
  j["schema_version"] = s.schema_version;
  j["scenario_name"] = scenario.name;
  j["constraints_held"] = s.constraints_held;
  j["completed"] = s.completed;
  if (s.first_violation) {
    const auto& v = *s.first_violation;
    j["first_violation"] = {{"time", v.time}, {"family", family_name(v.family)},
                            {"indices", v.indices}, {"ratio", v.ratio},
                            {"step_collapse", v.step_collapse}};
  } else {
    j["first_violation"] = nullptr;
  }
  j["families"] = {{"payload", family_json(s.payload)},
                   {"uav", family_json(s.uav)},
                   {"separation", family_json(s.separation)}};
  j["errors"] = {{"d_eL", tail_json(s.d_eL)},
                 {"d_ei", tail_json(s.d_ei)},
                 {"d_eij_abs", tail_json(s.d_eij_abs)},
                 {"payload_attitude", tail_json(s.payload_attitude_error)},
                 {"uav_attitude", tail_json(s.uav_attitude_error)}};
  // The same tracking errors of the true plant state (errors.* are the controller's measured
  // view; with sensing noise the two differ).
  j["true_state_errors"] = {{"d_eL", tail_json(s.true_d_eL)},
                            {"d_ei", tail_json(s.true_d_ei)},
                            {"d_eij_abs", tail_json(s.true_d_eij_abs)}};
  j["thrust"] = {{"max_commanded", s.max_commanded_thrust},
                 {"min_commanded", s.min_commanded_thrust},
                 {"max_applied", s.max_applied_thrust},
                 {"time_saturated", s.time_saturated}};
  j["cables"] = {{"min_tension", s.min_tension},
                 {"slack_events", s.slack_events},
                 {"taut_events", s.taut_events}};
  j["deadlock_events"] = s.deadlock_events;
  j["rotor_clamped"] = s.rotor_clamped;
  j["attitude_assumption"] = {
      {"samples_outside", s.attitude_assumption_samples},
      {"first_time", s.attitude_assumption_first_time ? json(*s.attitude_assumption_first_time)
                                                      : json(nullptr)}};
  j["barrier_clipped"] = {
      {"samples", s.barrier_clipped_samples},
      {"projections", s.barrier_clipped_projections},
      {"first_time", s.barrier_clipped_first_time ? json(*s.barrier_clipped_first_time)
                                                  : json(nullptr)}};
  if (s.wind) {
    const WindSummary& w = *s.wind;
    j["wind"] = {{"mean", {w.mean.x(), w.mean.y(), w.mean.z()}},
                 {"std", {w.std.x(), w.std.y(), w.std.z()}},
                 {"mean_speed", w.mean_speed},
                 {"max_speed", w.max_speed},
                 {"window_clamped", w.window_clamped}};
  }
  if (s.numerical_failure)
    j["numerical_failure"] = {{"time", s.numerical_failure_time},
                              {"message", *s.numerical_failure}};
  else
    j["numerical_failure"] = nullptr;
  if (!scenario.events.empty()) {  // failures (events.h): only when the scenario has some
    json ev = json::array();
    for (const EventRecord& r : s.events) {
      json e = {{"kind", event_kind_name(r.event.kind)},
                {"uav", r.event.uav + 1},
                {"time", r.event.time},
                {"applied_time", r.applied_time}};
      if (r.event.kind == Event::Kind::kThrustLoss) e["fraction"] = r.event.fraction;
      ev.push_back(std::move(e));
    }
    j["events"] = std::move(ev);
  }
  j["simulated_time"] = s.simulated_time;
  if (include_wall_time) {
    j["wall_time"] = s.wall_time;
    j["real_time_factor"] = s.wall_time > 0 ? s.simulated_time / s.wall_time : 0.0;
  }
  j["steps"] = {{"control", s.control_steps}, {"integration", s.integration_steps}};
  json prov = scenario_provenance_json(scenario);
  prov["version"] = kVersion;
  prov["commit"] = kGitCommit;
  j["provenance"] = prov;
  return j;
}

}  // namespace cotrans::io
