#include "cotrans/reference.h"

#include <cmath>
#include <functional>
#include <random>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cotrans/control/allocation.h"
#include "testing/alloc_guard.h"  // defines the counting allocator: this file only
#include "testing/section_v.h"

namespace cotrans {
namespace {

using ::testing::HasSubstr;

using testing::section_v_geometry;

ReferenceSpec section_v_spec() {
  ReferenceSpec s;
  s.payload_position = {"0.2*t - 0.35", "3.5*sin(0.15*t)", "-0.2*t + 0.01*sin(25*t) - 1.5"};
  s.payload_euler = {"0", "0", "0"};
  s.uav_yaw = {"0"};
  s.formation.rule = FormationRule::kLookahead;
  s.formation.phi = 0.35;
  s.formation.lookahead = 2.0;
  return s;
}

// Section V's path with a moving attitude reference, so that R(Theta_dL(t)) matters.
ReferenceSpec attitude_spec() {
  ReferenceSpec s = section_v_spec();
  s.payload_euler = {"0.2*sin(0.7*t)", "-0.15*cos(0.4*t) + 0.1", "0.3*t - 0.2"};
  s.uav_yaw = {"0.1*t", "-0.2", "sin(t)", "0"};
  return s;
}

ReferenceGenerator make(const ReferenceSpec& spec,
                        const FormationGeometry& geometry = section_v_geometry()) {
  std::string error;
  auto g = ReferenceGenerator::create(spec, geometry, ConstraintSpec{}, &error);
  EXPECT_TRUE(g.has_value()) << error;
  return std::move(*g);
}

std::string create_error(const ReferenceSpec& spec,
                         const ConstraintSpec& constraints = ConstraintSpec{},
                         const FormationGeometry& geometry = section_v_geometry()) {
  std::string error;
  EXPECT_FALSE(ReferenceGenerator::create(spec, geometry, constraints, &error).has_value());
  return error;
}

ReferenceSample sample_ok(const ReferenceGenerator& g, double t) {
  ReferenceSample s = g.make_sample();
  ReferenceFault fault;
  EXPECT_TRUE(g.sample(t, s, &fault)) << g.describe(fault);
  return s;
}

// Checks that 2000 calls of sample() on a sample made once all succeed and make no heap
// allocation (after checking that the counter can see one).
void expect_sampling_does_not_allocate(const ReferenceGenerator& g) {
  ASSERT_TRUE(testing::allocation_counter_works());
  ReferenceSample s = g.make_sample();
  ReferenceFault fault;
  bool ok = true;
  const long n = testing::count_allocations([&] {
    for (int k = 0; k < 2000; ++k) ok = g.sample(0.01 * k, s, &fault) && ok;
  });
  EXPECT_TRUE(ok);
  EXPECT_EQ(n, 0);
}

// For a signal t -> jet (rows x (K+1), column k = k-th derivative): checks each column k+1
// against the 4th-order central difference of column k at nearby times. Since column 0 is
// checked against independent formulas elsewhere, this checks every derivative.
template <class Jet>
void expect_derivative_chain(const std::function<Jet(double)>& f, double t, double h,
                             double tol, const std::string& what) {
  const Jet j0 = f(t), p1 = f(t + h), m1 = f(t - h), p2 = f(t + 2 * h), m2 = f(t - 2 * h);
  for (int k = 0; k + 1 < j0.cols(); ++k) {
    for (int r = 0; r < j0.rows(); ++r) {
      const double fd = (-p2(r, k) + 8 * p1(r, k) - 8 * m1(r, k) + m2(r, k)) / (12 * h);
      EXPECT_NEAR(j0(r, k + 1), fd, tol * std::max(1.0, std::fabs(j0(r, k + 1))))
          << what << " row " << r << " derivative " << k + 1 << " at t = " << t;
    }
  }
}

TEST(BoundJet, ClosedFormAndLimits) {
  // GIVEN Section V's Omega_dHL WHEN its jet is taken THEN Omega(0) = start, Omega -> end,
  // and derivative k = (start - end) (-rate)^k exp(-rate t).
  const BoundSpec b{7.8, 0.2, 0.4};
  EXPECT_DOUBLE_EQ(bound_jet(b, 0.0)(0, 0), 7.8);
  EXPECT_NEAR(bound_jet(b, 200.0)(0, 0), 0.2, 1e-12);
  const double t = 3.7;
  const RefJet1 j = bound_jet(b, t);
  for (int k = 0; k <= kRefOrder; ++k) {
    const double ref = 7.6 * std::pow(-0.4, k) * std::exp(-0.4 * t) + (k == 0 ? 0.2 : 0.0);
    EXPECT_NEAR(j(0, k), ref, 1e-14) << k;
  }
  expect_derivative_chain<RefJet1>([&](double s) { return bound_jet(b, s); }, t, 1e-3, 1e-9,
                                   "Omega");
}

TEST(ReferenceGenerator, SectionVLookaheadIsTheLiteralFormulaAndUnit) {
  // GIVEN Section V's references WHEN sampled over the 40 s THEN e_di is a unit vector and
  // equals Section V's formulas literally (e_di3 = sqrt(1 - phi^2 + phi^2 dz^2/||d||^2)),
  // and all four vehicles share it.
  const ReferenceGenerator g = make(section_v_spec());
  const Expression x = *Expression::parse("0.2*t - 0.35", nullptr);
  const Expression y = *Expression::parse("3.5*sin(0.15*t)", nullptr);
  const Expression z = *Expression::parse("-0.2*t + 0.01*sin(25*t) - 1.5", nullptr);
  auto p = [&](double t) {
    Vec3 v;
    x.eval(t, 0, &v[0]);
    y.eval(t, 0, &v[1]);
    z.eval(t, 0, &v[2]);
    return v;
  };
  for (double t = 0.0; t <= 40.0; t += 0.37) {
    const ReferenceSample s = sample_ok(g, t);
    const Vec3 d = p(t) - p(t + 2.0);
    const double phi = 0.35;
    const Vec3 e_paper(phi * d.x() / d.norm(), phi * d.y() / d.norm(),
                       std::sqrt(1 - phi * phi + phi * phi * d.z() * d.z() / d.squaredNorm()));
    for (int i = 0; i < 4; ++i) {
      const Vec3 e = s.e_di[static_cast<size_t>(i)].col(0);
      EXPECT_NEAR(e.norm(), 1.0, 1e-14);
      EXPECT_LT((e - e_paper).norm(), 1e-14) << "t = " << t;
    }
    EXPECT_LT((s.p_dL.col(0) - p(t)).norm(), 1e-14);
    EXPECT_NEAR(s.psi_di[3](0, 0), 0.0, 0.0);
  }
  // Section V's cables lean at most asin(phi) = 20.5 deg from vertical (the vertical part of
  // the look-ahead displacement takes some of it): 19.2 deg at t = 0.
  const Vec3 e0 = sample_ok(g, 0.0).e_di[0].col(0);
  EXPECT_NEAR(std::acos(e0.z()) * 180 / M_PI, 19.2, 0.05);
}

TEST(ReferenceGenerator, DesiredPositionsAreEq3Formation) {
  // GIVEN a moving attitude reference WHEN sampled at random t
  // THEN p_di = p_dL + R(Theta_dL) r_i - l_i e_di with R from rotation_zyx (eq. (3)), and
  // the attitude and yaw references are the expressions' values.
  const ReferenceGenerator g = make(attitude_spec());
  const FormationGeometry geo = section_v_geometry();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 40.0);
  for (int trial = 0; trial < 50; ++trial) {
    const double t = u(rng);
    const ReferenceSample s = sample_ok(g, t);
    const Vec3 Theta(0.2 * std::sin(0.7 * t), -0.15 * std::cos(0.4 * t) + 0.1, 0.3 * t - 0.2);
    EXPECT_LT((s.Theta_dL.col(0) - Theta).norm(), 1e-14);
    const Mat3 R = rotation_zyx(Theta);
    for (int i = 0; i < 4; ++i) {
      const size_t ui = static_cast<size_t>(i);
      const Vec3 expected = s.p_dL.col(0) + R * geo.r_i[ui] - geo.l_i[ui] * s.e_di[ui].col(0);
      EXPECT_LT((s.p_di[ui].col(0) - expected).norm(), 1e-13) << "t = " << t;
      // Cable length and direction: ||a_i - p_di|| = l_i along e_di.
      const Vec3 a_i = s.p_dL.col(0) + R * geo.r_i[ui];
      EXPECT_NEAR((a_i - s.p_di[ui].col(0)).norm(), 2.5, 1e-13);
    }
    EXPECT_NEAR(s.psi_di[0](0, 0), 0.1 * t, 1e-14);
    EXPECT_NEAR(s.psi_di[1](0, 0), -0.2, 0.0);
    EXPECT_NEAR(s.psi_di[2](0, 1), std::cos(t), 1e-14);
    EXPECT_LT((s.Theta_dL_formation.leftCols(kRefOrder + 1) - s.Theta_dL).norm(), 1e-15);
    EXPECT_LT((s.p_dL_formation.leftCols(kRefOrder + 1) - s.p_dL).norm(), 1e-15);
  }
}

TEST(ReferenceGenerator, DerivativesMatchFiniteDifferencesAtRandomTimes) {
  // GIVEN a moving attitude reference and Section V's path (with its 25 rad/s term)
  // WHEN sampled at random t and at nearby times
  // THEN every derivative of p_di, e_di, p_dL, Theta_dL, psi_di (to kRefOrder) and of the
  //      formation signals (to kFormationOrder) matches a 4th-order central difference of
  //      the derivative below it.
  const ReferenceGenerator g = make(attitude_spec());
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0.5, 39.0);
  for (int trial = 0; trial < 8; ++trial) {
    const double t = u(rng);
    const double h = 1e-3;
    for (int i = 0; i < 4; ++i) {
      const size_t ui = static_cast<size_t>(i);
      expect_derivative_chain<RefJet3>([&](double s) { return sample_ok(g, s).p_di[ui]; }, t,
                                       h, 2e-6, "p_di");
      expect_derivative_chain<RefJet3>([&](double s) { return sample_ok(g, s).e_di[ui]; }, t,
                                       h, 2e-6, "e_di");
      expect_derivative_chain<RefJet1>([&](double s) { return sample_ok(g, s).psi_di[ui]; }, t,
                                       h, 2e-6, "psi_di");
    }
    expect_derivative_chain<RefJet3>([&](double s) { return sample_ok(g, s).Theta_dL; }, t, h,
                                     2e-6, "Theta_dL");
    expect_derivative_chain<FormationJet3>(
        [&](double s) { return sample_ok(g, s).p_dL_formation; }, t, h, 2e-6, "p_dL_formation");
    expect_derivative_chain<FormationJet3>(
        [&](double s) { return sample_ok(g, s).Theta_dL_formation; }, t, h, 2e-6,
        "Theta_dL_formation");
  }
}

