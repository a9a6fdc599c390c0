// Sweep files: parsing and checking (docs/sweep.md), member draws, member scenarios.
#include "io/sweep_file.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "io/did_you_mean.h"
#include "io/scenario_json.h"

namespace cotrans::io {

namespace {

using json = nlohmann::ordered_json;
namespace fs = std::filesystem;

// ---------------------------------------------------------------- key paths in a tree

struct Segment {
  std::string name;  // empty for a pure index segment
  int index = -1;    // -1: none; -2: [*]; >= 0: [index]
};

std::optional<std::string> parse_path(const std::string& key, std::vector<Segment>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < key.size()) {
    Segment s;
    while (i < key.size() && key[i] != '.' && key[i] != '[') s.name += key[i++];
    if (s.name.empty() && (out.empty() || i >= key.size() || key[i] != '['))
      return fmt::format("'{}' is not a key path (write names joined by '.', e.g. payload.mass)", key);
    if (!s.name.empty()) out.push_back(s);
    while (i < key.size() && key[i] == '[') {
      const std::size_t close = key.find(']', i);
      if (close == std::string::npos) return fmt::format("'{}': '[' without ']'", key);
      const std::string inside = key.substr(i + 1, close - i - 1);
      Segment ix;
      if (inside == "*") {
        ix.index = -2;
      } else if (!inside.empty() && inside.find_first_not_of("0123456789") == std::string::npos &&
                 inside.size() < 7) {
        ix.index = std::stoi(inside);
      } else {
        return fmt::format("'{}': an index is a whole number or * (got [{}])", key, inside);
      }
      out.push_back(ix);
      i = close + 1;
    }
    if (i < key.size()) {
      if (key[i] != '.') return fmt::format("'{}' is not a key path", key);
      ++i;
      if (i == key.size()) return fmt::format("'{}' ends with '.'", key);
    }
  }
  if (out.empty()) return "an empty key path";
  return std::nullopt;
}

std::string path_string(const std::vector<Segment>& segs, std::size_t upto) {
  std::string s;
  for (std::size_t i = 0; i < upto && i < segs.size(); ++i) {
    if (segs[i].index == -1) s += (s.empty() ? "" : ".") + segs[i].name;
    else s += segs[i].index == -2 ? "[*]" : fmt::format("[{}]", segs[i].index);
  }
  return s;
}

// What `set` writes at its key: a mapping is merged into the base's mapping key by key
// (`controller: {K_2L: 6}` changes K_2L and keeps every other gain the base gives), anything
// else (a number, a list, a mapping where the base has none) replaces the node.
void set_value(json& node, const json& value) {
  if (!node.is_object() || !value.is_object()) {
    node = value;
    return;
  }
  for (const auto& [k, v] : value.items()) set_value(node[k], v);
}

// Calls fn on every node the path names. A last name segment missing from an existing mapping
// is created (null) so that a key the base leaves at its default can be set; the loader then
// judges it. Returns what is wrong with the path, or nothing.
std::optional<std::string> visit(json& node, const std::vector<Segment>& segs, std::size_t i,
                                 const std::function<std::optional<std::string>(json&)>& fn) {
  if (i == segs.size()) return fn(node);
  const Segment& s = segs[i];
  if (s.index == -1) {
    if (!node.is_object())
      return fmt::format("{} is not a group of keys", path_string(segs, i).empty() ? "the scenario" : path_string(segs, i));
    if (!node.contains(s.name)) {
      if (i + 1 != segs.size()) {
        std::vector<std::string> keys;
        for (const auto& [k, v] : node.items()) keys.push_back(k);
        return fmt::format("{} has no key '{}'{}", path_string(segs, i).empty() ? "the scenario" : path_string(segs, i),
                           s.name, did_you_mean(s.name, keys));
      }
      node[s.name] = nullptr;
    }
    return visit(node[s.name], segs, i + 1, fn);
  }
  if (!node.is_array())
    return fmt::format("{} is not a list (no index [{}])", path_string(segs, i),
                       s.index == -2 ? "*" : std::to_string(s.index));
  if (s.index == -2) {
    if (node.empty()) return fmt::format("{} is an empty list", path_string(segs, i));
    for (auto& e : node)
      if (auto err = visit(e, segs, i + 1, fn)) return err;
    return std::nullopt;
  }
  if (static_cast<std::size_t>(s.index) >= node.size())
    return fmt::format("{} has {} entries (indices 0 to {})", path_string(segs, i), node.size(),
                       node.size() - 1);
  return visit(node[static_cast<std::size_t>(s.index)], segs, i + 1, fn);
}

std::optional<std::string> multiply(json& node, double factor, const std::string& key) {
  if (node.is_number()) {
    node = node.get<double>() * factor;
    return std::nullopt;
  }
  if (node.is_array() || (node.is_object() && !node.empty())) {
    for (auto& e : node)
      if (auto err = multiply(e, factor, key)) return err;
    return std::nullopt;
  }
  return fmt::format("{}: a scale multiplies numbers, and this value is {}", key,
                     node.is_null() ? "not set in the base scenario (nothing to scale)" : "not a number");
}

// ---------------------------------------------------------------- YAML -> JSON values

json to_json(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Sequence: {
      json a = json::array();
      for (const auto& e : n) a.push_back(to_json(e));
      return a;
    }
    case YAML::NodeType::Map: {
      json o = json::object();
      for (const auto& kv : n) o[kv.first.Scalar()] = to_json(kv.second);
      return o;
    }
    case YAML::NodeType::Scalar: {
      const std::string& s = n.Scalar();
      if (n.Tag() == "!") return s;  // quoted: a string
      long long i = 0;
      double d = 0.0;
      if (s.find_first_of(".eE") == std::string::npos && YAML::convert<long long>::decode(n, i)) return i;
      if (YAML::convert<double>::decode(n, d)) return d;
      if (s == "true" || s == "false") return s == "true";
      return s;
    }
    default: return nullptr;
  }
}

