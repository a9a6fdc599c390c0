// YAML scenario loader: maps the file format of docs/scenario.md onto Scenario, one key at a
// time, and reports the first problem with its file, key path, line and fix.
#include "io/scenario_yaml.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "io/did_you_mean.h"
#include "text.h"

namespace cotrans::io {

using cotrans::clip_echo;

std::string LoadError::to_string() const {
  std::string where = file;
  if (line > 0) where += fmt::format(":{}", line);
  if (line > 0 && column > 0) where += fmt::format(":{}", column);
  std::string s = fmt::format("{}: error: {}{}", where, key.empty() ? "" : key + ": ", message);
  if (!fix.empty()) s += "\n  fix: " + fix;
  return s;
}

namespace {

// Thrown inside the loader only; turned into the returned LoadError at the top.
struct Failure {
  LoadError error;
};

std::string child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}
std::string index(const std::string& path, std::size_t i) { return fmt::format("{}[{}]", path, i); }

std::string describe(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null: return "nothing (an empty value)";
    case YAML::NodeType::Scalar: {
      // A quoted or tagged scalar is text, whatever it spells (YAML 1.2 core schema).
      const std::string& tag = n.Tag();
      std::string kind;
      if (tag == "!") kind = "the quoted text ";
      else if (tag != "?" && !tag.empty()) kind = "the text tagged " + clip_echo(tag) + " ";
      return fmt::format("{}'{}'", kind, clip_echo(n.Scalar()));
    }
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Map: return "a mapping";
    default: return "nothing";
  }
}

struct Where {
  int line = -1;  // 0-based as in YAML::Mark
  int column = -1;
};

class Loader {
 public:
  explicit Loader(std::string file) : file_(std::move(file)) {}

  void load(const YAML::Node& root, Scenario& s);

  // Error at a key path that has been read (line from the recorded marks).
  LoadError error_at(const std::string& key, std::string message, std::string fix) const {
    LoadError e{file_, 0, 0, key, std::move(message), std::move(fix)};
    // Walk up the path to the nearest recorded key; a field taken from quadrotor_defaults is
    // followed there (with the rest of the path, e.g. an element index).
    std::string k = key, suffix, via;
    for (int guard = 0; guard < 64 && !k.empty(); ++guard) {
      if (auto it = where_.find(k); it != where_.end()) {
        e.line = it->second.line + 1;
        e.column = it->second.column + 1;
        break;
      }
      if (auto it = alias_.find(k); it != alias_.end()) {
        k = it->second + suffix;
        via = it->second;
        suffix.clear();
        continue;
      }
      const auto cut = k.find_last_of(".[");
      if (cut == std::string::npos) break;
      suffix = k.substr(cut) + suffix;
      k.resize(cut);
    }
    if (!via.empty()) e.key = fmt::format("{} (set by {})", key, via);
    return e;
  }

 private:
  [[noreturn]] void fail(const std::string& key, const YAML::Mark& m, std::string message,
                         std::string fix) const {
    LoadError e{file_, m.line >= 0 ? m.line + 1 : 0, m.column >= 0 ? m.column + 1 : 0, key,
                std::move(message), std::move(fix)};
    throw Failure{std::move(e)};
  }
  [[noreturn]] void fail_at(const std::string& key, std::string message, std::string fix) const {
    throw Failure{error_at(key, std::move(message), std::move(fix))};
  }

  void note(const std::string& key, const YAML::Mark& m) {
    if (m.line >= 0) where_.emplace(key, Where{m.line, m.column});
  }