TEST(ReferenceGenerator, VelocityOfDesiredPositionMatchesSixthOrderDifferenceOfValues) {
  // GIVEN the attitude reference WHEN p_di(t) values alone are differenced (6th order)
  // THEN the difference equals the exact first derivative (an independent check of column 1).
  const ReferenceGenerator g = make(attitude_spec());
  const double t = 12.345, h = 1e-3;
  auto p = [&](double s) { return Vec3(sample_ok(g, s).p_di[2].col(0)); };
  const Vec3 fd = (p(t + 3 * h) - 9 * p(t + 2 * h) + 45 * p(t + h) - 45 * p(t - h) +
                   9 * p(t - 2 * h) - p(t - 3 * h)) / (60 * h);
  EXPECT_LT((sample_ok(g, t).p_di[2].col(1) - fd).norm(), 1e-9);
}

ReferenceSpec stopping_spec(double hover_distance) {
  // x_dL(t) = t - t^2/20: the payload slows down and reverses at t = 10, so the look-ahead
  // displacement d = x(t) - x(t + 2) = -2 (1 - (t + 1)/10) passes through 0 at t = 9, at
  // 0.2 m/s, and is below hover_distance for |t - 9| < 5 hover_distance.
  ReferenceSpec s;
  s.payload_position = {"t - t^2/20", "0", "-1"};
  s.formation.rule = FormationRule::kLookahead;
  s.formation.hover_distance = hover_distance;
  return s;
}

TEST(ReferenceGenerator, HoverFallbackIsSmoothAndVerticalAtRest) {
  // GIVEN a reference whose look-ahead displacement passes through 0 (the rule's 0/0), with
  //       the default hover_distance (0.25 m)
  // WHEN sampled densely across the blend region t in [7.75, 10.25] and beyond
  // THEN e_di is finite and unit, vertical at d = 0, exactly Section V's rule outside the
  //      blend, and every derivative is bounded: the cable turns from -phi to +phi within
  //      the 2.5 s the displacement spends below 0.25 m, so |e^(k)| stays of the order of
  //      2 phi / (2.5 s)^k times the blend's shape constants (2, 10, 110, 2300).
  ASSERT_EQ(FormationSpec{}.hover_distance, 0.25);
  const ReferenceGenerator g = make(stopping_spec(0.25));
  double max_abs[kRefOrder + 1] = {};
  for (double t = 7.0; t <= 11.0; t += 0.001) {
    const ReferenceSample s = sample_ok(g, t);
    const RefJet3& e = s.e_di[0];
    ASSERT_TRUE(e.allFinite()) << t;
    EXPECT_NEAR(e.col(0).norm(), 1.0, 1e-14);
    EXPECT_GE(e(2, 0), std::sqrt(1 - 0.35 * 0.35) - 1e-15);
    for (int k = 0; k <= kRefOrder; ++k) {
      max_abs[k] = std::max(max_abs[k], e.col(k).cwiseAbs().maxCoeff());
    }
    const double d = -2.0 * (1.0 - (t + 1.0) / 10.0);
    if (std::fabs(d) >= 0.25 + 1e-9) {  // outside the blend: Section V's rule exactly
      EXPECT_NEAR(e(0, 0), 0.35 * (d > 0 ? 1.0 : -1.0), 1e-14) << t;
      EXPECT_LT(e.rightCols(kRefOrder).norm(), 1e-12) << t;
    }
  }
  const double bound[kRefOrder + 1] = {1.0, 1.0, 5.0, 40.0, 500.0};
  for (int k = 1; k <= kRefOrder; ++k) EXPECT_LT(max_abs[k], bound[k]) << "derivative " << k;
  EXPECT_GT(max_abs[1], 0.28);  // it does turn: by 2 phi = 0.7 within 2.5 s
  const ReferenceSample s9 = sample_ok(g, 9.0);
  EXPECT_NEAR(s9.e_di[0](0, 0), 0.0, 1e-12);
  EXPECT_NEAR(s9.e_di[0](2, 0), 1.0, 1e-12);
  // Across the switch points (7.75, 10.25), near the flat core (|d| = 1e-3 hover_distance)
  // and at d = 0, every derivative is the derivative of the one below it; also for a
  // narrower blend (0.1 m).
  for (double delta : {0.25, 0.1}) {
    const ReferenceGenerator gd = make(stopping_spec(delta));
    const double edge = 5 * delta;
    for (double t : {9 - edge - 5e-4, 9 - edge, 9 - edge + 5e-4, 9 - 0.3 * edge,
                     9 - 5e-3 * delta, 9.0, 9 + 0.7 * edge, 9 + edge, 9 + edge + 5e-4}) {
      expect_derivative_chain<RefJet3>([&](double s) { return sample_ok(gd, s).e_di[0]; }, t,
                                       1e-4, 1e-5, "e_di (hover blend)");
      expect_derivative_chain<RefJet3>([&](double s) { return sample_ok(gd, s).p_di[1]; }, t,
                                       1e-4, 1e-5, "p_di (hover blend)");
    }
  }
}

