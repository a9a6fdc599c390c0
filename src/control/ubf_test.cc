// Tests of the universal barrier functions (15), their partials, the removable 0/0 forms,
// Lemma 1, and the dual numbers used for exact time derivatives.
#include "cotrans/control/ubf.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "control/dual.h"

namespace cotrans {
namespace {

// 4th-order central difference of f at x.
template <class F>
double fd(F&& f, double x, double h) {
  return (-f(x + 2 * h) + 8 * f(x + h) - 8 * f(x - h) + f(x - 2 * h)) / (12 * h);
}

TEST(Ubf, UpperPartialsMatchFiniteDifferences) {
  // GIVEN random points strictly inside the one-sided constraint 0 <= d < Omega
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const double Omega = 0.1 + 8.0 * U(rng);
    const double d = 0.95 * Omega * U(rng);
    const double h = 1e-4 * Omega;
    // WHEN the analytic partials are compared with finite differences of eta of (15)
    const auto u = ubf::upper(d, Omega);
    const auto eta_d = [&](double x) { return ubf::upper(x, Omega).eta; };
    const auto eta_O = [&](double x) { return ubf::upper(d, x).eta; };
    const auto deta_dd_d = [&](double x) { return ubf::upper(x, Omega).deta_dd; };
    const auto deta_dd_O = [&](double x) { return ubf::upper(d, x).deta_dd; };
    const auto deta_dO_O = [&](double x) { return ubf::upper(d, x).deta_dOmega; };
    const double scale = 1.0 + std::abs(u.d2eta_dd2) * Omega;
    // THEN they agree to the accuracy of the difference
    EXPECT_NEAR(u.eta, Omega * d / (Omega - d), 1e-14 * (1 + u.eta));
    EXPECT_NEAR(u.deta_dd, fd(eta_d, d, h), 1e-6 * scale);
    EXPECT_NEAR(u.deta_dOmega, fd(eta_O, Omega, h), 1e-6 * scale);
    EXPECT_NEAR(u.d2eta_dd2, fd(deta_dd_d, d, h), 1e-5 * scale);
    EXPECT_NEAR(u.d2eta_dddOmega, fd(deta_dd_O, Omega, h), 1e-5 * scale);
    EXPECT_NEAR(u.d2eta_dOmega2, fd(deta_dO_O, Omega, h), 1e-5 * scale);
  }
}

TEST(Ubf, UpperGoesToInfinityAtTheBoundAndVanishesAtZero) {
  // GIVEN a bound Omega
  const double Omega = 0.7;
  // WHEN d approaches Omega from inside, and d = 0
  // THEN eta grows without bound (V_eL = eta^2 / 2 too) and eta(0) = 0, d eta/d d > 0
  double prev = 0.0;
  for (double gap = 1e-1; gap > 1e-12; gap *= 0.1) {
    const double eta = ubf::upper(Omega - gap, Omega).eta;
    EXPECT_GT(eta, prev);
    prev = eta;
  }
  EXPECT_GT(prev, 1e10);
  EXPECT_EQ(ubf::upper(0.0, Omega).eta, 0.0);
  EXPECT_GT(ubf::upper(0.0, Omega).deta_dd, 0.0);
  EXPECT_TRUE(ubf::inside_upper(Omega * 0.999, Omega));
  EXPECT_FALSE(ubf::inside_upper(Omega, Omega));
}

TEST(Ubf, TwoSidedPartialsMatchFiniteDifferences) {
  // GIVEN random points strictly inside -Omega_W < x < Omega_H
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const double OH = 0.1 + 2.0 * U(rng), OW = 0.1 + 2.0 * U(rng);
    const double x = -0.95 * OW + 0.95 * (OH + OW) * U(rng);
    const double h = 1e-5 * std::min(OH, OW);
    const auto u = ubf::two_sided(x, OH, OW);
    // WHEN compared with finite differences of eta_eij of (15)
    const double scale = 1.0 + std::abs(u.deta_dx) * (1.0 + 1.0 / std::min(OH - x, OW + x));
    // THEN they agree
    EXPECT_NEAR(u.eta, OH * OW * x / ((OH - x) * (OW + x)), 1e-13 * (1 + std::abs(u.eta)));
    EXPECT_NEAR(u.deta_dx, fd([&](double y) { return ubf::two_sided(y, OH, OW).eta; }, x, h),
                1e-6 * scale);
    EXPECT_NEAR(u.deta_dOmegaH,
                fd([&](double y) { return ubf::two_sided(x, y, OW).eta; }, OH, h), 1e-6 * scale);
    EXPECT_NEAR(u.deta_dOmegaW,
                fd([&](double y) { return ubf::two_sided(x, OH, y).eta; }, OW, h), 1e-6 * scale);
    EXPECT_GT(u.deta_dx, 0.0);  // eta_eij is increasing in d_eij
  }
}

