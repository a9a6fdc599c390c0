// The optimised ReferenceGenerator::sample() (docs/benchmarks.md) against the straightforward
// evaluation it was optimised from (sample_straightforward(), the code before the
// optimisation, kept unchanged): every signal, every derivative, at random times, random
// team geometries and random references, for each path the optimisation touches (constant
// and time-varying attitude, balanced and look-ahead rules, with and without the filter, the
// hover blend, the reference moment), equal to 1e-12 relative; and the same faults.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "cotrans/reference.h"
#include "io/scenario_yaml.h"

namespace cotrans {
namespace {

constexpr double kRelTol = 1e-12;

// max over derivative orders k of |fast_k - ref_k|_inf / |ref_k|_inf (each order against
// its own magnitude; an order that is exactly zero in the reference must be exactly zero,
// up to 1e-300, in the optimised result too).
template <class M>
double relative_error(const M& fast, const M& ref) {
  double worst = 0.0;
  for (Eigen::Index k = 0; k < ref.cols(); ++k) {
    const double scale = ref.col(k).cwiseAbs().maxCoeff();
    const double diff = (fast.col(k) - ref.col(k)).cwiseAbs().maxCoeff();
    if (!std::isfinite(diff)) return INFINITY;
    worst = std::max(worst, scale > 0.0 ? diff / scale : (diff > 1e-300 ? INFINITY : 0.0));
  }
  return worst;
}

// The largest relative error over every field of two samples.
double sample_error(const ReferenceSample& a, const ReferenceSample& b, std::string* where) {
  double worst = 0.0;
  auto check = [&](double e, const std::string& name) {
    if (e > worst) {
      worst = e;
      *where = name;
    }
  };
  check(relative_error(a.p_dL, b.p_dL), "p_dL");
  check(relative_error(a.Theta_dL, b.Theta_dL), "Theta_dL");
  check(relative_error(a.p_dL_formation, b.p_dL_formation), "p_dL_formation");
  check(relative_error(a.Theta_dL_formation, b.Theta_dL_formation), "Theta_dL_formation");
  check(relative_error(a.Omega_dHL, b.Omega_dHL), "Omega_dHL");
  check(relative_error(a.Omega_dHi, b.Omega_dHi), "Omega_dHi");
  check(relative_error(a.Omega_Hij, b.Omega_Hij), "Omega_Hij");
  check(relative_error(a.Omega_Wij, b.Omega_Wij), "Omega_Wij");
  for (size_t i = 0; i < b.p_di.size(); ++i) {
    check(relative_error(a.p_di[i], b.p_di[i]), fmt::format("p_di[{}]", i));
    check(relative_error(a.e_di[i], b.e_di[i]), fmt::format("e_di[{}]", i));
    check(relative_error(a.T_ref[i], b.T_ref[i]), fmt::format("T_ref[{}]", i));
    check(relative_error(a.psi_di[i], b.psi_di[i]), fmt::format("psi_di[{}]", i));
  }
  if (a.t != b.t) check(INFINITY, "t");
  return worst;
}

struct Case {
  std::string name;
  FormationRule rule = FormationRule::kBalanced;
  bool attitude_varies = false;
  bool moment = false;   // balanced: a nominal inertia, so M_ref != 0
  bool filter = false;   // balanced: the low-pass filter on p_dL
  bool slow_path = false;  // lookahead: a path slow enough for the hover blend
  bool constant_yaw = false;   // psi_di constants (their jets made once by create())
  bool equal_bounds = false;   // constraints.uav == constraints.payload (one exp)
  bool any_filter_order = false;  // filter order drawn from 1..kMaxFilterOrder, not 4
};

// A random team of N on a random payload, and a random reference of the kind of the case.
struct Random {
  explicit Random(unsigned seed) : rng(seed) {}
  double u(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
  std::mt19937 rng;
};

FormationGeometry random_geometry(Random& r, int N) {
  FormationGeometry g;
  for (int i = 0; i < N; ++i) {
    const double phi = 2.0 * M_PI * (i + r.u(-0.2, 0.2)) / N;
    const double rad = r.u(0.3, 0.7);
    g.r_i.emplace_back(rad * std::cos(phi), rad * std::sin(phi), r.u(-0.3, 0.0));
    g.l_i.push_back(r.u(1.5, 3.0));
  }
  g.m_L = r.u(1.0, 3.0);
  g.g = 9.81;
  return g;
}

ReferenceSpec random_spec(Random& r, const Case& c, int N) {
  ReferenceSpec s;
  const double v = c.slow_path ? 0.02 : 0.2;
  s.payload_position = {fmt::format("{}*t + {}*sin({}*t)", r.u(0.5, 1.0) * v, r.u(0.5, 2.0),
                                    r.u(0.05, 0.2)),
                        fmt::format("{}*cos({}*t) - {}", r.u(0.5, 2.0), r.u(0.05, 0.2),
                                    r.u(0.0, 1.0)),
                        fmt::format("-2 - {}*t + {}*sin({}*t)", r.u(0.0, 0.05), r.u(0.0, 0.02),
                                    r.u(1.0, 25.0))};
  if (c.slow_path) {
    s.payload_position[1] = fmt::format("{}*sin({}*t)", r.u(0.0, 0.02), r.u(0.05, 0.2));
    s.payload_position[2] = "-2";
  }
  if (c.attitude_varies) {
    s.payload_euler = {fmt::format("{}*sin({}*t)", r.u(0.0, 0.2), r.u(0.1, 0.5)),
                       fmt::format("{}*cos({}*t) - {}", r.u(0.0, 0.2), r.u(0.1, 0.5),
                                   r.u(0.0, 0.1)),
                       fmt::format("{}*t + {}", r.u(-0.1, 0.1), r.u(-1.0, 1.0))};
  } else {
    s.payload_euler = {fmt::format("{}", r.u(-0.2, 0.2)), fmt::format("{}", r.u(-0.2, 0.2)),
                       fmt::format("{}", r.u(-1.0, 1.0))};
  }
  s.uav_yaw.clear();
  for (int i = 0; i < N; ++i) s.uav_yaw.push_back(fmt::format("{}*sin({}*t)", r.u(0, 1), r.u(0, 1)));
  if (c.constant_yaw) {
    // one constant for all, or one per vehicle with one of them varying
    if (r.u(0.0, 1.0) < 0.5) {
      s.uav_yaw = {fmt::format("{}", r.u(-1.0, 1.0))};
    } else {
      for (int i = 0; i < N; ++i) s.uav_yaw[static_cast<size_t>(i)] = fmt::format("{}", r.u(-1.0, 1.0));
      s.uav_yaw[1] = fmt::format("{}*t", r.u(-0.1, 0.1));
    }
  }
  s.formation.rule = c.rule;
  s.formation.phi = r.u(0.2, 0.5);
  s.formation.lookahead = r.u(1.0, 3.0);
  s.formation.spread = r.u(0.2, 0.8);
  if (c.moment)
    s.formation.nominal_inertia = Eigen::Vector3d(r.u(0.05, 0.3), r.u(0.05, 0.3),
                                                  r.u(0.1, 0.4)).asDiagonal();
  if (c.filter) {
    s.formation.filter_bandwidth = r.u(1.0, 4.0);
    s.formation.filter_order = c.any_filter_order ? 1 + static_cast<int>(r.rng() % kMaxFilterOrder) : 4;
  }
  return s;
}

ConstraintSpec random_constraints(Random& r) {
  ConstraintSpec c;
  c.payload = {r.u(1.0, 8.0), r.u(0.1, 0.5), r.u(0.1, 0.5)};
  c.uav = {r.u(1.0, 8.0), r.u(0.1, 0.5), r.u(0.1, 0.5)};
  c.separation_upper = {r.u(1.0, 2.0), r.u(0.1, 0.3), r.u(0.05, 0.2)};
  c.separation_lower = {r.u(1.0, 2.0), r.u(0.1, 0.3), r.u(0.05, 0.2)};
  return c;
}

class ReferenceFast : public ::testing::TestWithParam<Case> {};

TEST_P(ReferenceFast, OptimisedSampleEqualsTheStraightforwardOne) {
  const Case& c = GetParam();
  int compared = 0;
  double worst = 0.0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    // GIVEN a random team (N = 3..9), a random reference of the case's kind and bounds
    Random r(seed * 7919u + static_cast<unsigned>(c.name.size()));
    const int N = 3 + static_cast<int>(seed % 7);
    std::string err;
    ConstraintSpec bounds = random_constraints(r);
    if (c.equal_bounds) bounds.uav = bounds.payload;
    const auto gen = ReferenceGenerator::create(random_spec(r, c, N), random_geometry(r, N),
                                                bounds, &err);
    ASSERT_TRUE(gen) << err;
    ReferenceSample fast = gen->make_sample(), ref = gen->make_sample();
    std::vector<double> xf0;  // with the filter: its steady state at a random time
    if (const ReferenceFilter* f = gen->filter()) {
      xf0.assign(static_cast<size_t>(f->state_size()), 0.0);
      ASSERT_NE(f->initial_state(r.u(0.0, 40.0), xf0.data()), ReferenceFilter::Start::kFailed);
    }
    for (int k = 0; k < 10; ++k) {
      // WHEN both evaluations run at a random time (and, with the filter, at a random state
      // near a steady response of the filter)
      const double t = r.u(0.0, 40.0);
      std::vector<double> xf = xf0;
      for (double& x : xf) x *= 1.0 + r.u(-1e-2, 1e-2);
      const double* xs = xf.empty() ? nullptr : xf.data();
      ReferenceFault f1, f2;
      const bool ok_fast = gen->sample(t, fast, &f1, xs);
      const bool ok_ref = gen->sample_straightforward(t, ref, &f2, xs);
      // THEN they agree on success, and on every signal to 1e-12 relative
      ASSERT_EQ(ok_fast, ok_ref) << c.name << " seed " << seed << " t " << t;
      if (!ok_ref) {
        EXPECT_EQ(f1.signal, f2.signal);
        EXPECT_EQ(f1.index, f2.index);
        continue;
      }
      std::string where;
      const double e = sample_error(fast, ref, &where);
      EXPECT_LE(e, kRelTol) << c.name << " seed " << seed << " t = " << t << ": " << where;
      worst = std::max(worst, e);
      ++compared;
    }
  }
  EXPECT_GE(compared, 100) << "too few successful samples to compare";
  RecordProperty("worst_relative_difference", fmt::format("{:.3g}", worst));
  std::printf("  %s: %d samples, worst relative difference %.3g\n", c.name.c_str(), compared,
              worst);
}

INSTANTIATE_TEST_SUITE_P(
    Paths, ReferenceFast,
    ::testing::Values(Case{"balanced_constant_attitude", FormationRule::kBalanced},
                      Case{"balanced_varying_attitude", FormationRule::kBalanced, true},
                      Case{"balanced_varying_attitude_moment", FormationRule::kBalanced, true, true},
                      Case{"balanced_filter", FormationRule::kBalanced, false, false, true},
                      Case{"balanced_filter_varying", FormationRule::kBalanced, true, true, true},
                      Case{"lookahead_constant_attitude", FormationRule::kLookahead},
                      Case{"lookahead_varying_attitude", FormationRule::kLookahead, true},
                      Case{"lookahead_hover_blend", FormationRule::kLookahead, false, false,
                           false, true},
                      Case{"balanced_filter_constant_yaw_equal_bounds", FormationRule::kBalanced,
                           false, false, true, false, true, true},
                      Case{"balanced_filter_any_order", FormationRule::kBalanced, false, false,
                           true, false, false, false, true},
                      Case{"balanced_filter_varying_any_order", FormationRule::kBalanced, true,
                           true, true, false, true, true, true},
                      Case{"lookahead_constant_yaw_equal_bounds", FormationRule::kLookahead,
                           false, false, false, false, true, true}),
    [](const ::testing::TestParamInfo<Case>& i) { return i.param.name; });

// The built-in scenario of `cotrans run` (scenarios/paper.yaml), loaded as the app loads it.
Scenario paper_scenario() {
  Scenario sc;
  std::ifstream in(std::string(COTRANS_SOURCE_DIR) + "/scenarios/paper.yaml");
  std::stringstream text;
  text << in.rdbuf();
  const auto err = io::load_scenario_string(text.str(), "paper.yaml", sc);
  EXPECT_FALSE(err) << err->to_string();
  return sc;
}

TEST(ReferenceFastCheck, PaperScenarioAlongItsFlight) {
  // GIVEN the paper scenario's generator (balanced, constant attitude and yaw, equal bounds,
  // the 4th-order filter at 2 rad/s) and its filter started at three times of the flight
  const Scenario sc = paper_scenario();
  std::string err;
  const auto gen = ReferenceGenerator::create(sc.reference, formation_geometry(sc.model),
                                              sc.constraints, &err);
  ASSERT_TRUE(gen) << err;
  const ReferenceFilter* f = gen->filter();
  ASSERT_NE(f, nullptr);
  const int ns = f->state_size();
  ReferenceSample fast = gen->make_sample(), ref = gen->make_sample();
  double worst = 0.0, worst_filter = 0.0;
  int compared = 0;
  for (const double t0 : {0.0, 13.7, 38.0}) {
    std::vector<double> x(static_cast<size_t>(ns)), tmp(x), k1(x), k2(x), k3(x), k4(x), kk(x);
    ASSERT_EQ(f->initial_state(t0, x.data()), ReferenceFilter::Start::kSteadyState);
    const double h = 1e-3;
    for (int step = 0; step < 1000; ++step) {
      const double t = t0 + step * h;
      // WHEN the simulation's RK4 step of the filter is taken by derivative() and by
      // input() + derivative_from_input(), and the reference is sampled both ways
      double u[3];
      const auto stage = [&](double ts, const std::vector<double>& xs, std::vector<double>& k) {
        ASSERT_TRUE(f->derivative(ts, xs.data(), k.data()));
        ASSERT_TRUE(f->input(ts, u));
        f->derivative_from_input(u, xs.data(), kk.data());
        for (int j = 0; j < ns; ++j) {
          const size_t uj = static_cast<size_t>(j);
          worst_filter = std::max(worst_filter, std::fabs(kk[uj] - k[uj]) /
                                                    std::max(std::fabs(k[uj]), 1e-300));
        }
      };
      stage(t, x, k1);
      for (int j = 0; j < ns; ++j) tmp[j] = x[j] + 0.5 * h * k1[j];
      stage(t + 0.5 * h, tmp, k2);
      for (int j = 0; j < ns; ++j) tmp[j] = x[j] + 0.5 * h * k2[j];
      stage(t + 0.5 * h, tmp, k3);
      for (int j = 0; j < ns; ++j) tmp[j] = x[j] + h * k3[j];
      stage(t + h, tmp, k4);
      if (step % 50 == 0) {
        ReferenceFault f1, f2;
        ASSERT_TRUE(gen->sample(t, fast, &f1, x.data())) << gen->describe(f1);
        ASSERT_TRUE(gen->sample_straightforward(t, ref, &f2, x.data())) << gen->describe(f2);
        std::string where;
        const double e = sample_error(fast, ref, &where);
        // THEN every signal agrees to 1e-12 relative, and the filter steps bit for bit
        EXPECT_LE(e, kRelTol) << "t = " << t << ": " << where;
        worst = std::max(worst, e);
        ++compared;
      }
      for (int j = 0; j < ns; ++j) x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
  }
  EXPECT_EQ(worst_filter, 0.0);
  EXPECT_EQ(compared, 60);
  std::printf("  paper: %d samples, worst relative difference %.3g; filter derivative "
              "split: worst %.3g\n", compared, worst, worst_filter);
}

TEST(ReferenceFastCheck, FilterOutputFromInputIsTheOutput) {
  // GIVEN a filter of each order 1..8 on a random path, at a random steady state
  for (int m = 1; m <= kMaxFilterOrder; ++m) {
    Random r(100 + static_cast<unsigned>(m));
    Case c{"balanced_filter", FormationRule::kBalanced, false, false, true};
    ReferenceSpec spec = random_spec(r, c, 4);
    spec.formation.filter_order = m;
    std::string err;
    const auto gen = ReferenceGenerator::create(spec, random_geometry(r, 4), ConstraintSpec{}, &err);
    ASSERT_TRUE(gen) << err;
    const ReferenceFilter* f = gen->filter();
    ASSERT_NE(f, nullptr);
    std::vector<double> x(static_cast<size_t>(f->state_size()));
    const double t = r.u(0.0, 40.0);
    ASSERT_NE(f->initial_state(t, x.data()), ReferenceFilter::Start::kFailed);
    // WHEN the output is made from the state alone and from p_dL's series to order 6
    double series[3][kFormationOrder + 1];
    std::vector<Expression> p;
    for (int a = 0; a < 3; ++a) {
      p.push_back(*Expression::parse(spec.payload_position[static_cast<size_t>(a)], &err));
      ASSERT_TRUE(p.back().eval_taylor(t, kFormationOrder, series[a]).ok());
    }
    const double* const u[3] = {series[0], series[1], series[2]};
    FormationJet3 y1, y2;
    ASSERT_TRUE(f->output(t, x.data(), y1));
    f->output_from_input(u, x.data(), y2);
    // THEN the two are the same numbers; and the input is p_dL's value
    EXPECT_EQ(relative_error(y2, y1), 0.0) << "m = " << m;
    double v[3];
    ASSERT_TRUE(f->input(t, v));
    for (int a = 0; a < 3; ++a) EXPECT_EQ(v[a], series[a][0]);
  }
}

TEST(ReferenceFastCheck, TheComparisonDetectsADifference) {
  // GIVEN one generator sampled at t and at t + 1e-9 (a change far below any tolerance a
  // physical check would use)
  Random r(3);
  const Case c{"balanced_varying_attitude", FormationRule::kBalanced, true};
  std::string err;
  const auto gen =
      ReferenceGenerator::create(random_spec(r, c, 4), random_geometry(r, 4), random_constraints(r), &err);
  ASSERT_TRUE(gen) << err;
  ReferenceSample a = gen->make_sample(), b = gen->make_sample();
  ASSERT_TRUE(gen->sample(10.0, a));
  ASSERT_TRUE(gen->sample_straightforward(10.0 + 1e-9, b));
  b.t = a.t;
  // WHEN they are compared as above, THEN the difference shows above 1e-12
  std::string where;
  EXPECT_GT(sample_error(a, b, &where), kRelTol);
}

TEST(ReferenceFastCheck, SameFaultForAnImpossibleWrench) {
  // GIVEN a balanced formation whose path accelerates downwards faster than g (z down)
  ReferenceSpec s;
  s.payload_position = {"0", "0", "8*t^2"};
  Random r(5);
  std::string err;
  const auto gen = ReferenceGenerator::create(s, random_geometry(r, 4), ConstraintSpec{}, &err);
  ASSERT_TRUE(gen) << err;
  ReferenceSample a = gen->make_sample(), b = gen->make_sample();
  ReferenceFault fa, fb;
  // WHEN both evaluations sample it, THEN both fail on the same cable with the same numbers
  EXPECT_FALSE(gen->sample(1.0, a, &fa));
  EXPECT_FALSE(gen->sample_straightforward(1.0, b, &fb));
  EXPECT_EQ(fa.signal, ReferenceFault::Signal::kFormationCable);
  EXPECT_EQ(fa.signal, fb.signal);
  EXPECT_EQ(fa.index, fb.index);
  EXPECT_NEAR(fa.cable_tension, fb.cable_tension, 1e-12 * (1.0 + fb.cable_tension));
}

}  // namespace
}  // namespace cotrans