TEST(ReferenceGenerator, ConstantReferenceHangsEveryCableVertically) {
  // GIVEN a hovering reference (constant p_dL) WHEN sampled THEN e_di = (0, 0, 1) with zero
  // derivatives and p_di = p_dL + r_i - l_i e_z: the documented 0/0 fallback.
  ReferenceSpec spec;
  spec.payload_position = {"1", "-2", "-3"};
  spec.formation.rule = FormationRule::kLookahead;
  const ReferenceGenerator g = make(spec);
  const ReferenceSample s = sample_ok(g, 5.0);
  const FormationGeometry geo = section_v_geometry();
  for (int i = 0; i < 4; ++i) {
    const size_t ui = static_cast<size_t>(i);
    EXPECT_LT((s.e_di[ui].col(0) - Vec3::UnitZ()).norm(), 1e-15);
    EXPECT_LT(s.e_di[ui].rightCols(kRefOrder).norm(), 1e-15);
    EXPECT_LT((s.p_di[ui].col(0) - (Vec3(1, -2, -3) + geo.r_i[ui] - 2.5 * Vec3::UnitZ())).norm(),
              1e-15);
  }
}

TEST(ReferenceGenerator, SampleDoesNotAllocate) {
  // GIVEN a generator and a sample made once WHEN sample() runs many times THEN no heap
  // allocation happens.
  const ReferenceGenerator g = make(attitude_spec());
  expect_sampling_does_not_allocate(g);
}

TEST(ReferenceGenerator, DomainFaultsStopWithAMessageNamingTheKey) {
  // GIVEN references that leave their domain WHEN sampled THEN sample() fails and the fault
  // names the scenario key, the fault and the time (including the look-ahead time).
  ReferenceSpec spec = section_v_spec();
  spec.payload_position[2] = "log(t - 1)";
  const ReferenceGenerator g = make(spec);
  ReferenceSample s = g.make_sample();
  ReferenceFault fault;
  EXPECT_FALSE(g.sample(0.5, s, &fault));
  EXPECT_EQ(fault.signal, ReferenceFault::Signal::kPayloadPosition);
  EXPECT_EQ(fault.index, 2);
  EXPECT_THAT(g.describe(fault),
              HasSubstr("reference.payload_position[2]: log of a non-positive value (-0.5) at "
                        "column 1 of 'log(t - 1)', at t = 0.5"));
  // The look-ahead evaluates p_dL(t + 2): sqrt(5 - t) fails there first.
  spec.payload_position[2] = "sqrt(5 - t)";
  const ReferenceGenerator g2 = make(spec);
  EXPECT_TRUE(g2.sample(2.9, s, &fault));
  EXPECT_FALSE(g2.sample(4.0, s, &fault));
  EXPECT_DOUBLE_EQ(fault.t, 6.0);
  EXPECT_EQ(fault.status.fault, Expression::Fault::kSqrtNegative);
  // A sample sized for another team is refused, not overrun.
  ReferenceSample wrong(3);
  EXPECT_FALSE(g2.sample(1.0, wrong, &fault));
  EXPECT_EQ(fault.signal, ReferenceFault::Signal::kSampleSize);
}

TEST(ReferenceGenerator, CreateRejectsBadSpecsNamingTheField) {
  // GIVEN invalid specs WHEN create() runs THEN it fails with the field named.
  ReferenceSpec s = section_v_spec();
  s.payload_position[1] = "2 + sine(t)";
  EXPECT_EQ(create_error(s),
            "reference.payload_position[1]: unknown function 'sine' at column 5; known: sin cos "
            "tan exp log sqrt tanh");
  s = section_v_spec();
  s.payload_euler[0] = "(t";
  EXPECT_THAT(create_error(s), HasSubstr("reference.payload_euler[0]: expected ')'"));
  s = section_v_spec();
  s.uav_yaw = {"0", "0"};
  EXPECT_THAT(create_error(s), HasSubstr("reference.uav_yaw: give one expression"));
  s = section_v_spec();
  s.formation.phi = 1.0;
  EXPECT_THAT(create_error(s), HasSubstr("reference.formation.phi"));
  s = section_v_spec();
  s.formation.lookahead = 0.0;
  EXPECT_THAT(create_error(s), HasSubstr("reference.formation.lookahead"));
  s = section_v_spec();
  s.formation.hover_distance = -1.0;
  EXPECT_THAT(create_error(s), HasSubstr("reference.formation.hover_distance"));
  s = section_v_spec();
  s.formation.filter_bandwidth = 2.0;
  EXPECT_THAT(create_error(s), HasSubstr("lookahead rule takes no filter"));
  ConstraintSpec c;
  c.separation_lower.end = 0.0;
  EXPECT_THAT(create_error(section_v_spec(), c), HasSubstr("constraints.separation_lower.end"));
  FormationGeometry geo = section_v_geometry();
  geo.l_i[2] = 0.0;
  EXPECT_THAT(create_error(section_v_spec(), ConstraintSpec{}, geo),
              HasSubstr("quadrotors[2].cable_length"));
}

// ---- The formation's low-pass filter.

std::vector<Expression> parse3(const char* x, const char* y, const char* z) {
  return {*Expression::parse(x, nullptr), *Expression::parse(y, nullptr),
          *Expression::parse(z, nullptr)};
}