TEST(Ubf, TwoSidedLimitsAtBothBounds) {
  // GIVEN asymmetric bounds
  const double OH = 2.0, OW = 1.8;
  // WHEN x -> Omega_H from below and x -> -Omega_W from above
  // THEN eta -> +inf and -inf respectively; eta = 0 iff x = 0 and sign(eta) = sign(x)
  EXPECT_GT(ubf::two_sided(OH - 1e-10, OH, OW).eta, 1e9);
  EXPECT_LT(ubf::two_sided(-OW + 1e-10, OH, OW).eta, -1e9);
  EXPECT_EQ(ubf::two_sided(0.0, OH, OW).eta, 0.0);
  EXPECT_GT(ubf::two_sided(0.3, OH, OW).eta, 0.0);
  EXPECT_LT(ubf::two_sided(-0.3, OH, OW).eta, 0.0);
  EXPECT_FALSE(ubf::inside_two_sided(OH, OH, OW));
  EXPECT_FALSE(ubf::inside_two_sided(-OW, OH, OW));
  EXPECT_TRUE(ubf::inside_two_sided(0.0, OH, OW));
}

TEST(Ubf, RemovableFormsEqualThePrintedQuotientsAndAreFiniteAtZero) {
  // GIVEN points with d > 0, where the printed quotients are defined
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 100; ++k) {
    const double Omega = 0.2 + 7.0 * U(rng), d = 1e-3 + 0.9 * Omega * U(rng);
    const double Omega_dot = -3.0 * U(rng), K = 0.5 + 3.0 * U(rng);
    const auto u = ubf::upper(d, Omega);
    // WHEN the simplified forms are compared with the quotients of (18), (21), (80)
    // THEN they are equal
    EXPECT_NEAR(ubf::eta_deta_dd_over_d(d, Omega), u.eta * u.deta_dd / d,
                1e-12 * u.eta * u.deta_dd / d);
    const double printed = (-u.deta_dOmega * Omega_dot - K * u.eta) / (u.deta_dd * d);
    EXPECT_NEAR(ubf::alpha_gain(d, Omega, Omega_dot, K), printed, 1e-12 * (1 + std::abs(printed)));
    EXPECT_NEAR(ubf::eta_deta_dOmega(d, Omega), u.eta * u.deta_dOmega,
                1e-12 * (1 + std::abs(u.eta * u.deta_dOmega)));
  }
  // AND at d = 0 they are finite, with the limits 1, -K and 0
  EXPECT_DOUBLE_EQ(ubf::eta_deta_dd_over_d(0.0, 3.0), 1.0);
  EXPECT_DOUBLE_EQ(ubf::alpha_gain(0.0, 3.0, -1.0, 2.0), -2.0);
  EXPECT_DOUBLE_EQ(ubf::eta_deta_dOmega(0.0, 3.0), 0.0);
}

TEST(Ubf, Lemma1Bounds) {
  // GIVEN random z (including 0 and huge values) and eps > 0
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int k = 0; k < 1000; ++k) {
    const double z = std::pow(10.0, 4.0 * U(rng)) * U(rng);
    const double eps = std::pow(10.0, 2.0 * U(rng));
    // WHEN |z| - z^2 / sqrt(z^2 + eps^2) is formed
    const double gap = std::abs(z) - ubf::lemma1(z * z, eps);
    // THEN 0 <= gap < eps (Lemma 1)
    EXPECT_GE(gap, -1e-15 * std::abs(z));
    EXPECT_LT(gap, eps);
  }
  EXPECT_EQ(ubf::lemma1(0.0, 0.1), 0.0);
}

TEST(Dual, ArithmeticGivesExactTimeDerivatives) {
  // GIVEN f(t) = sqrt(a(t)) * b(t) / (c(t) - a(t)) with a, b, c smooth
  auto a = [](double t) { return 1.0 + 0.5 * std::sin(t); };
  auto b = [](double t) { return std::exp(0.3 * t); };
  auto c = [](double t) { return 4.0 + t * t; };
  auto f = [&](double t) { return std::sqrt(a(t)) * b(t) / (c(t) - a(t)); };
  const double t = 0.7;
  // WHEN it is evaluated in dual numbers seeded with the derivatives of a, b, c
  const Dual A(a(t), 0.5 * std::cos(t)), B(b(t), 0.3 * b(t)), C(c(t), 2 * t);
  const Dual F = sqrt(A) * B / (C - A);
  // THEN the value is f(t) and the derivative matches a finite difference
  EXPECT_DOUBLE_EQ(F.v, f(t));
  EXPECT_NEAR(F.d, fd(f, t, 1e-3), 1e-10);
  // AND the one-sided barrier in duals differentiates like its partials say
  const Dual d(0.4, 0.9), Om(2.0, -0.3);
  const auto u = ubf::upper(d, Om);
  const auto ud = ubf::upper(d.v, Om.v);
  EXPECT_NEAR(u.eta.d, ud.deta_dd * d.d + ud.deta_dOmega * Om.d, 1e-14);
}

TEST(Dual, VectorNormAtZeroHasZeroDerivative) {
  // GIVEN e = 0 with a non-zero rate
  const Vec3D e = make_dual(Eigen::Vector3d::Zero(), Eigen::Vector3d(1.0, 2.0, 3.0));
  // WHEN its norm is formed and multiplies e (as in (18))
  const Dual n = sqrt(e.squaredNorm());
  const Vec3D p = e * n;
  // THEN everything is finite and the product's derivative is the exact 0
  EXPECT_EQ(n.v, 0.0);
  EXPECT_EQ(n.d, 0.0);
  EXPECT_EQ(deriv(p).norm(), 0.0);
}

}  // namespace
}  // namespace cotrans