std::string cell_of(const json& v) {
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number()) return fmt::format("{:.17g}", v.get<double>());
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

// ---------------------------------------------------------------- team.* keys

struct TeamKey {
  const char* name;
  bool numeric;     // a number (else shape: text)
  bool scalable;    // `scale` allowed
  const char* what;
};
const std::vector<TeamKey> kTeamKeys = {
    {"N", true, false, "the number of quadrotors (whole number >= 3)"},
    {"shape", false, false, "the payload shape, box or prism"},
    {"spread", true, true, "formation.spread (>= 0)"},
    {"uav_mass", true, true, "m_i [kg]; scales the generator's vehicle inertia by (m_i / 1 kg)^2"},
    {"uav_inertia", true, true, "J_i diagonal [kg m^2] (a scale multiplies the generator's)"},
    {"max_thrust", true, true, "F_Mi [N]"},
    {"cable_length", true, true, "l_i [m]"},
    {"payload_mass", true, true, "m_L [kg]"},
    {"payload_mass_ratio", true, true, "m_L / m_i"},
    {"clearance", true, true, "the smallest UAV distance the funnels allow [m] (default 0.6 m (m_i / 1 kg)^(1/3))"},
    {"duration", true, true, "the simulated time [s]"},
};

std::vector<std::string> team_key_names() {
  std::vector<std::string> v;
  for (const auto& k : kTeamKeys) v.emplace_back(k.name);
  return v;
}

// The generator's spec for a set of team values (init fields overridden by the member's
// team.* draws; a scale multiplies the init value or the generator's default).
std::optional<std::string> build_team(const TeamSpec& base, const json& values, TeamSpec& spec) {
  spec = base;
  const TeamSpec defaults;
  auto num = [&](const char* k) { return values[k].get<double>(); };
  if (values.contains("N")) {
    const double n = num("N");
    if (n != std::floor(n) || n < 3 || n > 1000) return fmt::format("team.N must be a whole number in [3, 1000] (got {})", n);
    spec.num_uavs = static_cast<int>(n);
  }
  if (values.contains("shape")) {
    const std::string s = values["shape"].is_string() ? values["shape"].get<std::string>() : "";
    if (s != "box" && s != "prism") return fmt::format("team.shape must be box or prism (got {})", values["shape"].dump());
    spec.shape = s == "box" ? TeamSpec::Shape::kBox : TeamSpec::Shape::kPrism;
  }
  if (values.contains("spread")) spec.formation.spread = num("spread");
  if (values.contains("clearance")) spec.clearance = num("clearance");
  if (values.contains("duration")) spec.duration = num("duration");
  if (values.contains("cable_length")) spec.cable_length = num("cable_length");
  if (values.contains("max_thrust")) spec.max_thrust = num("max_thrust");
  if (values.contains("uav_mass")) {
    const double m = num("uav_mass");
    if (!(m > 0)) return fmt::format("team.uav_mass must be > 0 (got {})", m);
    // As real vehicles scale (docs/paper-notes.md, "Scale-free defaults"), and as the
    // controller's mass-only prior does: so the prior's error does not depend on the size.
    spec.uav_inertia = defaults.uav_inertia * std::pow(m / defaults.uav_mass, 2);
    spec.uav_mass = m;
  }
  if (values.contains("uav_inertia")) {
    const json& J = values["uav_inertia"];
    if (J.is_number()) spec.uav_inertia *= J.get<double>();  // a scale
    else if (J.is_array() && J.size() == 3) spec.uav_inertia = Vec3(J[0].get<double>(), J[1].get<double>(), J[2].get<double>());
    else return "team.uav_inertia must be a list of 3 numbers or a scale";
  }
  scale_payload_to_team(spec);  // N > 8: cotrans init's larger prism payload
  if (values.contains("payload_mass")) spec.payload_mass = num("payload_mass");
  if (values.contains("payload_mass_ratio")) spec.payload_mass = num("payload_mass_ratio") * spec.uav_mass;
  return std::nullopt;
}

double team_default(const TeamSpec& spec, const std::string& key) {
  if (key == "spread") return spec.formation.spread;
  if (key == "uav_mass") return spec.uav_mass;
  if (key == "max_thrust") return spec.max_thrust;
  if (key == "cable_length") return spec.cable_length;
  if (key == "payload_mass") return spec.payload_mass;
  if (key == "payload_mass_ratio") return spec.payload_mass / spec.uav_mass;
  if (key == "clearance") return clearance_of(spec);
  if (key == "duration") return spec.duration;
  return 1.0;  // uav_inertia: a scale of the generator's
}

// ---------------------------------------------------------------- the loader

struct Failure {
  LoadError error;
};

class SweepLoader {
 public:
  SweepLoader(std::string file, std::string base_dir, const BuiltinScenarios& builtins)
      : file_(std::move(file)), base_dir_(std::move(base_dir)), builtins_(builtins) {}

  void load(const YAML::Node& root, SweepPlan& plan);

 private:
  [[noreturn]] void fail(const YAML::Mark& m, const std::string& key, std::string message,
                         std::string fix) const {
    throw Failure{LoadError{file_, m.line >= 0 ? m.line + 1 : 0, m.column >= 0 ? m.column + 1 : 0,
                            key, std::move(message), std::move(fix)}};
  }
  void check_keys(const YAML::Node& n, const std::string& path, const std::vector<std::string>& allowed);
  void read_base(const YAML::Node& n, SweepPlan& plan);
  void read_init(const YAML::Node& n, SweepPlan& plan);
  sweep::Distribution read_distribution(const YAML::Node& n, const std::string& key, SweepFactor& f,
                                        bool inner);
  void read_factor(const YAML::Node& key, const YAML::Node& spec, SweepPlan& plan);
  void check_factor_on_base(const SweepPlan& plan, const SweepFactor& f);
  void check_team(const SweepPlan& plan);
  long whole(const YAML::Node& n, const std::string& key, long lo, const char* what);

  std::string file_, base_dir_;
  const BuiltinScenarios& builtins_;
  json init_values_ = json::object();
};