// One RK4 step of the filter ODE.
void rk4_step(const ReferenceFilter& f, double t, double h, std::vector<double>& x) {
  const size_t n = x.size();
  std::vector<double> k1(n), k2(n), k3(n), k4(n), tmp(n);
  ASSERT_TRUE(f.derivative(t, x.data(), k1.data()));
  for (size_t i = 0; i < n; ++i) tmp[i] = x[i] + 0.5 * h * k1[i];
  ASSERT_TRUE(f.derivative(t + 0.5 * h, tmp.data(), k2.data()));
  for (size_t i = 0; i < n; ++i) tmp[i] = x[i] + 0.5 * h * k2[i];
  ASSERT_TRUE(f.derivative(t + 0.5 * h, tmp.data(), k3.data()));
  for (size_t i = 0; i < n; ++i) tmp[i] = x[i] + h * k3[i];
  ASSERT_TRUE(f.derivative(t + h, tmp.data(), k4.data()));
  for (size_t i = 0; i < n; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

TEST(ReferenceFilter, WarmStartIsTheSteadyStateResponse) {
  // GIVEN a critically damped filter (lambda = 2 rad/s, m = 4) on a sinusoid, a ramp and a
  //       constant
  // WHEN it is warm-started at t0 and then integrated for 5 s
  // THEN its output and every derivative to kFormationOrder equal the analytic steady-state
  //      response: |H| sin(w t + arg H) with H = (lambda / (lambda + i w))^m, the ramp
  //      delayed by m / lambda, the constant unchanged.
  const double lambda = 2.0, w = 1.5;
  const int m = 4;
  const ReferenceFilter f(parse3("sin(1.5*t)", "0.5*t", "-2"), lambda, m);
  const double gain = std::pow(lambda / std::hypot(lambda, w), m);
  const double phase = -m * std::atan2(w, lambda);
  std::vector<double> x(static_cast<size_t>(f.state_size()));
  const double t0 = 1.0;
  ASSERT_EQ(f.initial_state(t0, x.data()), ReferenceFilter::Start::kSteadyState);
  double t = t0;
  for (int step = 0; step <= 5000; ++step, t += 1e-3) {
    if (step % 2500 == 0) {
      FormationJet3 y;
      ASSERT_TRUE(f.output(t, x.data(), y));
      for (int k = 0; k <= kFormationOrder; ++k) {
        const double sine = gain * std::pow(w, k) * std::sin(w * t + phase + k * M_PI / 2);
        EXPECT_NEAR(y(0, k), sine, 1e-9) << "sine, t = " << t << ", k = " << k;
        const double ramp = k == 0 ? 0.5 * (t - m / lambda) : (k == 1 ? 0.5 : 0.0);
        EXPECT_NEAR(y(1, k), ramp, 1e-9) << "ramp, k = " << k;
        EXPECT_NEAR(y(2, k), k == 0 ? -2.0 : 0.0, 1e-9) << "constant, k = " << k;
      }
    }
    rk4_step(f, t, 1e-3, x);
  }
}

TEST(ReferenceFilter, RemovesSectionVsHighFrequencyTermAndDerivativesAreExact) {
  // GIVEN Section V's z_dL = -0.2 t + 0.01 sin(25 t) - 1.5 through lambda = 2, m = 4
  // WHEN warm-started THEN the 25 rad/s term's acceleration (6.25 m/s^2 in p_dL) is
  //      attenuated by |H(25)| = (2 / sqrt(629))^4 = 4.1e-5, and the output derivatives
  //      are consistent with each other along the integrated trajectory.
  const ReferenceFilter f(parse3("0", "0", "-0.2*t + 0.01*sin(25*t) - 1.5"), 2.0, 4);
  std::vector<double> x(static_cast<size_t>(f.state_size()));
  ASSERT_EQ(f.initial_state(0.0, x.data()), ReferenceFilter::Start::kSteadyState);
  const double gain = std::pow(2.0 / std::hypot(2.0, 25.0), 4);
  double max_acc = 0.0;
  std::vector<FormationJet3> traj;
  const double h = 1e-4;
  for (int step = 0; step <= 20000; ++step) {
    FormationJet3 y;
    ASSERT_TRUE(f.output(step * h, x.data(), y));
    max_acc = std::max(max_acc, std::fabs(y(2, 2)));
    traj.push_back(y);
    rk4_step(f, step * h, h, x);
  }
  EXPECT_LT(max_acc, 6.25 * gain * 1.01);
  EXPECT_GT(max_acc, 6.25 * gain * 0.9);
  // Derivative k+1 against the 4th-order central difference of derivative k along the path.
  for (size_t i : {size_t{2}, size_t{9000}, size_t{19997}}) {
    for (int k = 0; k < kFormationOrder; ++k) {
      const double fd = (-traj[i + 2](2, k) + 8 * traj[i + 1](2, k) - 8 * traj[i - 1](2, k) +
                         traj[i - 2](2, k)) / (12 * h);
      EXPECT_NEAR(traj[i](2, k + 1), fd, 1e-6 * std::max(1.0, std::fabs(fd))) << i << " " << k;
    }
  }
}

TEST(ReferenceFilter, FallsBackWhenThePastIsOutsideTheDomain) {
  // GIVEN a reference undefined before t = 0 (sqrt(t)) WHEN started at t0 = 1 THEN the
  //      filter starts on the reference's value and velocity; at t0 = 0 it reports failure.
  const ReferenceFilter f(parse3("sqrt(t)", "0", "0"), 1.0, 3);
  std::vector<double> x(static_cast<size_t>(f.state_size()));
  ASSERT_EQ(f.initial_state(1.0, x.data()), ReferenceFilter::Start::kMatched);
  EXPECT_DOUBLE_EQ(x[0], 1.0);
  EXPECT_DOUBLE_EQ(x[1], 0.5);
  EXPECT_DOUBLE_EQ(x[2], 0.0);
  ReferenceFault fault;
  EXPECT_EQ(f.initial_state(0.0, x.data(), &fault), ReferenceFilter::Start::kFailed);
  EXPECT_EQ(fault.status.fault, Expression::Fault::kSqrtZero);
}

// ---- The balanced formation (docs/paper-notes.md).

// N attachment points evenly on a horizontal circle of radius 0.5 m, 0.15 m above the
// centre of mass (z_L = -0.15, z down); 2.5 m cables; a 2 kg payload.
FormationGeometry ring_geometry(int N) {
  FormationGeometry g;
  for (int i = 0; i < N; ++i) {
    const double a = 2 * M_PI * i / N;
    g.r_i.push_back(Vec3(0.5 * std::cos(a), 0.5 * std::sin(a), -0.15));
    g.l_i.push_back(2.5);
  }
  g.m_L = 2.0;
  g.g = 9.81;
  return g;
}

ReferenceSpec balanced(ReferenceSpec s, double spread) {
  s.formation.rule = FormationRule::kBalanced;
  s.formation.spread = spread;
  return s;
}

// The balanced rule on Section V's path with its high-frequency term slowed to 10 rad/s
// (1 m/s^2) and a moving attitude reference. (At 25 rad/s the unfiltered path's 6.25 m/s^2
// downward peaks leave Section V's lowest cable, r_3, almost no vertical tension with
// spread 0.5, and the moving attitude then makes it push: the guard's case, not this one.)
ReferenceSpec balanced_attitude_spec(double spread) {
  ReferenceSpec s = balanced(attitude_spec(), spread);
  s.payload_position[2] = "-0.2*t + 0.01*sin(10*t) - 1.5";
  return s;
}

// Section V's J_L, the nominal inertia of the moment tests.
Mat3 section_v_inertia() { return testing::section_v_J_L(); }

// The reference wrench [R_dL^T F_ref; M_ref] recomputed from the sample's jets with the
// rotation.h matrices (independent of the series code): F_ref = m_L (g e_z - p''_dLf),
// M_ref = -(J w' + w x J w), w = Psi Theta', w' = Psi' Theta' + Psi Theta''.
Eigen::Matrix<double, 6, 1> expected_wrench(const ReferenceSample& s, const FormationGeometry& geo,
                                            const Mat3& J) {
  const Vec3 Theta = s.Theta_dL.col(0), dTheta = s.Theta_dL.col(1), ddTheta = s.Theta_dL.col(2);
  const Mat3 R = rotation_zyx(Theta);
  const Vec3 F = geo.m_L * (geo.g * Vec3::UnitZ() - Vec3(s.p_dL_formation.col(2)));
  const Vec3 w = psi_matrix(Theta) * dTheta;
  const Vec3 dw = psi_matrix_dot(Theta, dTheta) * dTheta + psi_matrix(Theta) * ddTheta;
  Eigen::Matrix<double, 6, 1> W;
  W << R.transpose() * F, -(J * dw + w.cross(J * w));
  return W;
}

// The net wrench of the cable forces t_i = T_di R_dL^T e_di on the payload-frame points r_i:
// [sum t_i; sum r_i x t_i] (what P t computes, written out).
Eigen::Matrix<double, 6, 1> cable_wrench(const ReferenceSample& s, const FormationGeometry& geo) {
  const Mat3 R = rotation_zyx(s.Theta_dL.col(0));
  Eigen::Matrix<double, 6, 1> W = Eigen::Matrix<double, 6, 1>::Zero();
  for (int i = 0; i < geo.num_uavs(); ++i) {
    const size_t ui = static_cast<size_t>(i);
    const Vec3 t_i = s.T_ref[ui](0, 0) * (R.transpose() * s.e_di[ui].col(0));
    W.head<3>() += t_i;
    W.tail<3>() += geo.r_i[ui].cross(t_i);
  }
  return W;
}

TEST(BalancedFormation, HoverIsSymmetricLeansAtanSpreadAndCarriesTheWeight) {
  // GIVEN symmetric teams (N = 3, 4, 6 on a ring above the centre of mass), a hovering
  //       reference with Theta_dL = 0, and spread s in {0, 0.5}
  // WHEN sampled
  // THEN every cable carries the same tension (m_L g / N) sqrt(1 + s^2), leans atan(s) from
  //      vertical with its UAV outward of its attachment point (e_di's horizontal part
  //      points from the UAV inwards, along -(r_i - centroid)), the tensions hold exactly the
  //      weight (sum T_di e_di = m_L g e_z), and nothing moves (zero derivatives).
  for (int N : {3, 4, 6}) {
    for (double sp : {0.0, 0.5}) {
      ReferenceSpec spec;
      spec.payload_position = {"1", "-2", "-3"};
      const FormationGeometry geo = ring_geometry(N);
      const ReferenceGenerator g = make(balanced(spec, sp), geo);
      const ReferenceSample s = sample_ok(g, 3.0);
      Vec3 sum = Vec3::Zero();
      const double T = 2.0 * 9.81 / N * std::sqrt(1 + sp * sp);
      for (int i = 0; i < N; ++i) {
        const size_t ui = static_cast<size_t>(i);
        const Vec3 e = s.e_di[ui].col(0);
        sum += s.T_ref[ui](0, 0) * e;
        EXPECT_NEAR(s.T_ref[ui](0, 0), T, 1e-12) << N << " " << sp;
        const Vec3 out = Vec3(geo.r_i[ui].x(), geo.r_i[ui].y(), 0).normalized();
        const Vec3 e_expected = (Vec3::UnitZ() - sp * out) / std::sqrt(1 + sp * sp);
        EXPECT_LT((e - e_expected).norm(), 1e-12) << N << " " << sp << " cable " << i;
        EXPECT_NEAR(std::atan2(e.head<2>().norm(), e.z()), std::atan(sp), 1e-12);
        EXPECT_LT(s.e_di[ui].rightCols(kRefOrder).norm(), 1e-12);
        EXPECT_LT(s.T_ref[ui].rightCols(kRefOrder).norm(), 1e-12);
        // The UAV sits l_i sin(atan s) further out than its attachment point.
        const Vec3 p = s.p_di[ui].col(0) - Vec3(1, -2, -3);
        EXPECT_NEAR(p.head<2>().norm(), 0.5 + 2.5 * sp / std::sqrt(1 + sp * sp), 1e-12);
      }
      EXPECT_LT((sum - 2.0 * 9.81 * Vec3::UnitZ()).norm(), 1e-12) << N << " " << sp;
    }
  }
}

TEST(BalancedFormation, AllocationReproducesTheReferenceWrenchAtRandomTimes) {
  // GIVEN Section V's irregular team, balanced_attitude_spec's path and moving attitude
  //       reference, the balanced rule with spread 0.5 and Section V's J_L as nominal inertia
  // WHEN sampled at random times
  // THEN the cable forces t_i = T_di R_dL^T e_di give exactly the reference wrench:
  //      P t = [sum t_i; sum r_i x t_i] = [R_dL^T m_L (g e_z - p''_dL); -(J w' + w x J w)],
  //      with the right-hand side recomputed from rotation.h's Psi and Psi'; each e_di is a
  //      unit vector hanging below its UAV, and t minus the internal force lies in the range
  //      of P^T (the minimum-norm part of (35)).
  ReferenceSpec spec = balanced_attitude_spec(0.5);
  spec.formation.nominal_inertia = section_v_inertia();
  const FormationGeometry geo = section_v_geometry();
  const ReferenceGenerator g = make(spec, geo);
  Eigen::Matrix3Xd r(3, 4);
  for (int i = 0; i < 4; ++i) r.col(i) = geo.r_i[static_cast<size_t>(i)];
  const Eigen::MatrixXd Z = null_space_basis(allocation_matrix(r));  // 12 x 6
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(0.0, 40.0);
  for (int trial = 0; trial < 60; ++trial) {
    const double t = u(rng);
    const ReferenceSample s = sample_ok(g, t);
    const Eigen::Matrix<double, 6, 1> W = expected_wrench(s, geo, section_v_inertia());
    const Eigen::Matrix<double, 6, 1> C = cable_wrench(s, geo);
    EXPECT_LT((C - W).norm(), 1e-12 * (1 + W.norm())) << "t = " << t << "\n"
                                                      << C.transpose() << "\n"
                                                      << W.transpose();
    Eigen::VectorXd t_stack(12);
    const Mat3 R = rotation_zyx(s.Theta_dL.col(0));
    for (int i = 0; i < 4; ++i) {
      const size_t ui = static_cast<size_t>(i);
      EXPECT_NEAR(s.e_di[ui].col(0).norm(), 1.0, 1e-14);
      EXPECT_GT(s.e_di[ui](2, 0), 0.0);
      t_stack.segment<3>(3 * i) = s.T_ref[ui](0, 0) * (R.transpose() * s.e_di[ui].col(0));
    }
    EXPECT_LT((Z.transpose() * (t_stack - g.internal_force())).norm(), 1e-12 * t_stack.norm());
    // The moment term matters here (it is not trivially zero).
    EXPECT_GT(W.tail<3>().norm(), 1e-3);
  }
}

// Section V's irregular team (attachment points at several heights) hovering at
// p_dL = (0, 0, -2): its geometry, the attachment points r_i as columns and P of (14).
struct HoveringTeam {
  FormationGeometry geo;
  Eigen::Matrix3Xd r;
  Matrix6Xd P;
  ReferenceSpec spec;
};
HoveringTeam hovering_section_v_team() {
  HoveringTeam t{section_v_geometry(), Eigen::Matrix3Xd(3, 4), Matrix6Xd(), ReferenceSpec{}};
  for (int i = 0; i < 4; ++i) t.r.col(i) = t.geo.r_i[static_cast<size_t>(i)];
  t.P = allocation_matrix(t.r);
  t.spec.payload_position = {"0", "0", "-2"};
  return t;
}

TEST(BalancedFormation, InternalForceIsInTheNullSpaceWithTheRequestedSize) {
  // GIVEN Section V's irregular team (attachment points at several heights) and spreads
  //       0.25 and 0.5
  // WHEN the generator is made
  // THEN the internal force changes no net wrench (P t_int = 0), its RMS size per cable is
  //      spread m_L g / N, it scales linearly with spread, and at hover it moves every UAV
  //      horizontally outward of its attachment point (seen from the attachment centroid).
  const auto [geo, r, P, spec] = hovering_section_v_team();
  const ReferenceGenerator g25 = make(balanced(spec, 0.25), geo);
  const ReferenceGenerator g50 = make(balanced(spec, 0.5), geo);
  const Eigen::VectorXd& t25 = g25.internal_force();
  const Eigen::VectorXd& t50 = g50.internal_force();
  ASSERT_EQ(t50.size(), 12);
  EXPECT_LT((P * t50).norm(), 1e-13);
  EXPECT_NEAR(t50.norm() / std::sqrt(4.0), 0.5 * 2.0 * 9.81 / 4, 1e-12);
  EXPECT_LT((t50 - 2.0 * t25).norm(), 1e-13);
  const Vec3 c = r.rowwise().mean();
  const ReferenceSample s0 = sample_ok(make(balanced(spec, 0.0), geo), 0.0);
  const ReferenceSample s = sample_ok(g50, 0.0);
  for (int i = 0; i < 4; ++i) {
    const size_t ui = static_cast<size_t>(i);
    const Vec3 h = Vec3(r(0, i) - c.x(), r(1, i) - c.y(), 0).normalized();
    const double out0 = (s0.p_di[ui].col(0) - s0.p_dL.col(0)).dot(h);
    const double out = (s.p_di[ui].col(0) - s.p_dL.col(0)).dot(h);
    EXPECT_GT(out - out0, 0.5) << "cable " << i;
  }
}

TEST(BalancedFormation, HorizontalInternalForceMovesNoWeightBetweenTheCables) {
  // GIVEN Section V's irregular team (attachment points at several heights) hovering with
  //       a wide spread, 1.5, whose projected internal force takes more vertical load off
  //       cable 3 than the payload's weight gives it
  const auto [geo, r, P, spec] = hovering_section_v_team();
  ReferenceSpec horizontal = balanced(spec, 1.5);
  horizontal.formation.internal_force = FormationSpec::InternalForce::kHorizontal;
  const ReferenceGenerator projected = make(balanced(spec, 1.5), geo);
  const ReferenceGenerator level = make(horizontal, geo);
  const ReferenceGenerator none = make(balanced(spec, 0.0), geo);
  // WHEN each is sampled
  ReferenceSample s_p = projected.make_sample(), s_h = level.make_sample();
  ReferenceFault fault;
  // THEN the projected formation is refused (cable 3 would hang above its UAV), naming the cable
  EXPECT_FALSE(projected.sample(0.0, s_p, &fault));
  EXPECT_EQ(fault.signal, ReferenceFault::Signal::kFormationCable);
  EXPECT_EQ(fault.index, 2);
  // AND the horizontal one is not: its internal force changes no wrench, has no vertical
  //     part and the requested RMS size, so every cable keeps the vertical load it has
  //     without a spread, and the team spreads outward on the whole (with attachment
  //     points at several heights the moment balance can pull a single UAV inward)
  ASSERT_TRUE(level.sample(0.0, s_h, &fault)) << level.describe(fault);
  const Eigen::VectorXd& t = level.internal_force();
  EXPECT_LT((P * t).norm(), 1e-12);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(t[3 * i + 2], 0.0, 1e-12) << "cable " << i;
  EXPECT_NEAR(t.norm() / std::sqrt(4.0), 1.5 * 2.0 * 9.81 / 4, 1e-12);
  const ReferenceSample s0 = sample_ok(none, 0.0);
  const Vec3 c = r.rowwise().mean();
  double outward = 0.0;
  for (int i = 0; i < 4; ++i) {
    const size_t ui = static_cast<size_t>(i);
    const double vertical = s_h.T_ref[ui](0) * s_h.e_di[ui](2, 0);
    const double vertical0 = s0.T_ref[ui](0) * s0.e_di[ui](2, 0);
    EXPECT_NEAR(vertical, vertical0, 1e-9) << "cable " << i;
    const Vec3 h = Vec3(r(0, i) - c.x(), r(1, i) - c.y(), 0).normalized();
    outward += (s_h.p_di[ui].col(0) - s0.p_di[ui].col(0)).dot(h) / 4.0;
  }
  EXPECT_GT(outward, 0.5);
}

TEST(BalancedFormation, LeansIntoASteadyLoadWithExactDerivatives) {
  // GIVEN the balanced rule on balanced_attitude_spec's path with a moving attitude reference
  //       and a nominal inertia, and a steady load f(t) = f0 + f1 (t - t0) + f2 (t - t0)^2 / 2
  //       (what the corrected design's C14 hands the generator)
  ReferenceSpec spec = balanced_attitude_spec(0.5);
  spec.formation.nominal_inertia = section_v_inertia();
  const FormationGeometry geo = section_v_geometry();
  const ReferenceGenerator g = make(spec, geo);
  FormationLoad load;
  load.t0 = 5.0;
  load.f0 = Vec3(6.0, -2.0, 1.0);
  load.f1 = Vec3(0.5, 0.3, -0.2);
  load.f2 = Vec3(0.1, -0.05, 0.02);
  auto sample_loaded = [&](double t) {
    ReferenceSample s = g.make_sample();
    ReferenceFault fault;
    EXPECT_TRUE(g.sample(t, s, &fault, nullptr, &load)) << g.describe(fault);
    return s;
  };
  for (double t : {4.9, 5.0, 5.3}) {
    // WHEN sampled near t0
    const ReferenceSample s = sample_loaded(t);
    // THEN the cables carry the path's wrench plus the load: P t = [R_dL^T (F_ref + f); M_ref]
    const double tau = t - load.t0;
    const Vec3 f = load.f0 + tau * load.f1 + 0.5 * tau * tau * load.f2;
    Eigen::Matrix<double, 6, 1> W = expected_wrench(s, geo, section_v_inertia());
    W.head<3>() += rotation_zyx(s.Theta_dL.col(0)).transpose() * f;
    EXPECT_LT((cable_wrench(s, geo) - W).norm(), 1e-12 * W.norm()) << "t = " << t;
    // AND every derivative of e_di, p_di, T_di is the derivative of the one below it (the
    //     load is a quadratic in t, so its series is exact)
    for (int i = 0; i < 4; ++i) {
      const size_t ui = static_cast<size_t>(i);
      expect_derivative_chain<RefJet3>([&](double x) { return sample_loaded(x).p_di[ui]; }, t,
                                       1e-3, 2e-6, "p_di (balanced, loaded)");
      expect_derivative_chain<RefJet1>([&](double x) { return sample_loaded(x).T_ref[ui]; }, t,
                                       1e-3, 2e-6, "T_ref (balanced, loaded)");
    }
  }
  // AND a horizontal load along +x (a wind's drag towards +x) moves every UAV upwind (-x)
  //     of where it hangs in still air, and no load is the generator without one
  ReferenceSpec hover;
  hover.payload_position = {"0", "0", "-2"};
  const ReferenceGenerator h = make(balanced(hover, 0.5), geo);
  FormationLoad wind;
  wind.f0 = Vec3(3.0, 0.0, 0.0);
  ReferenceSample still = h.make_sample(), leaning = h.make_sample(), none = h.make_sample();
  ASSERT_TRUE(h.sample(0.0, still));
  ASSERT_TRUE(h.sample(0.0, leaning, nullptr, nullptr, &wind));
  ASSERT_TRUE(h.sample(0.0, none, nullptr, nullptr, nullptr));
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_LT(leaning.p_di[i](0, 0) - still.p_di[i](0, 0), -0.05) << "cable " << i;
    EXPECT_EQ(none.p_di[i], still.p_di[i]);
  }
}

TEST(BalancedFormation, DerivativesMatchFiniteDifferences) {
  // GIVEN the balanced rule on balanced_attitude_spec's path with a moving attitude
  //       reference and a nominal inertia (every term of the wrench active)
  // WHEN sampled at random times and nearby
  // THEN every derivative of e_di, p_di and T_di to kRefOrder matches the 4th-order central
  //      difference of the one below it.
  ReferenceSpec spec = balanced_attitude_spec(0.5);
  spec.formation.nominal_inertia = section_v_inertia();
  const ReferenceGenerator g = make(spec);
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(0.5, 39.0);
  for (int trial = 0; trial < 6; ++trial) {
    const double t = u(rng);
    for (int i = 0; i < 4; ++i) {
      const size_t ui = static_cast<size_t>(i);
      expect_derivative_chain<RefJet3>([&](double s) { return sample_ok(g, s).e_di[ui]; }, t,
                                       1e-3, 2e-6, "e_di (balanced)");
      expect_derivative_chain<RefJet3>([&](double s) { return sample_ok(g, s).p_di[ui]; }, t,
                                       1e-3, 2e-6, "p_di (balanced)");
      expect_derivative_chain<RefJet1>([&](double s) { return sample_ok(g, s).T_ref[ui]; }, t,
                                       1e-3, 2e-6, "T_ref (balanced)");
    }
  }
}

TEST(BalancedFormation, FilteredFormationHasExactDerivativesAndStopsTheCableSwing) {
  // GIVEN Section V's path, whose 0.01 sin(25 t) term is 6.25 m/s^2 of acceleration, and the
  //       balanced rule without and with the low-pass filter (lambda = 2 rad/s, m = 4)
  // WHEN the filter state is integrated along t in [5, 7] and the formation sampled
  // THEN the wrench is the filtered path's (P t = [m_L (g e_z - p''_dLf); 0]); the filtered
  //      cables turn at most 1/100 as fast as the unfiltered ones; and along the trajectory
  //      every derivative of e_di and T_di is the derivative of the one below it.
  const FormationGeometry geo = section_v_geometry();
  ReferenceSpec spec = balanced(section_v_spec(), 0.5);
  const ReferenceGenerator raw = make(spec, geo);
  spec.formation.filter_bandwidth = 2.0;
  spec.formation.filter_order = 4;
  const ReferenceGenerator g = make(spec, geo);
  ASSERT_NE(g.filter(), nullptr);
  std::vector<double> x(static_cast<size_t>(g.filter()->state_size()));
  const double t0 = 5.0, h = 1e-4;
  ASSERT_EQ(g.filter()->initial_state(t0, x.data()), ReferenceFilter::Start::kSteadyState);
  std::vector<ReferenceSample> traj;
  double rate_raw = 0.0, rate_filtered = 0.0;
  ReferenceFault fault;
  for (int step = 0; step <= 20000; ++step) {
    const double t = t0 + step * h;
    ReferenceSample s = g.make_sample();
    ASSERT_TRUE(g.sample(t, s, &fault, x.data())) << g.describe(fault);
    if (step % 100 == 0) {
      const Eigen::Matrix<double, 6, 1> W = expected_wrench(s, geo, Mat3::Zero());
      EXPECT_LT((cable_wrench(s, geo) - W).norm(), 1e-12 * W.norm());
      const ReferenceSample r = sample_ok(raw, t);
      for (size_t i = 0; i < 4; ++i) {
        rate_raw = std::max(rate_raw, r.e_di[i].col(1).norm());
        rate_filtered = std::max(rate_filtered, s.e_di[i].col(1).norm());
      }
    }
    traj.push_back(std::move(s));
    rk4_step(*g.filter(), t, h, x);
  }
  EXPECT_GT(rate_raw, 0.5);  // the unfiltered cables swing at the 25 rad/s term
  EXPECT_LT(rate_filtered, rate_raw / 100);
  for (size_t idx : {size_t{2}, size_t{10000}, size_t{19997}}) {
    for (size_t i = 0; i < 4; ++i) {
      for (int k = 0; k < kRefOrder; ++k) {
        for (int a = 0; a < 3; ++a) {
          const double fd = (-traj[idx + 2].e_di[i](a, k) + 8 * traj[idx + 1].e_di[i](a, k) -
                             8 * traj[idx - 1].e_di[i](a, k) + traj[idx - 2].e_di[i](a, k)) /
                            (12 * h);
          EXPECT_NEAR(traj[idx].e_di[i](a, k + 1), fd, 1e-6 * std::max(1.0, std::fabs(fd)))
              << "e_di " << idx << " " << i << " " << k;
        }
        const double fd = (-traj[idx + 2].T_ref[i](0, k) + 8 * traj[idx + 1].T_ref[i](0, k) -
                           8 * traj[idx - 1].T_ref[i](0, k) + traj[idx - 2].T_ref[i](0, k)) /
                          (12 * h);
        EXPECT_NEAR(traj[idx].T_ref[i](0, k + 1), fd, 1e-6 * std::max(1.0, std::fabs(fd)))
            << "T_ref " << idx << " " << i << " " << k;
      }
    }
  }
}

TEST(BalancedFormation, CableThatWouldPushIsReportedNotUsed) {
  // GIVEN a reference that accelerates downwards at 12 m/s^2 > g (z_dL = 6 t^2, z down)
  // WHEN the balanced formation is sampled
  // THEN sample() fails with a kFormationCable fault naming the cable, its e_di z component
  //      (<= 0) and the time, instead of returning a cable that would have to push.
  ReferenceSpec spec;
  spec.payload_position = {"0", "0", "6*t^2"};
  const ReferenceGenerator g = make(balanced(spec, 0.5), ring_geometry(4));
  ReferenceSample s = g.make_sample();
  ReferenceFault fault;
  EXPECT_FALSE(g.sample(1.5, s, &fault));
  EXPECT_EQ(fault.signal, ReferenceFault::Signal::kFormationCable);
  EXPECT_LE(fault.cable_e_z, 0.0);
  EXPECT_GT(fault.cable_tension, 0.0);
  EXPECT_THAT(g.describe(fault), HasSubstr("reference.formation: the balanced allocation asks "
                                           "cable 1 (quadrotors[0])"));
  EXPECT_THAT(g.describe(fault), HasSubstr("at t = 1.5"));
  // At 9 m/s^2 (< g) the same team hangs: every cable below its UAV.
  spec.payload_position = {"0", "0", "4.5*t^2"};
  const ReferenceGenerator ok = make(balanced(spec, 0.5), ring_geometry(4));
  EXPECT_TRUE(ok.sample(1.5, s, &fault)) << ok.describe(fault);
}

TEST(BalancedFormation, SampleDoesNotAllocate) {
  // GIVEN the balanced rule with the moment term WHEN sampled many times THEN no heap
  //       allocation happens.
  ReferenceSpec spec = balanced_attitude_spec(0.5);
  spec.formation.nominal_inertia = section_v_inertia();
  const ReferenceGenerator g = make(spec);
  expect_sampling_does_not_allocate(g);
}

TEST(BalancedFormation, CreateRejectsWhatTheRuleCannotUse) {
  // GIVEN balanced specs with collinear attachment points, no payload mass, a negative
  //       spread, or a non-symmetric nominal inertia
  // WHEN create() runs THEN it fails naming the field; a filter is accepted.
  ReferenceSpec spec = balanced(section_v_spec(), 0.5);
  FormationGeometry line = ring_geometry(3);
  for (int i = 0; i < 3; ++i) line.r_i[static_cast<size_t>(i)] = Vec3(0.3 * i, 0, 0);
  EXPECT_THAT(create_error(spec, ConstraintSpec{}, line), HasSubstr("rank(P) = 6"));
  FormationGeometry massless = section_v_geometry();
  massless.m_L = 0.0;
  EXPECT_THAT(create_error(spec, ConstraintSpec{}, massless), HasSubstr("payload.mass"));
  ReferenceSpec neg = spec;
  neg.formation.spread = -0.1;
  EXPECT_THAT(create_error(neg), HasSubstr("reference.formation.spread"));
  ReferenceSpec skew_J = spec;
  skew_J.formation.nominal_inertia(0, 1) = 0.1;
  EXPECT_THAT(create_error(skew_J), HasSubstr("reference.formation.nominal_inertia"));
  ReferenceSpec filtered = spec;
  filtered.formation.filter_bandwidth = 2.0;
  std::string error;
  EXPECT_TRUE(ReferenceGenerator::create(filtered, section_v_geometry(), ConstraintSpec{}, &error))
      << error;
  // The lookahead rule fills no tensions.
  const ReferenceSample s = sample_ok(make(section_v_spec()), 1.0);
  for (const RefJet1& T : s.T_ref) EXPECT_EQ(T.norm(), 0.0);
}

}  // namespace
}  // namespace cotrans

