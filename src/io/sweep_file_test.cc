// Sweep files: checking (errors name file, key, line before any flight), draws that depend
// only on (seed, member, key), factors applied at their key paths, derived keys, members'
// rows (the measured and the true-state tail side by side) and the summary's statistics.
#include "io/sweep_file.h"

#include <cmath>
#include <filesystem>
#include <set>
#include <string>
#include <utility>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "io/sweep_members.h"
#include "testing/temp_dir.h"

namespace cotrans::io {
namespace {

using ::testing::HasSubstr;
using json = nlohmann::ordered_json;

const std::string kShort = std::string(COTRANS_SOURCE_DIR) + "/scenarios/test-short.yaml";

BuiltinScenarios builtins() {
  return [](const std::string& name) -> std::optional<std::string> {
    if (name == "paper") return testing::slurp(std::string(COTRANS_SOURCE_DIR) + "/scenarios/paper.yaml");
    return std::nullopt;
  };
}

// Loads a sweep from text whose base is scenarios/test-short.yaml.
std::optional<LoadError> load(const std::string& body, SweepPlan& plan) {
  return load_sweep_string("base: " + kShort + "\n" + body, "s.yaml", ".", builtins(), plan);
}

// Loads a sweep whose base is the formation generator's `init` spec (YAML flow text).
std::optional<LoadError> load_init(const std::string& init, const std::string& body, SweepPlan& plan) {
  return load_sweep_string("base: {init: " + init + "}\n" + body, "t.yaml", ".", builtins(), plan);
}

TEST(SweepFile, GivenAGoodFile_WhenLoaded_ThenFactorsColumnsAndCountAreRead) {
  SweepPlan p;
  const auto e = load("count: 5\nseed: 9\nfactors:\n"
                      "  payload.mass: {uniform: [1.6, 2.4]}\n"
                      "  quadrotors[*].inertia: {scale: {loguniform: [0.1, 10]}}\n"
                      "  initial.offset: {ball: 1.0}\n", p);
  ASSERT_FALSE(e) << e->to_string();
  EXPECT_EQ(p.count, 5);
  EXPECT_EQ(p.seed, 9u);
  EXPECT_FALSE(p.grid);
  EXPECT_EQ(p.factor_columns(), (std::vector<std::string>{"payload.mass", "quadrotors[*].inertia",
                                                          "initial.offset[0]", "initial.offset[1]", "initial.offset[2]"}));
  const auto cols = members_csv_columns(p);
  EXPECT_EQ(cols.front(), "member");
  EXPECT_EQ(cols[1], "held");
  EXPECT_EQ(cols[2], "verdict");
  EXPECT_EQ(cols.back(), "wall_time");
}

struct BadCase {
  const char* body;
  const char* key;
  int line;
  const char* says;
};

class SweepFileErrors : public ::testing::TestWithParam<BadCase> {};

TEST_P(SweepFileErrors, GivenABadFile_WhenLoaded_ThenTheErrorNamesFileKeyAndLine) {
  const BadCase& c = GetParam();
  SweepPlan p;
  const auto e = load(c.body, p);
  ASSERT_TRUE(e) << c.body;
  EXPECT_EQ(e->file, "s.yaml");
  EXPECT_THAT(e->key, HasSubstr(c.key)) << e->to_string();
  EXPECT_EQ(e->line, c.line) << e->to_string();
  EXPECT_THAT(e->to_string(), HasSubstr(c.says));
  EXPECT_FALSE(e->fix.empty());
}

INSTANTIATE_TEST_SUITE_P(
    Cases, SweepFileErrors,
    ::testing::Values(
        BadCase{"count: 0\nfactors:\n  payload.mass: {uniform: [1, 2]}\n", "count", 2, ">= 1"},
        BadCase{"count: 3\nfactors:\n  payload.colour: {uniform: [1, 2]}\n", "payload.colour", 4, "unknown key 'colour'"},
        BadCase{"count: 3\nfactors:\n  payload.mas: {uniform: [1, 2]}\n", "payload.mas", 4, "did you mean 'mass'"},
        BadCase{"count: 3\nfactors:\n  quadrotors[7].mass: {uniform: [1, 2]}\n", "quadrotors[7].mass", 4, "4 entries"},
        BadCase{"count: 3\nfactors:\n  payload.mass: {uniform: [2, 1]}\n", "payload.mass", 4, "a < b"},
        BadCase{"count: 3\nfactors:\n  payload.mass: {normal: [2, 0]}\n", "payload.mass", 4, "sigma > 0"},
        BadCase{"count: 3\nfactors:\n  payload.mass: {gaussian: [2, 1]}\n", "payload.mass", 4, "unknown distribution"},
        BadCase{"count: 3\nfactors:\n  payload.mass: {uniform: [-3, -1]}\n", "payload.mass", 4, "> 0"},
        BadCase{"count: 3\nfactors:\n  payload.position: {uniform: [0, 1]}\n", "payload.position", 4, "component"},
        BadCase{"count: 3\nfactors:\n  team.N: {integer: [3, 6]}\n", "team.N", 4, "init base"},
        BadCase{"count: 3\nfactors:\n  reference.formation.rule: {choice: [lookahead, lokahead]}\n",
                "reference.formation.rule", 4, "lokahead"},
        BadCase{"count: 3\nfactor:\n  payload.mass: {uniform: [1, 2]}\n", "factor", 3, "did you mean 'factors'"},
        BadCase{"count: 3\nfactors:\n  wind.sped: {uniform: [0, 8]}\n", "wind.sped", 4, "did you mean 'speed'"},
        BadCase{"count: 3\nfactors:\n  wind.speed: {scale: {uniform: [0, 2]}}\n", "wind.speed", 4, "value itself"},
        BadCase{"count: 3\nfactors:\n  wind.speed: {uniform: [-2, -1]}\n", "wind.speed", 4, ">= 0"},
        BadCase{"count: 3\nfactors:\n  noise_scale: {uniform: [0, 3]}\n", "noise_scale", 4, "no sensing"},
        BadCase{"told: plant\ncount: 3\nfactors:\n  payload.mass: {uniform: [1, 2]}\n", "told", 2, "'base' or 'drawn'"}));

TEST(SweepFile, GivenAFactorPathOnTheDefaults_WhenResolved_ThenEveryVehicleTakesIt) {
  // GIVEN test-short.yaml, whose cable lengths come from quadrotor_defaults
  SweepPlan p;
  ASSERT_FALSE(load("count: 4\nfactors:\n  quadrotors[*].cable_length: {uniform: [1, 2]}\n"
                    "  quadrotors[*].mass: {scale: {uniform: [0.5, 1.5]}}\n"
                    "  quadrotors[2].inertia: {scale: {grid: [2, 3]}}\n", p));
  for (long k = 0; k < p.count; ++k) {
    const MemberDraw d = draw_member(p, k);
    Scenario s;
    ASSERT_FALSE(member_scenario(p, d, s));
    // THEN every vehicle has the drawn length and its mass scaled from 1 kg
    for (const auto& q : s.model.quadrotors) {
      EXPECT_EQ(q.cable_length, d.factors[0].numbers[0]);
      EXPECT_DOUBLE_EQ(q.mass, d.factors[1].numbers[0]);
    }
    // AND only vehicle 2's inertia is scaled, by the grid value of the member
    EXPECT_DOUBLE_EQ(s.model.quadrotors[2].inertia(0, 0), 0.109 * d.factors[2].value.get<double>());
    EXPECT_DOUBLE_EQ(s.model.quadrotors[1].inertia(0, 0), 0.109);
  }
}

TEST(SweepFile, GivenASeed_WhenMembersAreDrawn_ThenEachDependsOnlyOnSeedMemberAndKey) {
  SweepPlan a, b, c;
  ASSERT_FALSE(load("count: 50\nseed: 3\nfactors:\n  payload.mass: {uniform: [1, 3]}\n", a));
  // b: another factor before it and a larger count; c: another seed
  ASSERT_FALSE(load("count: 80\nseed: 3\nfactors:\n  duration: {uniform: [0.2, 0.4]}\n  payload.mass: {uniform: [1, 3]}\n", b));
  ASSERT_FALSE(load("count: 50\nseed: 4\nfactors:\n  payload.mass: {uniform: [1, 3]}\n", c));
  std::set<double> values;
  int same_as_c = 0;
  for (long k = 0; k < 50; ++k) {
    const double x = draw_member(a, k).factors[0].numbers[0];
    EXPECT_EQ(x, draw_member(a, k).factors[0].numbers[0]);
    EXPECT_EQ(x, draw_member(b, k).factors[1].numbers[0]);
    same_as_c += x == draw_member(c, k).factors[0].numbers[0];
    values.insert(x);
    EXPECT_GE(x, 1.0);
    EXPECT_LT(x, 3.0);
  }
  EXPECT_EQ(values.size(), 50u);
  EXPECT_EQ(same_as_c, 0);
}

TEST(SweepFile, GivenGridFactors_WhenEnumerated_ThenTheFullFactorialRepeated) {
  SweepPlan p;
  ASSERT_FALSE(load("count: 2\nfactors:\n  payload.mass: {grid: [1.5, 2, 2.5]}\n"
                    "  quadrotors[*].cable_length: {grid: [1, 2]}\n", p));
  EXPECT_TRUE(p.grid);
  EXPECT_EQ(p.count, 12);
  std::set<std::pair<double, double>> cells;
  std::map<std::pair<double, double>, int> seen;
  for (long k = 0; k < p.count; ++k) {
    const MemberDraw d = draw_member(p, k);
    ++seen[{d.factors[0].value.get<double>(), d.factors[1].value.get<double>()}];
  }
  EXPECT_EQ(seen.size(), 6u);
  for (const auto& [cell, n] : seen) EXPECT_EQ(n, 2);
}

TEST(SweepFile, GivenWindAndNoiseKeys_WhenResolved_ThenTheMeanWindTurnsAndEverySensingErrorScales) {
  // GIVEN scenarios/paper-windy.yaml (3 m/s towards +x, sensing errors) as the base
  SweepPlan p;
  const std::string windy = std::string(COTRANS_SOURCE_DIR) + "/scenarios/paper-windy.yaml";
  const auto e = load_sweep_string("base: " + windy + "\ncount: 4\nfactors:\n"
                                   "  wind.speed: {uniform: [0, 8]}\n  wind.direction: {uniform: [0, 360]}\n"
                                   "  noise_scale: {uniform: [0, 3]}\n"
                                   "  sensing.payload: {scale: {uniform: [1, 2]}}\n",
                                   "s.yaml", ".", builtins(), p);
  ASSERT_FALSE(e) << e->to_string();
  Scenario base;
  ASSERT_FALSE(load_scenario_file(windy, base));
  for (long k = 0; k < p.count; ++k) {
    const MemberDraw d = draw_member(p, k);
    Scenario s;
    ASSERT_FALSE(member_scenario(p, d, s));
    // THEN the mean wind has the drawn speed, blowing towards the drawn heading
    const double V = d.factors[0].numbers[0], psi = d.factors[1].numbers[0] * M_PI / 180;
    EXPECT_DOUBLE_EQ(std::stod(s.environment.wind.mean[0]), V * std::cos(psi));
    EXPECT_DOUBLE_EQ(std::stod(s.environment.wind.mean[1]), V * std::sin(psi));
    EXPECT_EQ(std::stod(s.environment.wind.mean[2]), 0.0);
    // AND every sensing sigma is the base's times noise_scale (the payload's also times its
    // own scale of the whole block), the delay unchanged
    const double c = d.factors[2].numbers[0], cp = d.factors[3].numbers[0];
    EXPECT_DOUBLE_EQ(s.sensing.vehicles.angular_rate.sigma, base.sensing.vehicles.angular_rate.sigma * c);
    EXPECT_DOUBLE_EQ(s.sensing.vehicles.position.sigma, base.sensing.vehicles.position.sigma * c);
    EXPECT_NEAR(s.sensing.payload.velocity.sigma, base.sensing.payload.velocity.sigma * c * cp, 1e-15);
    EXPECT_EQ(s.sensing.delay, base.sensing.delay);
  }
}

TEST(SweepFile, GivenOffsetAndThrustToWeight_WhenResolved_ThenTheTeamMovesAndThrustFollowsTheMasses) {
  SweepPlan p;
  ASSERT_FALSE(load("count: 3\nfactors:\n  initial.offset: {ball: 0.5}\n  thrust_to_weight: {uniform: [2, 3]}\n"
                    "  payload.mass: {uniform: [1, 3]}\n", p));
  Scenario base;
  ASSERT_FALSE(load_scenario_file(kShort, base));
  for (long k = 0; k < 3; ++k) {
    const MemberDraw d = draw_member(p, k);
    Scenario s;
    ASSERT_FALSE(member_scenario(p, d, s));
    const Vec3 off(d.factors[0].numbers[0], d.factors[0].numbers[1], d.factors[0].numbers[2]);
    EXPECT_LE(off.norm(), 0.5);
    EXPECT_TRUE(s.initial.payload_position.isApprox(base.initial.payload_position + off, 1e-15));
    // the funnels are the base's: nothing widened
    EXPECT_EQ(s.constraints.payload.start, base.constraints.payload.start);
    const double r = d.factors[1].numbers[0], mL = d.factors[2].numbers[0];
    for (const auto& q : s.model.quadrotors) EXPECT_NEAR(q.max_thrust, r * (q.mass + mL / 4) * 9.81, 1e-12);
  }
}

TEST(SweepFile, GivenMassesLengthsAndThrustDrawn_WhenResolved_ThenTheControllerKeepsTheBasesAndIsToldTheThrust) {
  // GIVEN a sweep that draws the plant's masses and cable lengths, and the team's thrust
  const std::string factors = "count: 3\nfactors:\n  payload.mass: {scale: {uniform: [0.8, 1.2]}}\n"
                              "  quadrotors[*].mass: {scale: {uniform: [0.8, 1.2]}}\n"
                              "  quadrotors[*].cable_length: {uniform: [1, 2]}\n"
                              "  thrust_to_weight: {uniform: [2, 3]}\n";
  Scenario base;
  ASSERT_FALSE(load_scenario_file(kShort, base));
  SweepPlan told_base, told_drawn, told_set;
  ASSERT_FALSE(load(factors, told_base));
  ASSERT_FALSE(load("told: drawn\n" + factors, told_drawn));
  ASSERT_FALSE(load("set: {controller.known: {payload_mass: 3}}\n" + factors, told_set));
  for (long k = 0; k < 3; ++k) {
    Scenario s, drawn, set;
    ASSERT_FALSE(member_scenario(told_base, draw_member(told_base, k), s));
    ASSERT_FALSE(member_scenario(told_drawn, draw_member(told_drawn, k), drawn));
    ASSERT_FALSE(member_scenario(told_set, draw_member(told_set, k), set));
    // WHEN the plant moved off the base
    const double f = draw_member(told_base, k).factors[0].numbers[0];
    ASSERT_DOUBLE_EQ(s.model.payload.mass, f * base.model.payload.mass);
    // THEN the controller is told the base's masses, lengths and attachments
    ASSERT_TRUE(s.known.payload_mass);
    EXPECT_EQ(*s.known.payload_mass, base.model.payload.mass);
    ASSERT_EQ(s.known.mass.size(), 4u);
    ASSERT_EQ(s.known.attachment.size(), 4u);
    for (int i = 0; i < 4; ++i) {
      const QuadrotorModel& q = s.model.quadrotors[static_cast<std::size_t>(i)];
      const QuadrotorModel& b = base.model.quadrotors[static_cast<std::size_t>(i)];
      EXPECT_EQ(s.known.mass[static_cast<std::size_t>(i)], b.mass);
      EXPECT_NE(q.mass, b.mass);
      EXPECT_EQ(s.known.cable_length[static_cast<std::size_t>(i)], b.cable_length);
      EXPECT_NE(q.cable_length, b.cable_length);
      EXPECT_EQ(s.known.attachment[static_cast<std::size_t>(i)], b.attachment);
      // AND the thrust its vehicles were built with, as a team key would be
      EXPECT_EQ(s.known.max_thrust[static_cast<std::size_t>(i)], q.max_thrust);
    }
    // AND `told: drawn` tells it each member's own values, the plant's
    EXPECT_TRUE(drawn.known.empty());
    EXPECT_EQ(drawn.model.payload.mass, s.model.payload.mass);
    // AND a told value the sweep sets is kept, the others still pinned to the base
    EXPECT_EQ(*set.known.payload_mass, 3.0);
    EXPECT_EQ(set.known.mass, s.known.mass);
  }
}

TEST(SweepFile, GivenAnInitBase_WhenTeamNIsDrawn_ThenTheGeneratorBuildsThatTeam) {
  SweepPlan p;
  const auto e = load_init("{N: 4, duration: 2}", "count: 6\nfactors:\n  team.N: {choice: [3, 5, 9]}\n"
                           "  team.uav_mass: {loguniform: [0.1, 2]}\n", p);
  ASSERT_FALSE(e) << e->to_string();
  EXPECT_TRUE(p.init_base);
  for (long k = 0; k < p.count; ++k) {
    const MemberDraw d = draw_member(p, k);
    Scenario s;
    ASSERT_FALSE(member_scenario(p, d, s));
    EXPECT_EQ(s.model.num_uavs(), d.factors[0].value.get<int>());
    const double m = d.factors[1].numbers[0];
    EXPECT_DOUBLE_EQ(s.model.quadrotors[0].mass, m);
    // J scales as m^2 from Section V's 1 kg vehicle, as real vehicles' inertias do
    EXPECT_NEAR(s.model.quadrotors[0].inertia(0, 0), 0.109 * m * m, 1e-12);
    // AND the controller's mass-only prior scales alike: its error does not depend on the
    //     vehicle's size (0.05 against Section V's smallest moment 0.0625)
    EXPECT_NEAR(s.controller.rho_hat_Ji0[0] / s.model.quadrotors[0].inertia(2, 2), 0.8, 1e-12);
    EXPECT_EQ(s.duration, 2.0);
  }
}

TEST(SweepFile, EveryShippedSweepLoads) {
  // GIVEN every file under sweeps/: the shipped sweeps and, in sweeps/probes/, the probes
  int sweeps = 0, files = 0;
  const std::filesystem::path root = std::string(COTRANS_SOURCE_DIR) + "/sweeps";
  for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
    if (e.path().extension() != ".yaml") continue;
    ++files;
    const bool shipped = e.path().parent_path() == root;
    sweeps += shipped;
    // WHEN loaded THEN it loads, a shipped sweep with 1000 members or more and a probe with
    //      100 or more, and its member 0 becomes a scenario
    SweepPlan p;
    const auto err = load_sweep_file(e.path().string(), builtins(), p);
    ASSERT_FALSE(err) << err->to_string();
    EXPECT_GE(p.count, shipped ? 1000 : 100) << e.path();
    Scenario s;
    const auto why = member_scenario(p, draw_member(p, 0), s);
    EXPECT_FALSE(why) << e.path() << ": " << why.value_or("");
  }
  EXPECT_GE(sweeps, 3);
  EXPECT_GE(files, 9);
}

TEST(SweepFile, GivenSetWithAMapping_WhenResolved_ThenItIsMergedIntoTheBasesBlock) {
  // GIVEN paper-windy (which gives K_2L = 12) and a set of one controller key as a mapping
  SweepPlan p;
  const std::string windy = std::string(COTRANS_SOURCE_DIR) + "/scenarios/paper-windy.yaml";
  const auto e = load_sweep_string("base: " + windy + "\ncount: 1\nset: {controller: {omega_lean: 0.5}}\n"
                                   "factors:\n  wind.speed: {uniform: [0, 1]}\n",
                                   "s.yaml", ".", builtins(), p);
  ASSERT_FALSE(e) << e->to_string();
  // WHEN member 0 is resolved
  Scenario s;
  ASSERT_FALSE(member_scenario(p, draw_member(p, 0), s));
  // THEN the key is set and the base's other gains stay (a replaced block would have lost
  //      K_2L = 12 to the default 3 m_L = 6)
  EXPECT_DOUBLE_EQ(s.controller.omega_lean, 0.5);
  EXPECT_DOUBLE_EQ(s.controller.K_2L, 12.0);
}

TEST(SweepFile, GivenAThrustToWeightGrid_WhenLoaded_ThenEachValueIsCheckedAndApplied) {
  // GIVEN thrust_to_weight as a grid (its values are not drawn numbers)
  SweepPlan p;
  const auto e = load("count: 1\nfactors:\n  thrust_to_weight: {grid: [1.5, 3]}\n", p);
  // WHEN loaded and resolved THEN it loads (a grid value was once read from the empty list of
  //      drawn numbers), and member k's vehicles lift its ratio of their share of the weight
  ASSERT_FALSE(e) << e->to_string();
  for (long k = 0; k < 2; ++k) {
    Scenario s;
    ASSERT_FALSE(member_scenario(p, draw_member(p, k), s));
    const double share = s.model.quadrotors[0].mass + s.model.payload.mass / s.model.num_uavs();
    EXPECT_DOUBLE_EQ(s.model.quadrotors[0].max_thrust, (k == 0 ? 1.5 : 3.0) * share * s.model.gravity);
  }
  SweepPlan bad;
  const auto neg = load("count: 1\nfactors:\n  thrust_to_weight: {grid: [-1, 2]}\n", bad);
  ASSERT_TRUE(neg);
  EXPECT_THAT(neg->to_string(), HasSubstr("must be > 0"));
}

TEST(SweepFile, GivenADrawOutsideTheValidRange_WhenResolved_ThenTheMemberIsInfeasibleWithTheKey) {
  SweepPlan p;
  ASSERT_FALSE(load("count: 40\nfactors:\n  payload.mass: {normal: [0.3, 1]}\n", p));
  int infeasible = 0;
  for (long k = 0; k < p.count; ++k) {
    const MemberDraw d = draw_member(p, k);
    Scenario s;
    const auto why = member_scenario(p, d, s);
    if (d.factors[0].numbers[0] > 0) {
      EXPECT_FALSE(why);
    } else {
      ASSERT_TRUE(why);
      EXPECT_THAT(*why, HasSubstr("payload.mass"));
      ++infeasible;
    }
  }
  EXPECT_GT(infeasible, 0);  // N(0.3, 1) < 0 with probability 0.38
}

TEST(SweepMembers, GivenRowsWithTextAndATornLine_WhenParsed_ThenCompleteRowsKeptAndTheTornOneCut) {
  const std::string text = "member,held,reason,wall_time\n0,true,,0.1\n1,false,\"a, \"\"b\"\"\",0.2\n2,fal";
  MembersTable t;
  ASSERT_FALSE(parse_members_csv(text, "m.csv", t));
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[1][2], "a, \"b\"");
  EXPECT_EQ(t.complete_bytes, text.size() - 5);
  EXPECT_EQ(t.torn_bytes, 5u);
  const auto bad = parse_members_csv("member,held\n0,true,extra\n", "m.csv", t);
  ASSERT_TRUE(bad);
  EXPECT_THAT(*bad, HasSubstr("m.csv:2"));
}

