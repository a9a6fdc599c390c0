// The order-0 shortcut of sin and cos in Expression::run (the formation filter's
// derivative needs values only) against the full series evaluation it skips: the value must
// be the same double, at random arguments, for nested sin/cos expressions. And the optimised
// eval_taylor() (sparse series, sin/cos of an affine argument by their one-term recurrence,
// the order-0 value interpreter) against the general interpreter it was optimised from
// (eval_taylor_straightforward()): every coefficient at every order 0..kMaxOrder, at random
// times, for expressions using every operation, equal to 1e-12 relative (in fact to the
// last bit), and the same domain faults.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "cotrans/expression.h"

namespace cotrans {
namespace {

TEST(ExpressionFast, OrderZeroSinCosEqualsTheSeriesValue) {
  // GIVEN expressions with sin and cos at several depths
  const char* texts[] = {"3.5*sin(0.15*t)", "-0.2*t + 0.01*sin(25*t) - 1.5", "cos(t)^2 + sin(t)",
                         "sin(cos(0.3*t) + 1) * cos(sin(2*t))", "exp(-t/10)*cos(3*t - 1)"};
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  int checked = 0;
  for (const char* text : texts) {
    std::string err;
    const auto e = Expression::parse(text, &err);
    ASSERT_TRUE(e) << err;
    for (int k = 0; k < 200; ++k) {
      const double t = u(rng);
      // WHEN it is evaluated for its value alone and as a series to order 6
      double v0 = 0.0, series[7];
      ASSERT_TRUE(e->eval_taylor(t, 0, &v0).ok());
      ASSERT_TRUE(e->eval_taylor(t, 6, series).ok());
      // THEN the value is the series' first coefficient, to the last bit
      EXPECT_EQ(v0, series[0]) << text << " at t = " << t;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 1000);
}

TEST(ExpressionFast, OrderZeroValueIsTheFunction) {
  // GIVEN sin and cos of t; WHEN evaluated at order 0; THEN they are std::sin and std::cos
  // (the shortcut cannot swap the two: this check would fail)
  std::string err;
  const auto s = Expression::parse("sin(t)", &err), c = Expression::parse("cos(t)", &err);
  ASSERT_TRUE(s && c);
  double vs = 0.0, vc = 0.0;
  ASSERT_TRUE(s->eval_taylor(0.7, 0, &vs).ok());
  ASSERT_TRUE(c->eval_taylor(0.7, 0, &vc).ok());
  EXPECT_EQ(vs, std::sin(0.7));
  EXPECT_EQ(vc, std::cos(0.7));
}

// Expressions covering every operation of the interpreter, on constant, affine and general
// series (the sparse path's three cases), with faults possible at some t.
const std::vector<std::string>& operation_cases() {
  static const std::vector<std::string> texts = {
      "0.2*t - 0.35", "3.5*sin(0.15*t)", "-0.2*t + 0.01*sin(25*t) - 1.5", "t", "-t", "-(2*t)",
      "1 - t", "2 - sin(t)", "t/3", "3/t", "3/(t*t + 1)", "t*t", "t*t*t - 2*t", "(t + 1)*(2 - t)",
      "sin(t)*cos(0.5*t)", "(1 + t)*sin(t)", "sin(t)/cos(t)", "t / (1 + sin(t)^2)",
      "cos(2*t + 1)", "cos(t^2)", "sin(0.3*t)^2 + cos(0.3*t)^2", "t^2", "t^3 - t^2",
      "(t + 1)^-2", "(2*t)^-3", "t^0", "(t^2 + 1)^0.5", "(t^2 + 1)^-1.5", "t^0.5",
      "2^t", "t^t", "(1 + t^2)^sin(t)", "exp(-t/10)*cos(3*t - 1)", "exp(0.1*t)", "log(t)",
      "log(1 + t^2)", "sqrt(t)", "sqrt(1 + t^2)", "tan(0.1*t)", "tanh(t - 1)",
      "sin(cos(0.3*t) + 1) * cos(sin(2*t))", "t - t", "0*t", "(t - t)*sin(t)",
      "sin(0*t + 1)", "1/(t - t + 1)", "-(t + 2)/-(3 - t)", "tan(t)", "log(t - 1)",
      "sqrt(t - 2)", "(t - 1)^0.5", "(t - 3)^-1", "1/(t - 2)", "exp(100*t)"};
  return texts;
}

// |a - b| / max(|b|, tiny) over the coefficients, 0 when bit-identical; INFINITY when only
// one is finite.
double coefficient_error(const double* a, const double* b, int n) {
  double worst = 0.0;
  for (int k = 0; k <= n; ++k) {
    if (std::isfinite(a[k]) != std::isfinite(b[k])) return INFINITY;
    if (!std::isfinite(b[k]) || a[k] == b[k]) continue;
    worst = std::max(worst, std::fabs(a[k] - b[k]) / std::max(std::fabs(b[k]), 1e-300));
  }
  return worst;
}

TEST(ExpressionFast, OptimisedEvaluationEqualsTheGeneralInterpreter) {
  // GIVEN expressions using every operation on constant, affine and general series
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(-8.0, 8.0);
  int compared = 0, faults = 0, bit_identical = 0;
  double worst = 0.0;
  for (const std::string& text : operation_cases()) {
    std::string err;
    const auto e = Expression::parse(text, &err);
    ASSERT_TRUE(e) << text << ": " << err;
    for (int trial = 0; trial < 40; ++trial) {
      const double t = trial == 0 ? 0.0 : u(rng);
      for (int order = 0; order <= Expression::kMaxOrder; ++order) {
        // WHEN both evaluations run at a random t to each order
        double fast[Expression::kMaxOrder + 1], ref[Expression::kMaxOrder + 1];
        const Expression::EvalStatus sf = e->eval_taylor(t, order, fast);
        const Expression::EvalStatus sr = e->eval_taylor_straightforward(t, order, ref);
        // THEN they agree on the fault (kind, column, argument) or on every coefficient
        ASSERT_EQ(sf.fault, sr.fault) << text << " at t = " << t << ", order " << order;
        if (!sr.ok()) {
          EXPECT_EQ(sf.column, sr.column) << text << " at t = " << t;
          if (std::isfinite(sr.argument)) {
            EXPECT_EQ(sf.argument, sr.argument) << text;
          }
          ++faults;
          continue;
        }
        const double d = coefficient_error(fast, ref, order);
        EXPECT_LE(d, 1e-12) << text << " at t = " << t << ", order " << order;
        worst = std::max(worst, d);
        bit_identical += d == 0.0;
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 30000);
  EXPECT_GT(faults, 100);  // the domain-fault cases were exercised
  std::printf("  %d evaluations compared (%d bit-identical), %d faults, worst relative "
              "difference %.3g\n", compared, bit_identical, faults, worst);
}

TEST(ExpressionFast, TheComparisonDetectsADifference) {
  // GIVEN the paper's fast axis evaluated by both interpreters at t and t + 1e-12
  std::string err;
  const auto e = Expression::parse("-0.2*t + 0.01*sin(25*t) - 1.5", &err);
  ASSERT_TRUE(e) << err;
  double a[7], b[7];
  ASSERT_TRUE(e->eval_taylor(3.0, 6, a).ok());
  ASSERT_TRUE(e->eval_taylor_straightforward(3.0 + 1e-12, 6, b).ok());
  // WHEN compared as above, THEN the difference shows above 1e-12
  EXPECT_GT(coefficient_error(a, b, 6), 1e-12);
}

TEST(ExpressionFast, SparsePathsLeaveNoStaleCoefficients) {
  // GIVEN an affine expression evaluated to order 8 after a general one filled a buffer
  std::string err;
  const auto g = Expression::parse("exp(t)", &err), a = Expression::parse("2*t + 1", &err);
  ASSERT_TRUE(g && a);
  double out[9];
  ASSERT_TRUE(g->eval_taylor(1.0, 8, out).ok());
  // WHEN the affine one is evaluated into the same buffer
  ASSERT_TRUE(a->eval_taylor(1.0, 8, out).ok());
  // THEN its coefficients beyond the first two are exactly zero
  EXPECT_EQ(out[0], 3.0);
  EXPECT_EQ(out[1], 2.0);
  for (int k = 2; k <= 8; ++k) EXPECT_EQ(out[k], 0.0) << k;
}

}  // namespace
}  // namespace cotrans
