// Tests of the YAML scenario loader, the value validation of finalize_scenario and the JSON
// dump of a resolved scenario.
#include "io/scenario_yaml.h"

#include <cmath>
#include <algorithm>
#include <filesystem>
#include <vector>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cotrans/plant.h"
#include "cotrans/simulate.h"
#include <fmt/format.h>

#include "io/scenario_json.h"

namespace cotrans::io {
namespace {

using ::testing::HasSubstr;

const std::string kPaper = std::string(COTRANS_SOURCE_DIR) + "/scenarios/paper-printed.yaml";

// A valid three-vehicle scenario; the cases below edit one line of it.
const std::string kBase = R"(gravity: 9.81
duration: 10
payload:
  mass: 2.0
  inertia: [0.1, 0.1, 0.15]
  position: [0, 0, 0]
  euler: [0.1, -0.1, 0.3]
quadrotor_defaults:
  inertia: [0.01, 0.01, 0.02]
  max_thrust: 40
  cable_length: 2.0
quadrotors:
  - mass: 1.0
    attachment: [0.5, 0, 0]
    cable_direction: [0, 0, 1]
  - mass: 1.0
    attachment: [-0.25, 0.43, 0]
    cable_direction: [0, 0, 1]
  - mass: 1.0
    attachment: [-0.25, -0.43, 0]
    cable_direction: [0, 0, 1]
simulation: {integrator: rk4, dt: 0.001}
reference:
  payload_position: ["0.1*t", "0", "0"]
controller:
  variant: printed
  K_1L: 3.55
)";

// kBase with the first occurrence of `from` replaced by `to`.
std::string edit(const std::string& from, const std::string& to) {
  std::string s = kBase;
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

// 1-based line of the first line of `text` containing `needle`.
int line_of(const std::string& text, const std::string& needle) {
  const auto pos = text.find(needle);
  if (pos == std::string::npos) return -1;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + pos, '\n'));
}

TEST(ScenarioYaml, BaseScenarioIsValid) {
  // GIVEN the base scenario WHEN it is loaded THEN it is valid with no warnings.
  Scenario s;
  const auto e = load_scenario_string(kBase, "base.yaml", s);
  ASSERT_FALSE(e) << e->to_string();
  EXPECT_EQ(s.name, "base");
  EXPECT_EQ(s.model.num_uavs(), 3);
  EXPECT_TRUE(s.warnings.empty());
}

TEST(ScenarioYaml, PaperPrintedHasSectionVValues) {
  // GIVEN the shipped Section V scenario WHEN it is loaded
  Scenario s;
  const auto e = load_scenario_file(kPaper, s);
  ASSERT_FALSE(e) << e->to_string();
  // THEN it holds Section V's numbers under Section IV's names.
  EXPECT_EQ(s.name, "paper-printed");
  ASSERT_EQ(s.model.num_uavs(), 4);
  EXPECT_DOUBLE_EQ(s.model.payload.mass, 2.0);
  EXPECT_DOUBLE_EQ(s.model.payload.inertia(2, 2), 0.2388);
  EXPECT_DOUBLE_EQ(s.model.quadrotors[3].inertia(1, 1), 0.103);
  EXPECT_DOUBLE_EQ(s.model.quadrotors[2].max_thrust, 75.0);
  EXPECT_DOUBLE_EQ(s.model.quadrotors[1].attachment.x(), -0.5);
  EXPECT_DOUBLE_EQ(s.initial.payload_position.z(), 4.5);
  EXPECT_DOUBLE_EQ(s.initial.uav_euler[0].z(), 0.3);
  EXPECT_EQ(s.controller.variant, ControllerVariant::kPrinted);
  EXPECT_DOUBLE_EQ(s.controller.K_1L, 3.55);
  ASSERT_EQ(s.controller.K_2i.size(), 4u);
  EXPECT_DOUBLE_EQ(s.controller.K_2i[3], 3.15);   // K_vi
  EXPECT_DOUBLE_EQ(s.controller.K_3i[0], 0.75);   // K_Theta_i
  EXPECT_DOUBLE_EQ(s.controller.K_4i[1], 1.2);    // K_omega_i
  EXPECT_DOUBLE_EQ(s.controller.nu_i[2], 0.5);    // v_i
  EXPECT_DOUBLE_EQ(s.controller.sigma_rhomi[0], 0.01);
  EXPECT_DOUBLE_EQ(s.controller.rho_hat_mi0[0], 1.0);  // resolved from m_i
  EXPECT_EQ(s.reference.payload_position[2], "-0.2*t + 0.01*sin(25*t) - 1.5");
  EXPECT_EQ(s.reference.formation.rule, FormationRule::kLookahead);
  EXPECT_DOUBLE_EQ(s.constraints.separation_lower.rate, 0.15);
  EXPECT_EQ(s.obstacles.size(), 2u);
  // AND the payload's inertia draws exactly one warning, naming the triangle inequality.
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_THAT(s.warnings[0], HasSubstr("payload.inertia"));
  EXPECT_THAT(s.warnings[0], HasSubstr("triangle inequality"));
  // AND the cable directions are unit vectors.
  for (const Vec3& e_i : s.initial.cable_direction) EXPECT_NEAR(e_i.norm(), 1.0, 1e-15);
}

