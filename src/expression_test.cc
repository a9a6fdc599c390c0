#include "cotrans/expression.h"

#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include <boost/math/differentiation/autodiff.hpp>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "testing/alloc_guard.h"  // defines the counting allocator: this file only

namespace cotrans {
namespace {

using ::testing::HasSubstr;

constexpr int kOrder = 8;
using Derivs = std::array<double, kOrder + 1>;

Expression parse_ok(const std::string& text) {
  std::string error;
  auto e = Expression::parse(text, &error);
  EXPECT_TRUE(e.has_value()) << text << ": " << error;
  return e ? *e : *Expression::parse("0", nullptr);
}

Derivs eval_ok(const Expression& e, double t, int order = kOrder) {
  Derivs d{};
  const auto status = e.eval(t, order, d.data());
  EXPECT_TRUE(status.ok()) << e.text() << " at t = " << t << ": " << e.describe(status);
  return d;
}

double value(const std::string& text, double t = 0.0) { return eval_ok(parse_ok(text), t, 0)[0]; }

std::string parse_error(const std::string& text) {
  std::string error;
  EXPECT_FALSE(Expression::parse(text, &error).has_value()) << text;
  return error;
}

// Checks every derivative k + 1 against a fourth-order central difference of derivative k
// (itself exact from the series): by induction from the value, all orders are checked.
void expect_consistent_chain(const Expression& e, double t, double h, double rel_tol) {
  const Derivs d0 = eval_ok(e, t);
  const Derivs dp1 = eval_ok(e, t + h), dm1 = eval_ok(e, t - h);
  const Derivs dp2 = eval_ok(e, t + 2 * h), dm2 = eval_ok(e, t - 2 * h);
  for (int k = 0; k < kOrder; ++k) {
    const double fd = (-dp2[k] + 8 * dp1[k] - 8 * dm1[k] + dm2[k]) / (12 * h);
    const double scale = std::max({1.0, std::fabs(d0[k + 1]), std::fabs(d0[k]) / h * 1e-6});
    EXPECT_NEAR(d0[k + 1], fd, rel_tol * scale)
        << e.text() << " at t = " << t << ", derivative " << k + 1;
  }
}

TEST(Expression, EveryFunctionMatchesClosedFormDerivativesToOrder8) {
  // GIVEN each function applied to an affine argument, at random t
  // WHEN evaluated to order 8
  // THEN every derivative equals its closed form (chain rule of an affine inner function).
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.2, 1.4);
  const double a = 1.3, b = 0.4;
  for (int trial = 0; trial < 20; ++trial) {
    const double t = u(rng);
    const double x = a * t + b;
    const Derivs s = eval_ok(parse_ok("sin(1.3*t + 0.4)"), t);
    const Derivs c = eval_ok(parse_ok("cos(1.3*t + 0.4)"), t);
    const Derivs ex = eval_ok(parse_ok("exp(1.3*t + 0.4)"), t);
    const Derivs lg = eval_ok(parse_ok("log(1.3*t + 0.4)"), t);
    const Derivs sq = eval_ok(parse_ok("sqrt(1.3*t + 0.4)"), t);
    const Derivs p3 = eval_ok(parse_ok("(1.3*t + 0.4)^3"), t);
    const Derivs pr = eval_ok(parse_ok("(1.3*t + 0.4)^-2.5"), t);
    double ak = 1.0, fall_half = 1.0, fall_r = 1.0, fall3 = 1.0, fact = 1.0;
    for (int k = 0; k <= kOrder; ++k) {
      const double tol = 1e-11 * std::max(1.0, ak * 50 * fact);
      EXPECT_NEAR(s[k], ak * std::sin(x + k * std::numbers::pi / 2), tol) << k;
      EXPECT_NEAR(c[k], ak * std::cos(x + k * std::numbers::pi / 2), tol) << k;
      EXPECT_NEAR(ex[k], ak * std::exp(x), tol * std::exp(x)) << k;
      if (k == 0) {
        EXPECT_NEAR(lg[0], std::log(x), 1e-14);
      } else {
        // d^k/dx^k log x = (-1)^(k-1) (k-1)! / x^k
        EXPECT_NEAR(lg[k], ak * std::pow(-1.0, k - 1) * fact / k / std::pow(x, k),
                    tol * std::pow(x, -k)) << k;
      }
      EXPECT_NEAR(sq[k], ak * fall_half * std::pow(x, 0.5 - k), tol * std::pow(x, -k)) << k;
      EXPECT_NEAR(pr[k], ak * fall_r * std::pow(x, -2.5 - k), tol * std::pow(x, -2.5 - k)) << k;
      EXPECT_NEAR(p3[k], k <= 3 ? ak * fall3 * std::pow(x, 3 - k) : 0.0, tol) << k;
      fall_half *= 0.5 - k;
      fall_r *= -2.5 - k;
      fall3 *= 3 - k;
      ak *= a;
      fact *= k + 1;
    }
  }
}

TEST(Expression, TanAndTanhDerivativesMatchFiniteDifferencesToOrder8) {
  // GIVEN tan and tanh (no simple closed form for high derivatives) at random t
  // WHEN evaluated to order 8
  // THEN the value matches the library and each derivative matches a 4th-order central
  //      difference of the one below it.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 0.5);
  const Expression tn = parse_ok("tan(0.9*t + 0.1)");
  const Expression th = parse_ok("tanh(1.7*t - 0.3)");
  for (int trial = 0; trial < 10; ++trial) {
    const double t = u(rng);
    EXPECT_NEAR(eval_ok(tn, t)[0], std::tan(0.9 * t + 0.1), 1e-14);
    EXPECT_NEAR(eval_ok(th, t)[0], std::tanh(1.7 * t - 0.3), 1e-14);
    EXPECT_NEAR(eval_ok(tn, t)[1], 0.9 / std::pow(std::cos(0.9 * t + 0.1), 2), 1e-12);
    EXPECT_NEAR(eval_ok(th, t)[1], 1.7 * (1 - std::pow(std::tanh(1.7 * t - 0.3), 2)), 1e-12);
    expect_consistent_chain(tn, t, 1e-3, 1e-7);
    expect_consistent_chain(th, t, 1e-3, 1e-7);
  }
}

TEST(Expression, CompositionMatchesBoostAutodiffToOrder8) {
  // GIVEN a composition of every operation and function
  // WHEN evaluated to order 8 at random t
  // THEN each derivative equals Boost.Math's independent forward-mode result.
  namespace ad = boost::math::differentiation;
  const Expression e = parse_ok(
      "sin(t^2) * exp(-0.5*t) / (1 + t^2) + tanh(3*t) - log(2 + cos(t))^3"
      " + sqrt(4 + t^4) - tan(0.3*t) * 2^t + t^t - 1/(2 - t)^2");
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.3, 1.5);
  for (int trial = 0; trial < 10; ++trial) {
    const double t0 = u(rng);
    const auto t = ad::make_fvar<double, kOrder>(t0);
    const auto ref = sin(t * t) * exp(-0.5 * t) / (1.0 + t * t) + tanh(3.0 * t) -
                     pow(log(2.0 + cos(t)), 3) + sqrt(4.0 + pow(t, 4)) -
                     tan(0.3 * t) * exp(t * std::log(2.0)) + exp(t * log(t)) -
                     1.0 / ((2.0 - t) * (2.0 - t));
    const Derivs d = eval_ok(e, t0);
    for (int k = 0; k <= kOrder; ++k) {
      const double r = ref.derivative(static_cast<size_t>(k));
      EXPECT_NEAR(d[k], r, 1e-10 * std::max(1.0, std::fabs(r))) << "t = " << t0 << ", k = " << k;
    }
  }
}