  // A mapping whose keys must all be in `allowed`; records each key's mark.
  void check_map(const YAML::Node& n, const std::string& path,
                 const std::vector<std::string>& allowed) {
    if (!n.IsMap())
      fail_at(path, fmt::format("expected a mapping (key: value lines), got {}", describe(n)),
              fmt::format("see docs/scenario.md for the keys of '{}'", path.empty() ? "the file" : path));
    std::set<std::string> seen;
    for (const auto& kv : n) {
      const YAML::Node k = kv.first;
      if (!k.IsScalar())
        fail(path, k.Mark(), "has a key that is not a plain name", "write keys as plain words");
      const std::string name = k.Scalar();
      const std::string p = child(path, name);
      if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(p, k.Mark(),
             fmt::format("unknown key '{}'{}", clip_echo(name), did_you_mean(name, allowed)),
             fmt::format("the keys allowed {} are: {}",
                         path.empty() ? "at the top level" : "in " + path, list));
      }
      if (!seen.insert(name).second)
        fail(p, k.Mark(), "is given twice", "keep one of the two entries");
      note(p, k.Mark());
    }
  }

  // n[key] if present and not explicitly empty (a present empty value is an error).
  static bool has(const YAML::Node& map, const char* key) { return map[key].IsDefined(); }

  YAML::Node required(const YAML::Node& map, const std::string& path, const char* key,
                      const std::string& what) {
    const YAML::Node n = map[key];
    if (!n.IsDefined())
      fail_at(path, fmt::format("missing key '{}'", key),
              fmt::format("add '{}: ...' ({})", key, what));
    return n;
  }

  double number(const YAML::Node& n, const std::string& path) {
    if (!n.IsScalar())
      fail_at(path, fmt::format("expected a number, got {}", describe(n)), "write a plain number");
    // '2.0', "2.0", !!str 2.0 and !anything 2.0 are text in YAML, not numbers.
    const std::string& tag = n.Tag();
    if (tag != "?" && tag != "tag:yaml.org,2002:float" && tag != "tag:yaml.org,2002:int")
      fail_at(path, fmt::format("expected a number, got {}", describe(n)),
              "write the number without quotes or tag, e.g. 2.5");
    double v = 0.0;
    if (!YAML::convert<double>::decode(n, v)) {
      // A number beyond the range of a double (1.8e308) is not "not a number".
      const std::string& text = n.Scalar();
      char* end = nullptr;
      errno = 0;
      const double big = std::strtod(text.c_str(), &end);
      if (errno == ERANGE && end == text.c_str() + text.size() && std::abs(big) > 1.0)
        fail_at(path, fmt::format("{} is beyond the largest number cotrans can hold (about "
                                  "1.8e308)", clip_echo(text)),
                "give the value in SI units; no physical quantity here comes near this");
      fail_at(path, fmt::format("expected a number, got {}", describe(n)),
              "write a plain number such as 2.5 or 1e-3");
    }
    if (!std::isfinite(v))
      fail_at(path, fmt::format("must be a finite number (got {})", clip_echo(n.Scalar())),
              "write a finite number (no .inf or .nan)");
    return v;
  }

  // A non-negative whole number below 2^64, written in decimal digits.
  std::uint64_t seed(const YAML::Node& n, const std::string& path) {
    const char* fix = "write a whole number from 0 to 18446744073709551615, e.g. 42";
    if (!n.IsScalar())
      fail_at(path, fmt::format("expected a non-negative whole number, got {}", describe(n)), fix);
    const std::string& v = n.Scalar();
    std::uint64_t out = 0;
    bool ok = !v.empty() && v.size() <= 20;
    for (char ch : v) ok = ok && ch >= '0' && ch <= '9';
    if (ok) {
      const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
      ok = ec == std::errc() && end == v.data() + v.size();
    }
    if (!ok)
      fail_at(path, fmt::format("expected a non-negative whole number, got '{}'", v), fix);
    return out;
  }

  std::vector<double> numbers(const YAML::Node& n, const std::string& path, std::size_t size,
                              const char* what) {
    if (!n.IsSequence() || (size != 0 && n.size() != size))
      fail_at(path,
              fmt::format("expected {}, got {}{}", what, describe(n),
                          n.IsSequence() ? fmt::format(" of {}", n.size()) : std::string()),
              fmt::format("write {}", what));
    std::vector<double> out;
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string p = index(path, i);
      note(p, n[i].Mark());
      out.push_back(number(n[i], p));
    }
    return out;
  }

  Vec3 vec3(const YAML::Node& n, const std::string& path) {
    const auto v = numbers(n, path, 3, "a list of 3 numbers [x, y, z]");
    return Vec3(v[0], v[1], v[2]);
  }

  Eigen::Vector2d vec2(const YAML::Node& n, const std::string& path) {
    const auto v = numbers(n, path, 2, "a list of 2 numbers [x, y]");
    return Eigen::Vector2d(v[0], v[1]);
  }

  // Diagonal [a, b, c] or a 3x3 nested list.
  Mat3 inertia(const YAML::Node& n, const std::string& path) {
    const char* fix = "write the diagonal [Jxx, Jyy, Jzz] or a 3x3 nested list "
                      "[[Jxx, Jxy, Jxz], [Jxy, Jyy, Jyz], [Jxz, Jyz, Jzz]], in kg m^2";
    if (!n.IsSequence() || n.size() != 3)
      fail_at(path, fmt::format("expected an inertia, got {}", describe(n)), fix);
    Mat3 J = Mat3::Zero();
    if (n[0].IsSequence()) {
      for (int r = 0; r < 3; ++r) {
        const std::string p = index(path, r);
        note(p, n[r].Mark());
        if (!n[r].IsSequence() || n[r].size() != 3)
          fail_at(p, fmt::format("expected a row of 3 numbers, got {}", describe(n[r])), fix);
        J.row(r) = vec3(n[r], p).transpose();
      }
    } else {
      J.diagonal() = vec3(n, path);
    }
    return J;
  }

  std::string text(const YAML::Node& n, const std::string& path, const char* what) {
    if (!n.IsScalar())
      fail_at(path, fmt::format("expected {}, got {}", what, describe(n)),
              fmt::format("write {}", what));
    return n.Scalar();
  }

  int choice(const YAML::Node& n, const std::string& path, const std::vector<std::string>& options) {
    std::string list;
    for (const auto& o : options) list += (list.empty() ? "" : " | ") + o;
    if (!n.IsScalar())
      fail_at(path, fmt::format("expected one of {}, got {}", list, describe(n)),
              fmt::format("write one of {}", list));
    const std::string v = n.Scalar();
    for (std::size_t i = 0; i < options.size(); ++i)
      if (v == options[i]) return static_cast<int>(i);
    fail_at(path,
            fmt::format("'{}' is not one of {}{}", clip_echo(v), list, did_you_mean(v, options)),
            fmt::format("write one of {}", list));
  }

  void read_payload(const YAML::Node& n, Scenario& s);
  void read_payload_drag(const YAML::Node& n, Scenario& s);
  void read_environment(const YAML::Node& n, Scenario& s);
  void read_turbulence(const YAML::Node& n, const std::string& path, WindSpec& spec);
  void read_gusts(const YAML::Node& n, const std::string& path, WindSpec& spec);
  void read_shape(const YAML::Node& n, const std::string& path, PayloadShape& shape);
  void read_quadrotors(const YAML::Node& defaults, const YAML::Node& list, Scenario& s);
  void read_quadrotor_field(const YAML::Node& n, const std::string& path, const std::string& field,
                            int i, Scenario& s);
  void read_rotor(const YAML::Node& entry, const YAML::Node& defaults, const std::string& path,
                  const std::string& defaults_path, RotorModel& r);
  void read_cables(const YAML::Node& n, CableSettings& c);
  void read_simulation(const YAML::Node& n, Scenario& s);
  void read_reference(const YAML::Node& n, Scenario& s);
  void read_constraints(const YAML::Node& n, ConstraintSpec& c);
  void read_bound(const YAML::Node& n, const std::string& path, BoundSpec& b);
  void read_controller(const YAML::Node& n, Scenario& s);
  void read_obstacles(const YAML::Node& n, Scenario& s);
  void read_known(const YAML::Node& n, Scenario& s);
  void read_noise(const YAML::Node& n, const std::string& path, QuantityNoise& q);
  void read_body_noise(const YAML::Node& n, const std::string& path, BodyNoise& b);
  void read_sensing(const YAML::Node& n, SensingSpec& g);
  void read_actuators(const YAML::Node& n, ActuatorSpec& a);
  void read_events(const YAML::Node& n, Scenario& s);
  // One number (every vehicle) or a list of numbers (one per vehicle).
  std::vector<double> per_vehicle(const YAML::Node& n, const std::string& path) {
    if (n.IsSequence()) return numbers(n, path, 0, "a number or a list with one number per vehicle");
    return {number(n, path)};
  }

  std::string file_;
  std::map<std::string, Where> where_;        // key path -> line/column of its key or element
  std::map<std::string, std::string> alias_;  // merged path -> path it was read from
  bool payload_drag_given_ = false;
};

