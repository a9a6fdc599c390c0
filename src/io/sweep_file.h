#pragma once
// Sweep files (format: docs/sweep.md) -> SweepPlan, and member k of a plan -> its scenario.
//
// A plan holds the base scenario as its resolved file-format tree (scenario_to_json: every
// default filled in, every vehicle written out), or, for an `init` base, the formation
// generator's TeamSpec. Member k is built by
//   1. the base tree (an init base: the generator run on the TeamSpec with the member's
//      team.* values, exactly as `cotrans init` does);
//   2. the `set` values, then every factor at its key path, in file order;
//   3. wind.speed / wind.direction (the horizontal mean wind), noise_scale (every sensing
//      error), initial.offset (the payload, hence the whole team, moved; no funnel widened),
//      then thrust_to_weight (every max_thrust from the member's masses);
//   4. the tree loaded by the same loader as `cotrans run` (load_scenario_string), so every
//      value a member draws is checked like a value in a scenario file.
// The draws come from include/cotrans/sweep.h's streams: they depend only on (seed, k, key).
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cotrans/formation.h"
#include "cotrans/scenario.h"
#include "cotrans/sweep.h"
#include "io/scenario_yaml.h"

namespace cotrans::io {

struct SweepFactor {
  enum class Target {
    kScenario,        ///< a key path of the scenario file format
    kTeam,            ///< team.*: a TeamSpec field of an init base
    kOffset,          ///< initial.offset or initial.offset[c]
    kThrustToWeight,  ///< thrust_to_weight
    kWind,            ///< wind.speed (component 0) or wind.direction (component 1)
    kNoiseScale,      ///< noise_scale: every sensing error multiplied
  };
  std::string key;  ///< as written, e.g. "quadrotors[*].mass"
  int line = 0, column = 0;
  Target target = Target::kScenario;
  sweep::Distribution dist;
  bool scale = false;  ///< the drawn number multiplies the base value
  std::vector<nlohmann::ordered_json> values;  ///< choice / grid values
  std::vector<std::string> columns;             ///< members.csv columns (ball: key[0..2])
  int component = -1;                           ///< initial.offset[c]: c; wind.*: 0 speed, 1 direction
};

struct SweepPlan {
  std::string file;  ///< the sweep file, as given
  std::string name;  ///< its stem
  std::uint64_t seed = 1;
  long count = 0;       ///< members in all (grid: grid points x repeat)
  long repeat = 1;      ///< grid: members per grid point (the file's `count`)
  bool grid = false;    ///< some factor is a grid: full factorial over the grid values
  std::string base_label;  ///< "builtin: paper", "init: N=4, shape=box", or the path
  bool init_base = false;
  nlohmann::ordered_json base_tree;    ///< resolved base (init: generated from init_values)
  nlohmann::ordered_json init_values;  ///< init base: its team keys as written
  std::vector<std::pair<std::string, nlohmann::ordered_json>> set;  ///< fixed values
  std::vector<SweepFactor> factors;
  bool disturbance_seed = false;  ///< the scenario format has a disturbance_seed key: drawn
  /// `told`: what the controller is told of the masses, cable lengths, thrust limits and
  /// attachments (controller.known). kBase: the base's (the team's, with an `init` base), so
  /// a factor on them changes the plant only; kDrawn: each member's drawn values.
  enum class Told { kBase, kDrawn };
  Told told = Told::kBase;
  std::vector<std::string> base_warnings;
  std::uint64_t fingerprint = 0;  ///< of the sweep file's text, the resolved base and `told`

  std::vector<std::string> factor_columns() const;
};

/// `told`'s value as the sweep file writes it: "base" or "drawn".
inline const char* told_name(SweepPlan::Told t) { return t == SweepPlan::Told::kBase ? "base" : "drawn"; }

/// `builtin: NAME` bases: the YAML text of a built-in scenario, or nothing.
using BuiltinScenarios = std::function<std::optional<std::string>(const std::string& name)>;

/// Reads and checks a sweep file whole (distributions, key paths against the base, every
/// choice / grid value and every factor's typical value applied to the base and loaded), so
/// that a bad file fails before any flight. Errors name the sweep file, key, line and fix.
std::optional<LoadError> load_sweep_file(const std::string& path, const BuiltinScenarios& builtins,
                                         SweepPlan& out);
/// The same for text; `source_name` names it in messages and gives the sweep name; a relative
/// base path is taken relative to `base_dir`.
std::optional<LoadError> load_sweep_string(const std::string& text, const std::string& source_name,
                                           const std::string& base_dir,
                                           const BuiltinScenarios& builtins, SweepPlan& out);

/// What member k drew: one entry per factor (numbers: 1, or 3 for a ball; a choice / grid:
/// the value's index in `numbers` and the value in `value`).
struct FactorDraw {
  std::vector<double> numbers;
  nlohmann::ordered_json value;  ///< the value written into the tree (choice / grid)
};
struct MemberDraw {
  long member = 0;
  std::uint64_t seed = 0;             ///< sweep::member_seed(plan.seed, member)
  std::uint64_t disturbance_seed = 0; ///< a 53-bit seed for the member's disturbances
  std::vector<FactorDraw> factors;
};
MemberDraw draw_member(const SweepPlan& plan, long k);

/// The CSV cells of a draw, one per factor column.
std::vector<std::string> draw_cells(const SweepPlan& plan, const MemberDraw& draw);

/// Member k's resolved scenario tree (steps 1-3 above). Returns the reason it cannot be
/// built (the generator's or a path's complaint) or nothing.
std::optional<std::string> member_tree(const SweepPlan& plan, const MemberDraw& draw,
                                       nlohmann::ordered_json& tree);

/// Member k's scenario, loaded and finalized (name "<sweep>-member-<k>"). Returns the reason
/// when the draw gives no valid scenario (the loader's message, naming the key).
std::optional<std::string> member_scenario(const SweepPlan& plan, const MemberDraw& draw,
                                           Scenario& out);

}  // namespace cotrans::io