TEST(Expression, IntegerPowersAreExactForNegativeAndZeroBases) {
  // GIVEN integer constant exponents WHEN the base is negative or zero
  // THEN value and derivatives are the exact polynomial ones (no exp(n log a) path).
  const Derivs c = eval_ok(parse_ok("t^3"), -2.0);
  EXPECT_EQ(c[0], -8.0);
  EXPECT_EQ(c[1], 12.0);
  EXPECT_EQ(c[2], -12.0);
  EXPECT_EQ(c[3], 6.0);
  EXPECT_EQ(c[4], 0.0);
  const Derivs z = eval_ok(parse_ok("t^2"), 0.0);
  EXPECT_EQ(z[0], 0.0);
  EXPECT_EQ(z[1], 0.0);
  EXPECT_EQ(z[2], 2.0);
  EXPECT_EQ(z[3], 0.0);
  const Derivs inv = eval_ok(parse_ok("t^-2"), -0.5);
  EXPECT_DOUBLE_EQ(inv[0], 4.0);
  EXPECT_DOUBLE_EQ(inv[1], 16.0);   // -2 t^-3
  EXPECT_DOUBLE_EQ(inv[2], 96.0);   // 6 t^-4
  EXPECT_EQ(value("(-2)^3"), -8.0);
  EXPECT_EQ(value("t^0", 0.0), 1.0);
}