const std::vector<std::string> kTopKeys = {
    "gravity",     "duration",    "payload",    "quadrotor_defaults", "quadrotors", "cables",
    "simulation",  "reference",   "constraints", "controller",        "obstacles",
    "disturbance_seed", "environment", "sensing", "actuators", "events"};
const std::vector<std::string> kPayloadKeys = {"mass",     "inertia",          "position", "euler",
                                               "velocity", "angular_velocity", "shape", "drag"};
const std::vector<std::string> kQuadKeys = {
    "mass",  "inertia",  "max_thrust",       "cable_length", "attachment", "cable_direction",
    "euler", "velocity", "angular_velocity", "rotor", "drag", "rotor_drag"};
// Fields every vehicle must have, from its entry or from quadrotor_defaults.
const std::vector<std::pair<std::string, std::string>> kQuadRequired = {
    {"mass", "the vehicle mass in kg"},
    {"inertia", "the vehicle inertia [Jxx, Jyy, Jzz] in kg m^2"},
    {"max_thrust", "the thrust limit F_M in N"},
    {"cable_length", "the cable length l_i in m"},
    {"attachment", "r_i, the attachment point in the payload body frame, in m"},
    {"cable_direction", "e_i(0), the world-frame unit vector from the UAV to its attachment point"}};
const std::vector<std::string> kRotorKeys = {"arm_length", "thrust_factor", "drag_factor",
                                             "max_speed"};

void Loader::load(const YAML::Node& root, Scenario& s) {
  if (!root.IsDefined() || root.IsNull())
    fail("", YAML::Mark::null_mark(), "the file is empty",
         "write a scenario (see docs/scenario.md or scenarios/example-hover.yaml)");
  check_map(root, "", kTopKeys);
  if (has(root, "gravity")) s.model.gravity = number(root["gravity"], "gravity");
  if (has(root, "duration")) s.duration = number(root["duration"], "duration");
  read_payload(required(root, "", "payload", "the payload's mass and inertia"), s);
  const YAML::Node defaults = root["quadrotor_defaults"];
  read_quadrotors(defaults, required(root, "", "quadrotors", "a list with one entry per vehicle"), s);
  if (has(root, "cables")) read_cables(root["cables"], s.model.cables);
  if (has(root, "simulation")) read_simulation(root["simulation"], s);
  if (has(root, "reference")) read_reference(root["reference"], s);
  if (has(root, "constraints")) read_constraints(root["constraints"], s.constraints);
  read_controller(root["controller"], s);
  if (has(root, "obstacles")) read_obstacles(root["obstacles"], s);
  if (has(root, "disturbance_seed"))
    s.disturbance_seed = seed(root["disturbance_seed"], "disturbance_seed");
  if (has(root, "environment")) read_environment(root["environment"], s);
  if (has(root, "sensing")) read_sensing(root["sensing"], s.sensing);
  if (has(root, "actuators")) read_actuators(root["actuators"], s.actuators);
  if (has(root, "events")) read_events(root["events"], s);
}

void Loader::read_payload(const YAML::Node& n, Scenario& s) {
  const std::string p = "payload";
  check_map(n, p, kPayloadKeys);
  s.model.payload.mass = number(required(n, p, "mass", "the payload mass in kg"), p + ".mass");
  s.model.payload.inertia =
      inertia(required(n, p, "inertia", "the payload inertia [Jxx, Jyy, Jzz] in kg m^2"),
              p + ".inertia");
  InitialCondition& ic = s.initial;
  if (has(n, "position")) ic.payload_position = vec3(n["position"], p + ".position");
  if (has(n, "euler")) ic.payload_euler = vec3(n["euler"], p + ".euler");
  if (has(n, "velocity")) ic.payload_velocity = vec3(n["velocity"], p + ".velocity");
  if (has(n, "angular_velocity"))
    ic.payload_angular_velocity = vec3(n["angular_velocity"], p + ".angular_velocity");
  if (has(n, "shape")) read_shape(n["shape"], p + ".shape", s.payload_shape);
  if (has(n, "drag")) read_payload_drag(n["drag"], s);
}

void Loader::read_payload_drag(const YAML::Node& n, Scenario& s) {
  const std::string p = "payload.drag";
  payload_drag_given_ = true;
  if (n.IsSequence()) {
    s.model.payload.drag_area = vec3(n, p);
    return;
  }
  const char* fix = "write drag: [CdA_x, CdA_y, CdA_z] (m^2, payload body axes) or "
                    "drag: {coefficient: 1.05} (areas from payload.shape)";
  if (!n.IsMap()) fail_at(p, fmt::format("expected a list or a mapping, got {}", describe(n)), fix);
  check_map(n, p, {"coefficient"});
  const double cd = has(n, "coefficient") ? number(n["coefficient"], p + ".coefficient")
                                          : kBoxDragCoefficient;
  if (s.payload_shape.kind == PayloadShape::Kind::kNone)
    fail_at(p, "takes its areas from payload.shape, which is not given", fix);
  if (!(cd >= 0.0)) fail_at(p + ".coefficient", fmt::format("must be >= 0 (got {})", cd), fix);
  s.model.payload.drag_area = shape_drag_areas(s.payload_shape, cd);
}

