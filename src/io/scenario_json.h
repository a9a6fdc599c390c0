#pragma once
// The resolved scenario as JSON, with every default filled in (for provenance in
// summary.json and for `cotrans check --json`).
//
// The tree uses exactly the keys of the YAML file format (docs/scenario.md), and JSON is
// YAML, so the dump loads back as a scenario file with the same values: every quadrotor is
// written out in full (no quadrotor_defaults), cable directions normalised, inertias as a
// diagonal [a, b, c] when diagonal and as a 3x3 list otherwise, controller parameters as a
// number (payload keys) or a list of N (per-vehicle keys), and the disturbed world's blocks
// that are on (environment, sensing, actuators, events, controller.known), so that a
// resolved file flies the same flight. Name, source and warnings are not
// part of the file format: scenario_provenance_json() wraps them around the tree.
#include <nlohmann/json.hpp>

#include "cotrans/scenario.h"

namespace cotrans::io {

/// The file-format tree of a (finalized) scenario; numbers round-trip exactly.
nlohmann::ordered_json scenario_to_json(const Scenario& s);

/// {"name", "source", "warnings", "scenario": scenario_to_json(s)}.
nlohmann::ordered_json scenario_provenance_json(const Scenario& s);

}  // namespace cotrans::io
