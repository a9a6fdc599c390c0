// YAML scenario loader: maps the file format of docs/scenario.md onto Scenario, walking the
// tables of io/scenario_schema.h (plain keys read generically, structured ones by hand), and
// reports the first problem with its file, key path, line and fix.
#include "io/scenario_yaml.h"

#include <algorithm>
#include <array>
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
#include <stdexcept>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "io/did_you_mean.h"
#include "io/scenario_schema.h"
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
        if (const std::string_view why = schema::retired(p); !why.empty())
          fail(p, k.Mark(), fmt::format("is no longer a key: {}", why), "remove the line");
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

  // A mapping of the schema (scenario_schema.h): its keys checked, then every given key read
  // in the table's order (a required one missing is an error); custom keys by read_custom.
  void read_table(const YAML::Node& n, const std::string& path, const SchemaTable& table,
                  Scenario& s, int i);
  void read_key(const YAML::Node& n, const std::string& path, const SchemaField& f, Scenario& s,
                int i);
  // One plain value of the schema into s (vehicle i).
  void read_value(const SchemaField& f, const YAML::Node& n, const std::string& path, Scenario& s,
                  int i);
  double checked(const SchemaField& f, double v, const std::string& path) const {
    if (f.check)
      if (auto bad = f.check(v)) fail_at(path, bad->first, bad->second);
    return v;
  }
  // The SchemaCustom keys, by key path.
  void read_custom(const YAML::Node& n, const std::string& path, Scenario& s);
  void read_payload_drag(const YAML::Node& n, Scenario& s);
  void read_wind(const YAML::Node& w, const std::string& path, Scenario& s);
  void read_turbulence(const YAML::Node& n, const std::string& path, WindSpec& spec);
  void read_gusts(const YAML::Node& n, const std::string& path, WindSpec& spec);
  void read_shape(const YAML::Node& n, const std::string& path, PayloadShape& shape);
  void read_quadrotors(const YAML::Node& defaults, const YAML::Node& list, Scenario& s);
  void check_quadrotor_defaults(const YAML::Node& defaults, const std::string& path);
  void read_rotor(const YAML::Node& entry, const YAML::Node& defaults, const std::string& path,
                  const std::string& defaults_path, Scenario& s, int i);
  void read_expressions3(const YAML::Node& v, const std::string& path, std::array<std::string, 3>& dst);
  void read_uav_yaw(const YAML::Node& v, const std::string& path, ReferenceSpec& r);
  void read_controller(const YAML::Node& n, Scenario& s);
  void read_obstacles(const YAML::Node& n, Scenario& s);
  void read_known_attachment(const YAML::Node& a, const std::string& path, KnownModel& k);
  void read_noise(const YAML::Node& n, const std::string& path, QuantityNoise& q);
  void read_body_noise(const YAML::Node& n, const std::string& path, BodyNoise& b);
  void read_events(const YAML::Node& n, Scenario& s);
  // One number (every vehicle) or a list of numbers (one per vehicle).
  std::vector<double> per_vehicle(const YAML::Node& n, const std::string& path) {
    if (n.IsSequence()) return numbers(n, path, 0, "a number or a list with one number per vehicle");
    return {number(n, path)};
  }

  std::string file_;
  YAML::Node root_;                           // the file's top-level mapping
  std::map<std::string, Where> where_;        // key path -> line/column of its key or element
  std::map<std::string, std::string> alias_;  // merged path -> path it was read from
  bool payload_drag_given_ = false;
};

void Loader::load(const YAML::Node& root, Scenario& s) {
  if (!root.IsDefined() || root.IsNull())
    fail("", YAML::Mark::null_mark(), "the file is empty",
         "write a scenario (see docs/scenario.md or scenarios/example-hover.yaml)");
  root_ = root;
  read_table(root, "", schema::top(), s, 0);
  // Without a controller block every parameter takes the default variant's value.
  if (!has(root, "controller"))
    s.controller = default_params(ControllerParams{}.variant, s.model.num_uavs());
}