void SweepLoader::check_keys(const YAML::Node& n, const std::string& path,
                             const std::vector<std::string>& allowed) {
  if (!n.IsMap())
    fail(n.Mark(), path, "expected a mapping (key: value lines)", "see docs/sweep.md");
  std::set<std::string> seen;
  for (const auto& kv : n) {
    const std::string k = kv.first.Scalar();
    const std::string p = path.empty() ? k : path + "." + k;
    if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail(kv.first.Mark(), p, fmt::format("unknown key '{}'{}", k, did_you_mean(k, allowed)),
           fmt::format("the keys allowed {} are: {}", path.empty() ? "at the top level" : "in " + path, list));
    }
    if (!seen.insert(k).second) fail(kv.first.Mark(), p, "is given twice", "keep one of the two entries");
  }
}

long SweepLoader::whole(const YAML::Node& n, const std::string& key, long lo, const char* what) {
  long v = 0;
  if (!n.IsScalar() || !YAML::convert<long>::decode(n, v) || v < lo)
    fail(n.Mark(), key, fmt::format("must be a whole number >= {} (got {})", lo, n.IsScalar() ? n.Scalar() : "a list"),
         fmt::format("write {}", what));
  return v;
}

void SweepLoader::load(const YAML::Node& root, SweepPlan& plan) {
  if (!root.IsDefined() || root.IsNull())
    fail(YAML::Mark::null_mark(), "", "the file is empty", "write a sweep (see docs/sweep.md or sweeps/)");
  check_keys(root, "", {"description", "base", "count", "seed", "set", "told", "factors"});
  if (!root["base"].IsDefined())
    fail(root.Mark(), "", "missing key 'base'",
         "add 'base: PATH' (relative to this file), 'base: {builtin: paper}' or 'base: {init: {N: 4}}'");
  read_base(root["base"], plan);
  if (root["seed"].IsDefined()) {
    std::uint64_t s = 0;
    if (!root["seed"].IsScalar() || !YAML::convert<std::uint64_t>::decode(root["seed"], s))
      fail(root["seed"].Mark(), "seed", fmt::format("must be a whole number >= 0 (got {})", root["seed"].IsScalar() ? root["seed"].Scalar() : "a list"),
           "write the master seed, e.g. 'seed: 1'");
    plan.seed = s;
  }
  if (root["set"].IsDefined()) {
    if (!root["set"].IsMap()) fail(root["set"].Mark(), "set", "expected a mapping of key paths to values", "write 'set: {duration: 10}'");
    for (const auto& kv : root["set"]) {
      const std::string key = kv.first.Scalar();
      json probe = plan.base_tree;
      std::vector<Segment> segs;
      if (auto err = parse_path(key, segs)) fail(kv.first.Mark(), "set." + key, *err, "see docs/sweep.md, 'Key paths'");
      const json v = to_json(kv.second);
      if (auto err = visit(probe, segs, 0, [&](json& n) -> std::optional<std::string> { set_value(n, v); return std::nullopt; }))
        fail(kv.first.Mark(), "set." + key, *err, "name a key of the scenario format (docs/scenario.md)");
      Scenario sc;
      if (auto e = load_scenario_string(probe.dump(), plan.name + ".yaml", sc))
        fail(kv.first.Mark(), "set." + key, e->key + ": " + e->message, e->fix);
      plan.set.emplace_back(key, v);
      plan.base_tree = probe;
    }
  }
  if (root["told"].IsDefined()) {
    const YAML::Node& t = root["told"];
    const std::string v = t.IsScalar() ? t.Scalar() : std::string();
    if (v != told_name(SweepPlan::Told::kBase) && v != told_name(SweepPlan::Told::kDrawn))
      fail(t.Mark(), "told", fmt::format("must be 'base' or 'drawn' (got {})", t.IsScalar() ? v : "a list"),
           "write 'told: base' (the controller keeps the base's masses, lengths, thrust limits and "
           "attachments) or 'told: drawn' (it is told each member's)");
    plan.told = v == told_name(SweepPlan::Told::kBase) ? SweepPlan::Told::kBase : SweepPlan::Told::kDrawn;
  }
  {  // A scenario format with a disturbance_seed key gets one per member.
    json probe = plan.base_tree;
    probe["disturbance_seed"] = 1;
    Scenario sc;
    plan.disturbance_seed = !load_scenario_string(probe.dump(), "probe.yaml", sc);
  }
  if (!root["factors"].IsDefined() || !root["factors"].IsMap() || root["factors"].size() == 0)
    fail(root["factors"].IsDefined() ? root["factors"].Mark() : root.Mark(), "factors",
         "needs at least one factor", "write 'factors: {payload.mass: {uniform: [1.6, 2.4]}}' (docs/sweep.md)");
  std::set<std::string> keys;
  for (const auto& kv : root["factors"]) {
    if (!keys.insert(kv.first.Scalar()).second)
      fail(kv.first.Mark(), "factors." + kv.first.Scalar(), "is given twice", "keep one of the two entries");
    read_factor(kv.first, kv.second, plan);
  }
  check_team(plan);
  long cells = 1;
  for (const auto& f : plan.factors)
    if (f.dist.kind == sweep::DistKind::kGrid) {
      plan.grid = true;
      cells *= f.dist.count;
      if (cells > 100000000L) fail(root["factors"].Mark(), "factors", "the grid has more than 1e8 points", "use fewer grid values");
    }
  if (!root["count"].IsDefined()) {
    if (!plan.grid) fail(root.Mark(), "", "missing key 'count'", "add 'count: 1000' (the number of members)");
    plan.repeat = 1;
  } else {
    plan.repeat = whole(root["count"], "count", 1,
                        plan.grid ? "the number of members per grid point (>= 1)" : "the number of members (>= 1)");
  }
  plan.count = plan.grid ? cells * plan.repeat : plan.repeat;
}