void Loader::read_environment(const YAML::Node& n, Scenario& s) {
  const std::string p = "environment";
  check_map(n, p, {"air_density", "wind"});
  if (has(n, "air_density")) s.model.air_density = number(n["air_density"], p + ".air_density");
  if (!has(n, "wind")) return;
  const std::string wp = p + ".wind";
  const YAML::Node w = n["wind"];
  check_map(w, wp, {"mean", "turbulence", "gusts"});
  WindSpec& spec = s.environment.wind;
  spec.enabled = true;
  if (has(w, "mean")) {
    const std::string mp = wp + ".mean";
    const YAML::Node v = w["mean"];
    const char* three = "a list of 3 numbers or expressions of t [x, y, z] in m/s (world, z down)";
    if (!v.IsSequence() || v.size() != 3)
      fail_at(mp, fmt::format("expected {}, got {}", three, describe(v)), fmt::format("write {}", three));
    for (std::size_t k = 0; k < 3; ++k) {
      note(index(mp, k), v[k].Mark());
      spec.mean[k] = text(v[k], index(mp, k), "a number or an expression of t");
    }
  }
  if (has(w, "turbulence")) read_turbulence(w["turbulence"], wp + ".turbulence", spec);
  if (has(w, "gusts")) read_gusts(w["gusts"], wp + ".gusts", spec);
  // The payload's drag areas default to its shape's when the wind blows.
  if (!payload_drag_given_) s.model.payload.drag_area = shape_drag_areas(s.payload_shape);
}

void Loader::read_turbulence(const YAML::Node& n, const std::string& p, WindSpec& spec) {
  check_map(n, p, {"intensity", "wind_speed_6m", "sigma", "scale_length", "altitude",
                   "transport_speed"});
  TurbulenceSpec t;
  if (has(n, "intensity") && has(n, "wind_speed_6m"))
    fail_at(p + ".intensity", "is given together with wind_speed_6m",
            "give one: intensity (light | moderate | severe) or wind_speed_6m in m/s");
  if (has(n, "intensity")) {
    const int c = choice(n["intensity"], p + ".intensity", {"light", "moderate", "severe"});
    t.wind_speed_6m = c == 0 ? kWindSpeed6mLight : c == 1 ? kWindSpeed6mModerate : kWindSpeed6mSevere;
  }
  auto nonneg = [&](const char* key, const char* what) {
    const double v = number(n[key], child(p, key));
    if (!(v >= 0.0)) fail_at(child(p, key), fmt::format("must be >= 0 (got {})", v), what);
    return v;
  };
  auto positive3 = [&](const char* key, bool zero_ok, const char* what) {
    const Vec3 v = vec3(n[key], child(p, key));
    for (int k = 0; k < 3; ++k)
      if (!(zero_ok ? v[k] >= 0.0 : v[k] > 0.0))
        fail_at(index(child(p, key), k), fmt::format("must be {} 0 (got {})", zero_ok ? ">=" : ">", v[k]), what);
    return v;
  };
  if (has(n, "wind_speed_6m")) t.wind_speed_6m = nonneg("wind_speed_6m", "give W20, the mean wind speed at 6 m, in m/s");
  if (has(n, "sigma")) t.sigma = positive3("sigma", true, "give [sigma_u, sigma_v, sigma_w] in m/s");
  if (has(n, "scale_length")) t.scale_length = positive3("scale_length", false, "give [L_u, L_v, L_w] in m");
  if (has(n, "altitude")) t.altitude = number(n["altitude"], p + ".altitude");
  if (has(n, "transport_speed")) t.transport_speed = number(n["transport_speed"], p + ".transport_speed");
  spec.turbulence = t;
}

void Loader::read_gusts(const YAML::Node& n, const std::string& p, WindSpec& spec) {
  if (!n.IsSequence())
    fail_at(p, fmt::format("expected a list of gusts, got {}", describe(n)),
            "write '- {time: t0, amplitude: A, duration: T}' per gust");
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string q = index(p, i);
    note(q, n[i].Mark());
    check_map(n[i], q, {"time", "amplitude", "direction", "duration", "length"});
    GustSpec g;
    g.time = number(required(n[i], q, "time", "when the gust front reaches the payload, in s"), q + ".time");
    g.amplitude = number(required(n[i], q, "amplitude", "the peak gust speed in m/s"), q + ".amplitude");
    if (has(n[i], "direction")) g.direction = vec3(n[i]["direction"], q + ".direction");
    if (has(n[i], "duration")) g.duration = number(n[i]["duration"], q + ".duration");
    if (has(n[i], "length")) g.length = number(n[i]["length"], q + ".length");
    if (!g.duration && !g.length)
      fail_at(q, "missing key 'duration' (or 'length')", "add duration: T in s, or length: in m");
    spec.gusts.push_back(g);
  }
}

void Loader::read_shape(const YAML::Node& n, const std::string& path, PayloadShape& shape) {
  check_map(n, path, {"box", "prism"});
  if (n.size() != 1)
    fail_at(path, "must hold exactly one of 'box' or 'prism'",
            "write shape: {box: [sx, sy, sz]} or shape: {prism: {vertices: [[x, y], ...], height: h}}");
  if (has(n, "box")) {
    shape.kind = PayloadShape::Kind::kBox;
    shape.box_sides = vec3(n["box"], path + ".box");
    return;
  }
  const std::string p = path + ".prism";
  const YAML::Node prism = n["prism"];
  check_map(prism, p, {"vertices", "height"});
  shape.kind = PayloadShape::Kind::kPrism;
  const YAML::Node v = required(prism, p, "vertices", "the polygon [[x, y], ...] in m");
  if (!v.IsSequence())
    fail_at(p + ".vertices", fmt::format("expected a list of [x, y] points, got {}", describe(v)),
            "write vertices: [[x1, y1], [x2, y2], [x3, y3], ...]");
  shape.vertices.clear();
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string q = index(p + ".vertices", i);
    note(q, v[i].Mark());
    shape.vertices.push_back(vec2(v[i], q));
  }
  shape.height = number(required(prism, p, "height", "the prism height in m"), p + ".height");
}