void Loader::read_table(const YAML::Node& n, const std::string& path, const SchemaTable& table,
                        Scenario& s, int i) {
  check_map(n, path, schema::keys(table));
  for (const bool last : {false, true})
    for (const SchemaField& f : table)
      if (f.read_last == last) read_key(n, path, f, s, i);
}

void Loader::read_key(const YAML::Node& n, const std::string& path, const SchemaField& f,
                      Scenario& s, int i) {
  const YAML::Node v = n[f.key];
  if (!v.IsDefined()) {
    if (!f.required.empty())
      fail_at(path, fmt::format("missing key '{}'", f.key),
              fmt::format("add '{}: ...' ({})", f.key, f.required));
    return;
  }
  const std::string p = child(path, f.key);
  if (const auto* t = std::get_if<SchemaNested>(&f.access)) read_table(v, p, t->table(), s, i);
  else if (std::holds_alternative<SchemaCustom>(f.access)) read_custom(v, p, s);
  else read_value(f, v, p, s, i);
}

void Loader::read_value(const SchemaField& f, const YAML::Node& n, const std::string& path,
                        Scenario& s, int i) {
  std::visit(
      [&](const auto& a) {
        using A = std::decay_t<decltype(a)>;
        if constexpr (std::is_same_v<A, SchemaMember<double>> ||
                      std::is_same_v<A, SchemaMember<std::optional<double>>>)
          a.get(s, i) = checked(f, number(n, path), path);
        else if constexpr (std::is_same_v<A, SchemaMember<int>>)
          a.get(s, i) = static_cast<int>(checked(f, number(n, path), path));
        else if constexpr (std::is_same_v<A, SchemaMember<std::uint64_t>>) a.get(s, i) = seed(n, path);
        else if constexpr (std::is_same_v<A, SchemaMember<Vec3>>) a.get(s, i) = vec3(n, path);
        else if constexpr (std::is_same_v<A, SchemaMember<Mat3>>) a.get(s, i) = inertia(n, path);
        else if constexpr (std::is_same_v<A, SchemaMember<std::vector<double>>>)
          a.get(s, i) = per_vehicle(n, path);
        else if constexpr (std::is_same_v<A, SchemaChoice>) a.set(s, i, choice(n, path, a.options));
      },
      f.access);
}

void Loader::read_custom(const YAML::Node& n, const std::string& p, Scenario& s) {
  if (p == "quadrotor_defaults") return;  // read with each entry of quadrotors
  if (p == "quadrotors") read_quadrotors(root_["quadrotor_defaults"], n, s);
  else if (p == "payload.shape") read_shape(n, p, s.payload_shape);
  else if (p == "payload.drag") read_payload_drag(n, s);
  else if (p == "reference.payload_position") read_expressions3(n, p, s.reference.payload_position);
  else if (p == "reference.payload_euler") read_expressions3(n, p, s.reference.payload_euler);
  else if (p == "reference.uav_yaw") read_uav_yaw(n, p, s.reference);
  else if (p == "controller") read_controller(n, s);
  else if (p == "controller.known.attachment") read_known_attachment(n, p, s.known);
  else if (p == "obstacles") read_obstacles(n, s);
  else if (p == "environment.wind") read_wind(n, p, s);
  else if (p == "sensing.payload") read_body_noise(n, p, s.sensing.payload);
  else if (p == "sensing.vehicles") read_body_noise(n, p, s.sensing.vehicles);
  else if (p == "sensing.cable_direction") read_noise(n, p, s.sensing.cable_direction);
  else if (p == "events") read_events(n, s);
  else throw std::logic_error("scenario loader: no reader for the custom key " + p);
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
  check_map(n, p, schema::keys(schema::payload_drag()));
  const double cd = has(n, "coefficient") ? number(n["coefficient"], p + ".coefficient")
                                          : kBoxDragCoefficient;
  if (s.payload_shape.kind == PayloadShape::Kind::kNone)
    fail_at(p, "takes its areas from payload.shape, which is not given", fix);
  if (!(cd >= 0.0)) fail_at(p + ".coefficient", fmt::format("must be >= 0 (got {})", cd), fix);
  s.model.payload.drag_area = shape_drag_areas(s.payload_shape, cd);
}

