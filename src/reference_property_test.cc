// Properties of ReferenceGenerator::sample() on every path its optimisations touch (constant
// and time-varying attitude, balanced and look-ahead rules, with and without the filter of
// any order, the hover blend, the reference moment, constant yaws, equal bounds), at random
// times, random team geometries and random references: every derivative of every signal is
// the derivative of the one below it (4th-order central differences, the filter state
// integrated alongside), p_di is Section V's p_dL + R(Theta_dL) r_i - l_i e_di, e_di is a
// unit vector below its UAV, the balanced cables carry the reference force, and Omega is
// its closed form. (These replace the comparison with a frozen straightforward copy of
// sample(): they check the equations themselves.)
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
#include "cotrans/rotation.h"
#include "io/scenario_yaml.h"

namespace cotrans {
namespace {

// The worst relative mismatch of a derivative chain: for jets j(t + s h), s = -2..2, of one
// signal, max over columns k and rows of |j_k+1(t) - D j_k(t)| / max(1, max_rows |j_k+1(t)|),
// D the 4th-order central difference.
template <class M>
double chain_error(const M& m2, const M& m1, const M& j0, const M& p1, const M& p2, double h) {
  double worst = 0.0;
  for (Eigen::Index k = 0; k + 1 < j0.cols(); ++k) {
    const double scale = std::max(1.0, j0.col(k + 1).cwiseAbs().maxCoeff());
    for (Eigen::Index r = 0; r < j0.rows(); ++r) {
      const double fd = (-p2(r, k) + 8 * p1(r, k) - 8 * m1(r, k) + m2(r, k)) / (12 * h);
      const double e = std::fabs(j0(r, k + 1) - fd) / scale;
      worst = std::max(worst, std::isfinite(e) ? e : INFINITY);
    }
  }
  return worst;
}

// The worst chain error over every signal of five samples at t - 2h .. t + 2h.
double sample_chain_error(const std::vector<ReferenceSample>& s, double h, std::string* where) {
  double worst = 0.0;
  auto check = [&](double e, const std::string& name) {
    if (e > worst) {
      worst = e;
      *where = name;
    }
  };
#define COTRANS_CHAIN(field) chain_error(s[0].field, s[1].field, s[2].field, s[3].field, s[4].field, h)
  check(COTRANS_CHAIN(p_dL), "p_dL");
  check(COTRANS_CHAIN(Theta_dL), "Theta_dL");
  check(COTRANS_CHAIN(p_dL_formation), "p_dL_formation");
  check(COTRANS_CHAIN(Theta_dL_formation), "Theta_dL_formation");
  check(COTRANS_CHAIN(Omega_dHL), "Omega_dHL");
  check(COTRANS_CHAIN(Omega_dHi), "Omega_dHi");
  check(COTRANS_CHAIN(Omega_Hij), "Omega_Hij");
  check(COTRANS_CHAIN(Omega_Wij), "Omega_Wij");
  for (size_t i = 0; i < s[2].p_di.size(); ++i) {
    check(COTRANS_CHAIN(p_di[i]), fmt::format("p_di[{}]", i));
    check(COTRANS_CHAIN(e_di[i]), fmt::format("e_di[{}]", i));
    check(COTRANS_CHAIN(T_ref[i]), fmt::format("T_ref[{}]", i));
    check(COTRANS_CHAIN(psi_di[i]), fmt::format("psi_di[{}]", i));
  }
#undef COTRANS_CHAIN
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

// The worst violation of the sample's algebraic equations at its own time (values):
// Section V's p_di, unit e_di below the UAV, the balanced cables' net force (eq. (35): the
// first three rows of P t are sum_i t_i) and Omega's closed form. Inside the start blend
// p_di and the cable forces carry the blend's offsets, so those two are checked after it.
double equation_error(const ReferenceGenerator& g, const ReferenceSample& s, std::string* where) {
  double worst = 0.0;
  auto check = [&](double e, const std::string& name) {
    if (!(e <= worst)) {
      worst = std::isfinite(e) ? e : INFINITY;
      *where = name;
    }
  };
  const FormationGeometry& geo = g.geometry();
  const bool blending = s.t < g.start_blend_time();
  const Mat3 R = rotation_zyx(s.Theta_dL.col(0));
  Vec3 force = Vec3::Zero();
  for (int i = 0; i < g.num_uavs(); ++i) {
    const size_t ui = static_cast<size_t>(i);
    const Vec3 e = s.e_di[ui].col(0);
    const Vec3 p = Vec3(s.p_dL.col(0)) + R * geo.r_i[ui] - geo.l_i[ui] * e;
    if (!blending)
      check((Vec3(s.p_di[ui].col(0)) - p).norm() / (1.0 + p.norm()), fmt::format("p_di[{}]", i));
    check(std::fabs(e.norm() - 1.0), fmt::format("|e_di[{}]|", i));
    check(e.z() > 0.0 ? 0.0 : 1.0, fmt::format("e_di[{}] below", i));
    force += s.T_ref[ui](0, 0) * e;
  }
  if (g.spec().formation.rule == FormationRule::kBalanced && !blending) {
    const Vec3 F = geo.m_L * (geo.g * Vec3::UnitZ() - Vec3(s.p_dL_formation.col(2)));
    check((force - F).norm() / F.norm(), "sum T_di e_di = m_L (g e_z - p''_dLf)");
  }
  const BoundSpec& b = g.constraints().separation_lower;
  const double omega = (b.start - b.end) * std::exp(-b.rate * s.t) + b.end;
  check(std::fabs(s.Omega_Wij(0, 0) - omega) / omega, "Omega_Wij");
  return worst;
}

// Samples of g at t - 2h .. t + 2h; with the filter, its state started at a steady state at
// t - 2h and integrated by RK4 (step h) through the five times. false when one fails.
bool samples_around(const ReferenceGenerator& g, double t, double h,
                    std::vector<ReferenceSample>& s) {
  s.assign(5, g.make_sample());
  const ReferenceFilter* f = g.filter();
  std::vector<double> x(f ? static_cast<size_t>(f->state_size()) : 0);
  if (f && f->initial_state(t - 2 * h, x.data()) == ReferenceFilter::Start::kFailed) return false;
  for (int j = 0; j < 5; ++j) {
    const double tj = t + (j - 2) * h;
    if (!g.sample(tj, s[static_cast<size_t>(j)], nullptr, f ? x.data() : nullptr)) return false;
    if (!f) continue;
    const size_t n = x.size();
    std::vector<double> k1(n), k2(n), k3(n), k4(n), tmp(n);
    if (!f->derivative(tj, x.data(), k1.data())) return false;
    for (size_t i = 0; i < n; ++i) tmp[i] = x[i] + 0.5 * h * k1[i];
    if (!f->derivative(tj + 0.5 * h, tmp.data(), k2.data())) return false;
    for (size_t i = 0; i < n; ++i) tmp[i] = x[i] + 0.5 * h * k2[i];
    if (!f->derivative(tj + 0.5 * h, tmp.data(), k3.data())) return false;
    for (size_t i = 0; i < n; ++i) tmp[i] = x[i] + h * k3[i];
    if (!f->derivative(tj + h, tmp.data(), k4.data())) return false;
    for (size_t i = 0; i < n; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  }
  return true;
}

constexpr double kChainStep = 2.5e-4;
constexpr double kChainTol = 2e-6;  // 4th-order differences at kChainStep
constexpr double kEquationTol = 1e-12;

class ReferenceProperties : public ::testing::TestWithParam<Case> {};

TEST_P(ReferenceProperties, DerivativesAreExactAndTheEquationsHold) {
  const Case& c = GetParam();
  int checked = 0;
  double worst_chain = 0.0, worst_eq = 0.0;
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
    for (int k = 0; k < 4; ++k) {
      // WHEN it is sampled at a random time and at four nearby times
      const double t = r.u(1.0, 40.0), h = kChainStep;
      std::vector<ReferenceSample> s;
      if (!samples_around(*gen, t, h, s)) continue;  // a wrench the cables cannot give
      // THEN every derivative is the derivative of the one below it, and the sample's
      //      equations hold
      std::string where;
      const double e_chain = sample_chain_error(s, h, &where);
      EXPECT_LE(e_chain, kChainTol) << c.name << " seed " << seed << " t = " << t << ": " << where;
      const double e_eq = equation_error(*gen, s[2], &where);
      EXPECT_LE(e_eq, kEquationTol) << c.name << " seed " << seed << " t = " << t << ": " << where;
      worst_chain = std::max(worst_chain, e_chain);
      worst_eq = std::max(worst_eq, e_eq);
      ++checked;
    }
  }
  EXPECT_GE(checked, 30) << "too few successful samples to check";
  std::printf("  %s: %d samples, worst chain error %.3g, worst equation error %.3g\n",
              c.name.c_str(), checked, worst_chain, worst_eq);
}

INSTANTIATE_TEST_SUITE_P(
    Paths, ReferenceProperties,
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

TEST(ReferencePropertiesCheck, PaperScenarioAlongItsFlight) {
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
  double worst = 0.0, worst_eq = 0.0, worst_filter = 0.0;
  int checked = 0;
  for (const double t0 : {0.0, 13.7, 38.0}) {
    std::vector<double> x(static_cast<size_t>(ns)), tmp(x), k1(x), k2(x), k3(x), k4(x), kk(x);
    ASSERT_EQ(f->initial_state(t0, x.data()), ReferenceFilter::Start::kSteadyState);
    const double h = 1e-3;
    std::vector<ReferenceSample> traj;
    for (int step = 0; step < 1000; ++step) {
      const double t = t0 + step * h;
      // WHEN the simulation's RK4 step of the filter is taken by derivative() and by
      // input() + derivative_from_input(), and the reference is sampled along it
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
      ReferenceSample s = gen->make_sample();
      ReferenceFault fault;
      ASSERT_TRUE(gen->sample(t, s, &fault, x.data())) << gen->describe(fault);
      traj.push_back(std::move(s));
      for (int j = 0; j < ns; ++j) x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
    // THEN along the flight every signal's derivatives are the derivatives of the ones below
    //      (the samples are continuous), its equations hold, and the filter steps bit for bit
    for (size_t idx = 2; idx + 2 < traj.size(); idx += 50) {
      const std::vector<ReferenceSample> s(traj.begin() + static_cast<long>(idx) - 2,
                                           traj.begin() + static_cast<long>(idx) + 3);
      std::string where;
      const double e = sample_chain_error(s, h, &where);
      EXPECT_LE(e, kChainTol) << "t = " << s[2].t << ": " << where;
      const double e_eq = equation_error(*gen, s[2], &where);
      EXPECT_LE(e_eq, kEquationTol) << "t = " << s[2].t << ": " << where;
      worst = std::max(worst, e);
      worst_eq = std::max(worst_eq, e_eq);
      ++checked;
    }
  }
  EXPECT_EQ(worst_filter, 0.0);
  EXPECT_EQ(checked, 60);
  std::printf("  paper: %d samples, worst chain error %.3g, equation error %.3g; filter "
              "derivative split: worst %.3g\n", checked, worst, worst_eq, worst_filter);
}

TEST(ReferencePropertiesCheck, FilterOutputFromInputIsTheOutput) {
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
    EXPECT_EQ(y2, y1) << "m = " << m;
    double v[3];
    ASSERT_TRUE(f->input(t, v));
    for (int a = 0; a < 3; ++a) EXPECT_EQ(v[a], series[a][0]);
  }
}

TEST(ReferencePropertiesCheck, TheChecksDetectAWrongDerivativeOrEquation) {
  // GIVEN five good samples of a balanced formation with a moving attitude
  Random r(3);
  const Case c{"balanced_varying_attitude", FormationRule::kBalanced, true};
  std::string err;
  const auto gen =
      ReferenceGenerator::create(random_spec(r, c, 4), random_geometry(r, 4), random_constraints(r), &err);
  ASSERT_TRUE(gen) << err;
  std::vector<ReferenceSample> s;
  ASSERT_TRUE(samples_around(*gen, 10.0, kChainStep, s));
  std::string where;
  ASSERT_LE(sample_chain_error(s, kChainStep, &where), kChainTol) << where;
  ASSERT_LE(equation_error(*gen, s[2], &where), kEquationTol) << where;
  // WHEN one derivative of e_di is off by 1e-5 of its size, or p_di by 1 um
  std::vector<ReferenceSample> bad = s;
  bad[2].e_di[1](0, 3) += 1e-5 * std::max(1.0, s[2].e_di[1].col(3).cwiseAbs().maxCoeff());
  ReferenceSample off = s[2];
  off.p_di[2](1, 0) += 1e-6;
  // THEN the checks report it
  EXPECT_GT(sample_chain_error(bad, kChainStep, &where), kChainTol);
  EXPECT_EQ(where, "e_di[1]");
  EXPECT_GT(equation_error(*gen, off, &where), kEquationTol);
}

TEST(ReferencePropertiesCheck, ImpossibleWrenchIsACableFault) {
  // GIVEN a balanced formation whose path accelerates downwards faster than g (z down)
  ReferenceSpec s;
  s.payload_position = {"0", "0", "8*t^2"};
  Random r(5);
  std::string err;
  const auto gen = ReferenceGenerator::create(s, random_geometry(r, 4), ConstraintSpec{}, &err);
  ASSERT_TRUE(gen) << err;
  ReferenceSample a = gen->make_sample();
  ReferenceFault fa;
  // WHEN it is sampled, THEN it fails on a cable, with the cable's tension and direction
  EXPECT_FALSE(gen->sample(1.0, a, &fa));
  EXPECT_EQ(fa.signal, ReferenceFault::Signal::kFormationCable);
  EXPECT_GE(fa.index, 0);
  EXPECT_LT(fa.index, 4);
  EXPECT_EQ(fa.t, 1.0);
  EXPECT_LE(fa.cable_e_z, 0.0);
}

}  // namespace
}  // namespace cotrans