void Loader::read_quadrotor_field(const YAML::Node& n, const std::string& path,
                                  const std::string& field, int i, Scenario& s) {
  // i < 0: quadrotor_defaults, parsed only to check it.
  QuadrotorModel dummy;
  QuadrotorModel& q = i >= 0 ? s.model.quadrotors[i] : dummy;
  Vec3 v3;
  if (field == "mass") q.mass = number(n, path);
  else if (field == "inertia") q.inertia = inertia(n, path);
  else if (field == "max_thrust") q.max_thrust = number(n, path);
  else if (field == "cable_length") q.cable_length = number(n, path);
  else if (field == "attachment") q.attachment = vec3(n, path);
  else if (field == "drag") q.drag_area = vec3(n, path);
  else if (field == "rotor_drag") q.rotor_drag = number(n, path);
  else {
    v3 = vec3(n, path);
    if (i < 0) return;
    InitialCondition& ic = s.initial;
    if (field == "cable_direction") ic.cable_direction[i] = v3;
    else if (field == "euler") ic.uav_euler[i] = v3;
    else if (field == "velocity") ic.uav_velocity[i] = v3;
    else if (field == "angular_velocity") ic.uav_angular_velocity[i] = v3;
  }
}

void Loader::read_rotor(const YAML::Node& entry, const YAML::Node& defaults,
                        const std::string& path, const std::string& defaults_path, RotorModel& r) {
  if (entry.IsDefined()) check_map(entry, path, kRotorKeys);
  for (const std::string& k : kRotorKeys) {
    YAML::Node src;
    std::string p;
    if (entry.IsDefined() && entry[k].IsDefined()) {
      src = entry[k];
      p = child(path, k);
    } else if (defaults.IsDefined() && defaults[k].IsDefined()) {
      src = defaults[k];
      p = child(defaults_path, k);
      alias_.emplace(child(path, k), p);
    } else {
      fail_at(entry.IsDefined() ? path : defaults_path, fmt::format("missing key '{}'", k),
              fmt::format("add '{}: ...' to the rotor block (arm_length [m], thrust_factor "
                          "[N s^2], drag_factor [N m s^2], max_speed [rad/s])",
                          k));
    }
    const double v = number(src, p);
    if (k == "arm_length") r.arm_length = v;
    else if (k == "thrust_factor") r.thrust_factor = v;
    else if (k == "drag_factor") r.drag_factor = v;
    else r.max_speed = v;
  }
}

void Loader::read_quadrotors(const YAML::Node& defaults, const YAML::Node& list, Scenario& s) {
  const std::string dp = "quadrotor_defaults";
  if (defaults.IsDefined()) {
    check_map(defaults, dp, kQuadKeys);
    for (const std::string& f : kQuadKeys) {
      if (!defaults[f].IsDefined()) continue;
      if (f == "rotor") check_map(defaults[f], child(dp, f), kRotorKeys);
      else read_quadrotor_field(defaults[f], child(dp, f), f, -1, s);
    }
  }
  if (!list.IsSequence())
    fail_at("quadrotors", fmt::format("expected a list of vehicles, got {}", describe(list)),
            "write one '- mass: ...' entry per vehicle under 'quadrotors:'");
  const int N = static_cast<int>(list.size());
  s.model.quadrotors.assign(N, QuadrotorModel{});
  s.initial.cable_direction.assign(N, Vec3(0, 0, 1));
  s.initial.uav_euler.assign(N, Vec3::Zero());
  s.initial.uav_velocity.assign(N, Vec3::Zero());
  s.initial.uav_angular_velocity.assign(N, Vec3::Zero());
  for (int i = 0; i < N; ++i) {
    const std::string p = index("quadrotors", i);
    const YAML::Node e = list[i];
    note(p, e.Mark());
    check_map(e, p, kQuadKeys);
    for (const std::string& f : kQuadKeys) {
      if (f == "rotor") continue;
      const std::string fp = child(p, f);
      if (e[f].IsDefined()) {
        read_quadrotor_field(e[f], fp, f, i, s);
      } else if (defaults.IsDefined() && defaults[f].IsDefined()) {
        alias_.emplace(fp, child(dp, f));
        read_quadrotor_field(defaults[f], child(dp, f), f, i, s);
      } else {
        for (const auto& [req, what] : kQuadRequired)
          if (req == f)
            fail_at(p, fmt::format("missing key '{}' (and no quadrotor_defaults.{})", f, f),
                    fmt::format("add '{}: ...' ({}) to this entry or to quadrotor_defaults", f, what));
      }
    }
    const YAML::Node re = e["rotor"];
    const YAML::Node rd = defaults.IsDefined() ? defaults["rotor"] : YAML::Node(YAML::NodeType::Undefined);
    if (re.IsDefined() || rd.IsDefined()) {
      RotorModel r;
      read_rotor(re, rd, child(p, "rotor"), child(dp, "rotor"), r);
      s.model.quadrotors[i].rotor = r;
    }
  }
}

void Loader::read_cables(const YAML::Node& n, CableSettings& c) {
  const std::string p = "cables";
  check_map(n, p, {"model", "stiffness", "damping", "baumgarte_rate", "slack_threshold"});
  if (has(n, "model"))
    c.kind = choice(n["model"], p + ".model", {"rigid", "elastic"}) == 0 ? CableKind::kRigid
                                                                          : CableKind::kElastic;
  if (has(n, "stiffness")) c.stiffness = number(n["stiffness"], p + ".stiffness");
  if (has(n, "damping")) c.damping = number(n["damping"], p + ".damping");
  if (has(n, "baumgarte_rate")) c.baumgarte_rate = number(n["baumgarte_rate"], p + ".baumgarte_rate");
  if (has(n, "slack_threshold"))
    c.slack_threshold = number(n["slack_threshold"], p + ".slack_threshold");
}