void SweepLoader::read_base(const YAML::Node& n, SweepPlan& plan) {
  Scenario sc;
  if (n.IsScalar()) {
    const fs::path p = fs::path(n.Scalar()).is_absolute() ? fs::path(n.Scalar()) : fs::path(base_dir_) / n.Scalar();
    if (auto e = load_scenario_file(p.lexically_normal().string(), sc)) {
      if (e->line == 0 && e->key.empty())
        fail(n.Mark(), "base", fmt::format("{}: {}", p.lexically_normal().string(), e->message),
             "give the base scenario's path relative to the sweep file");
      throw Failure{*e};
    }
    plan.base_label = n.Scalar();
  } else if (n.IsMap() && n["builtin"].IsDefined()) {
    check_keys(n, "base", {"builtin"});
    const std::string name = n["builtin"].Scalar();
    const auto text = builtins_ ? builtins_(name) : std::nullopt;
    if (!text) fail(n["builtin"].Mark(), "base.builtin", fmt::format("no built-in scenario '{}'", name), "write 'builtin: paper'");
    if (auto e = load_scenario_string(*text, name + ".yaml", sc)) throw Failure{*e};
    plan.base_label = "builtin: " + name;
  } else if (n.IsMap() && n["init"].IsDefined()) {
    check_keys(n, "base", {"init"});
    read_init(n["init"], plan);
    return;
  } else {
    fail(n.Mark(), "base", "expected a scenario path, {builtin: NAME} or {init: {...}}",
         "write 'base: ../scenarios/paper.yaml', 'base: {builtin: paper}' or 'base: {init: {N: 4, shape: box}}'");
  }
  plan.base_warnings = sc.warnings;
  plan.base_tree = scenario_to_json(sc);
}

void SweepLoader::read_init(const YAML::Node& n, SweepPlan& plan) {
  if (n.IsNull()) {
    init_values_ = json::object();
  } else {
    check_keys(n, "base.init", team_key_names());
    init_values_ = to_json(n);
  }
  std::string label;
  for (const auto& [k, v] : init_values_.items()) label += fmt::format("{}{}={}", label.empty() ? "" : ", ", k, cell_of(v));
  plan.base_label = "init" + (label.empty() ? std::string() : ": " + label);
  plan.init_base = true;
  TeamSpec spec;
  if (auto err = build_team(TeamSpec{}, init_values_, spec)) fail(n.Mark(), "base.init", *err, "see docs/sweep.md, 'init base'");
  plan.init_values = init_values_;
  std::string error;
  const auto sc = generate_scenario(spec, &error);
  if (!sc) fail(n.Mark(), "base.init", "the formation generator refuses this team: " + error, "change the init values");
  plan.base_warnings = sc->warnings;
  plan.base_tree = scenario_to_json(*sc);
}

sweep::Distribution SweepLoader::read_distribution(const YAML::Node& n, const std::string& key,
                                                   SweepFactor& f, bool inner) {
  static const std::vector<std::string> kNames = {"uniform", "normal", "lognormal", "loguniform", "integer",
                                                  "choice",  "ball",   "grid",      "scale"};
  if (!n.IsMap() || n.size() == 0)
    fail(n.Mark(), key, "expected a distribution, e.g. {uniform: [a, b]}",
         "write one of: uniform, normal, lognormal, loguniform, integer, choice, ball, grid, scale (docs/sweep.md)");
  sweep::Distribution d;
  std::string name;
  YAML::Node params;
  for (const auto& kv : n) {
    const std::string k = kv.first.Scalar();
    if (k == "truncate") continue;
    if (!name.empty() || std::find(kNames.begin(), kNames.end(), k) == kNames.end())
      fail(kv.first.Mark(), key,
           name.empty() ? fmt::format("unknown distribution '{}'{}", k, did_you_mean(k, kNames))
                        : fmt::format("has two distributions ('{}' and '{}')", name, k),
           "write exactly one of: uniform, normal, lognormal, loguniform, integer, choice, ball, grid, scale");
    name = k;
    params = kv.second;
  }
  if (name.empty()) fail(n.Mark(), key, "'truncate' without a distribution", "write {normal: [mu, sigma], truncate: [lo, hi]}");
  if (name == "scale") {
    if (inner) fail(n.Mark(), key, "a scale inside a scale", "write {scale: {uniform: [0.8, 1.2]}}");
    f.scale = true;
    return read_distribution(params, key, f, true);
  }
  auto numbers = [&](const YAML::Node& p) {
    std::vector<double> v;
    if (!p.IsSequence()) fail(p.Mark(), key, fmt::format("{}: expected a list of numbers", name), "see docs/sweep.md");
    for (const auto& e : p) {
      double x = 0;
      if (!e.IsScalar() || !YAML::convert<double>::decode(e, x))
        fail(e.Mark(), key, fmt::format("{}: expected a number, got {}", name, e.IsScalar() ? e.Scalar() : "a list"), "see docs/sweep.md");
      v.push_back(x);
    }
    return v;
  };
  const std::map<std::string, sweep::DistKind> kinds = {
      {"uniform", sweep::DistKind::kUniform},       {"normal", sweep::DistKind::kNormal},
      {"lognormal", sweep::DistKind::kLognormal},   {"loguniform", sweep::DistKind::kLoguniform},
      {"integer", sweep::DistKind::kInteger},       {"choice", sweep::DistKind::kChoice},
      {"ball", sweep::DistKind::kBall},             {"grid", sweep::DistKind::kGrid}};
  d.kind = kinds.at(name);
  if (d.kind == sweep::DistKind::kChoice || d.kind == sweep::DistKind::kGrid) {
    if (!params.IsSequence()) fail(params.Mark(), key, fmt::format("{}: expected a list of values", name), "write e.g. {choice: [3, 4, 6]}");
    for (const auto& e : params) f.values.push_back(to_json(e));
    d.count = static_cast<int>(f.values.size());
    if (f.scale)
      for (const auto& v : f.values)
        if (!v.is_number()) fail(params.Mark(), key, fmt::format("{}: a scale's values must be numbers", name), "write numbers");
  } else if (d.kind == sweep::DistKind::kBall) {
    double r = 0;
    if (!params.IsScalar() || !YAML::convert<double>::decode(params, r))
      fail(params.Mark(), key, "ball: expected the radius (a number)", "write {ball: 1.0}");
    d.params = {r};
    if (inner) fail(n.Mark(), key, "a scale takes a scalar distribution, not a ball", "draw the multiplier with uniform, loguniform, ...");
  } else {
    d.params = numbers(params);
  }
  if (n["truncate"].IsDefined()) {
    const auto t = numbers(n["truncate"]);
    if (t.size() != 2) fail(n["truncate"].Mark(), key, "truncate: expected [lo, hi]", "write truncate: [lo, hi]");
    d.truncate = std::array<double, 2>{t[0], t[1]};
  }
  if (auto err = sweep::check(d)) fail(params.Mark(), key, *err, "see docs/sweep.md, 'Distributions'");
  return d;
}