TEST(ScenarioYaml, PaperInitialStateHasTautCablesAtLength) {
  // GIVEN Section V's scenario WHEN its initial state is built
  Scenario s;
  ASSERT_FALSE(load_scenario_file(kPaper, s));
  const State x = make_initial_state(s.model, s.initial);
  Eigen::VectorXd g(4), g_dot(4);
  cable_kinematics(s.model, x.x, g, g_dot);
  // THEN every cable is exactly at its length and not stretching (all at rest).
  EXPECT_LT(g.cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(g_dot.cwiseAbs().maxCoeff(), 1e-12);
  // AND UAV 1 sits at p_L + R(Theta_L) r_1 - l_1 e_1(0) (Section V's formula, e_1 normalised).
  const Vec3 e1 = Vec3(0.2208, -0.2208, 0.95).normalized();
  const Vec3 p1 = Vec3(0.6, 0.6, 4.5) + rotation_zyx(Vec3(-0.2, -0.2, 0.3)) *
                                            Vec3(0.25, -0.2, -0.45) - 2.5 * e1;
  EXPECT_LT((body(x.x, 1).p - p1).norm(), 1e-12);
}

TEST(ScenarioYaml, QuadrotorDefaultsAreOverriddenByEntries) {
  // GIVEN defaults for every vehicle and one entry that overrides the cable length
  const std::string text = edit("  - mass: 1.0\n    attachment: [-0.25, 0.43, 0]",
                                "  - mass: 1.5\n    cable_length: 3.0\n    attachment: [-0.25, 0.43, 0]");
  Scenario s;
  const auto e = load_scenario_string(text, "t.yaml", s);
  ASSERT_FALSE(e) << e->to_string();
  // THEN that entry's fields win and the others keep the defaults.
  EXPECT_DOUBLE_EQ(s.model.quadrotors[1].cable_length, 3.0);
  EXPECT_DOUBLE_EQ(s.model.quadrotors[1].mass, 1.5);
  EXPECT_DOUBLE_EQ(s.model.quadrotors[0].cable_length, 2.0);
  EXPECT_DOUBLE_EQ(s.model.quadrotors[2].cable_length, 2.0);
  EXPECT_DOUBLE_EQ(s.model.quadrotors[2].inertia(2, 2), 0.02);
  EXPECT_DOUBLE_EQ(s.model.quadrotors[2].max_thrust, 40.0);
}

TEST(ScenarioYaml, CableDirectionNearUnitIsNormalised) {
  // GIVEN a cable direction 5e-4 longer than a unit vector WHEN loaded
  Scenario s;
  const auto e = load_scenario_string(
      edit("cable_direction: [0, 0, 1]\n  - mass", "cable_direction: [0.6, 0, 0.8004]\n  - mass"),
      "t.yaml", s);
  ASSERT_FALSE(e) << e->to_string();
  // THEN it is normalised, keeping its direction.
  const Vec3& d = s.initial.cable_direction[0];
  EXPECT_NEAR(d.norm(), 1.0, 1e-15);
  EXPECT_NEAR(d.x() / d.z(), 0.6 / 0.8004, 1e-15);
}

TEST(ScenarioYaml, CableDirectionFarFromUnitIsAnError) {
  // GIVEN a cable direction 1 % too long WHEN loaded THEN the error names that vehicle's key.
  const std::string text =
      edit("    attachment: [-0.25, -0.43, 0]\n    cable_direction: [0, 0, 1]",
           "    attachment: [-0.25, -0.43, 0]\n    cable_direction: [0, 0, 1.01]");
  Scenario s;
  const auto e = load_scenario_string(text, "t.yaml", s);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->key, "quadrotors[2].cable_direction");
  EXPECT_EQ(e->line, line_of(text, "[0, 0, 1.01]"));
  EXPECT_THAT(e->message, HasSubstr("unit vector"));
}

struct BadCase {
  const char* name;
  std::string text;     // the scenario
  std::string key;      // expected key path (substring of LoadError::key)
  std::string needle;   // the error's line is the first line containing this ("" = no line)
  std::string message;  // substring of the message
};