void Loader::read_wind(const YAML::Node& w, const std::string& wp, Scenario& s) {
  check_map(w, wp, schema::keys(schema::wind()));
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
  check_map(n, p, schema::keys(schema::turbulence()));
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
    check_map(n[i], q, schema::keys(schema::gust()));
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
  check_map(n, path, schema::keys(schema::shape()));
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
  check_map(prism, p, schema::keys(schema::prism()));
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

void Loader::read_rotor(const YAML::Node& entry, const YAML::Node& defaults,
                        const std::string& path, const std::string& defaults_path, Scenario& s,
                        int i) {
  const SchemaTable& table = schema::rotor();
  if (entry.IsDefined()) check_map(entry, path, schema::keys(table));
  std::string units;
  for (const SchemaField& f : table) units += fmt::format("{}{} {}", units.empty() ? "" : ", ", f.key, f.doc);
  s.model.quadrotors[i].rotor = RotorModel{};
  for (const SchemaField& f : table) {
    const std::string& k = f.key;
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
              fmt::format("add '{}: ...' to the rotor block ({})", k, units));
    }
    read_value(f, src, p, s, i);
  }
}

// quadrotor_defaults is read with each entry; here its keys and values are only checked (into
// a scratch one-vehicle scenario).
void Loader::check_quadrotor_defaults(const YAML::Node& defaults, const std::string& dp) {
  const SchemaTable& table = schema::quadrotor();
  check_map(defaults, dp, schema::keys(table));
  Scenario scratch;
  scratch.model.quadrotors.resize(1);
  scratch.initial.cable_direction.resize(1);
  scratch.initial.uav_euler.resize(1);
  scratch.initial.uav_velocity.resize(1);
  scratch.initial.uav_angular_velocity.resize(1);
  for (const SchemaField& f : table) {
    if (!defaults[f.key].IsDefined()) continue;
    if (const auto* t = std::get_if<SchemaNested>(&f.access))
      check_map(defaults[f.key], child(dp, f.key), schema::keys(t->table()));
    else
      read_value(f, defaults[f.key], child(dp, f.key), scratch, 0);
  }
}

void Loader::read_quadrotors(const YAML::Node& defaults, const YAML::Node& list, Scenario& s) {
  const std::string dp = "quadrotor_defaults";
  if (defaults.IsDefined()) check_quadrotor_defaults(defaults, dp);
  if (!list.IsSequence())
    fail_at("quadrotors", fmt::format("expected a list of vehicles, got {}", describe(list)),
            "write one '- mass: ...' entry per vehicle under 'quadrotors:'");
  const int N = static_cast<int>(list.size());
  s.model.quadrotors.assign(N, QuadrotorModel{});
  s.initial.cable_direction.assign(N, Vec3(0, 0, 1));
  s.initial.uav_euler.assign(N, Vec3::Zero());
  s.initial.uav_velocity.assign(N, Vec3::Zero());
  s.initial.uav_angular_velocity.assign(N, Vec3::Zero());
  const SchemaTable& table = schema::quadrotor();
  for (int i = 0; i < N; ++i) {
    const std::string p = index("quadrotors", i);
    const YAML::Node e = list[i];
    note(p, e.Mark());
    check_map(e, p, schema::keys(table));
    for (const SchemaField& f : table) {
      if (std::holds_alternative<SchemaNested>(f.access)) continue;  // rotor: below
      const std::string fp = child(p, f.key);
      if (e[f.key].IsDefined()) {
        read_value(f, e[f.key], fp, s, i);
      } else if (defaults.IsDefined() && defaults[f.key].IsDefined()) {
        alias_.emplace(fp, child(dp, f.key));
        read_value(f, defaults[f.key], child(dp, f.key), s, i);
      } else if (!f.required.empty()) {
        fail_at(p, fmt::format("missing key '{}' (and no quadrotor_defaults.{})", f.key, f.key),
                fmt::format("add '{}: ...' ({}) to this entry or to quadrotor_defaults", f.key,
                            f.required));
      }
    }
    const YAML::Node re = e["rotor"];
    const YAML::Node rd = defaults.IsDefined() ? defaults["rotor"] : YAML::Node(YAML::NodeType::Undefined);
    if (re.IsDefined() || rd.IsDefined()) read_rotor(re, rd, child(p, "rotor"), child(dp, "rotor"), s, i);
  }
}