void Loader::read_simulation(const YAML::Node& n, Scenario& s) {
  const std::string p = "simulation";
  check_map(n, p, {"integrator", "dt", "rtol", "atol", "control_rate", "mode", "output_rate"});
  IntegratorSettings& g = s.integrator;
  if (has(n, "integrator"))
    g.kind = choice(n["integrator"], p + ".integrator", {"rk4", "dopri5"}) == 0
                 ? IntegratorKind::kRk4
                 : IntegratorKind::kDopri5;
  if (has(n, "dt")) g.dt = number(n["dt"], p + ".dt");
  if (has(n, "rtol")) g.rtol = number(n["rtol"], p + ".rtol");
  if (has(n, "atol")) g.atol = number(n["atol"], p + ".atol");
  if (has(n, "control_rate")) s.simulation.control_rate = number(n["control_rate"], p + ".control_rate");
  if (has(n, "mode"))
    s.simulation.mode = choice(n["mode"], p + ".mode", {"zoh", "continuous"}) == 0
                            ? ControlMode::kZoh
                            : ControlMode::kContinuous;
  if (has(n, "output_rate")) s.simulation.output_rate = number(n["output_rate"], p + ".output_rate");
}

void Loader::read_reference(const YAML::Node& n, Scenario& s) {
  const std::string p = "reference";
  check_map(n, p, {"payload_position", "payload_euler", "uav_yaw", "formation"});
  ReferenceSpec& r = s.reference;
  const char* three = "a list of 3 expressions of t, e.g. [\"0.2*t\", \"0\", \"-1.5\"]";
  for (const char* key : {"payload_position", "payload_euler"}) {
    if (!has(n, key)) continue;
    const std::string kp = child(p, key);
    const YAML::Node v = n[key];
    if (!v.IsSequence() || v.size() != 3)
      fail_at(kp, fmt::format("expected {}, got {}", three, describe(v)), fmt::format("write {}", three));
    auto& dst = std::string_view(key) == "payload_position" ? r.payload_position : r.payload_euler;
    for (std::size_t k = 0; k < 3; ++k) {
      note(index(kp, k), v[k].Mark());
      dst[k] = text(v[k], index(kp, k), "an expression of t (a string)");
    }
  }
  if (has(n, "uav_yaw")) {
    const YAML::Node v = n["uav_yaw"];
    const std::string kp = p + ".uav_yaw";
    r.uav_yaw.clear();
    if (v.IsSequence()) {
      for (std::size_t k = 0; k < v.size(); ++k) {
        note(index(kp, k), v[k].Mark());
        r.uav_yaw.push_back(text(v[k], index(kp, k), "an expression of t (a string)"));
      }
    } else {
      r.uav_yaw.push_back(text(v, kp, "an expression of t, or a list with one per vehicle"));
    }
  }
  if (has(n, "formation")) {
    const std::string fp = p + ".formation";
    const YAML::Node f = n["formation"];
    check_map(f, fp, {"rule", "phi", "lookahead", "spread", "nominal_inertia", "hover_distance",
                      "filter_bandwidth", "filter_order", "start", "start_blend_time"});
    FormationSpec& fs = r.formation;
    if (has(f, "rule"))
      fs.rule = choice(f["rule"], fp + ".rule", {"lookahead", "balanced"}) == 0
                    ? FormationRule::kLookahead
                    : FormationRule::kBalanced;
    if (has(f, "phi")) fs.phi = number(f["phi"], fp + ".phi");
    if (has(f, "lookahead")) fs.lookahead = number(f["lookahead"], fp + ".lookahead");
    if (has(f, "spread")) fs.spread = number(f["spread"], fp + ".spread");
    if (has(f, "nominal_inertia"))
      fs.nominal_inertia = inertia(f["nominal_inertia"], fp + ".nominal_inertia");
    if (has(f, "hover_distance")) fs.hover_distance = number(f["hover_distance"], fp + ".hover_distance");
    if (has(f, "filter_bandwidth"))
      fs.filter_bandwidth = number(f["filter_bandwidth"], fp + ".filter_bandwidth");
    if (has(f, "start"))
      fs.start = choice(f["start"], fp + ".start", {"initial", "balanced"}) == 0
                     ? FormationSpec::Start::kInitial
                     : FormationSpec::Start::kBalanced;
    if (has(f, "start_blend_time"))
      fs.start_blend_time = number(f["start_blend_time"], fp + ".start_blend_time");
    if (has(f, "filter_order")) {
      const std::string op = fp + ".filter_order";
      const double m = number(f["filter_order"], op);
      if (m != std::floor(m) || m < 1 || m > kMaxFilterOrder)
        fail_at(op, fmt::format("must be a whole number from 1 to {} (got {})", kMaxFilterOrder, m),
                "give the order m of the low-pass filter (lambda / (s + lambda))^m, e.g. 4");
      fs.filter_order = static_cast<int>(m);
    }
  }
}

void Loader::read_bound(const YAML::Node& n, const std::string& path, BoundSpec& b) {
  check_map(n, path, {"start", "end", "rate"});
  if (has(n, "start")) b.start = number(n["start"], path + ".start");
  if (has(n, "end")) b.end = number(n["end"], path + ".end");
  if (has(n, "rate")) b.rate = number(n["rate"], path + ".rate");
}

void Loader::read_constraints(const YAML::Node& n, ConstraintSpec& c) {
  const std::string p = "constraints";
  check_map(n, p, {"payload", "uav", "separation_upper", "separation_lower"});
  if (has(n, "payload")) read_bound(n["payload"], p + ".payload", c.payload);
  if (has(n, "uav")) read_bound(n["uav"], p + ".uav", c.uav);
  if (has(n, "separation_upper"))
    read_bound(n["separation_upper"], p + ".separation_upper", c.separation_upper);
  if (has(n, "separation_lower"))
    read_bound(n["separation_lower"], p + ".separation_lower", c.separation_lower);
}