std::vector<BadCase> bad_cases() {
  return {
      {"MissingKey", edit("  mass: 2.0\n  inertia: [0.1", "  inertia: [0.1"), "payload",
       "payload:", "missing key 'mass'"},
      {"MistypedKey", edit("  - mass: 1.0\n    attachment: [-0.25, -0.43", "  - mas: 1.0\n    attachment: [-0.25, -0.43"),
       "quadrotors[2].mas", "mas: 1.0", "did you mean 'mass'"},
      {"MistypedTopKey", edit("duration: 10", "duraton: 10"), "duraton", "duraton",
       "did you mean 'duration'"},
      {"WrongType", edit("  mass: 2.0", "  mass: heavy"), "payload.mass", "heavy",
       "expected a number"},
      {"WrongTypeList", edit("max_thrust: 40", "max_thrust: [40, 40]"),
       "quadrotor_defaults.max_thrust", "max_thrust: [40", "expected a number"},
      {"NonPositiveMass",
       edit("  - mass: 1.0\n    attachment: [-0.25, -0.43", "  - mass: -1\n    attachment: [-0.25, -0.43"),
       "quadrotors[2].mass", "mass: -1", "> 0"},
      {"NonPositiveDefiniteInertia", edit("inertia: [0.1, 0.1, 0.15]", "inertia: [0.1, -0.1, 0.15]"),
       "payload.inertia", "inertia: [0.1, -0.1", "not positive definite"},
      {"NonSymmetricInertia",
       edit("inertia: [0.1, 0.1, 0.15]", "inertia: [[0.1, 0.01, 0], [0, 0.1, 0], [0, 0, 0.15]]"),
       "payload.inertia", "inertia: [[", "not symmetric"},
      {"TooFewVehicles",
       edit("  - mass: 1.0\n    attachment: [-0.25, -0.43, 0]\n    cable_direction: [0, 0, 1]\n", ""),
       "quadrotors", "quadrotors:", "at least 3"},
      {"NonFiniteNumber", edit("gravity: 9.81", "gravity: .inf"), "gravity", "gravity", "finite"},
      {"NonFiniteInVector", edit("position: [0, 0, 0]", "position: [0, .nan, 0]"),
       "payload.position[1]", "position:", "finite"},
      {"YamlSyntaxError", edit("  position: [0, 0, 0]", "  position: [0, 0, 0"), "", "", "YAML syntax"},
      {"AttitudeOutsideAssumption5", edit("euler: [0.1, -0.1, 0.3]", "euler: [0.1, -1.6, 0.3]"),
       "payload.euler[1]", "euler: [0.1, -1.6", "Assumption 5"},
      {"BadChoice", edit("integrator: rk4", "integrator: rk5"), "simulation.integrator",
       "simulation:", "did you mean 'rk4'"},
      {"BadExpression", edit("\"0.1*t\"", "\"0.1*t +\""), "reference.payload_position[0]",
       "0.1*t +", "does not parse"},
      {"UnknownControllerKey", edit("  K_1L: 3.55", "  K_1l: 3.55"), "controller.K_1l", "K_1l",
       "did you mean 'K_1L'"},
      {"RetiredControllerKey", edit("  K_1L: 3.55", "  a0_Ji: 30"), "controller.a0_Ji", "a0_Ji",
       "no longer a key: C10's prediction-error law replaced C6's gradient"},
      {"ControllerListWrongSize", edit("  K_1L: 3.55", "  K_2i: [1, 2]"), "controller.K_2i", "K_2i",
       "expects one value or 3"},
      {"ControllerNonPositiveGain", edit("  K_1L: 3.55", "  K_1L: -3.55"), "controller.K_1L", "K_1L",
       "> 0"},
      {"DuplicateKey", edit("duration: 10", "duration: 10\nduration: 20"), "duration", "duration: 20",
       "twice"},
      {"EmptyValue", edit("  mass: 2.0", "  mass:"), "payload.mass", "  mass:", "expected a number"},
      {"DefaultsSourcedError", edit("  cable_length: 2.0", "  cable_length: 0"),
       "quadrotors[0].cable_length (set by quadrotor_defaults.cable_length)", "cable_length: 0", "> 0"},
      {"MissingRequiredVehicleField", edit("  max_thrust: 40\n", ""), "quadrotors[0]", "  - mass: 1.0",
       "missing key 'max_thrust'"},
      {"RotorOnSomeVehiclesOnly",
       edit("  - mass: 1.0\n    attachment: [0.5, 0, 0]",
            "  - mass: 1.0\n    rotor: {arm_length: 0.2, thrust_factor: 1e-5, drag_factor: 1e-7, "
            "max_speed: 3000}\n    attachment: [0.5, 0, 0]"),
       "quadrotors", "quadrotors:", "all vehicles or none"},
      {"PrismWithTwoVertices",
       edit("  euler: [0.1, -0.1, 0.3]",
            "  euler: [0.1, -0.1, 0.3]\n  shape: {prism: {vertices: [[0, 0], [1, 0]], height: 0.2}}"),
       "payload.shape.prism.vertices", "shape:", "at least 3"},
      {"ObstacleBadZRange", kBase + "obstacles:\n  - {center: [1, 2], radius: 0.5, z: [3, -3]}\n",
       "obstacles[0].z", "z: [3, -3]", "zmin < zmax"},
      {"NotAMapping", "- just\n- a list\n", "", "", "expected a mapping"},
      {"FormationCheckedByTheReferenceGenerator",
       edit("  payload_position: [\"0.1*t\", \"0\", \"0\"]",
            "  payload_position: [\"0.1*t\", \"0\", \"0\"]\n  formation: {rule: lookahead, "
            "filter_bandwidth: 2}"),
       "reference.formation.filter_bandwidth", "filter_bandwidth", "no filter"},
      {"QuotedNumber", edit("  mass: 2.0", "  mass: '2.0'"), "payload.mass", "mass: '2.0'",
       "quoted text"},
      {"DoubleQuotedNumber", edit("gravity: 9.81", "gravity: \"9.81\""), "gravity", "gravity",
       "quoted text"},
      {"StrTaggedNumber", edit("  mass: 2.0", "  mass: !!str 2.0"), "payload.mass", "!!str",
       "tagged"},
      {"LocallyTaggedNumber", edit("max_thrust: 40", "max_thrust: !anything 40"),
       "quadrotor_defaults.max_thrust", "!anything", "tagged"},
      {"TwoVehiclesAtOnePoint",
       edit("    attachment: [-0.25, 0.43, 0]", "    attachment: [0.5, 0, 0]"), "quadrotors[1]",
       "", "quadrotors[0] and quadrotors[1] would start 0 m apart"},
      {"TwoVehiclesCloserThanTheClearance",
       edit("    attachment: [-0.25, 0.43, 0]", "    attachment: [0.45, 0, 0]"), "quadrotors[1]",
       "", "closer than the clearance"},
      {"UavBelowItsAttachment",
       edit("    attachment: [-0.25, 0.43, 0]\n    cable_direction: [0, 0, 1]",
            "    attachment: [-0.25, 0.43, 0]\n    cable_direction: [0, 0.6, -0.8]"),
       "quadrotors[1].cable_direction", "[0, 0.6, -0.8]", "below its attachment point"},
      {"PayloadMassBeyondADouble", edit("  mass: 2.0", "  mass: 1.8e308"), "payload.mass",
       "mass: 1.8e308", "beyond the largest number"},
      {"PayloadMassWhoseWeightOverflows", edit("  mass: 2.0", "  mass: 1e308"), "payload.mass",
       "mass: 1e308", "cannot hold its weight"},
      {"TeamTooWeakForItsLoad", edit("  mass: 2.0", "  mass: 200"), "quadrotors", "",
       "cannot hold its weight"},
      {"FilterOrderNotWhole",
       edit("  payload_position: [\"0.1*t\", \"0\", \"0\"]",
            "  payload_position: [\"0.1*t\", \"0\", \"0\"]\n  formation: {filter_order: 2.5}"),
       "reference.formation.filter_order", "filter_order", "whole number"},
      {"SeedNegative", kBase + "disturbance_seed: -1\n", "disturbance_seed",
       "disturbance_seed", "non-negative whole number"},
      {"SeedNotWhole", kBase + "disturbance_seed: 2.5\n", "disturbance_seed",
       "disturbance_seed", "non-negative whole number"},
      {"SeedTooLarge", kBase + "disturbance_seed: 18446744073709551616\n", "disturbance_seed",
       "disturbance_seed", "non-negative whole number"},
      {"SeedNaN", kBase + "disturbance_seed: .nan\n", "disturbance_seed", "disturbance_seed",
       "non-negative whole number"},
      {"SeedList", kBase + "disturbance_seed: [1]\n", "disturbance_seed", "disturbance_seed",
       "non-negative whole number"},
      {"NegativeSigma",
       kBase + "environment:\n  wind:\n    turbulence: {sigma: [1, -0.5, 1], scale_length: [50, 50, 10]}\n",
       "environment.wind.turbulence.sigma[1]", "turbulence:", ">= 0"},
      {"NaNAirDensity", kBase + "environment:\n  air_density: .nan\n", "environment.air_density",
       "air_density", "finite"},
      {"NegativeAirDensity", kBase + "environment:\n  air_density: -1\n", "environment.air_density",
       "air_density", "> 0"},
      {"UnknownWindKey", kBase + "environment:\n  wind:\n    turbulance: {}\n",
       "environment.wind.turbulance", "turbulance", "did you mean 'turbulence'"},
      {"WindMeanNotThree", kBase + "environment:\n  wind:\n    mean: [1, 2]\n",
       "environment.wind.mean", "mean:", "3 numbers or expressions"},
      {"WindMeanBadExpression", kBase + "environment:\n  wind:\n    mean: [\"sin(\", 0, 0]\n",
       "environment.wind.mean[0]", "mean:", "does not parse"},
      {"TurbulenceWithoutAltitude",
       kBase + "environment:\n  wind:\n    turbulence: {intensity: light}\n",
       "environment.wind.turbulence.altitude", "turbulence:", "is needed"},
      {"TurbulenceAboveTheLowAltitudeLayer",
       kBase + "environment:\n  wind:\n    turbulence: {intensity: light, altitude: 500}\n",
       "environment.wind.turbulence.altitude", "turbulence:", "304.8"},
      {"TurbulenceBadIntensity",
       kBase + "environment:\n  wind:\n    turbulence: {intensity: strong, altitude: 10}\n",
       "environment.wind.turbulence.intensity", "turbulence:", "not one of"},
      {"GustWithoutDuration",
       kBase + "environment:\n  wind:\n    gusts:\n      - {time: 1, amplitude: 2}\n",
       "environment.wind.gusts[0]", "- {time: 1", "duration"},
      {"GustNegativeAmplitude",
       kBase + "environment:\n  wind:\n    gusts:\n      - {time: 1, amplitude: -2, duration: 1}\n",
       "environment.wind.gusts[0].amplitude", "amplitude: -2", ">= 0"},
      {"NegativePayloadDrag", edit("  position: [0, 0, 0]", "  position: [0, 0, 0]\n  drag: [0.1, -0.1, 0.1]"),
       "payload.drag[1]", "drag:", ">= 0"},
      {"DragCoefficientWithoutShape",
       edit("  position: [0, 0, 0]", "  position: [0, 0, 0]\n  drag: {coefficient: 1.0}"),
       "payload.drag", "drag:", "payload.shape"},
      {"NegativeRotorDragFromDefaults", edit("  max_thrust: 40", "  max_thrust: 40\n  rotor_drag: -0.3"),
       "quadrotors[0].rotor_drag (set by quadrotor_defaults.rotor_drag)", "rotor_drag: -0.3", ">= 0"},
  };
}