void SweepLoader::read_factor(const YAML::Node& keynode, const YAML::Node& spec, SweepPlan& plan) {
  SweepFactor f;
  f.key = keynode.Scalar();
  f.line = keynode.Mark().line + 1;
  f.column = keynode.Mark().column + 1;
  f.dist = read_distribution(spec, f.key, f, false);
  const bool ball = f.dist.kind == sweep::DistKind::kBall;
  f.columns = {f.key};
  if (f.key.rfind("team.", 0) == 0) {
    f.target = SweepFactor::Target::kTeam;
    const std::string k = f.key.substr(5);
    const auto names = team_key_names();
    const auto it = std::find_if(kTeamKeys.begin(), kTeamKeys.end(), [&](const TeamKey& t) { return k == t.name; });
    if (it == kTeamKeys.end())
      fail(keynode.Mark(), f.key, fmt::format("unknown team key '{}'{}", k, did_you_mean(k, names)),
           "team.* keys are the generator's: N, shape, spread, uav_mass, uav_inertia, max_thrust, cable_length, "
           "payload_mass, payload_mass_ratio, clearance, duration");
    if (!plan.init_base)
      fail(keynode.Mark(), f.key, "team.* keys need an init base (the team is built by the generator)",
           "write 'base: {init: {N: 4}}' or set scenario keys such as quadrotors[*].mass");
    if (f.scale && !it->scalable) fail(keynode.Mark(), f.key, "cannot be scaled", "draw the value itself");
    if (ball) fail(keynode.Mark(), f.key, "a ball draws a 3-D vector; this key takes a number", "use a scalar distribution");
    if (!it->numeric && f.dist.kind != sweep::DistKind::kChoice && f.dist.kind != sweep::DistKind::kGrid)
      fail(keynode.Mark(), f.key, "takes text (box or prism): draw it with choice or grid", "write {choice: [box, prism]}");
    if (k == "N" && !f.dist.discrete())
      fail(keynode.Mark(), f.key, "takes whole numbers: draw it with integer, choice or grid", "write {integer: [3, 16]}");
  } else if (f.key == "initial.offset" || f.key.rfind("initial.offset[", 0) == 0) {
    f.target = SweepFactor::Target::kOffset;
    if (f.key == "initial.offset") {
      if (!ball) fail(keynode.Mark(), f.key, "is a vector: draw it with {ball: r}, or draw initial.offset[0], [1], [2] one by one", "write {ball: 1.0}");
      f.columns = {f.key + "[0]", f.key + "[1]", f.key + "[2]"};
    } else {
      const std::string c = f.key.substr(15);
      if (c != "0]" && c != "1]" && c != "2]") fail(keynode.Mark(), f.key, "the offset has components [0], [1], [2]", "write initial.offset[0] for x");
      if (ball || f.scale || f.dist.kind == sweep::DistKind::kChoice) fail(keynode.Mark(), f.key, "a component takes a scalar distribution of metres", "write {uniform: [-1, 1]}");
      f.component = c[0] - '0';
    }
  } else if (f.key == "thrust_to_weight") {
    f.target = SweepFactor::Target::kThrustToWeight;
    if (ball || f.scale) fail(keynode.Mark(), f.key, "takes a scalar distribution of the ratio", "write {uniform: [1.7, 4]}");
  } else if (f.key == "wind.speed" || f.key == "wind.direction" || f.key == "noise_scale") {
    f.target = f.key == "noise_scale" ? SweepFactor::Target::kNoiseScale : SweepFactor::Target::kWind;
    f.component = f.key == "wind.direction" ? 1 : 0;
    const char* example = f.key == "wind.speed" ? "write {uniform: [0, 8]}"
                          : f.key == "wind.direction" ? "write {uniform: [0, 360]}"
                                                      : "write {uniform: [0, 3]}";
    if (ball || f.scale) fail(keynode.Mark(), f.key, "takes a scalar distribution of the value itself", example);
    for (const auto& v : f.values)
      if (!v.is_number()) fail(keynode.Mark(), f.key, "takes numbers", example);
  } else if (f.key.rfind("wind.", 0) == 0) {
    const std::string k = f.key.substr(5);
    fail(keynode.Mark(), f.key, fmt::format("unknown wind key '{}'{}", k, did_you_mean(k, {"speed", "direction"})),
         "wind.* keys are speed [m/s] and direction [deg]; other wind keys are under environment.wind");
  } else {
    f.target = SweepFactor::Target::kScenario;
    if (ball) fail(keynode.Mark(), f.key, "a ball is for initial.offset", "draw components one by one, e.g. payload.position[0]");
    std::vector<Segment> segs;
    if (auto err = parse_path(f.key, segs)) fail(keynode.Mark(), f.key, *err, "see docs/sweep.md, 'Key paths'");
    if (f.dist.kind == sweep::DistKind::kGrid || f.dist.kind == sweep::DistKind::kChoice)
      for (const auto& v : f.values)
        if (!f.scale && v.is_object()) fail(keynode.Mark(), f.key, "a value may not be a mapping", "set keys one by one");
  }
  if (f.target != SweepFactor::Target::kTeam) check_factor_on_base(plan, f);
  plan.factors.push_back(std::move(f));
}