void Loader::read_controller(const YAML::Node& n, Scenario& s) {
  // A key left out takes the variant's default (default_params), so the variant comes first.
  const int N = s.model.num_uavs();
  const std::string p = "controller";
  ControllerVariant variant = ControllerParams{}.variant;
  if (!n.IsDefined()) {
    s.controller = default_params(variant, N);
    return;
  }
  std::vector<std::string> keys = {"variant", "known"};
  for_each_controller_param(default_params(variant, N),
                            [&](std::string_view k, const std::vector<double>&) { keys.emplace_back(k); });
  check_map(n, p, keys);
  if (has(n, "variant"))
    variant = choice(n["variant"], p + ".variant", {"printed", "corrected"}) == 0
                  ? ControllerVariant::kPrinted
                  : ControllerVariant::kCorrected;
  s.controller = default_params(variant, N);
  for (const auto& kv : n) {
    const YAML::Node k = kv.first;
    const std::string key = k.Scalar();
    if (key == "variant") continue;
    if (key == "known") {
      read_known(kv.second, s);
      continue;
    }
    const std::string kp = child(p, key);
    const YAML::Node v = kv.second;
    std::vector<double> values;
    if (v.IsSequence()) values = numbers(v, kp, 0, "a number or a list with one number per vehicle");
    else values.push_back(number(v, kp));
    std::string error;
    if (!set_controller_param(s.controller, key, values, N, &error))
      fail_at(kp, error,
              "payload gains take one number; per-vehicle parameters (suffix i) take one number "
              "for all vehicles or a list with one per vehicle");
  }
}

void Loader::read_known(const YAML::Node& n, Scenario& s) {
  const std::string p = "controller.known";
  check_map(n, p, {"payload_mass", "mass", "cable_length", "max_thrust", "attachment"});
  KnownModel& k = s.known;
  if (has(n, "payload_mass")) k.payload_mass = number(n["payload_mass"], p + ".payload_mass");
  if (has(n, "mass")) k.mass = per_vehicle(n["mass"], p + ".mass");
  if (has(n, "cable_length")) k.cable_length = per_vehicle(n["cable_length"], p + ".cable_length");
  if (has(n, "max_thrust")) k.max_thrust = per_vehicle(n["max_thrust"], p + ".max_thrust");
  if (has(n, "attachment")) {
    const YAML::Node a = n["attachment"];
    const std::string ap = p + ".attachment";
    if (!a.IsSequence())
      fail_at(ap, fmt::format("expected a list of [x, y, z], got {}", describe(a)),
              "give one [x, y, z] per vehicle, payload frame, in m");
    k.attachment.clear();
    for (std::size_t i = 0; i < a.size(); ++i) {
      note(index(ap, i), a[i].Mark());
      k.attachment.push_back(vec3(a[i], index(ap, i)));
    }
  }
}

// A quantity's errors: a number (the white-noise sigma) or {sigma, bias, bias_walk}.
void Loader::read_noise(const YAML::Node& n, const std::string& p, QuantityNoise& q) {
  if (n.IsScalar()) {
    q.sigma = number(n, p);
    return;
  }
  check_map(n, p, {"sigma", "bias", "bias_walk"});
  if (has(n, "sigma")) q.sigma = number(n["sigma"], p + ".sigma");
  if (has(n, "bias")) {
    const YAML::Node b = n["bias"];
    q.bias = b.IsSequence() ? vec3(b, p + ".bias") : Vec3::Constant(number(b, p + ".bias"));
  }
  if (has(n, "bias_walk")) q.bias_walk = number(n["bias_walk"], p + ".bias_walk");
}

void Loader::read_body_noise(const YAML::Node& n, const std::string& p, BodyNoise& b) {
  check_map(n, p, {"position", "velocity", "attitude", "angular_rate"});
  if (has(n, "position")) read_noise(n["position"], p + ".position", b.position);
  if (has(n, "velocity")) read_noise(n["velocity"], p + ".velocity", b.velocity);
  if (has(n, "attitude")) read_noise(n["attitude"], p + ".attitude", b.attitude);
  if (has(n, "angular_rate")) read_noise(n["angular_rate"], p + ".angular_rate", b.angular_rate);
}

void Loader::read_sensing(const YAML::Node& n, SensingSpec& g) {
  const std::string p = "sensing";
  check_map(n, p, {"payload", "vehicles", "cable_direction", "delay", "rate"});
  if (has(n, "payload")) read_body_noise(n["payload"], p + ".payload", g.payload);
  if (has(n, "vehicles")) read_body_noise(n["vehicles"], p + ".vehicles", g.vehicles);
  if (has(n, "cable_direction"))
    read_noise(n["cable_direction"], p + ".cable_direction", g.cable_direction);
  if (has(n, "delay")) g.delay = number(n["delay"], p + ".delay");
  if (has(n, "rate")) g.rate = number(n["rate"], p + ".rate");
}

void Loader::read_actuators(const YAML::Node& n, ActuatorSpec& a) {
  const std::string p = "actuators";
  check_map(n, p, {"thrust_time_constant", "torque_time_constant", "thrust_rate_limit",
                   "computation_delay"});
  if (has(n, "thrust_time_constant"))
    a.thrust_time_constant = per_vehicle(n["thrust_time_constant"], p + ".thrust_time_constant");
  if (has(n, "torque_time_constant"))
    a.torque_time_constant = per_vehicle(n["torque_time_constant"], p + ".torque_time_constant");
  if (has(n, "thrust_rate_limit"))
    a.thrust_rate_limit = per_vehicle(n["thrust_rate_limit"], p + ".thrust_rate_limit");
  if (has(n, "computation_delay"))
    a.computation_delay = number(n["computation_delay"], p + ".computation_delay");
}