namespace cotrans {
namespace {

// A start configuration off the balanced formation: each cable tilted by up to 0.3 rad and
// the payload rolled, pitched and yawed.
ReferenceSpec start_blend_spec(double blend_time) {
  ReferenceSpec s = balanced_attitude_spec(0.5);
  s.formation.start = FormationSpec::Start::kInitial;
  s.formation.start_blend_time = blend_time;
  s.formation.start_payload_euler = Vec3(-0.2, 0.15, 0.3);
  s.formation.start_cable_direction = {Vec3(0.3, -0.1, 1.0).normalized(),
                                       Vec3(-0.2, 0.25, 1.0).normalized(),
                                       Vec3(0.0, 0.0, 1.0), Vec3(0.1, 0.3, 1.0).normalized()};
  return s;
}

TEST(StartBlend, StartsOnTheInitialConfigurationAndEndsOnTheBalancedFormation) {
  // GIVEN the balanced rule with start: initial, an initial configuration whose cables and
  //       payload attitude differ from the balanced formation's, and a 3 s blend
  // WHEN sampled at t = 0 and from t = 3 s on
  // THEN at 0 each e_di is the initial cable direction and p_di - p_dL equals
  //      R(Theta_L(0)) r_i - l_i e_i(0) (so vartheta_ij(0) = d_ij(0)); from 3 s on every
  //      signal equals the balanced formation's (start: balanced) bit for bit.
  const ReferenceSpec spec = start_blend_spec(3.0);
  ReferenceSpec plain = spec;
  plain.formation.start = FormationSpec::Start::kBalanced;
  plain.formation.start_cable_direction.clear();
  const FormationGeometry geo = section_v_geometry();
  const ReferenceGenerator g = make(spec, geo), b = make(plain, geo);
  EXPECT_DOUBLE_EQ(g.start_blend_time(), 3.0);
  EXPECT_EQ(b.start_blend_time(), 0.0);
  const ReferenceSample s0 = sample_ok(g, 0.0);
  const Mat3 R0 = rotation_zyx(spec.formation.start_payload_euler);
  for (int i = 0; i < 4; ++i) {
    const size_t ui = static_cast<size_t>(i);
    const Vec3 n0 = spec.formation.start_cable_direction[ui];
    EXPECT_LT((Vec3(s0.e_di[ui].col(0)) - n0).norm(), 1e-12) << "cable " << i;
    const Vec3 rel = Vec3(s0.p_di[ui].col(0)) - Vec3(s0.p_dL.col(0));
    EXPECT_LT((rel - (R0 * geo.r_i[ui] - geo.l_i[ui] * n0)).norm(), 1e-12) << "vehicle " << i;
  }
  for (double t : {3.0, 3.5, 10.0}) {
    const ReferenceSample x = sample_ok(g, t), y = sample_ok(b, t);
    for (int i = 0; i < 4; ++i) {
      const size_t ui = static_cast<size_t>(i);
      EXPECT_EQ(x.p_di[ui], y.p_di[ui]);
      EXPECT_EQ(x.e_di[ui], y.e_di[ui]);
      EXPECT_EQ(x.T_ref[ui], y.T_ref[ui]);
    }
  }
}

TEST(StartBlend, DerivativesAreExactThroughTheBlendAndAtItsEnd) {
  // GIVEN the same blend
  // WHEN sampled inside it and on both sides of its end
  // THEN every derivative of e_di, p_di and T_di to kRefOrder matches the 4th-order central
  //      difference of the one below it (the C^4 step has no kink at 0 or at its end), and
  //      no derivative jumps at the end.
  const ReferenceGenerator g = make(start_blend_spec(3.0));
  for (double t : {0.4, 1.1, 1.5, 2.3, 2.97, 3.02}) {
    for (int i = 0; i < 4; ++i) {
      const size_t ui = static_cast<size_t>(i);
      expect_derivative_chain<RefJet3>([&](double s) { return sample_ok(g, s).e_di[ui]; }, t,
                                       1e-3, 2e-6, "e_di (blend)");
      expect_derivative_chain<RefJet3>([&](double s) { return sample_ok(g, s).p_di[ui]; }, t,
                                       1e-3, 2e-6, "p_di (blend)");
      expect_derivative_chain<RefJet1>([&](double s) { return sample_ok(g, s).T_ref[ui]; }, t,
                                       1e-3, 2e-6, "T_ref (blend)");
    }
  }
  // Across the end t = T: the derivatives 0..3 do not jump (each moves by no more than the
  // 2e-9 s step times the next derivative; the 4th is the chain's above).
  const double T = g.start_blend_time();
  const ReferenceSample a = sample_ok(g, T - 1e-9), c = sample_ok(g, T + 1e-9);
  const auto expect_continuous = [](const auto& x, const auto& y, const std::string& what) {
    for (int k = 0; k + 1 < x.cols(); ++k) {
      const double next = std::max(x.col(k + 1).cwiseAbs().maxCoeff(), 1.0);
      EXPECT_LT((x.col(k) - y.col(k)).cwiseAbs().maxCoeff(), 4e-9 * next) << what << " k " << k;
    }
  };
  for (int i = 0; i < 4; ++i) {
    const size_t ui = static_cast<size_t>(i);
    expect_continuous(a.p_di[ui], c.p_di[ui], "p_di");
    expect_continuous(a.e_di[ui], c.e_di[ui], "e_di");
    expect_continuous(a.T_ref[ui], c.T_ref[ui], "T_ref");
  }
}

TEST(StartBlend, DerivedTimeIsAPendulumPeriodOrSlowEnough) {
  // GIVEN start_blend_time 0 (derived) and Section V's 2.5 m cables
  // WHEN the generator is made
  // THEN the blend lasts at least one pendulum period 2 pi sqrt(l / g).
  const ReferenceGenerator g = make(start_blend_spec(0.0));
  EXPECT_GE(g.start_blend_time(), 2.0 * M_PI * std::sqrt(2.5 / 9.81) - 1e-12);
  EXPECT_LT(g.start_blend_time(), 20.0);
}

}  // namespace
}  // namespace cotrans