TEST(SweepMembers, GivenARefusedAndAHeldMember_WhenRun_ThenRowsAndSummaryCountThem) {
  // GIVEN test-short (0.5 s, inside its constraints) with the payload moved 0 or 20 m:
  // 20 m puts it outside the 7.8 m funnel, a refused start
  SweepPlan p;
  ASSERT_FALSE(load("count: 1\nfactors:\n  initial.offset[0]: {grid: [0, 20]}\n", p));
  const MemberRow held = run_member(p, 0), refused = run_member(p, 1);
  EXPECT_EQ(held.verdict, sweep::Verdict::kHeld) << held.reason;
  EXPECT_EQ(refused.verdict, sweep::Verdict::kRefused);
  EXPECT_THAT(refused.reason, HasSubstr("payload"));
  const std::string csv = members_csv_header(p) + format_member_row(p, held) + format_member_row(p, refused);
  MembersTable t;
  ASSERT_FALSE(parse_members_csv(csv, "m.csv", t));
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[1][static_cast<std::size_t>(t.find("verdict"))], "refused");
  EXPECT_EQ(t.rows[1][static_cast<std::size_t>(t.find("worst_ratio_payload"))], "");
  const json s = sweep_summary(p, t, SweepRunInfo{"cotrans sweep s.yaml", "out", 1.0, 2, 1, true});
  EXPECT_EQ(s["counts"]["held"], 1);
  EXPECT_EQ(s["counts"]["refused"], 1);
  EXPECT_EQ(s["sweep"]["told"], "base");  // the default: the controller keeps the base's values
  EXPECT_EQ(s["success"]["n"], 2);
  EXPECT_DOUBLE_EQ(s["success"]["rate"].get<double>(), 0.5);
  ASSERT_EQ(s["by_factor"][0]["bins"].size(), 2u);  // one bin per grid value
  EXPECT_EQ(s["worst_members"][0]["member"], 1);    // the refused one first
  EXPECT_THAT(s["worst_members"][0]["command"].get<std::string>(), HasSubstr("--member 1"));
}