class BadScenario : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadScenario, OneMessageNamingFileKeyAndLine) {
  // GIVEN a scenario with one defect WHEN it is loaded
  const BadCase& c = GetParam();
  Scenario s;
  const auto e = load_scenario_string(c.text, "bad.yaml", s);
  // THEN loading fails with one error naming the file, the key path, the line and a fix.
  ASSERT_TRUE(e) << c.name;
  EXPECT_EQ(e->file, "bad.yaml");
  EXPECT_THAT(e->key, HasSubstr(c.key));
  EXPECT_THAT(e->message, HasSubstr(c.message));
  if (!c.needle.empty()) {
    EXPECT_EQ(e->line, line_of(c.text, c.needle)) << e->to_string();
  }
  EXPECT_FALSE(e->fix.empty());
  const std::string text = e->to_string();
  EXPECT_THAT(text, HasSubstr("bad.yaml"));
  if (e->line > 0) {
    EXPECT_THAT(text, HasSubstr(fmt::format("bad.yaml:{}:", e->line)));
  }
  EXPECT_THAT(text, HasSubstr(c.key));
}

INSTANTIATE_TEST_SUITE_P(Cases, BadScenario, ::testing::ValuesIn(bad_cases()),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(ScenarioYaml, OneDocumentPerFile) {
  // GIVEN a valid scenario followed by a second document, garbage after an end marker, or
  // preceded by an empty document
  struct Case {
    std::string text;
    int line;  // where the second document starts
  };
  const int n = line_of(kBase, "  K_1L: 3.55") + 1;  // the line after kBase
  for (const Case& c : {Case{kBase + "---\nduration: 5\n", n}, Case{kBase + "...\ngarbage\n", n + 1},
                        Case{"---\n---\n" + kBase, 2}, Case{"---\n" + kBase + "---\n", n + 1}}) {
    Scenario s;
    const auto e = load_scenario_string(c.text, "multi.yaml", s);
    // THEN it is refused (not silently cut, not "empty"), naming the line of the second one
    ASSERT_TRUE(e) << c.text;
    EXPECT_THAT(e->message, HasSubstr("YAML documents"));
    EXPECT_THAT(e->message, ::testing::Not(HasSubstr("empty")));
    EXPECT_EQ(e->line, c.line) << c.text;
    EXPECT_FALSE(e->fix.empty());
  }
  // AND one document with explicit markers still loads
  Scenario s;
  EXPECT_FALSE(load_scenario_string("---\n" + kBase + "...\n# trailing comment\n", "one.yaml", s));
}

TEST(ScenarioYaml, EchoedValuesAreCut) {
  // GIVEN a 100 000-character value where a number belongs, and as an expression
  const std::string big(100000, '7');
  for (const std::string& text : {edit("  mass: 2.0", "  mass: x" + big),
                                  edit("\"0.1*t\"", "\"0.1*t +" + big + " +\"")}) {
    Scenario s;
    const auto e = load_scenario_string(text, "big.yaml", s);
    // THEN the message stays short and says how long the value was
    ASSERT_TRUE(e);
    EXPECT_LT(e->to_string().size(), 600u) << e->to_string().substr(0, 600);
    EXPECT_THAT(e->message, HasSubstr("bytes)"));
  }
}

TEST(ScenarioYaml, TriangleInequalityIsAWarningNotAnError) {
  // GIVEN a positive-definite inertia with J1 + J2 < J3 on one vehicle
  const std::string text = edit("  - mass: 1.0\n    attachment: [0.5, 0, 0]",
                                "  - mass: 1.0\n    inertia: [0.01, 0.01, 0.03]\n    attachment: [0.5, 0, 0]");
  Scenario s;
  const auto e = load_scenario_string(text, "t.yaml", s);
  // THEN it loads, with one warning naming the vehicle and the triangle inequality.
  ASSERT_FALSE(e) << e->to_string();
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_THAT(s.warnings[0], HasSubstr("quadrotors[0].inertia"));
  EXPECT_THAT(s.warnings[0], HasSubstr("triangle inequality"));
}

TEST(ScenarioYaml, RotorBlockMergesPerField) {
  // GIVEN a rotor block in the defaults and one entry overriding its speed limit
  std::string text = edit("  cable_length: 2.0",
                          "  cable_length: 2.0\n  rotor: {arm_length: 0.2, thrust_factor: 1e-5, "
                          "drag_factor: 1e-7, max_speed: 3000}");
  text.replace(text.find("    attachment: [0.5, 0, 0]"), 27,
               "    attachment: [0.5, 0, 0]\n    rotor: {max_speed: 2500}");
  Scenario s;
  const auto e = load_scenario_string(text, "t.yaml", s);
  ASSERT_FALSE(e) << e->to_string();
  // THEN every vehicle is rotor level, the entry's field wins, the rest come from the defaults.
  EXPECT_TRUE(s.model.rotor_level());
  EXPECT_DOUBLE_EQ(s.model.quadrotors[0].rotor->max_speed, 2500.0);
  EXPECT_DOUBLE_EQ(s.model.quadrotors[0].rotor->thrust_factor, 1e-5);
  EXPECT_DOUBLE_EQ(s.model.quadrotors[1].rotor->max_speed, 3000.0);
}

TEST(ScenarioYaml, DrawingDataIsStored) {
  // GIVEN a prism payload shape and an obstacle WHEN loaded THEN both are kept as given.
  const std::string text =
      edit("  euler: [0.1, -0.1, 0.3]",
           "  euler: [0.1, -0.1, 0.3]\n  shape: {prism: {vertices: [[0.5, 0], [-0.25, 0.43], "
           "[-0.25, -0.43]], height: 0.2}}") +
      "obstacles:\n  - {center: [1, 2], radius: 0.5, z: [-3, 3]}\n";
  Scenario s;
  const auto e = load_scenario_string(text, "t.yaml", s);
  ASSERT_FALSE(e) << e->to_string();
  EXPECT_EQ(s.payload_shape.kind, PayloadShape::Kind::kPrism);
  ASSERT_EQ(s.payload_shape.vertices.size(), 3u);
  EXPECT_DOUBLE_EQ(s.payload_shape.vertices[1].y(), 0.43);
  EXPECT_DOUBLE_EQ(s.payload_shape.height, 0.2);
  ASSERT_EQ(s.obstacles.size(), 1u);
  EXPECT_DOUBLE_EQ(s.obstacles[0].center.y(), 2.0);
  EXPECT_DOUBLE_EQ(s.obstacles[0].z_min, -3.0);
}

TEST(ScenarioYaml, MissingFileAndEmptyFileAreErrors) {
  // GIVEN a path that does not exist WHEN loaded THEN the error names the file.
  Scenario s;
  const auto e = load_scenario_file("/nonexistent/dir/x.yaml", s);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->file, "/nonexistent/dir/x.yaml");
  EXPECT_THAT(e->message, HasSubstr("no such file"));
  // GIVEN empty text WHEN loaded THEN it is an error, not a default scenario.
  const auto e2 = load_scenario_string("", "empty.yaml", s);
  ASSERT_TRUE(e2);
  EXPECT_THAT(e2->message, HasSubstr("empty"));
}

