// The order-0 shortcut of sin and cos in Expression::run (issue 6: the formation filter's
// derivative needs values only) against the full series evaluation it skips: the value must
// be the same double, at random arguments, for nested sin/cos expressions.
#include <random>
#include <string>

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

}  // namespace
}  // namespace cotrans
