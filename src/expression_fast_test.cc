// The optimised paths of Expression::eval_taylor() (sparse series: constants carry one
// coefficient, affine terms two; sin/cos of an affine argument by their one-term recurrence;
// the order-0 value interpreter; the fault-locating second pass) checked by properties of
// the series themselves: the value alone is the series' first coefficient, a lower order is
// exactly the leading part of a higher one, every coefficient of closed forms (sin, cos,
// exp, log, powers, polynomials, rational functions) to kMaxOrder, every derivative the
// derivative of the one below it, and a fault reported the same at every order.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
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

// Taylor coefficients a[k] = f^(k)(t) / k! of closed forms, for k = 0..kMaxOrder.
struct ClosedForm {
  std::string text;
  std::function<double(double t, int k)> coefficient;
};

double factorial(int k) {
  double f = 1.0;
  for (int j = 2; j <= k; ++j) f *= j;
  return f;
}

std::vector<ClosedForm> closed_forms() {
  const double a = 0.7, b = -0.4, r = 1.5;
  return {
      // sin(a t + b): a^k sin(a t + b + k pi / 2) / k!  (and cos likewise)
      {"sin(0.7*t - 0.4)", [=](double t, int k) {
         return std::pow(a, k) * std::sin(a * t + b + k * M_PI / 2) / factorial(k); }},
      {"cos(0.7*t - 0.4)", [=](double t, int k) {
         return std::pow(a, k) * std::cos(a * t + b + k * M_PI / 2) / factorial(k); }},
      {"exp(0.7*t - 0.4)", [=](double t, int k) {
         return std::pow(a, k) * std::exp(a * t + b) / factorial(k); }},
      // 3 t^3 - 2 t + 5: coefficients of the polynomial shifted to t
      {"3*t^3 - 2*t + 5", [](double t, int k) {
         switch (k) {
           case 0: return 3 * t * t * t - 2 * t + 5;
           case 1: return 9 * t * t - 2;
           case 2: return 9 * t;
           case 3: return 3.0;
           default: return 0.0;
         } }},
      {"(t - 1)*(t + 2)", [](double t, int k) {
         return k == 0 ? (t - 1) * (t + 2) : k == 1 ? 2 * t + 1 : k == 2 ? 1.0 : 0.0; }},
      // 1 / (1 + t^2)... the geometric series of 1 / (2 + t): (-1)^k / (2 + t)^(k + 1)
      {"1/(2 + t)", [](double t, int k) { return std::pow(-1.0, k) / std::pow(2 + t, k + 1); }},
      // log(2 + t): (-1)^(k+1) / (k (2 + t)^k) for k >= 1
      {"log(2 + t)", [](double t, int k) {
         return k == 0 ? std::log(2 + t) : std::pow(-1.0, k + 1) / (k * std::pow(2 + t, k)); }},
      // (2 + t)^r: C(r, k) (2 + t)^(r - k)
      {"(2 + t)^1.5", [=](double t, int k) {
         double c = 1.0;
         for (int j = 0; j < k; ++j) c *= (r - j) / (j + 1);
         return c * std::pow(2 + t, r - k); }},
      {"sqrt(2 + t)", [](double t, int k) {
         double c = 1.0;
         for (int j = 0; j < k; ++j) c *= (0.5 - j) / (j + 1);
         return c * std::pow(2 + t, 0.5 - k); }},
      // sin(t)^2 = (1 - cos(2 t)) / 2
      {"sin(t)^2", [](double t, int k) {
         const double c = -std::pow(2.0, k) * std::cos(2 * t + k * M_PI / 2) / (2 * factorial(k));
         return k == 0 ? 0.5 + c : c; }},
      // 2^t = exp(t log 2)
      {"2^t", [](double t, int k) {
         return std::pow(std::log(2.0), k) * std::pow(2.0, t) / factorial(k); }},
  };
}