TEST(ScenarioJson, ResolvedDumpLoadsBackToTheSameScenario) {
  // GIVEN Section V's scenario, resolved
  Scenario s;
  ASSERT_FALSE(load_scenario_file(kPaper, s));
  const auto j = scenario_to_json(s);
  // WHEN its JSON dump is loaded as a scenario file (JSON is YAML)
  Scenario back;
  const auto e = load_scenario_string(j.dump(), "dump.json", back);
  ASSERT_FALSE(e) << e->to_string();
  // THEN the dump of the reloaded scenario is identical (every number round-trips)
  EXPECT_EQ(scenario_to_json(back).dump(), j.dump());
  // AND every default is filled in, per-vehicle parameters as lists of N.
  EXPECT_EQ(j["controller"]["K_2i"].size(), 4u);
  EXPECT_TRUE(j["controller"]["K_1L"].is_number());
  EXPECT_TRUE(j["controller"]["rho_hat_mi0"][0].is_number());
  EXPECT_EQ(j["simulation"]["integrator"], "rk4");
  EXPECT_EQ(j["quadrotors"].size(), 4u);
  EXPECT_EQ(j["quadrotors"][3]["cable_length"], 2.5);
  EXPECT_EQ(back.model.quadrotors[2].attachment, s.model.quadrotors[2].attachment);
  const auto p = scenario_provenance_json(s);
  EXPECT_EQ(p["name"], "paper-printed");
  EXPECT_EQ(p["warnings"].size(), 1u);
}

