// Tests of the scenario file format's tables: the JSON writer and the YAML reader both walk
// them, so a plain key written by one is read by the other into the same member.
#include "io/scenario_schema.h"

#include <functional>
#include <set>
#include <string>
#include <variant>

#include <gtest/gtest.h>

#include "io/scenario_json.h"
#include "io/scenario_yaml.h"

namespace cotrans::io {
namespace {

using json = nlohmann::ordered_json;

const std::string kDisturbed = std::string(COTRANS_SOURCE_DIR) + "/scenarios/test-disturbed.yaml";

// Every entry reachable from the top table through nested tables, with its key path.
void walk(const SchemaTable& table, const std::string& path,
          const std::function<void(const SchemaField&, const std::string&)>& fn) {
  for (const SchemaField& f : table) {
    const std::string p = path.empty() ? f.key : path + "." + f.key;
    fn(f, p);
    if (const auto* n = std::get_if<SchemaNested>(&f.access)) walk(n->table(), p, fn);
  }
}

json* at(json& j, const std::string& path) {
  json* node = &j;
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!node->is_object() || !node->contains(key)) return nullptr;
    node = &(*node)[key];
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return node;
}

TEST(ScenarioSchema, NoTableListsAKeyTwice) {
  // GIVEN every table of the format WHEN its keys are listed THEN each key appears once (the
  // reader's "given twice" check and the writer's object keys rely on it).
  std::function<void(const SchemaTable&, const std::string&)> check = [&](const SchemaTable& t,
                                                                           const std::string& path) {
    std::set<std::string> seen;
    for (const SchemaField& f : t) {
      EXPECT_TRUE(seen.insert(f.key).second) << path << "." << f.key;
      if (const auto* n = std::get_if<SchemaNested>(&f.access)) {
        EXPECT_FALSE(n->table().empty()) << f.key;
        check(n->table(), path + "." + f.key);
      }
    }
  };
  check(schema::top(), "");
  check(schema::quadrotor(), "quadrotors[]");
}

TEST(ScenarioSchema, EveryPlainNumberIsWrittenAtItsKeyAndReadBackIntoItsMember) {
  // GIVEN a scenario with every disturbance block on, and its resolved JSON
  Scenario s;
  const auto e = load_scenario_file(kDisturbed, s);
  ASSERT_FALSE(e) << e->to_string();
  const json dump = scenario_to_json(s);
  int checked = 0;
  walk(schema::top(), "", [&](const SchemaField& f, const std::string& path) {
    const auto* m = std::get_if<SchemaMember<double>>(&f.access);
    if (!m || (f.written && !f.written(s, 0))) return;
    // THEN the dump holds the member's value at the key path
    json copy = dump;
    json* node = at(copy, path);
    ASSERT_NE(node, nullptr) << path;
    EXPECT_EQ(node->get<double>(), m->read(s, 0)) << path;
    // WHEN that value alone is changed in the dump and the dump is loaded back
    const double nudged = m->read(s, 0) == 0.0 ? 1e-3 : m->read(s, 0) * (1.0 + 0x1p-20);
    *node = nudged;
    Scenario back;
    const auto err = load_scenario_string(copy.dump(), "nudged.json", back);
    // THEN the member holds the new value, or the value check names that very key
    if (err) EXPECT_EQ(err->key, path) << err->to_string();
    else EXPECT_EQ(m->read(back, 0), nudged) << path;
    ++checked;
  });
  EXPECT_GT(checked, 30);
}

TEST(ScenarioSchema, FlowValuesAreTheYamlOfTheMember) {
  // GIVEN a loaded scenario WHEN entries are written as YAML flow text THEN numbers are in
  // their shortest round-trip form, vectors and diagonal inertias are lists, choices names.
  Scenario s;
  ASSERT_FALSE(load_scenario_file(kDisturbed, s));
  s.model.quadrotors[1].inertia(0, 1) = s.model.quadrotors[1].inertia(1, 0) = 1e-4;
  const SchemaTable& q = schema::quadrotor();
  EXPECT_EQ(schema::flow_value(schema::field(q, "attachment"), s, 0).front(), '[');
  EXPECT_EQ(schema::flow_value(schema::field(q, "inertia"), s, 1).substr(0, 2), "[[");
  EXPECT_EQ(schema::flow_value(schema::field(schema::cables(), "model"), s), "rigid");
  EXPECT_EQ(schema::flow_value(schema::field(schema::top(), "gravity"), s), "9.81");
  EXPECT_FALSE(schema::same_value(schema::field(q, "inertia"), s, 0, 1));
  EXPECT_TRUE(schema::same_value(schema::field(q, "max_thrust"), s, 0, 1));
}

}  // namespace
}  // namespace cotrans::io