TEST(ExpressionFast, CoefficientsOfClosedFormsToEveryOrder) {
  // GIVEN closed forms on constant, affine and general series
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(-1.5, 3.0);
  int checked = 0;
  for (const ClosedForm& c : closed_forms()) {
    std::string err;
    const auto e = Expression::parse(c.text, &err);
    ASSERT_TRUE(e) << c.text << ": " << err;
    for (int trial = 0; trial < 20; ++trial) {
      const double t = u(rng);
      // WHEN evaluated at a random t to kMaxOrder
      double out[Expression::kMaxOrder + 1];
      ASSERT_TRUE(e->eval_taylor(t, Expression::kMaxOrder, out).ok()) << c.text;
      // THEN every coefficient is the closed form's, to rounding
      for (int k = 0; k <= Expression::kMaxOrder; ++k) {
        const double want = c.coefficient(t, k);
        EXPECT_NEAR(out[k], want, 1e-12 * std::max(1.0, std::fabs(want)))
            << c.text << " at t = " << t << ", coefficient " << k;
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 11 * 20 * (Expression::kMaxOrder + 1));
}

TEST(ExpressionFast, LowerOrdersAreExactlyTheLeadingCoefficients) {
  // GIVEN expressions using every operation on constant, affine and general series
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> u(-8.0, 8.0);
  int compared = 0, faults = 0;
  for (const std::string& text : operation_cases()) {
    std::string err;
    const auto e = Expression::parse(text, &err);
    ASSERT_TRUE(e) << text << ": " << err;
    for (int trial = 0; trial < 40; ++trial) {
      const double t = trial == 0 ? 0.0 : u(rng);
      double full[Expression::kMaxOrder + 1];
      const Expression::EvalStatus sf = e->eval_taylor(t, Expression::kMaxOrder, full);
      for (int order = 0; order < Expression::kMaxOrder; ++order) {
        // WHEN evaluated to each lower order (order 0 by the value interpreter)
        double low[Expression::kMaxOrder + 1];
        const Expression::EvalStatus sl = e->eval_taylor(t, order, low);
        // THEN a fault at order >= 1 is the full order's fault (kind, column, operand), and
        //      a result is the full result's leading coefficients, bit for bit
        //      (an overflow may appear only in the higher coefficients)
        if (order >= 1 && sf.fault != Expression::Fault::kNonFinite) {
          ASSERT_EQ(sl.fault, sf.fault) << text << " at t = " << t << ", order " << order;
          EXPECT_EQ(sl.column, sf.column) << text << " at t = " << t;
          if (std::isfinite(sf.argument)) {
            EXPECT_EQ(sl.argument, sf.argument) << text;
          }
        }
        if (!sl.ok() || !sf.ok()) {
          ++faults;
          continue;
        }
        for (int k = 0; k <= order; ++k) {
          EXPECT_EQ(low[k], full[k]) << text << " at t = " << t << ", order " << order
                                     << ", coefficient " << k;
        }
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 25000);
  EXPECT_GT(faults, 100);  // the domain-fault cases were exercised
}

TEST(ExpressionFast, EveryDerivativeIsTheDerivativeOfTheOneBelow) {
  // GIVEN the operation cases at random times inside their domains
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(2.5, 6.0);  // clear of the cases' faults near 0..2
  constexpr int n = 8;
  const double h = 2e-4;
  int checked = 0;
  for (const std::string& text : operation_cases()) {
    if (text == "exp(100*t)" || text == "tan(t)") continue;  // overflow; poles in (2.5, 6)
    const auto e = Expression::parse(text, nullptr);
    ASSERT_TRUE(e) << text;
    for (int trial = 0; trial < 5; ++trial) {
      const double t = u(rng);
      // WHEN the derivatives are evaluated at t and at t +- h, t +- 2h
      double d[5][n + 1];
      bool ok = true;
      for (int j = 0; j < 5; ++j) ok = ok && e->eval(t + (j - 2) * h, n, d[j]).ok();
      ASSERT_TRUE(ok) << text << " at t = " << t;
      // THEN derivative k + 1 is the 4th-order central difference of derivative k
      for (int k = 0; k < n; ++k) {
        const double fd = (-d[4][k] + 8 * d[3][k] - 8 * d[1][k] + d[0][k]) / (12 * h);
        const double scale = std::max({1.0, std::fabs(d[2][k + 1]), std::fabs(d[2][k])});
        EXPECT_NEAR(d[2][k + 1], fd, 2e-6 * scale) << text << " at t = " << t << ", k " << k;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 2000);
}

TEST(ExpressionFast, OverflowIsLocatedAtTheOperationAtEveryOrder) {
  // GIVEN exp(100 t) + t, which overflows at t = 8 in the exp (column 1), and
  //       1 + tan(t) at its pole's float neighbour (finite but huge: no fault)
  std::string err;
  const auto e = Expression::parse("exp(100*t) + t", &err);
  ASSERT_TRUE(e) << err;
  for (int order : {0, 1, 4, Expression::kMaxOrder}) {
    // WHEN evaluated at each order
    double out[Expression::kMaxOrder + 1];
    const Expression::EvalStatus s = e->eval_taylor(8.0, order, out);
    // THEN the fault is the non-finite exp at its column, with its value
    EXPECT_EQ(s.fault, Expression::Fault::kNonFinite) << "order " << order;
    EXPECT_EQ(s.column, 1) << "order " << order;
    EXPECT_TRUE(std::isinf(s.argument)) << "order " << order;
  }
  double v[2];
  EXPECT_TRUE(Expression::parse("1 + tan(t)", &err)->eval_taylor(M_PI / 2, 1, v).ok());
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
