// Tests of the controller interface: parameters by key, defaults, the known model,
// measurement, the estimate layout, the dispatch, and zero heap allocation per step.
#include "cotrans/control/controller.h"
#include "cotrans/control/simulator_bridge.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "control/controller_test_util.h"
#include "testing/alloc_guard.h"  // defines the counting allocator: this file only
#include "testing/section_v.h"

namespace cotrans {
namespace {

TEST(ControllerParams, DefaultsAreSectionV) {
  // GIVEN the printed variant's defaults for N = 4
  const ControllerParams p = default_params(ControllerVariant::kPrinted, 4);
  // THEN they are Section V's values, with K_vi, K_Theta_i, K_omega_i, v_i under
  // Section IV's names K_2i, K_3i, K_4i, nu_i
  EXPECT_EQ(p.K_1L, 3.55);
  EXPECT_EQ(p.K_3L, 2.35);
  EXPECT_EQ(p.n_delta1L, 0.25);
  EXPECT_EQ(p.sigma_delta2L, 0.1);
  ASSERT_EQ(p.K_2i.size(), 4u);
  EXPECT_EQ(p.K_ei[3], 3.15);
  EXPECT_EQ(p.K_eij[0], 0.45);
  EXPECT_EQ(p.K_2i[1], 3.15);
  EXPECT_EQ(p.K_3i[2], 0.75);
  EXPECT_EQ(p.K_4i[0], 1.2);
  EXPECT_EQ(p.nu_i[0], 0.5);
  EXPECT_EQ(p.n_rhomi[0], 0.1);
  EXPECT_EQ(p.sigma_rhomi[0], 0.01);
  EXPECT_EQ(p.sigma_zetai[0], 0.05);
}

TEST(ControllerParams, SetByKeyReplicatesOrTakesOnePerVehicle) {
  ControllerParams p = default_params(ControllerVariant::kPrinted, 3);
  std::string err;
  // WHEN a per-vehicle key gets one value, then N values
  EXPECT_TRUE(set_controller_param(p, "K_2i", {2.0}, 3, &err)) << err;
  EXPECT_EQ(p.K_2i, (std::vector<double>{2.0, 2.0, 2.0}));
  EXPECT_TRUE(set_controller_param(p, "nu_i", {0.1, 0.2, 0.3}, 3, &err)) << err;
  EXPECT_EQ(p.nu_i, (std::vector<double>{0.1, 0.2, 0.3}));
  EXPECT_TRUE(set_controller_param(p, "K_1L", {5.0}, 3, &err));
  EXPECT_EQ(p.K_1L, 5.0);
  // THEN wrong counts and unknown keys are refused with a message naming the key
  EXPECT_FALSE(set_controller_param(p, "nu_i", {0.1, 0.2}, 3, &err));
  EXPECT_NE(err.find("nu_i"), std::string::npos);
  EXPECT_FALSE(set_controller_param(p, "K_1L", {1.0, 2.0}, 3, &err));
  EXPECT_NE(err.find("K_1L"), std::string::npos);
  EXPECT_FALSE(set_controller_param(p, "K_vi", {1.0}, 3, &err));
  EXPECT_NE(err.find("K_vi"), std::string::npos);
}

TEST(ControllerParams, ForEachVisitsEveryKeyAndRoundTrips) {
  // GIVEN modified parameters
  ControllerParams a = default_params(ControllerVariant::kPrinted, 4);
  std::string err;
  ASSERT_TRUE(set_controller_param(a, "K_4i", {1.0, 2.0, 3.0, 4.0}, 4, &err));
  ASSERT_TRUE(set_controller_param(a, "rho_hat_JL0", {0.5}, 4, &err));
  ASSERT_TRUE(set_controller_param(a, "deadlock_threshold", {1e-5}, 4, &err));
  // WHEN every visited (key, values) is set on fresh defaults
  ControllerParams b = default_params(ControllerVariant::kPrinted, 4);
  std::set<std::string> keys;
  for_each_controller_param(a, [&](std::string_view k, const std::vector<double>& v) {
    keys.insert(std::string(k));
    EXPECT_TRUE(set_controller_param(b, k, v, 4, &err)) << k << ": " << err;
  });
  // THEN no key repeats, all Section IV families are present, and b equals a
  EXPECT_EQ(keys.size(), 13u + 15u + 4u + 4u + 2u);
  for (const char* k : {"K_1L", "sigma_delta2L", "K_eij", "sigma_zetai", "rho_hat_mi0",
                        "zeta_hat_L0", "deadlock_bracket_tol"})
    EXPECT_TRUE(keys.count(k)) << k;
  std::map<std::string, std::vector<double>> va, vb;
  for_each_controller_param(a, [&](std::string_view k, const std::vector<double>& v) {
    va[std::string(k)] = v;
  });
  for_each_controller_param(b, [&](std::string_view k, const std::vector<double>& v) {
    vb[std::string(k)] = v;
  });
  // (NaN defaults compare unequal; compare element-wise treating NaN == NaN)
  ASSERT_EQ(va.size(), vb.size());
  for (const auto& [k, v] : va) {
    ASSERT_EQ(v.size(), vb[k].size()) << k;
    for (std::size_t n = 0; n < v.size(); ++n)
      EXPECT_TRUE(v[n] == vb[k][n] || (std::isnan(v[n]) && std::isnan(vb[k][n]))) << k;
  }
}

Model section_v_model() {
  Model m;
  m.payload.mass = 2.0;
  m.payload.inertia = testing::section_v_J_L();
  const Eigen::Matrix3Xd r = testing::section_v_r_i();
  for (int i = 0; i < 4; ++i) {
    QuadrotorModel q;
    q.mass = 1.0 + 0.1 * i;
    q.inertia = Vec3(0.109, 0.103, 0.0625).asDiagonal();
    q.attachment = r.col(i);
    m.quadrotors.push_back(q);
  }
  return m;
}

TEST(ControllerModel, KnownParametersAndResolvedInitialEstimates) {
  // GIVEN Section V's model with unequal masses
  const Model m = section_v_model();
  // WHEN the known model and the resolved defaults are formed
  const ControllerModel c = known_parameters(m);
  ControllerParams p = default_params(ControllerVariant::kPrinted, 4);
  std::string err;
  ASSERT_TRUE(resolve_controller_params(p, c, &err)) << err;
  const Eigen::VectorXd x = initial_estimates(p, c);
  // THEN masses, geometry and limits are copied, rho_hat_mi(0) = m_i, the others 0 or 1
  EXPECT_EQ(c.num_uavs, 4);
  EXPECT_EQ(c.m_L, 2.0);
  EXPECT_EQ(c.m_i[2], 1.2);
  EXPECT_EQ(c.r_i.col(1), Vec3(-0.5, -0.4, -0.15));
  EXPECT_EQ(c.F_Mi[0], 75.0);
  EXPECT_FALSE(c.rotor_level);
  ASSERT_EQ(x.size(), est::size(4));
  EXPECT_EQ(x[est::uav(3, est::kRhomi)], 1.3);
  EXPECT_EQ(p.rho_hat_mi0[3], 1.3);
  EXPECT_EQ(x[est::kRhoJL], 1.0);
  EXPECT_EQ(x[est::uav(0, est::kRhoJi)], 1.0);
  EXPECT_EQ(x[est::kDelta1L], 0.0);
  EXPECT_EQ(x[est::uav(2, est::kZetai)], 0.0);
  // AND names follow the layout
  const auto names = estimate_names(4);
  ASSERT_EQ(static_cast<int>(names.size()), est::size(4));
  EXPECT_EQ(names[est::kZetaL], "zeta_hat_L");
  EXPECT_EQ(names[est::uav(1, est::kRhomi)], "rho_hat_m2");
  EXPECT_EQ(names[est::uav(3, est::kZetai)], "zeta_hat_4");
  // AND a non-positive gain is refused
  p.K_2L = -1.0;
  EXPECT_FALSE(resolve_controller_params(p, c, &err));
  EXPECT_NE(err.find("K_2L"), std::string::npos);
}

TEST(ControllerMeasure, ReadsPosesAndCableDirectionsFromTheState) {
  // GIVEN Section V's initial condition
  const Model m = section_v_model();
  InitialCondition ic;
  ic.payload_position = Vec3(0.6, 0.6, 4.5);
  ic.payload_euler = Vec3(-0.2, -0.2, 0.3);
  ic.payload_angular_velocity = Vec3(0.1, -0.2, 0.3);
  ic.cable_direction = {{0.2208, -0.2208, 0.95}, {-0.1407, 0.1407, 0.98},
                        {-0.1407, -0.1407, 0.98}, {-0.1719, -0.1719, 0.97}};
  ic.uav_euler.assign(4, Vec3(0.0, 0.0, 0.3));
  const State s = make_initial_state(m, ic);
  // WHEN it is measured
  Measurement meas(4);
  measure(m, s, meas);
  // THEN Euler angles, body rates and world-frame cable directions are the initial ones
  EXPECT_LT((meas.p_L - ic.payload_position).norm(), 1e-14);
  EXPECT_LT((meas.Theta_L - ic.payload_euler).norm(), 1e-12);
  EXPECT_LT((meas.w_L - ic.payload_angular_velocity).norm(), 1e-14);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT((meas.n_i.col(i) - ic.cable_direction[i].normalized()).norm(), 1e-12) << i;
    EXPECT_LT((meas.Theta_i.col(i) - Vec3(0, 0, 0.3)).norm(), 1e-12) << i;
  }
}

TEST(ControllerMeasure, MakesNoHeapAllocation) {
  // GIVEN a state and a sized measurement
  const Model m = section_v_model();
  InitialCondition ic;
  ic.cable_direction.assign(4, Vec3(0.1, -0.1, 1.0));
  const State s = make_initial_state(m, ic);
  Measurement meas(4);
  measure(m, s, meas);
  // WHEN it is measured again THEN nothing is allocated
  ASSERT_TRUE(testing::allocation_counter_works());
  EXPECT_EQ(testing::count_allocations([&] {
    for (int k = 0; k < 10; ++k) measure(m, s, meas);
  }), 0);
}

TEST(ControllerIndices, PairIndexEnumeratesPairsInOrder) {
  // GIVEN N = 5 WHEN pairs i < j are enumerated THEN pair_index counts 0, 1, 2, ...
  int k = 0;
  for (int i = 0; i < 5; ++i)
    for (int j = i + 1; j < 5; ++j) EXPECT_EQ(pair_index(i, j, 5), k++);
  EXPECT_EQ(k, num_pairs(5));
}

TEST(ControllerStep, MakesNoHeapAllocation) {
  // GIVEN a sized workspace and output, rotor-level actuation on, and a random state
  std::mt19937 rng(22);
  testing::Scenario sc = testing::random_scenario(rng);
  sc.model.rotor_level = true;
  ReferenceSample ref(sc.N);
  Measurement meas(sc.N);
  sc.fill(0.3, ref, meas);
  ControllerParams p = default_params(ControllerVariant::kPrinted, sc.N);
  std::string err;
  ASSERT_TRUE(resolve_controller_params(p, sc.model, &err));
  const Eigen::VectorXd x = initial_estimates(p, sc.model);
  ControllerWorkspace ws(sc.model);
  ControllerOutput out(p, sc.N);
  controller_step(p, sc.model, ref, meas, x, ws, out);  // warm-up
  // WHEN steps are taken
  const long n = testing::count_allocations([&] {
    for (int k = 0; k < 10; ++k) controller_step(p, sc.model, ref, meas, x, ws, out);
  });
  // THEN nothing was allocated (and the counter does count: a std::vector and, outside
  // AddressSanitizer, an Eigen vector allocate)
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(out.ok) << out.failure;
  EXPECT_GT(out.rotor_speed.norm(), 0.0);
  EXPECT_TRUE(testing::allocation_counter_works());
}

}  // namespace
}  // namespace cotrans