TEST(Expression, PrecedenceAndAssociativity) {
  // GIVEN expressions that differ only in precedence WHEN evaluated THEN the grammar's
  // order holds: ^ right-assoc above unary minus above * / above + -, all else left-assoc.
  EXPECT_EQ(value("-t^2", 3.0), -9.0);
  EXPECT_EQ(value("(-t)^2", 3.0), 9.0);
  EXPECT_EQ(value("-2^2"), -4.0);
  EXPECT_EQ(value("2^3^2"), 512.0);
  EXPECT_EQ(value("2^-1"), 0.5);
  EXPECT_EQ(value("1 - 2 - 3"), -4.0);
  EXPECT_EQ(value("8 / 4 / 2"), 1.0);
  EXPECT_EQ(value("2*3 + 4*5"), 26.0);
  EXPECT_EQ(value("2*-3"), -6.0);
  EXPECT_EQ(value("--3"), 3.0);
  EXPECT_EQ(value("+3 - -t", 1.0), 4.0);
  EXPECT_EQ(value("t - 1 - t", 5.0), -1.0);
  EXPECT_EQ(value("6 / t * 2", 3.0), 4.0);
  EXPECT_DOUBLE_EQ(value("pi"), std::numbers::pi);
  EXPECT_DOUBLE_EQ(value("2*pi*t", 0.5), std::numbers::pi);
  EXPECT_EQ(value("1e-3"), 1e-3);
  EXPECT_EQ(value(".5 + 2.5E+2"), 250.5);
  EXPECT_EQ(value("  ( ( t ) )  ", 7.0), 7.0);
}

TEST(Expression, SectionVReferenceDerivatives) {
  // GIVEN Section V's z_dL = -0.2 t + 0.01 sin(25 t) - 1.5
  // WHEN evaluated to order 6 THEN the derivatives are the hand-differentiated ones.
  const Expression z = parse_ok("-0.2*t + 0.01*sin(25*t) - 1.5");
  const double t = 1.234;
  std::array<double, 7> d{};
  ASSERT_TRUE(z.eval(t, 6, d.data()).ok());
  EXPECT_NEAR(d[0], -0.2 * t + 0.01 * std::sin(25 * t) - 1.5, 1e-15);
  EXPECT_NEAR(d[1], -0.2 + 0.25 * std::cos(25 * t), 1e-14);
  EXPECT_NEAR(d[2], -6.25 * std::sin(25 * t), 1e-13);
  EXPECT_NEAR(d[6], -0.01 * std::pow(25, 6) * std::sin(25 * t), 1e-6);
  EXPECT_FALSE(z.is_constant());
  EXPECT_TRUE(parse_ok("2*sin(pi/6) + 1").is_constant());
}

TEST(Expression, ParseErrorsNameTheColumnAndWhatWasExpected) {
  // GIVEN malformed texts WHEN parsed THEN parse fails with a message naming where and what.
  EXPECT_EQ(parse_error("2 + sine(t)"),
            "unknown function 'sine' at column 5; known: sin cos tan exp log sqrt tanh");
  EXPECT_THAT(parse_error("x + 1"), HasSubstr("unknown name 'x' at column 1"));
  EXPECT_THAT(parse_error(""), HasSubstr("empty expression"));
  EXPECT_THAT(parse_error("   "), HasSubstr("empty expression"));
  EXPECT_THAT(parse_error("1 +"), HasSubstr("unexpected end of expression at column 4"));
  EXPECT_THAT(parse_error("(t + 1"), HasSubstr("expected ')' at column 7 to close the '(' at column 1"));
  EXPECT_THAT(parse_error("sin t"), HasSubstr("expected '(' after function 'sin' at column 5"));
  EXPECT_THAT(parse_error("sin(t"), HasSubstr("expected ')' at column 6"));
  EXPECT_THAT(parse_error("2t"), HasSubstr("malformed number '2t' at column 1"));
  EXPECT_THAT(parse_error("t t"), HasSubstr("unexpected 't' at column 3"));
  EXPECT_THAT(parse_error("t)"), HasSubstr("unexpected ')' at column 2"));
  EXPECT_THAT(parse_error("1e"), HasSubstr("malformed number '1e' at column 1"));
  EXPECT_THAT(parse_error("1.2.3"), HasSubstr("malformed number"));
  EXPECT_THAT(parse_error("2 * # 3"), HasSubstr("at column 5, found '#'"));
  EXPECT_THAT(parse_error("* 3"), HasSubstr("expected a number, 't', 'pi', a function or '(' at column 1"));
  EXPECT_THAT(parse_error(std::string(300, '(') + "t" + std::string(300, ')')),
              HasSubstr("nested too deeply"));
}

