// Loader tests of the disturbed-world keys: sensing, actuators, controller.known, events.
// Each bad value is one error naming the key (and its line) with a fix; good blocks land in
// the scenario's structs.
#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cotrans/simulate.h"
#include "io/scenario_json.h"
#include "io/scenario_yaml.h"
#include "testing/closed_loop.h"

namespace cotrans::io {
namespace {

using ::testing::HasSubstr;

// scenarios/example-hover.yaml (four vehicles), to which each case appends a block.
std::string hover() {
  std::ifstream f(std::string(COTRANS_SOURCE_DIR) + "/scenarios/example-hover.yaml");
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(ScenarioYamlWorld, BlocksAreRead) {
  // GIVEN every new block
  const std::string text = hover() + R"(
sensing:
  payload: {position: 0.02, velocity: {sigma: 0.05, bias: [0.01, 0, 0], bias_walk: 0.001}}
  vehicles: {attitude: {sigma: 0.01, bias: 0.002}, angular_rate: 0.02}
  cable_direction: 0.01
  delay: 0.01
  rate: 200
actuators: {thrust_time_constant: 0.02, torque_time_constant: [0.01, 0.01, 0.02, 0.02],
            thrust_rate_limit: 200, computation_delay: 0.002}
events:
  - {time: 3, kind: cable_break, uav: 2}
  - {time: 4, kind: thrust_loss, uav: 1, fraction: 0.25}
)";
  std::string with_known = text;
  with_known.replace(with_known.find("cables: {model: rigid}"), 22,
                     "cables: {model: rigid}\ncontroller:\n  known: {payload_mass: 2.2, "
                     "mass: [1, 1, 1.1, 1], cable_length: 2.05}");
  Scenario s;
  // WHEN it is loaded
  const auto e = load_scenario_string(with_known, "w.yaml", s);
  ASSERT_FALSE(e) << e->to_string();
  // THEN each value is where the docs say
  EXPECT_EQ(s.sensing.payload.position.sigma, 0.02);
  EXPECT_EQ(s.sensing.payload.velocity.bias, Vec3(0.01, 0, 0));
  EXPECT_EQ(s.sensing.payload.velocity.bias_walk, 0.001);
  EXPECT_EQ(s.sensing.vehicles.attitude.bias, Vec3::Constant(0.002));
  EXPECT_EQ(s.sensing.vehicles.angular_rate.sigma, 0.02);
  EXPECT_EQ(s.sensing.cable_direction.sigma, 0.01);
  EXPECT_EQ(s.sensing.delay, 0.01);
  EXPECT_EQ(s.sensing.rate, 200.0);
  EXPECT_EQ(s.actuators.thrust_time_constant, std::vector<double>(4, 0.02));  // replicated
  EXPECT_EQ(s.actuators.torque_time_constant[2], 0.02);
  EXPECT_EQ(s.actuators.thrust_rate_limit, std::vector<double>(4, 200.0));
  EXPECT_EQ(s.actuators.computation_delay, 0.002);
  ASSERT_EQ(s.events.size(), 2u);
  EXPECT_EQ(s.events[0].kind, Event::Kind::kCableBreak);
  EXPECT_EQ(s.events[0].uav, 1);  // 1-based in the file
  EXPECT_EQ(s.events[1].fraction, 0.25);
  ASSERT_TRUE(s.known.payload_mass);
  EXPECT_EQ(*s.known.payload_mass, 2.2);
  EXPECT_EQ(s.known.mass[2], 1.1);
  EXPECT_EQ(s.known.cable_length, std::vector<double>{2.05});
  EXPECT_EQ(known_parameters(s.model, s.known).l_i[3], 2.05);
}

struct BadWorld {
  const char* name;
  std::string block;    // appended to the hover scenario
  std::string key;      // expected key path (substring)
  std::string needle;   // the error's line is the first line containing this ("" = no line)
  std::string message;  // substring of the message
};

std::vector<BadWorld> bad_world() {
  return {
      {"NegativeSigma", "sensing: {payload: {position: -0.02}}", "sensing.payload.position.sigma",
       "", ">= 0"},
      {"NanSigma", "sensing: {vehicles: {velocity: .nan}}", "sensing.vehicles.velocity", "",
       "finite"},
      {"NegativeBiasWalk", "sensing: {vehicles: {attitude: {bias_walk: -1}}}",
       "sensing.vehicles.attitude.bias_walk", "", ">= 0"},
      {"BiasWrongLength", "sensing: {payload: {position: {bias: [1, 2]}}}",
       "sensing.payload.position.bias", "", "3 numbers"},
      {"NegativeDelay", "sensing: {delay: -0.01}", "sensing.delay", "", ">= 0"},
      {"HoldAboveControlRate", "sensing: {rate: 5000}", "sensing.rate", "", "control_rate"},
      {"UnknownSensingKey", "sensing: {dealy: 0.01}", "sensing.dealy", "dealy",
       "did you mean 'delay'"},
      {"UnknownQuantity", "sensing: {payload: {positon: 0.01}}", "sensing.payload.positon",
       "positon", "did you mean 'position'"},
      {"NegativeTimeConstant", "actuators: {thrust_time_constant: -0.02}",
       "actuators.thrust_time_constant", "", ">= 0"},
      {"TimeConstantsWrongCount", "actuators: {torque_time_constant: [0.1, 0.1]}",
       "actuators.torque_time_constant", "", "2 values for 4"},
      {"RateLimitWithoutLag", "actuators: {thrust_rate_limit: 100}", "actuators.thrust_rate_limit",
       "", "needs a thrust lag"},
      {"NegativeComputationDelay", "actuators: {computation_delay: -1e-3}",
       "actuators.computation_delay", "", ">= 0"},
      {"UnknownActuatorKey", "actuators: {thrust_lag: 0.1}", "actuators.thrust_lag", "thrust_lag",
       "unknown key"},
      {"EventUnknownKind", "events:\n  - {time: 1, kind: explosion, uav: 1}", "events[0].kind",
       "explosion", "not one of"},
      {"EventVehicleOutOfRange", "events:\n  - {time: 1, kind: cable_break, uav: 5}",
       "events[0].uav", "uav: 5", "from 1 to 4"},
      {"EventNegativeTime", "events:\n  - {time: -1, kind: cable_break, uav: 1}", "events[0].time",
       "", ">= 0"},
      {"EventsOutOfOrder",
       "events:\n  - {time: 2, kind: cable_break, uav: 1}\n  - {time: 1, kind: cable_break, uav: 2}",
       "events[1].time", "", "before the previous event"},
      {"ThrustLossFractionAboveOne", "events:\n  - {time: 1, kind: thrust_loss, uav: 1, fraction: 1.5}",
       "events[0].fraction", "", "(0, 1]"},
      {"ThrustLossWithoutFraction", "events:\n  - {time: 1, kind: thrust_loss, uav: 1}",
       "events[0]", "", "missing key 'fraction'"},
      {"CableBrokenTwice",
       "events:\n  - {time: 1, kind: cable_break, uav: 1}\n  - {time: 2, kind: cable_break, uav: 1}",
       "events[1].uav", "", "already broken"},
      {"KnownNegativeMass", "controller: {known: {payload_mass: -2}}", "controller.known.payload_mass",
       "", "> 0"},
      {"KnownWrongCount", "controller: {known: {cable_length: [2, 2]}}",
       "controller.known.cable_length", "", "2 values for 4"},
      {"KnownUnknownKey", "controller: {known: {inertia: 1}}", "controller.known.inertia",
       "inertia: 1", "unknown key"},
  };
}

class BadWorldScenario : public ::testing::TestWithParam<BadWorld> {};

TEST_P(BadWorldScenario, OneMessageNamingTheKey) {
  // GIVEN the hover scenario with one bad new key WHEN it is loaded
  const BadWorld& c = GetParam();
  const std::string text = hover() + "\n" + c.block + "\n";
  Scenario s;
  const auto e = load_scenario_string(text, "bad.yaml", s);
  // THEN loading fails (the CLI's exit 2) with one error naming the key, its line, a fix
  ASSERT_TRUE(e) << c.name;
  EXPECT_THAT(e->key, HasSubstr(c.key)) << e->to_string();
  EXPECT_THAT(e->message, HasSubstr(c.message)) << e->to_string();
  if (!c.needle.empty()) {
    EXPECT_EQ(e->line, 1 + static_cast<int>(std::count(text.begin(),
                                                        text.begin() + text.find(c.needle), '\n')));
  }
  EXPECT_FALSE(e->fix.empty());
}

INSTANTIATE_TEST_SUITE_P(Cases, BadWorldScenario, ::testing::ValuesIn(bad_world()),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(ScenarioYamlWorld, SensingAndActuatorsNeedZoh) {
  // GIVEN sensing or actuators in continuous mode
  std::string text = hover();
  text.replace(text.find("simulation: {integrator: rk4, dt: 0.001}"), 40,
               "simulation: {integrator: rk4, dt: 0.001, mode: continuous}");
  for (const char* block : {"sensing: {delay: 0.01}", "actuators: {computation_delay: 0.01}"}) {
    Scenario s;
    const auto e = load_scenario_string(text + "\n" + block + "\n", "bad.yaml", s);
    // THEN the block is refused, naming it
    ASSERT_TRUE(e) << block;
    EXPECT_THAT(e->message, HasSubstr("simulation.mode: zoh"));
  }
}

TEST(ScenarioYamlWorld, ResolvedScenarioRoundTripsEveryDisturbance) {
  for (const char* name : {"test-disturbed.yaml", "paper-windy.yaml"}) {
    SCOPED_TRACE(name);
    // GIVEN a shipped scenario with disturbances, loaded and resolved
    const Scenario s = testing::load_shipped_scenario(name);
    const auto j = scenario_to_json(s);
    // THEN the resolved tree carries every disturbance block that is on
    EXPECT_TRUE(j.contains("environment"));
    EXPECT_TRUE(j.contains("sensing"));
    EXPECT_EQ(j.contains("actuators"), s.actuators.enabled());
    EXPECT_EQ(j.contains("events"), !s.events.empty());
    EXPECT_EQ(j["controller"].contains("known"), !s.known.empty());
    // WHEN it is written and loaded again (JSON is YAML)
    Scenario back;
    const auto e = load_scenario_string(j.dump(), "resolved.json", back);
    ASSERT_FALSE(e) << e->to_string();
    // THEN it resolves to the same tree, and flies the same trajectory to the byte
    EXPECT_EQ(scenario_to_json(back).dump(), j.dump());
    Scenario a = s;
    a.duration = back.duration = 1.0;
    testing::MemorySink ra, rb;
    simulate(a, &ra);
    simulate(back, &rb);
    ASSERT_EQ(ra.rows().size(), rb.rows().size());
    ASSERT_FALSE(ra.rows().empty());
    for (std::size_t k = 0; k < ra.rows().size(); ++k)
      ASSERT_EQ(std::memcmp(ra.rows()[k].data(), rb.rows()[k].data(), ra.rows()[k].size() * sizeof(double)), 0)
          << "row " << k;
  }
}

}  // namespace
}  // namespace cotrans::io