// wind.speed V [m/s] and wind.direction psi [deg, from world x towards world y] set the
// horizontal mean wind to V (cos psi, sin psi); the one not drawn keeps the base's (none: 0),
// the vertical component stays. The base's mean must be constant (numbers).
std::optional<std::string> apply_wind(json& tree, std::optional<double> speed, std::optional<double> direction) {
  json& env = tree["environment"];
  if (env.is_null()) env = json::object();
  json& wind = env["wind"];
  if (wind.is_null()) wind = json::object();
  json& mean = wind["mean"];
  if (mean.is_null()) mean = json::array({0.0, 0.0, 0.0});
  std::array<double, 3> m{0, 0, 0};
  for (std::size_t a = 0; a < 3; ++a) {
    const json& e = mean[a];
    if (e.is_number()) { m[a] = e.get<double>(); continue; }
    const std::string text = e.is_string() ? e.get<std::string>() : e.dump();
    char* end = nullptr;
    m[a] = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size())
      return fmt::format("the base's environment.wind.mean[{}] is '{}', not a number: wind.speed and "
                         "wind.direction set a constant mean", a, text);
  }
  constexpr double kDeg = M_PI / 180.0;
  const double V = speed ? *speed : std::hypot(m[0], m[1]);
  const double psi = direction ? *direction * kDeg : std::atan2(m[1], m[0]);
  if (!(V >= 0.0) || !std::isfinite(V)) return fmt::format("wind.speed must be a finite number >= 0 (got {})", V);
  if (!std::isfinite(psi)) return "wind.direction must be a finite angle in degrees";
  mean = json::array({V * std::cos(psi), V * std::sin(psi), m[2]});
  return std::nullopt;
}

// noise_scale c: every number of sensing.payload, sensing.vehicles and
// sensing.cable_direction (sigma, bias, bias_walk) times c; delay and rate unchanged.
std::optional<std::string> apply_noise_scale(json& tree, double c) {
  if (!tree.contains("sensing") || !tree["sensing"].is_object())
    return "the base has no sensing errors to scale (no sensing block)";
  if (!(c >= 0.0) || !std::isfinite(c)) return fmt::format("noise_scale must be a finite number >= 0 (got {})", c);
  json& g = tree["sensing"];
  bool any = false;
  for (const char* k : {"payload", "vehicles", "cable_direction"}) {
    if (!g.contains(k)) continue;
    any = true;
    if (auto err = multiply(g[k], c, "noise_scale")) return err;
  }
  if (!any) return "the base's sensing block has no errors to scale (only a delay or a rate)";
  return std::nullopt;
}

// Applies one factor's value to a tree (scenario paths only).
std::optional<std::string> apply_scenario_factor(const SweepFactor& f, const FactorDraw& d, json& tree) {
  std::vector<Segment> segs;
  if (auto err = parse_path(f.key, segs)) return err;
  const bool under_controller = segs.front().name == "controller";
  const bool valued = f.dist.kind == sweep::DistKind::kChoice || f.dist.kind == sweep::DistKind::kGrid;
  return visit(tree, segs, 0, [&](json& node) -> std::optional<std::string> {
    if (f.scale) return multiply(node, valued ? d.value.get<double>() : d.numbers[0], f.key);
    if (valued) {
      node = d.value;
      return std::nullopt;
    }
    if (node.is_array() && !under_controller)
      return fmt::format("{} is a list of {} numbers: draw one component ({}[0]) or a scale", f.key,
                         node.size(), f.key);
    node = d.numbers[0];
    return std::nullopt;
  });
}

void SweepLoader::check_factor_on_base(const SweepPlan& plan, const SweepFactor& f) {
  std::vector<FactorDraw> candidates;
  if (f.dist.kind == sweep::DistKind::kChoice || f.dist.kind == sweep::DistKind::kGrid) {
    for (std::size_t i = 0; i < f.values.size(); ++i)
      candidates.push_back(FactorDraw{{static_cast<double>(i)}, f.values[i]});
  } else if (f.dist.kind == sweep::DistKind::kBall) {
    candidates.push_back(FactorDraw{{0.0, 0.0, 0.0}, nullptr});
  } else {
    candidates.push_back(FactorDraw{{sweep::central_value(f.dist)}, nullptr});
  }
  for (const FactorDraw& c : candidates) {
    json tree = plan.base_tree;
    if (f.target == SweepFactor::Target::kScenario) {
      if (auto err = apply_scenario_factor(f, c, tree))
        throw Failure{LoadError{file_, f.line, f.column, f.key, *err,
                                "name a key of the scenario format (docs/scenario.md); lists take [i] or [*]"}};
    }
    if (f.target == SweepFactor::Target::kWind || f.target == SweepFactor::Target::kNoiseScale) {
      const double v = c.value.is_null() ? c.numbers[0] : c.value.get<double>();
      std::optional<double> speed, direction;
      (f.component == 1 ? direction : speed) = v;
      auto err = f.target == SweepFactor::Target::kWind ? apply_wind(tree, speed, direction)
                                                        : apply_noise_scale(tree, v);
      if (err)
        throw Failure{LoadError{file_, f.line, f.column, f.key, *err,
                                f.target == SweepFactor::Target::kWind
                                    ? "give the base a constant environment.wind.mean (numbers), or none"
                                    : "give the base a sensing block with the errors to scale"}};
    }
    Scenario sc;
    const std::string shown = c.value.is_null() ? fmt::format("{:.6g}", c.numbers[0]) : cell_of(c.value);
    if (f.target == SweepFactor::Target::kThrustToWeight &&
        !((c.value.is_null() ? c.numbers[0] : c.value.get<double>()) > 0))
      throw Failure{LoadError{file_, f.line, f.column, f.key, fmt::format("must be > 0 (typical value {})", shown), "draw ratios > 0"}};
    if (auto e = load_scenario_string(tree.dump(), plan.name + ".yaml", sc))
      throw Failure{LoadError{file_, f.line, f.column, f.key,
                              fmt::format("with the value {} the base scenario is rejected: {}{}", shown,
                                          e->key.empty() ? "" : e->key + ": ", e->message),
                              e->fix}};
  }
}