void Loader::read_expressions3(const YAML::Node& v, const std::string& kp,
                               std::array<std::string, 3>& dst) {
  const char* three = "a list of 3 expressions of t, e.g. [\"0.2*t\", \"0\", \"-1.5\"]";
  if (!v.IsSequence() || v.size() != 3)
    fail_at(kp, fmt::format("expected {}, got {}", three, describe(v)), fmt::format("write {}", three));
  for (std::size_t k = 0; k < 3; ++k) {
    note(index(kp, k), v[k].Mark());
    dst[k] = text(v[k], index(kp, k), "an expression of t (a string)");
  }
}

void Loader::read_uav_yaw(const YAML::Node& v, const std::string& kp, ReferenceSpec& r) {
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

void Loader::read_controller(const YAML::Node& n, Scenario& s) {
  // A key left out takes the variant's default (default_params), so the variant comes first.
  const int N = s.model.num_uavs();
  const std::string p = "controller";
  const SchemaTable& table = schema::controller();
  std::vector<std::string> keys = schema::keys(table);
  for_each_controller_param(default_params(ControllerParams{}.variant, N),
                            [&](std::string_view k, const std::vector<double>&) { keys.emplace_back(k); });
  check_map(n, p, keys);
  if (has(n, "variant")) read_value(schema::field(table, "variant"), n["variant"], p + ".variant", s, 0);
  s.controller = default_params(s.controller.variant, N);
  for (const auto& kv : n) {
    const YAML::Node k = kv.first;
    const std::string key = k.Scalar();
    if (key == "variant") continue;
    if (key == "known") {
      read_table(kv.second, child(p, key), schema::known(), s, 0);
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

void Loader::read_known_attachment(const YAML::Node& a, const std::string& ap, KnownModel& k) {
  if (!a.IsSequence())
    fail_at(ap, fmt::format("expected a list of [x, y, z], got {}", describe(a)),
            "give one [x, y, z] per vehicle, payload frame, in m");
  k.attachment.clear();
  for (std::size_t i = 0; i < a.size(); ++i) {
    note(index(ap, i), a[i].Mark());
    k.attachment.push_back(vec3(a[i], index(ap, i)));
  }
}

// A quantity's errors: a number (the white-noise sigma) or {sigma, bias, bias_walk}.
void Loader::read_noise(const YAML::Node& n, const std::string& p, QuantityNoise& q) {
  if (n.IsScalar()) {
    q.sigma = number(n, p);
    return;
  }
  check_map(n, p, schema::keys(schema::noise()));
  if (has(n, "sigma")) q.sigma = number(n["sigma"], p + ".sigma");
  if (has(n, "bias")) {
    const YAML::Node b = n["bias"];
    q.bias = b.IsSequence() ? vec3(b, p + ".bias") : Vec3::Constant(number(b, p + ".bias"));
  }
  if (has(n, "bias_walk")) q.bias_walk = number(n["bias_walk"], p + ".bias_walk");
}

void Loader::read_body_noise(const YAML::Node& n, const std::string& p, BodyNoise& b) {
  check_map(n, p, schema::keys(schema::body_noise()));
  if (has(n, "position")) read_noise(n["position"], p + ".position", b.position);
  if (has(n, "velocity")) read_noise(n["velocity"], p + ".velocity", b.velocity);
  if (has(n, "attitude")) read_noise(n["attitude"], p + ".attitude", b.attitude);
  if (has(n, "angular_rate")) read_noise(n["angular_rate"], p + ".angular_rate", b.angular_rate);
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
    check_map(n[j], p, schema::keys(schema::event()));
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
    check_map(n[i], p, schema::keys(schema::obstacle()));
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
