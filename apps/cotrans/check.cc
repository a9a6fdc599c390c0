// `cotrans check SCENARIO`: load and validate a scenario file without running it.
#include <cstdio>

#include <fmt/format.h>

#include "commands.h"
#include "io/scenario_json.h"
#include "io/scenario_yaml.h"

namespace cotrans::cli {

int cmd_check(const CheckOptions& options) {
  Scenario s;
  if (const auto e = io::load_scenario_file(options.scenario, s)) {
    fmt::print(stderr, "{}\n", e->to_string());
    return kExitBadInput;
  }
  for (const std::string& w : s.warnings) fmt::print(stderr, "{}: warning: {}\n", options.scenario, w);
  if (options.json) {
    fmt::print("{}\n", io::scenario_to_json(s).dump(2));
    return kExitOk;
  }
  const char* variant = s.controller.variant == ControllerVariant::kPrinted ? "printed" : "corrected";
  fmt::print("{}: ok: {} quadrotors{}, {} cables, controller {}, duration {} s, {} warning{}\n",
             options.scenario, s.model.num_uavs(), s.model.rotor_level() ? " (rotor level)" : "",
             s.model.cables.kind == CableKind::kRigid ? "rigid" : "elastic", variant, s.duration,
             s.warnings.size(), s.warnings.size() == 1 ? "" : "s");
  return kExitOk;
}

}  // namespace cotrans::cli
