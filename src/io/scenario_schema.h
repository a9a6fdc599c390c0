#pragma once
// The scenario file format (docs/scenario.md) as data: one table per mapping of the file, one
// entry per key, in the file's order. The YAML reader (scenario_yaml.cc), the JSON writer
// (scenario_json.cc) and `cotrans init`'s commented writer (apps/cotrans/init.cc) all walk
// these tables, so a plain key (a number, vector, inertia, choice or per-vehicle list) is
// added with one entry here: the reader accepts and reads it, the resolved JSON writes it,
// init can write it with its comment.
//
// An entry names the key, where its value lives in a Scenario (the accessor; `i` is the
// vehicle for the per-vehicle tables quadrotor() and rotor(), 0 elsewhere), its meaning and
// unit, whether it is required, when the JSON writes it, and a read-time check. Defaults are
// the struct initialisers of include/cotrans/scenario.h (not repeated here); the checks of
// values that need the whole scenario stay in finalize_scenario(). Keys whose value has its
// own structure (lists of events, shapes, expressions, the controller's gains...) are
// SchemaCustom: the table still lists them, in order, and the reader and writers handle them
// by their key path.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "cotrans/scenario.h"

namespace cotrans::io {

/// Reference to a value of type V in a scenario, for writing and for reading.
template <class V>
struct SchemaMember {
  V& (*get)(Scenario& s, int i);
  const V& (*read)(const Scenario& s, int i);
};

/// An enum written as one of `options` (option k is the enum value k).
struct SchemaChoice {
  std::vector<std::string> options;
  int (*read)(const Scenario& s, int i);
  void (*set)(Scenario& s, int i, int option);
};

struct SchemaField;
using SchemaTable = std::vector<SchemaField>;

/// A mapping with its own table.
struct SchemaNested {
  const SchemaTable& (*table)();
};

/// A value with its own structure, read and written by hand (by its key path).
struct SchemaCustom {};

/// What a key holds: Vec3 is [x, y, z]; Mat3 an inertia (diagonal [a, b, c] or 3x3 rows);
/// std::vector<double> one number per vehicle (or one for all); std::optional<double> a number
/// that may be left unset (not written then).
using SchemaAccess =
    std::variant<SchemaCustom, SchemaNested, SchemaMember<double>, SchemaMember<int>,
                 SchemaMember<std::uint64_t>, SchemaMember<Vec3>, SchemaMember<Mat3>,
                 SchemaMember<std::vector<double>>, SchemaMember<std::optional<double>>,
                 SchemaChoice>;

/// A read-time check of a number: {message, fix} when it is refused.
using SchemaCheck = std::optional<std::pair<std::string, std::string>> (*)(double value);

struct SchemaField {
  std::string key = {};
  SchemaAccess access = SchemaCustom{};
  std::string doc = {};  ///< meaning and unit, e.g. "m_L [kg]" (`cotrans init`'s comments)
  std::string required = {};  ///< non-empty: the key must be given; says what to give
  /// The resolved JSON writes the key only when this is true (nullptr: always).
  bool (*written)(const Scenario& s, int i) = nullptr;
  SchemaCheck check = nullptr;  ///< numbers and whole numbers only
  /// The reader takes it after the table's other keys (the order the loader has always read
  /// them in, which decides which of two wrong keys of one mapping is reported).
  bool read_last = false;
};

namespace schema {

const SchemaTable& top();
const SchemaTable& payload();
const SchemaTable& payload_drag();  ///< the mapping form {coefficient}
const SchemaTable& shape();
const SchemaTable& prism();
const SchemaTable& quadrotor();  ///< an entry of quadrotors (and quadrotor_defaults), i = vehicle
const SchemaTable& rotor();      ///< i = vehicle
const SchemaTable& cables();
const SchemaTable& simulation();
const SchemaTable& reference();
const SchemaTable& formation();
const SchemaTable& constraints();
const SchemaTable& controller();  ///< its fixed keys; the gains follow (for_each_controller_param)
const SchemaTable& known();
const SchemaTable& obstacle();
const SchemaTable& environment();
const SchemaTable& wind();
const SchemaTable& turbulence();
const SchemaTable& gust();
const SchemaTable& sensing();
const SchemaTable& body_noise();
const SchemaTable& noise();
const SchemaTable& actuators();
const SchemaTable& event();

/// The keys of a table, in order.
std::vector<std::string> keys(const SchemaTable& table);

/// Why a key that an earlier version wrote (a resolved scenario lists every key) is no
/// longer one, by its path ("controller.a0_Ji"); empty for any other path.
std::string_view retired(std::string_view path);

/// The entry for `key` (it must be in the table).
const SchemaField& field(const SchemaTable& table, std::string_view key);

/// The value as YAML flow text: numbers in their shortest round-trip form, [x, y, z], an
/// inertia as [a, b, c] when diagonal, a choice by name. Custom and nested entries: "".
std::string flow_value(const SchemaField& f, const Scenario& s, int i = 0);

/// True when entry `f` holds the same value for vehicles i and j.
bool same_value(const SchemaField& f, const Scenario& s, int i, int j);

}  // namespace schema
}  // namespace cotrans::io