TEST(ScenarioYaml, EveryShippedScenarioLoadsStartsAndRoundTrips) {
  // GIVEN every scenario file shipped in scenarios/
  std::vector<std::string> names;
  for (const auto& f : std::filesystem::directory_iterator(std::string(COTRANS_SOURCE_DIR) + "/scenarios"))
    if (f.path().extension() == ".yaml") names.push_back(f.path().string());
  std::sort(names.begin(), names.end());
  ASSERT_GE(names.size(), 6u);
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    // WHEN each is loaded THEN it is valid, its start is not refused...
    Scenario s;
    const auto e = load_scenario_file(name, s);
    ASSERT_FALSE(e) << e->to_string();
    const auto refused = preflight(s);
    EXPECT_FALSE(refused) << *refused;
    // ... and its resolved dump loads back to the same resolved scenario
    const auto j = scenario_to_json(s);
    Scenario back;
    const auto eb = load_scenario_string(j.dump(), "dump.json", back);
    ASSERT_FALSE(eb) << eb->to_string();
    EXPECT_EQ(scenario_to_json(back).dump(), j.dump());
  }
}

TEST(ScenarioYaml, DisturbanceSeedTakesEvery64BitValueAndRoundTrips) {
  // GIVEN no seed, the largest seed, and a small one
  Scenario none, big, small;
  ASSERT_FALSE(load_scenario_string(kBase, "t.yaml", none));
  ASSERT_FALSE(load_scenario_string(kBase + "disturbance_seed: 18446744073709551615\n", "t.yaml", big));
  ASSERT_FALSE(load_scenario_string(kBase + "disturbance_seed: 42\n", "t.yaml", small));
  // THEN the default is 0 and the values are exact
  EXPECT_EQ(none.disturbance_seed, 0u);
  EXPECT_EQ(big.disturbance_seed, 18446744073709551615ULL);
  EXPECT_EQ(small.disturbance_seed, 42u);
  // AND the resolved dump carries it and loads back to the same value
  const auto j = scenario_to_json(big);
  Scenario back;
  const auto e = load_scenario_string(j.dump(), "dump.json", back);
  ASSERT_FALSE(e) << e->to_string();
  EXPECT_EQ(back.disturbance_seed, big.disturbance_seed);
}

