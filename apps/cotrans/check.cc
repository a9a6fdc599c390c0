// `cotrans check SCENARIO`: load and validate a scenario file without running it.
#include <cstdio>
#include <string>
#include <string_view>

#include <fmt/format.h>

#include "commands.h"
#include "io/scenario_json.h"
#include "io/scenario_yaml.h"

namespace cotrans::cli {
namespace {

/// Prints one message to stderr, ending with exactly one newline whatever its text ends with
/// (LoadError::to_string() ends without one, after its "fix:" line), so the next message
/// always starts on a line of its own.
void print_message(const std::string& text) {
  std::string_view v = text;
  while (!v.empty() && v.back() == '\n') v.remove_suffix(1);
  fmt::print(stderr, "{}\n", v);
}

}  // namespace

int cmd_check(const CheckOptions& options) {
  Scenario s;
  if (const auto e = io::load_scenario_file(options.scenario, s)) {
    print_message(e->to_string());  // the first problem, once
    return kExitBadInput;
  }
  for (const std::string& w : s.warnings)
    print_message(fmt::format("{}: warning: {}", options.scenario, w));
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