TEST(Expression, ConstantDomainFaultsAreParseErrors) {
  // GIVEN constant subexpressions outside their domain WHEN parsed THEN parse fails saying so.
  EXPECT_THAT(parse_error("t + log(-1)"), HasSubstr("log of a non-positive value (-1) at column 5"));
  EXPECT_THAT(parse_error("sqrt(-4)"), HasSubstr("sqrt of a negative value"));
  EXPECT_THAT(parse_error("t / (2 - 2)"), HasSubstr("division by zero at column 3"));
  EXPECT_THAT(parse_error("(-8)^(1/3)"), HasSubstr("non-integer power"));
  EXPECT_THAT(parse_error("exp(1000)"), HasSubstr("overflows"));
}

TEST(Expression, DomainFaultsAtRunTimeAreReportedNotNaN) {
  // GIVEN expressions evaluated outside their domain
  // WHEN evaluated THEN the status names the fault, the column and the operand.
  struct Case {
    const char* text;
    double t;
    Expression::Fault fault;
    int column;
  };
  using F = Expression::Fault;
  const Case cases[] = {
      {"log(t - 1)", 0.5, F::kLogNonPositive, 1},
      {"1 + sqrt(t)", -1.0, F::kSqrtNegative, 5},
      {"sqrt(t)", 0.0, F::kSqrtZero, 1},
      {"1 / t", 0.0, F::kDivisionByZero, 3},
      {"sin(t) / t", 0.0, F::kDivisionByZero, 8},
      {"t^-1", 0.0, F::kDivisionByZero, 2},
      {"t^0.5", -1.0, F::kPowNegativeBase, 2},
      {"t^1.5", 0.0, F::kPowZeroBase, 2},
      {"(t - 1)^t", 0.5, F::kPowNonPositiveBase, 8},
      {"exp(t)", 800.0, F::kNonFinite, 1},
  };
  for (const Case& c : cases) {
    const Expression e = parse_ok(c.text);
    Derivs d{};
    const auto status = e.eval(c.t, 3, d.data());
    EXPECT_EQ(status.fault, c.fault) << c.text;
    EXPECT_EQ(status.column, c.column) << c.text;
    EXPECT_THAT(e.describe(status), HasSubstr(std::string("of '") + c.text + "'"));
  }
  const Expression lg = parse_ok("log(t - 1)");
  Derivs d{};
  EXPECT_EQ(lg.describe(lg.eval(0.5, 2, d.data())),
            "log of a non-positive value (-0.5) at column 1 of 'log(t - 1)'");
  // sqrt at 0 is fine when no derivative is asked for.
  EXPECT_TRUE(parse_ok("sqrt(t)").eval(0.0, 0, d.data()).ok());
  EXPECT_EQ(parse_ok("t").eval(0.0, Expression::kMaxOrder + 1, d.data()).fault,
            F::kOrderOutOfRange);
}

TEST(Expression, EvaluationDoesNotAllocate) {
  // GIVEN a parsed expression WHEN evaluated many times THEN no heap allocation happens.
  const Expression e = parse_ok("0.2*t - 0.35 + 3.5*sin(0.15*t)^2 / (1 + t^2) + 2^t");
  std::array<double, Expression::kMaxOrder + 1> d{};
  ASSERT_TRUE(testing::allocation_counter_works());
  bool ok = true;
  const long n = testing::count_allocations([&] {
    for (int i = 0; i < 1000; ++i) ok = ok && e.eval(0.01 * i, Expression::kMaxOrder, d.data()).ok();
  });
  EXPECT_TRUE(ok);
  EXPECT_EQ(n, 0);
}

TEST(Expression, TooManyEvaluationSlotsIsAParseError) {
  // GIVEN a right-nested chain needing more than kMaxStack slots WHEN parsed THEN it fails.
  std::string text = "t";
  for (int i = 0; i < Expression::kMaxStack + 2; ++i) text = "t*(t+" + text + ")";
  EXPECT_THAT(parse_error(text), HasSubstr("evaluation slots"));
  std::string ok = "t";
  for (int i = 0; i < 10; ++i) ok = "t*(t+" + ok + ")";
  EXPECT_TRUE(Expression::parse(ok, nullptr).has_value());
}

}  // namespace
}  // namespace cotrans