TEST(ScenarioYaml, EnvironmentBlockLoadsAndRoundTrips) {
  // GIVEN a box payload in wind with turbulence from the low-altitude rules and a gust
  const std::string text =
      edit("  euler: [0.1, -0.1, 0.3]", "  euler: [0.1, -0.1, 0.3]\n  shape: {box: [1.0, 0.8, 0.2]}") +
      "environment:\n  air_density: 1.1\n  wind:\n    mean: [3, \"0.1*t\", 0]\n"
      "    turbulence: {intensity: moderate, altitude: 10}\n"
      "    gusts:\n      - {time: 2, amplitude: 4, length: 6, direction: [0, 1, 0]}\n"
      "disturbance_seed: 9\n";
  Scenario s;
  const auto e = load_scenario_string(text, "t.yaml", s);
  ASSERT_FALSE(e) << e->to_string();
  // THEN the values are stored
  EXPECT_EQ(s.model.air_density, 1.1);
  const WindSpec& w = s.environment.wind;
  EXPECT_TRUE(w.enabled);
  EXPECT_EQ(w.mean[1], "0.1*t");
  ASSERT_TRUE(w.turbulence);
  EXPECT_NEAR(*w.turbulence->wind_speed_6m, 30 * 0.514444, 1e-9);
  ASSERT_EQ(w.gusts.size(), 1u);
  EXPECT_EQ(*w.gusts[0].length, 6.0);
  // AND the payload's drag areas default to the box's faces times 1.05
  EXPECT_NEAR(s.model.payload.drag_area.x(), 1.05 * 0.8 * 0.2, 1e-15);
  EXPECT_NEAR(s.model.payload.drag_area.y(), 1.05 * 1.0 * 0.2, 1e-15);
  EXPECT_NEAR(s.model.payload.drag_area.z(), 1.05 * 1.0 * 0.8, 1e-15);
  // AND the resolved dump loads back to the same scenario
  const auto j = scenario_to_json(s);
  Scenario back;
  const auto eb = load_scenario_string(j.dump(), "dump.json", back);
  ASSERT_FALSE(eb) << eb->to_string();
  EXPECT_EQ(scenario_to_json(back).dump(), j.dump());
  EXPECT_EQ(back.model.payload.drag_area, s.model.payload.drag_area);
  // AND a still-air scenario's dump has no environment or drag keys
  Scenario calm;
  ASSERT_FALSE(load_scenario_string(kBase, "t.yaml", calm));
  const auto jc = scenario_to_json(calm);
  EXPECT_FALSE(jc.contains("environment"));
  EXPECT_FALSE(jc["payload"].contains("drag"));
  EXPECT_FALSE(calm.environment.wind.enabled);
  // AND wind without any drag is a warning
  Scenario nodrag;
  ASSERT_FALSE(load_scenario_string(kBase + "environment:\n  wind:\n    mean: [2, 0, 0]\n", "t.yaml", nodrag));
  ASSERT_FALSE(nodrag.warnings.empty());
  EXPECT_THAT(nodrag.warnings.back(), HasSubstr("no body has drag"));
}