namespace cotrans {
namespace {

TEST(ControllerParams, ADefaultConstructedSetHoldsNoGainsAndIsRefusedNamingTheField) {
  // GIVEN a ControllerParams{} whose per-vehicle vectors were filled from each variant's
  //       defaults (a user who relied on the struct for the payload gains)
  const ControllerModel model = known_parameters(section_v_model());
  for (ControllerVariant v : {ControllerVariant::kPrinted, ControllerVariant::kCorrected}) {
    ControllerParams p;
    p.variant = v;
    const ControllerParams d = default_params(v, 4);
    for_each_controller_param(d, [&](std::string_view k, const std::vector<double>& values) {
      if (values.size() == 4) set_controller_param(p, k, values, 4, nullptr);
    });
    // WHEN resolved
    std::string err;
    const bool ok = resolve_controller_params(p, model, &err);
    // THEN it is refused, naming the first payload gain not set (the struct's numbers are
    //      all NaN: neither variant's values, and no mix of the two)
    EXPECT_FALSE(ok);
    EXPECT_EQ(err.rfind("K_1L is not set", 0), 0u) << err;
    EXPECT_TRUE(std::isnan(ControllerParams{}.K_1L));
    EXPECT_TRUE(std::isnan(ControllerParams{}.omega_lean));
    EXPECT_TRUE(std::isnan(ControllerParams{}.deadlock_threshold));
  }
}

TEST(ControllerParams, EachVariantsDefaultsAreCompleteAndItsOwn) {
  const ControllerModel model = known_parameters(section_v_model());
  for (ControllerVariant v : {ControllerVariant::kPrinted, ControllerVariant::kCorrected}) {
    // GIVEN a variant's defaults WHEN resolved THEN every key has a finite value
    ControllerParams p = default_params(v, 4);
    std::string err;
    ASSERT_TRUE(resolve_controller_params(p, model, &err)) << err;
    for_each_controller_param(p, [&](std::string_view k, const std::vector<double>& values) {
      EXPECT_TRUE(values.size() == 1 || values.size() == 4) << k;
      for (double x : values) EXPECT_TRUE(std::isfinite(x)) << k;
    });
  }
  // AND the printed defaults do not carry the corrected design's settings: switching the
  //     variant of a set of defaults is refused, naming the first setting not set
  ControllerParams switched = default_params(ControllerVariant::kPrinted, 4);
  switched.variant = ControllerVariant::kCorrected;
  std::string err;
  EXPECT_FALSE(resolve_controller_params(switched, model, &err));
  EXPECT_EQ(err.rfind("v_max_L is not set", 0), 0u) << err;
  // AND C14's filter bandwidth has one default, the derived half pendulum frequency
  ControllerParams c = default_params(ControllerVariant::kCorrected, 4);
  ASSERT_TRUE(resolve_controller_params(c, model, &err)) << err;
  EXPECT_DOUBLE_EQ(c.omega_lean, 0.5 * std::sqrt(model.g / model.l_i.maxCoeff()));
}

TEST(ControllerParams, CorrectionSwitchesAreBooleansUnderTheirScenarioKeys) {
  // GIVEN the corrected defaults (every correction on but the option C17)
  ControllerParams p = default_params(ControllerVariant::kCorrected, 4);
  std::string err;
  // WHEN use_C7 and use_C14 are set to 0 by key
  ASSERT_TRUE(set_controller_param(p, "use_C7", {0.0}, 4, &err)) << err;
  ASSERT_TRUE(set_controller_param(p, "use_C14", {0.0}, 4, &err)) << err;
  // THEN exactly those switches are off, and the keys read back as 0 / 1 in order C1..C17
  EXPECT_FALSE(p.corrections.speed_caps);
  EXPECT_FALSE(p.corrections.leaning_formation);
  EXPECT_TRUE(p.corrections.swing_damping);
  std::vector<std::string> keys;
  std::vector<double> values;
  for_each_controller_param(p, [&](std::string_view k, const std::vector<double>& v) {
    if (k.substr(0, 5) == "use_C") {
      keys.emplace_back(k);
      values.push_back(v.at(0));
    }
  });
  ASSERT_EQ(keys.size(), 17u);
  for (int k = 0; k < 17; ++k) {
    EXPECT_EQ(keys[k], "use_C" + std::to_string(k + 1));
    EXPECT_EQ(values[k], k == 6 || k == 13 || k == 16 ? 0.0 : 1.0) << keys[k];
  }
  // AND a value other than 0 or 1 is refused, naming the key
  EXPECT_FALSE(set_controller_param(p, "use_C3", {0.5}, 4, &err));
  EXPECT_EQ(err, "use_C3 must be 0 (off) or 1 (on)");
  EXPECT_TRUE(p.corrections.projected_mass_estimate);
}

TEST(ControllerOutput, IsSizedForTheVariantOfItsParameters) {
  // GIVEN each variant's parameters WHEN an output is made from them and N
  for (ControllerVariant v : {ControllerVariant::kPrinted, ControllerVariant::kCorrected}) {
    const ControllerParams p = default_params(v, 5);
    const ControllerOutput out(p, 5);
    // THEN its estimate derivative has the variant's layout
    EXPECT_EQ(out.num_uavs(), 5);
    EXPECT_EQ(out.estimate_dot.size(), estimate_count(p, 5));
  }
  EXPECT_EQ(ControllerOutput().num_uavs(), 0);
}

TEST(ControllerParams, CorrectedScaleFreeDefaultsComeFromTheTeamAndGivenValuesWin) {
  // GIVEN Section V's 1 kg, 75 N vehicles on 2.5 m cables with a 2 kg payload, and the same
  //       team scaled to 30 g, 0.6 N, 0.5 m cables, 30 g payload
  Model big = section_v_model();
  for (QuadrotorModel& q : big.quadrotors) q.mass = 1.0;
  Model small = big;
  small.payload.mass = 0.03;
  for (QuadrotorModel& q : small.quadrotors) {
    q.mass = 0.03;
    q.max_thrust = 0.6;
    q.cable_length = 0.5;
  }
  auto resolve = [](ControllerParams p, const Model& m) {
    std::string err;
    EXPECT_TRUE(resolve_controller_params(p, known_parameters(m), &err)) << err;
    return p;
  };
  const ControllerParams b = resolve(default_params(ControllerVariant::kCorrected, 4), big);
  const ControllerParams s = resolve(default_params(ControllerVariant::kCorrected, 4), small);
  // WHEN resolved
  // THEN Section V's derived values are the former fixed defaults (to the rule's rounding)
  EXPECT_DOUBLE_EQ(b.rho_hat_Ji0[0], 0.05);
  EXPECT_DOUBLE_EQ(b.a_max_i[0], 6.0);
  EXPECT_DOUBLE_EQ(b.a_br_i[0], 4.0);
  EXPECT_DOUBLE_EQ(b.a_max_L, 4.0);
  EXPECT_DOUBLE_EQ(b.a_br_L, 4.0);
  EXPECT_NEAR(b.k_sw_i[0], 0.5, 0.01);
  EXPECT_NEAR(b.rho_hat_JL0, 0.25, 0.01);
  EXPECT_NEAR(b.rho_Ji_max[0] / b.rho_Ji_min[0], 900.0, 1e-9);
  // AND the small team's scale with its physics: inertia prior by m^2, caps by its
  //     thrust margin (0.6 / 0.0375 - 9.81 = 6.19 m/s^2), swing damping by sqrt(l / g)
  EXPECT_NEAR(s.rho_hat_Ji0[0], 0.05 * 0.03 * 0.03, 1e-15);
  EXPECT_NEAR(s.a_max_i[0], 0.3 * (0.6 / 0.0375 - 9.81), 1e-9);
  EXPECT_NEAR(s.k_sw_i[0], std::sqrt(0.5 / 9.81), 1e-12);
  EXPECT_NEAR(s.rho_hat_JL0, 0.03 / 2.0 * b.rho_hat_JL0, 1e-12);
  // AND each derived key is listed; a given value is kept and not listed.
  auto listed = [](const ControllerParams& p, const std::string& k) {
    return std::find(p.derived.begin(), p.derived.end(), k) != p.derived.end();
  };
  EXPECT_TRUE(listed(b, "rho_hat_Ji0"));
  EXPECT_TRUE(listed(b, "k_sw_i"));
  ControllerParams given = default_params(ControllerVariant::kCorrected, 4);
  given.rho_hat_Ji0.assign(4, 0.2);
  given = resolve(given, big);
  EXPECT_DOUBLE_EQ(given.rho_hat_Ji0[2], 0.2);
  EXPECT_FALSE(listed(given, "rho_hat_Ji0"));
  EXPECT_DOUBLE_EQ(given.rho_Ji_max[0], 6.0);  // its interval follows the given prior
  // AND a rotor arm, when given, sets the vehicle prior m a^2 / 3.
  ControllerModel km = known_parameters(small);
  km.rotor_arm = Eigen::VectorXd::Constant(4, 0.046);
  ControllerParams arm = default_params(ControllerVariant::kCorrected, 4);
  std::string err;
  ASSERT_TRUE(resolve_controller_params(arm, km, &err)) << err;
  EXPECT_NEAR(arm.rho_hat_Ji0[0], 0.03 * 0.046 * 0.046 / 3.0, 1e-15);
}

}  // namespace
}  // namespace cotrans