void Loader::read_events(const YAML::Node& n, Scenario& s) {
  const char* fix = "write '- {time: t, kind: cable_break, uav: i}' or "
                    "'- {time: t, kind: thrust_loss, uav: i, fraction: f}' per event";
  if (!n.IsSequence())
    fail_at("events", fmt::format("expected a list of events, got {}", describe(n)), fix);
  s.events.clear();
  for (std::size_t j = 0; j < n.size(); ++j) {
    const std::string p = index("events", j);
    note(p, n[j].Mark());
    check_map(n[j], p, {"time", "kind", "uav", "fraction"});
    Event e;
    e.time = number(required(n[j], p, "time", "the time of the failure in s"), p + ".time");
    e.kind = choice(required(n[j], p, "kind", "cable_break or thrust_loss"), p + ".kind",
                    {"cable_break", "thrust_loss"}) == 0
                 ? Event::Kind::kCableBreak
                 : Event::Kind::kThrustLoss;
    const double uav = number(required(n[j], p, "uav", "the 1-based vehicle number"), p + ".uav");
    if (uav != std::floor(uav) || uav < 1 || uav > s.model.num_uavs())
      fail_at(p + ".uav",
              fmt::format("must be a vehicle number from 1 to {} (got {})", s.model.num_uavs(), uav),
              "give the 1-based vehicle number, as in the trajectory columns");
    e.uav = static_cast<int>(uav) - 1;
    if (e.kind == Event::Kind::kThrustLoss)
      e.fraction = number(required(n[j], p, "fraction", "the share of the thrust limit lost"),
                          p + ".fraction");
    else if (has(n[j], "fraction"))
      fail_at(p + ".fraction", "applies to thrust_loss only", "remove it from the cable_break");
    s.events.push_back(e);
  }
}

void Loader::read_obstacles(const YAML::Node& n, Scenario& s) {
  if (!n.IsSequence())
    fail_at("obstacles", fmt::format("expected a list of cylinders, got {}", describe(n)),
            "write '- {center: [x, y], radius: r, z: [zmin, zmax]}' per obstacle");
  s.obstacles.clear();
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string p = index("obstacles", i);
    note(p, n[i].Mark());
    check_map(n[i], p, {"center", "radius", "z"});
    Obstacle o;
    o.center = vec2(required(n[i], p, "center", "[x, y] of the axis in m"), p + ".center");
    o.radius = number(required(n[i], p, "radius", "the radius in m"), p + ".radius");
    const auto z = numbers(required(n[i], p, "z", "[zmin, zmax] in m"), p + ".z", 2,
                           "a list [zmin, zmax]");
    o.z_min = z[0];
    o.z_max = z[1];
    s.obstacles.push_back(o);
  }
}

// 1-based line where the second YAML document of `yaml` starts: the second '---' (the first
// when content precedes it), or the first content after a '...' end marker; else the node's
// own mark (0 when unknown).
int second_document_line(std::string_view yaml, const YAML::Node& second) {
  auto marker = [](std::string_view l, std::string_view m) {
    return l.substr(0, 3) == m && (l.size() == 3 || l[3] == ' ' || l[3] == '\t' || l[3] == '\r');
  };
  bool content = false, ended = false;
  int line = 0;
  for (std::size_t pos = 0; pos <= yaml.size(); ++line) {
    std::size_t end = yaml.find('\n', pos);
    if (end == std::string_view::npos) end = yaml.size();
    const std::string_view l = yaml.substr(pos, end - pos);
    pos = end + 1;
    const std::size_t first = l.find_first_not_of(" \t\r");
    const bool blank = first == std::string_view::npos || l[first] == '#';
    const bool directive = !l.empty() && l[0] == '%';
    if (marker(l, "---")) {
      if (content || ended) return line + 1;
      content = true;  // the first document starts here (possibly with content on this line)
    } else if (marker(l, "...")) {
      ended = true;
    } else if (!blank && !directive) {
      if (ended) return line + 1;
      content = true;
    }
    if (end == yaml.size()) break;
  }
  return second.Mark().line >= 0 ? second.Mark().line + 1 : 0;
}

std::optional<LoadError> load_text(std::string_view yaml, const std::string& source,
                                   const std::string& path, Scenario& out) {
  out = Scenario{};
  out.name = std::filesystem::path(source).stem().string();
  out.source = path;
  Loader loader(source);
  try {
    const std::vector<YAML::Node> docs = YAML::LoadAll(std::string(yaml));
    if (docs.size() > 1) {
      const int line = second_document_line(yaml, docs[1]);
      return LoadError{source, line, line > 0 ? 1 : 0, "",
                       fmt::format("holds {} YAML documents; a scenario file holds exactly one",
                                   docs.size()),
                       line > 0 ? fmt::format("delete everything from line {} on (or split the "
                                              "file: one scenario per file)", line)
                                : "keep one document: delete the extra '---' and '...' lines"};
    }
    loader.load(docs.empty() ? YAML::Node() : docs[0], out);
  } catch (const Failure& f) {
    return f.error;
  } catch (const YAML::ParserException& e) {
    return LoadError{source, e.mark.line >= 0 ? e.mark.line + 1 : 0,
                     e.mark.column >= 0 ? e.mark.column + 1 : 0, "",
                     "YAML syntax error: " + e.msg,
                     "check the indentation (spaces, no tabs), colons and brackets near this line"};
  } catch (const YAML::Exception& e) {
    return LoadError{source, e.mark.line >= 0 ? e.mark.line + 1 : 0,
                     e.mark.column >= 0 ? e.mark.column + 1 : 0, "", "YAML error: " + e.msg,
                     "check the file against docs/scenario.md"};
  }
  if (auto e = finalize_scenario(out)) return loader.error_at(e->key, e->message, e->fix);
  return std::nullopt;
}

}  // namespace

std::optional<LoadError> load_scenario_string(std::string_view yaml, const std::string& source_name,
                                              Scenario& out) {
  return load_text(yaml, source_name, "", out);
}

std::optional<LoadError> load_scenario_file(const std::string& path, Scenario& out) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return LoadError{path, 0, 0, "", "is a directory, not a scenario file",
                     "give the path of a .yaml scenario file"};
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return LoadError{path, 0, 0, "",
                     std::filesystem::exists(path, ec) ? "cannot be read (permission denied?)"
                                                       : "no such file",
                     "check the path; shipped scenarios are in the scenarios/ folder"};
  std::ostringstream ss;
  ss << in.rdbuf();
  return load_text(ss.str(), path, path, out);
}

}  // namespace cotrans::io