TEST(ScenarioValidation, ScenarioBuiltInCodeIsCheckedTheSameWay) {
  // GIVEN a scenario built in code with two vehicles WHEN finalized THEN N >= 3 is enforced.
  Scenario s;
  s.model.quadrotors.resize(2);
  s.initial.cable_direction.assign(2, Vec3(0, 0, 1));
  auto e = finalize_scenario(s);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->key, "quadrotors");
  // GIVEN three vehicles at distinct attachment points WHEN finalized THEN it is valid and the
  // empty per-vehicle controller parameters take the variant's defaults.
  s.model.quadrotors.resize(3);
  s.model.quadrotors[0].attachment = Vec3(0.5, 0, 0);
  s.model.quadrotors[1].attachment = Vec3(-0.25, 0.43, 0);
  s.model.quadrotors[2].attachment = Vec3(-0.25, -0.43, 0);
  s.initial.cable_direction.assign(3, Vec3(0, 0, 1));
  e = finalize_scenario(s);
  ASSERT_FALSE(e) << e->key << ": " << e->message;
  EXPECT_EQ(s.controller.K_ei.size(), 3u);
  EXPECT_EQ(s.initial.uav_euler.size(), 3u);
}

TEST(ScenarioValidation, TriangleInequalityOfPrincipalMoments) {
  // GIVEN Section V's payload and a rotated version of it WHEN checked THEN both break it;
  // GIVEN a box-like inertia THEN it holds.
  const Mat3 J = Vec3(0.095, 0.14, 0.2388).asDiagonal();
  EXPECT_FALSE(satisfies_triangle_inequality(J));
  const Mat3 R = rotation_zyx(Vec3(0.3, -0.4, 1.1));
  EXPECT_FALSE(satisfies_triangle_inequality(R * J * R.transpose()));
  EXPECT_TRUE(satisfies_triangle_inequality(Vec3(0.1, 0.1, 0.15).asDiagonal().toDenseMatrix()));
  // A flat plate is the limit J1 + J2 = J3: accepted.
  EXPECT_TRUE(satisfies_triangle_inequality(Vec3(0.1, 0.2, 0.3).asDiagonal().toDenseMatrix()));
}

}  // namespace
}  // namespace cotrans::io