TEST(SweepMembers, GivenATeamTooWeakToLiftItsLoad_WhenRun_ThenItIsInfeasibleBeforeAnyFlight) {
  // GIVEN generator teams whose vehicles lift 1.1 or 2 x their share of the weight (the
  //       feasibility check asks for 1.2 x in total)
  SweepPlan p;
  const auto e = load_init("{N: 4, duration: 0.5}", "count: 1\nfactors:\n  thrust_to_weight: {grid: [1.1, 2]}\n", p);
  ASSERT_FALSE(e) << e->to_string();
  // WHEN run
  const MemberRow weak = run_member(p, 0), strong = run_member(p, 1);
  // THEN the weak one is infeasible with the check's reason and was not flown (no summary,
  //      excluded from the success rate); the other flies and holds
  EXPECT_EQ(weak.verdict, sweep::Verdict::kInfeasible);
  EXPECT_THAT(weak.reason, HasSubstr("feasibility: thrust"));
  EXPECT_FALSE(weak.summary);
  EXPECT_EQ(strong.verdict, sweep::Verdict::kHeld) << strong.reason;
}

TEST(SweepMembers, GivenAFlownMember_WhenItsRowIsWritten_ThenTheTrueStateTailSitsBesideTheMeasured) {
  // GIVEN test-short flown as a member, and a refused member (the payload 20 m off)
  SweepPlan p;
  ASSERT_FALSE(load("count: 1\nfactors:\n  initial.offset[0]: {grid: [0, 20]}\n", p));
  const MemberRow held = run_member(p, 0), refused = run_member(p, 1);
  ASSERT_TRUE(held.summary);
  // WHEN their rows are written and read back
  const std::string csv = members_csv_header(p) + format_member_row(p, held) + format_member_row(p, refused);
  MembersTable t;
  ASSERT_FALSE(parse_members_csv(csv, "m.csv", t));
  ASSERT_EQ(t.rows.size(), 2u);
  // THEN the true-state columns follow the measured ones and hold the summary's true-state
  // last-10-s maxima (round trip), empty for the refused member
  const int measured = t.find("last10_d_eij"), truth = t.find("last10_true_d_eL");
  ASSERT_GE(measured, 0);
  EXPECT_EQ(truth, measured + 1);
  const Summary& s = *held.summary;
  const std::pair<const char*, const TailStats*> cols[] = {{"last10_true_d_eL", &s.true_d_eL},
                                                           {"last10_true_d_ei", &s.true_d_ei},
                                                           {"last10_true_d_eij", &s.true_d_eij_abs}};
  for (const auto& [name, tail] : cols) {
    const int c = t.find(name);
    ASSERT_GE(c, 0) << name;
    ASSERT_TRUE(tail->last_10s_max) << name;
    EXPECT_EQ(std::stod(t.rows[0][static_cast<std::size_t>(c)]), *tail->last_10s_max) << name;
    EXPECT_EQ(t.rows[1][static_cast<std::size_t>(c)], "") << name;
  }
  // (no sensing in test-short: the true state's equal the measured ones)
  EXPECT_NEAR(std::stod(t.rows[0][static_cast<std::size_t>(t.find("last10_true_d_eL"))]),
              std::stod(t.rows[0][static_cast<std::size_t>(t.find("last10_d_eL"))]), 1e-12);
}

}  // namespace
}  // namespace cotrans::io
