#pragma once
// summary.json of `cotrans run` (schema documented in docs/scenario.md, "Outputs").
#include <nlohmann/json.hpp>

#include "cotrans/scenario.h"
#include "cotrans/simulate.h"

namespace cotrans::io {

/// The whole summary, with provenance (resolved scenario, version, commit, schema version).
/// `include_wall_time` false leaves wall-clock fields out (for comparing two runs).
nlohmann::ordered_json summary_to_json(const Summary& summary, const Scenario& scenario,
                                       bool include_wall_time = true);

}  // namespace cotrans::io