void SweepLoader::check_team(const SweepPlan& plan) {
  if (!plan.init_base) return;
  json values = init_values_;
  const SweepFactor* first = nullptr;
  for (const SweepFactor& f : plan.factors) {
    if (f.target != SweepFactor::Target::kTeam) continue;
    if (!first) first = &f;
    const std::string k = f.key.substr(5);
    json v;
    if (f.dist.kind == sweep::DistKind::kChoice || f.dist.kind == sweep::DistKind::kGrid) v = f.values[0];
    else v = sweep::central_value(f.dist);
    if (f.scale) v = v.get<double>() * (init_values_.contains(k) && init_values_[k].is_number() ? init_values_[k].get<double>() : team_default(TeamSpec{}, k));
    values[k] = v;
  }
  if (!first) return;
  TeamSpec spec;
  std::string error;
  if (auto err = build_team(TeamSpec{}, values, spec))
    throw Failure{LoadError{file_, first->line, first->column, first->key, *err, "see docs/sweep.md, 'team.* keys'"}};
  if (!generate_scenario(spec, &error))
    throw Failure{LoadError{file_, first->line, first->column, first->key,
                            "with every team.* factor at its typical value the formation generator refuses the team: " + error,
                            "narrow the team.* distributions"}};
}

std::uint64_t fnv1a(std::string_view s, std::uint64_t h = 0xcbf29ce484222325ULL) {
  for (const char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

}  // namespace

std::vector<std::string> SweepPlan::factor_columns() const {
  std::vector<std::string> c;
  for (const auto& f : factors) c.insert(c.end(), f.columns.begin(), f.columns.end());
  return c;
}

std::optional<LoadError> load_sweep_string(const std::string& text, const std::string& source_name,
                                           const std::string& base_dir,
                                           const BuiltinScenarios& builtins, SweepPlan& out) {
  out = SweepPlan{};
  out.file = source_name;
  out.name = fs::path(source_name).stem().string();
  SweepLoader loader(source_name, base_dir, builtins);
  try {
    const YAML::Node root = YAML::Load(text);
    loader.load(root, out);
  } catch (const Failure& f) {
    return f.error;
  } catch (const YAML::Exception& e) {
    return LoadError{source_name, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.mark.column >= 0 ? e.mark.column + 1 : 0,
                     "", "YAML error: " + e.msg, "check the indentation (spaces, no tabs), colons and brackets"};
  }
  // The told rule is part of what a member flies: folders made before it existed (when the
  // controller was told every drawn value) do not resume under it.
  out.fingerprint = fnv1a(std::string("told: ") + told_name(out.told), fnv1a(out.base_tree.dump(), fnv1a(text)));
  return std::nullopt;
}

std::optional<LoadError> load_sweep_file(const std::string& path, const BuiltinScenarios& builtins,
                                         SweepPlan& out) {
  std::ifstream in(path, std::ios::binary);
  std::error_code ec;
  if (!in || fs::is_directory(path, ec))
    return LoadError{path, 0, 0, "", fs::exists(path, ec) ? "cannot be read" : "no such file",
                     "check the path; shipped sweeps are in the sweeps/ folder"};
  std::ostringstream ss;
  ss << in.rdbuf();
  const fs::path dir = fs::path(path).parent_path();
  return load_sweep_string(ss.str(), path, dir.empty() ? "." : dir.string(), builtins, out);
}

MemberDraw draw_member(const SweepPlan& plan, long k) {
  MemberDraw d;
  d.member = k;
  d.seed = sweep::member_seed(plan.seed, static_cast<std::uint64_t>(k));
  // 53 bits: exact as a double, whatever number type a scenario reader uses.
  d.disturbance_seed = sweep::stream_seed(d.seed, "disturbance_seed") >> 11;
  d.factors.resize(plan.factors.size());
  long cell = plan.grid ? k / plan.repeat : 0;
  for (std::size_t j = plan.factors.size(); j-- > 0;) {  // grid: the last factor varies fastest
    const SweepFactor& f = plan.factors[j];
    FactorDraw& out = d.factors[j];
    sweep::Stream s(sweep::stream_seed(d.seed, f.key));
    if (f.dist.kind == sweep::DistKind::kGrid) {
      const long i = cell % f.dist.count;
      cell /= f.dist.count;
      out.numbers = {static_cast<double>(i)};
      out.value = f.values[static_cast<std::size_t>(i)];
    } else if (f.dist.kind == sweep::DistKind::kChoice) {
      const auto i = static_cast<std::size_t>(sweep::draw(f.dist, s));
      out.numbers = {static_cast<double>(i)};
      out.value = f.values[i];
    } else if (f.dist.kind == sweep::DistKind::kBall) {
      const auto b = sweep::draw_ball(f.dist.params[0], s);
      out.numbers = {b[0], b[1], b[2]};
    } else {
      out.numbers = {sweep::draw(f.dist, s)};
    }
  }
  return d;
}

std::vector<std::string> draw_cells(const SweepPlan& plan, const MemberDraw& draw) {
  std::vector<std::string> cells;
  for (std::size_t j = 0; j < plan.factors.size(); ++j) {
    const FactorDraw& d = draw.factors[j];
    if (!d.value.is_null()) {
      cells.push_back(cell_of(d.value));
    } else {
      for (const double v : d.numbers)
        cells.push_back(plan.factors[j].dist.kind == sweep::DistKind::kInteger ? fmt::format("{}", static_cast<long>(v))
                                                                               : fmt::format("{:.17g}", v));
    }
  }
  return cells;
}

namespace {

json team_values(const SweepPlan& plan, const MemberDraw& draw, const json& init) {
  json values = init;
  for (std::size_t j = 0; j < plan.factors.size(); ++j) {
    const SweepFactor& f = plan.factors[j];
    if (f.target != SweepFactor::Target::kTeam) continue;
    const std::string k = f.key.substr(5);
    const FactorDraw& d = draw.factors[j];
    json v = d.value.is_null() ? json(d.numbers[0]) : d.value;
    if (f.scale) {
      const double base = init.contains(k) && init[k].is_number() ? init[k].get<double>() : team_default(TeamSpec{}, k);
      v = v.get<double>() * base;
    }
    values[k] = v;
  }
  return values;
}

// One key of every vehicle, as a per-vehicle list.
json per_vehicle(const json& tree, const char* key) {
  json a = json::array();
  for (const json& q : tree.at("quadrotors")) a.push_back(q.at(key));
  return a;
}

// controller.known takes the tree's own masses, cable lengths, thrust limits and attachments,
// each unless the tree already gives it; returns whether max_thrust was taken here.
bool pin_told_values(json& tree) {
  json& known = tree["controller"]["known"];
  if (known.is_null()) known = json::object();
  if (!known.contains("payload_mass")) known["payload_mass"] = tree.at("payload").at("mass");
  for (const char* key : {"mass", "cable_length", "attachment"})
    if (!known.contains(key)) known[key] = per_vehicle(tree, key);
  if (known.contains("max_thrust")) return false;
  known["max_thrust"] = per_vehicle(tree, "max_thrust");
  return true;
}

}  // namespace

std::optional<std::string> member_tree(const SweepPlan& plan, const MemberDraw& draw, json& tree) {
  if (plan.init_base) {
    TeamSpec spec;
    if (auto err = build_team(TeamSpec{}, team_values(plan, draw, plan.init_values), spec)) return err;
    std::string error;
    const auto sc = generate_scenario(spec, &error);
    if (!sc) return "the formation generator refuses this team: " + error;
    tree = scenario_to_json(*sc);
  } else {
    tree = plan.base_tree;
  }
  for (const auto& [key, value] : plan.set) {
    std::vector<Segment> segs;
    if (auto err = parse_path(key, segs)) return err;
    if (auto err = visit(tree, segs, 0, [&](json& n) -> std::optional<std::string> { set_value(n, value); return std::nullopt; }))
      return "set." + key + ": " + *err;
  }
  // docs/sweep.md, "The controller is not told": the factors below change the plant only.
  const bool thrust_pinned = plan.told == SweepPlan::Told::kBase && pin_told_values(tree);
  std::array<double, 3> offset{0, 0, 0};
  std::optional<double> ttw, wind_speed, wind_direction, noise;
  bool seed_drawn = false;
  for (std::size_t j = 0; j < plan.factors.size(); ++j) {
    const SweepFactor& f = plan.factors[j];
    const FactorDraw& d = draw.factors[j];
    switch (f.target) {
      case SweepFactor::Target::kScenario:
        if (auto err = apply_scenario_factor(f, d, tree)) return err;
        seed_drawn = seed_drawn || f.key == "disturbance_seed";
        break;
      case SweepFactor::Target::kTeam: break;
      case SweepFactor::Target::kOffset:
        if (f.component >= 0) offset[static_cast<std::size_t>(f.component)] += d.value.is_null() ? d.numbers[0] : d.value.get<double>();
        else for (int c = 0; c < 3; ++c) offset[static_cast<std::size_t>(c)] += d.numbers[static_cast<std::size_t>(c)];
        break;
      case SweepFactor::Target::kThrustToWeight:
        ttw = d.value.is_null() ? d.numbers[0] : d.value.get<double>();
        break;
      case SweepFactor::Target::kWind:
        (f.component == 1 ? wind_direction : wind_speed) = d.value.is_null() ? d.numbers[0] : d.value.get<double>();
        break;
      case SweepFactor::Target::kNoiseScale:
        noise = d.value.is_null() ? d.numbers[0] : d.value.get<double>();
        break;
    }
  }
  if (wind_speed || wind_direction)
    if (auto err = apply_wind(tree, wind_speed, wind_direction)) return err;
  if (noise)
    if (auto err = apply_noise_scale(tree, *noise)) return err;
  // initial.offset: the payload moves, and with it every vehicle (their positions follow
  // from the payload pose, attachments, cable lengths and directions); no funnel changes.
  for (int c = 0; c < 3; ++c) {
    json& p = tree["payload"]["position"][static_cast<std::size_t>(c)];
    p = p.get<double>() + offset[static_cast<std::size_t>(c)];
  }
  // thrust_to_weight r: F_Mi = r (m_i + m_L / N) g, the vehicle's own weight and its equal
  // share of the payload's.
  if (ttw) {
    const double g = tree["gravity"].get<double>(), mL = tree["payload"]["mass"].get<double>();
    const double N = static_cast<double>(tree["quadrotors"].size());
    for (auto& q : tree["quadrotors"]) q["max_thrust"] = *ttw * (q["mass"].get<double>() + mL / N) * g;
    // A thrust-to-weight draw builds the team's vehicles, as `team.*` does: they are told it.
    if (thrust_pinned) tree["controller"]["known"]["max_thrust"] = per_vehicle(tree, "max_thrust");
  }
  if (plan.disturbance_seed && !seed_drawn) tree["disturbance_seed"] = draw.disturbance_seed;
  return std::nullopt;
}

std::optional<std::string> member_scenario(const SweepPlan& plan, const MemberDraw& draw, Scenario& out) {
  json tree;
  if (auto err = member_tree(plan, draw, tree)) return err;
  const std::string name = fmt::format("{}-member-{}", plan.name, draw.member);
  if (auto e = load_scenario_string(tree.dump(), name + ".yaml", out))
    return (e->key.empty() ? "" : e->key + ": ") + e->message;
  out.source = fmt::format("{} --member {}", plan.file, draw.member);
  return std::nullopt;
}

}  // namespace cotrans::io
