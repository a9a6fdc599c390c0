// Tests of the wind field: the Dryden turbulence has the specification's variance and
// spectrum (Welch estimate over a long sample), is frozen in the air and carried along the
// mean wind (a probe downwind sees the same gust Delta / V_T later), the low-altitude rules,
// the (1 - cos) gust shape, the mean wind as an expression of time, reproducibility from the
// seed, and no heap allocation in wind_sample().
#include "cotrans/environment.h"

#include <cmath>
#include <complex>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "testing/alloc_guard.h"  // defines the counting allocator: this file only

namespace cotrans {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// The number as an expression text that parses back to the same double.
std::string exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

/// One-sided Dryden spectra in cycles per metre: S(kappa) = 2 pi Phi(Omega = 2 pi kappa), so
/// that the integral over [0, inf) is sigma^2.
double dryden_psd(int axis, double sigma, double L, double kappa) {
  const double LO = L * 2.0 * kPi * kappa;
  if (axis == 0) return 2.0 * kPi * sigma * sigma * (2.0 * L / kPi) / (1.0 + LO * LO);
  return 2.0 * kPi * sigma * sigma * (L / kPi) * (1.0 + 3.0 * LO * LO) /
         ((1.0 + LO * LO) * (1.0 + LO * LO));
}

/// Welch's estimate (Hann window, 50 % overlap, segments of M samples, spacing d) of the
/// one-sided PSD of x at the DFT bins `bins` (frequency bin / (M d)).
std::vector<double> welch(const std::vector<double>& x, int M, double d,
                          const std::vector<int>& bins) {
  std::vector<double> w(M);
  double w2 = 0.0;
  for (int n = 0; n < M; ++n) {
    w[n] = 0.5 - 0.5 * std::cos(2.0 * kPi * n / M);
    w2 += w[n] * w[n];
  }
  std::vector<double> out(bins.size(), 0.0);
  int segments = 0;
  std::vector<std::complex<double>> twiddle(M);
  for (std::size_t b = 0; b < bins.size(); ++b) {
    for (int n = 0; n < M; ++n) twiddle[n] = std::polar(1.0, -2.0 * kPi * bins[b] * n / M);
    segments = 0;
    for (std::size_t start = 0; start + M <= x.size(); start += M / 2, ++segments) {
      double mean = 0.0;
      for (int n = 0; n < M; ++n) mean += x[start + n];
      mean /= M;
      std::complex<double> X = 0.0;
      for (int n = 0; n < M; ++n) X += w[n] * (x[start + n] - mean) * twiddle[n];
      out[b] += std::norm(X);
    }
  }
  for (double& v : out) v *= 2.0 * d / (w2 * segments);
  return out;
}

/// A wind model with turbulence given directly, one probe at the origin.
WindModel direct_model(double V, double sample_period, Vec3 sigma, Vec3 L, std::uint64_t seed,
                       const Eigen::Matrix3Xd& probes, double reach = 0.0) {
  WindSpec spec;
  spec.enabled = true;
  spec.mean = {exact(V), "0", "0"};
  TurbulenceSpec t;
  t.sigma = sigma;
  t.scale_length = L;
  spec.turbulence = t;
  SpecError err;
  auto m = make_wind_model(spec, sample_period, probes, reach, seed, &err);
  EXPECT_TRUE(m) << err.key << ": " << err.message;
  return *m;
}

TEST(Wind, DrydenTurbulenceHasTheSpecifiedVarianceAndSpectrum) {
  // GIVEN turbulence with sigma = (1.5, 1.0, 0.7) m/s and L = (60, 40, 20) m, carried at
  // 5 m/s and sampled at 10 Hz (spatial step 0.5 m), seen by a probe fixed at the origin
  const Vec3 sigma(1.5, 1.0, 0.7), L(60.0, 40.0, 20.0);
  const double V = 5.0, dt = 0.1;
  const WindModel m = direct_model(V, dt, sigma, L, 7, Eigen::Matrix3Xd::Zero(3, 1));
  WindState s(m);
  // WHEN 2^21 samples (about 5e4 scale lengths L_w) are taken
  const int n = 1 << 21;
  std::vector<std::vector<double>> x(3, std::vector<double>(n));
  for (int k = 0; k < n; ++k) {
    const Vec3 uvw = turbulence_at(m, s, 0.0, k * dt);
    for (int a = 0; a < 3; ++a) x[a][k] = uvw[a];
  }
  EXPECT_EQ(s.clamped, 0);
  for (int a = 0; a < 3; ++a) {
    // THEN the sample variance is sigma^2 within 5 % (its standard error is at most ~1.5 %,
    // with ~9000 independent stretches of 2 L_u)
    double m1 = 0.0, m2 = 0.0;
    for (double v : x[a]) { m1 += v; m2 += v * v; }
    m1 /= n;
    const double var = m2 / n - m1 * m1;
    EXPECT_NEAR(var / (sigma[a] * sigma[a]), 1.0, 0.05) << "axis " << a;
    // AND Welch's PSD estimate (segments of 8192 samples = 4096 m, 511 of them) matches the
    // Dryden spectrum within 16 % at each of 9 frequencies from 0.5 / L to 25 / L (the
    // estimate's own standard error is ~4.6 %, aliasing adds < 2 % at the top), and within
    // 5 % on their average
    const int M = 8192;
    const double d = V * dt;
    std::vector<int> bins;
    for (double LO : {0.5, 0.7, 1.0, 1.5, 2.0, 4.0, 7.0, 12.0, 25.0})
      bins.push_back(static_cast<int>(std::lround(LO / L[a] / (2.0 * kPi) * M * d)));
    const auto est = welch(x[a], M, d, bins);
    double ratio_sum = 0.0;
    for (std::size_t b = 0; b < bins.size(); ++b) {
      ASSERT_GE(bins[b], 3);
      const double kappa = bins[b] / (M * d);
      const double r = est[b] / dryden_psd(a, sigma[a], L[a], kappa);
      EXPECT_NEAR(r, 1.0, 0.16) << "axis " << a << " L Omega = " << L[a] * 2 * kPi * kappa;
      ratio_sum += r;
    }
    EXPECT_NEAR(ratio_sum / bins.size(), 1.0, 0.05) << "axis " << a;
  }
  // AND the three axes are uncorrelated (independent streams)
  double uv = 0.0, uw = 0.0;
  for (int k = 0; k < n; ++k) { uv += x[0][k] * x[1][k]; uw += x[0][k] * x[2][k]; }
  EXPECT_NEAR(uv / n / (sigma[0] * sigma[1]), 0.0, 0.05);
  EXPECT_NEAR(uw / n / (sigma[0] * sigma[2]), 0.0, 0.05);
}

TEST(Wind, ShapingFiltersAreExactDiscretisationsOfTheDrydenCorrelation) {
  // GIVEN the discrete filters over a step of 0.3 L (coarse, where an Euler scheme would be
  // far off)
  const double sigma = 2.0, L = 10.0, step = 3.0;
  for (int order : {1, 2}) {
    const ShapingFilter f = dryden_filter(order, sigma, L, step);
    // WHEN the stationary covariance P = chol_P chol_P' is propagated k steps
    const Eigen::Matrix2d P = f.chol_P * f.chol_P.transpose();
    Eigen::Matrix2d Phik = Eigen::Matrix2d::Identity();
    for (int k = 0; k <= 6; ++k) {
      const double r = k * step;
      // THEN the output covariance at lag r = k step is the Dryden correlation function
      // (u: sigma^2 e^{-r/L}; v, w: sigma^2 (1 - r/(2L)) e^{-r/L}) to rounding
      const double cov = f.c.dot(Phik * P * f.c);
      const double expected = order == 1 ? sigma * sigma * std::exp(-r / L)
                                          : sigma * sigma * (1.0 - r / (2 * L)) * std::exp(-r / L);
      EXPECT_NEAR(cov, expected, 1e-12 * sigma * sigma) << "order " << order << " lag " << k;
      Phik = f.Phi * Phik;
    }
    // AND P is stationary: Phi P Phi' + Q = P
    const Eigen::Matrix2d Q = f.chol_Q * f.chol_Q.transpose();
    EXPECT_LT((f.Phi * P * f.Phi.transpose() + Q - P).cwiseAbs().maxCoeff(), 1e-12 * P.norm());
  }
  // AND a tiny step (1e-6 L, 1 kHz in light wind) keeps Q accurate and positive definite
  const ShapingFilter tiny = dryden_filter(2, 1.0, 200.0, 2e-4);
  const Eigen::Matrix2d P = tiny.chol_P * tiny.chol_P.transpose();
  const Eigen::Matrix2d Q = tiny.chol_Q * tiny.chol_Q.transpose();
  EXPECT_GT(tiny.chol_Q(1, 1), 0.0);
  EXPECT_LT((tiny.Phi * P * tiny.Phi.transpose() + Q - P).cwiseAbs().maxCoeff(), 1e-12 * P.norm());
}

TEST(Wind, FrozenTurbulenceReachesADownwindProbeLater) {
  // GIVEN a 4 m/s wind along (1, 1, 0)/sqrt(2) and probes at the origin, 6 m downwind and
  // 6 m across the wind
  const double V = 4.0, dt = 0.002, D = 6.0;
  const Vec3 e_u = Vec3(1, 1, 0).normalized(), e_v = Vec3::UnitZ().cross(e_u);
  WindSpec spec;
  spec.enabled = true;
  spec.mean = {exact(V / std::sqrt(2.0)), exact(V / std::sqrt(2.0)), "0"};
  TurbulenceSpec t;
  t.sigma = Vec3(1.0, 0.8, 0.5);
  t.scale_length = Vec3(30, 30, 10);
  spec.turbulence = t;
  Eigen::Matrix3Xd p(3, 3);
  p.col(0) = Vec3::Zero();
  p.col(1) = D * e_u;
  p.col(2) = D * e_v;
  SpecError err;
  const auto m = make_wind_model(spec, dt, p, 5.0, 3, &err);
  ASSERT_TRUE(m) << err.message;
  EXPECT_NEAR(m->e_u.dot(e_u), 1.0, 1e-12);
  EXPECT_NEAR(m->transport_speed, V, 1e-12);
  WindState s(*m);
  // WHEN the wind is sampled at the three probes for 20 s
  const int n = 10000, lag = static_cast<int>(std::lround(D / V / dt));  // 1.5 s
  Eigen::Matrix3Xd w(3, 3);
  std::vector<Vec3> up(n), down(n), side(n);
  for (int k = 0; k < n; ++k) {
    ASSERT_TRUE(wind_sample(*m, s, k * dt, p, w));
    up[k] = w.col(0);
    down[k] = w.col(1);
    side[k] = w.col(2);
  }
  EXPECT_EQ(s.clamped, 0);
  double diff = 0.0, spread = 0.0, rms_side = 0.0;
  for (int k = lag; k < n; ++k) {
    // THEN the downwind probe sees the upwind probe's gust D / V later, to interpolation
    // rounding (both lie on the sample grid)
    diff = std::max(diff, (down[k] - up[k - lag]).cwiseAbs().maxCoeff());
    spread = std::max(spread, (down[k] - up[k]).cwiseAbs().maxCoeff());
    rms_side += (side[k] - up[k]).squaredNorm();
  }
  EXPECT_LT(diff, 1e-9);
  // AND not at the same time (the signals do differ)
  EXPECT_GT(spread, 0.1);
  // AND the field is one-dimensional: a probe across the wind sees the same wind
  EXPECT_LT(std::sqrt(rms_side / n), 1e-12);
  // AND the mean is added: the wind across e_u and e_z has no mean part, along e_u it does
  // (20 s = 80 m of field is under 3 L_u: its sample mean of u still varies by ~sigma_u)
  double mean_u = 0.0;
  for (const Vec3& v : up) mean_u += v.dot(e_u);
  EXPECT_NEAR(mean_u / n, V, 3.0 * 1.0);
}

TEST(Wind, LowAltitudeRulesOfMilF8785C) {
  // GIVEN the top of the low-altitude layer, 1000 ft
  // THEN the turbulence is isotropic there: L_u = L_v = L_w = 1000 ft, sigma_u = sigma_w =
  // 0.1 W20
  const DrydenParams top = dryden_low_altitude(304.8, 15.0);
  EXPECT_NEAR(top.scale_length[0], 304.8, 1e-9);
  EXPECT_NEAR(top.scale_length[1], 304.8, 1e-9);
  EXPECT_NEAR(top.scale_length[2], 304.8, 1e-9);
  EXPECT_NEAR(top.sigma[0], 1.5, 1e-12);
  EXPECT_NEAR(top.sigma[2], 1.5, 1e-12);
  // AND near the ground the horizontal components are stronger and longer than the vertical
  // (h = 50 ft: L_u = 50 / 0.21815^1.2 ft, sigma_u / sigma_w = 0.21815^-0.4)
  const DrydenParams low = dryden_low_altitude(15.24, 15.0);
  EXPECT_NEAR(low.scale_length[2], 15.24, 1e-9);
  EXPECT_NEAR(low.scale_length[0], 50.0 / std::pow(0.21815, 1.2) * 0.3048, 1e-9);
  EXPECT_NEAR(low.sigma[0] / low.sigma[2], std::pow(0.21815, -0.4), 1e-12);
  EXPECT_GT(low.sigma[0], low.sigma[2]);
  // AND below 10 ft the 10 ft values are used
  const DrydenParams ground = dryden_low_altitude(1.0, 15.0);
  const DrydenParams ten = dryden_low_altitude(3.048, 15.0);
  EXPECT_EQ(ground.scale_length, ten.scale_length);
  // AND a spec needs either the altitude or both sigma and scale_length
  TurbulenceSpec spec;
  spec.wind_speed_6m = 10.0;
  DrydenParams out;
  auto e = resolve_dryden(spec, out);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->key, "altitude");
  spec.altitude = 400.0;
  e = resolve_dryden(spec, out);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->key, "altitude");
  spec.altitude = 50.0;
  EXPECT_FALSE(resolve_dryden(spec, out));
  spec.sigma = Vec3(-1, 1, 1);
  e = resolve_dryden(spec, out);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->key, "sigma");
}

TEST(Wind, OneMinusCosineGustHasItsShapeAndTravelsWithTheWind) {
  // GIVEN a 3 m/s mean wind along x and a 4 m/s gust along y at t = 2 s lasting 1.5 s
  WindSpec spec;
  spec.enabled = true;
  spec.mean = {"3", "0", "0"};
  GustSpec g;
  g.time = 2.0;
  g.amplitude = 4.0;
  g.direction = Vec3(0, 2, 0);
  g.duration = 1.5;
  spec.gusts.push_back(g);
  Eigen::Matrix3Xd p(3, 2);
  p.col(0) = Vec3(1, 0, -2);  // payload: the gust's reference
  p.col(1) = Vec3(7, 0, -2);  // 6 m downwind: 2 s later
  SpecError err;
  const auto m = make_wind_model(spec, 0.01, p, 1.0, 0, &err);
  ASSERT_TRUE(m) << err.message;
  WindState s(*m);
  Eigen::Matrix3Xd w(3, 2);
  double peak = 0.0, t_peak = 0.0;
  for (int k = 0; k <= 800; ++k) {
    const double t = k * 0.01;
    ASSERT_TRUE(wind_sample(*m, s, t, p, w));
    // THEN the wind is the mean plus (A/2)(1 - cos(2 pi (t - t0) / T)) along y, zero outside
    const double tau = t - 2.0;
    const double expected = tau > 0 && tau < 1.5 ? 2.0 * (1.0 - std::cos(2 * kPi * tau / 1.5)) : 0.0;
    EXPECT_NEAR(w(1, 0), expected, 1e-12) << "t = " << t;
    EXPECT_EQ(w(0, 0), 3.0);
    EXPECT_EQ(w(2, 0), 0.0);
    // AND the downwind body sees it 2 s later
    const double tau2 = t - 4.0;
    const double expected2 =
        tau2 > 0 && tau2 < 1.5 ? 2.0 * (1.0 - std::cos(2 * kPi * tau2 / 1.5)) : 0.0;
    EXPECT_NEAR(w(1, 1), expected2, 1e-12) << "t = " << t;
    if (w(1, 0) > peak) { peak = w(1, 0); t_peak = t; }
  }
  // AND it peaks at A half-way through
  EXPECT_NEAR(peak, 4.0, 1e-12);
  EXPECT_NEAR(t_peak, 2.75, 1e-9);
  // AND a gust given by its length lasts length / V_T
  spec.gusts[0].duration.reset();
  spec.gusts[0].length = 6.0;
  const auto m2 = make_wind_model(spec, 0.01, p, 1.0, 0, &err);
  ASSERT_TRUE(m2);
  EXPECT_NEAR(m2->gusts[0].duration, 2.0, 1e-15);
}

TEST(Wind, MeanWindFollowsItsExpressionAndFaultsAreReported) {
  // GIVEN a mean wind ramping up along x
  WindSpec spec;
  spec.enabled = true;
  spec.mean = {"0.5*t", "0", "-0.1"};
  SpecError err;
  const auto m = make_wind_model(spec, 0.01, Eigen::Matrix3Xd::Zero(3, 1), 1.0, 0, &err);
  ASSERT_TRUE(m);
  WindState s(*m);
  Eigen::Matrix3Xd w(3, 1);
  // THEN it is evaluated at the sample time (z down: -0.1 is an updraft)
  ASSERT_TRUE(wind_sample(*m, s, 4.0, Eigen::Matrix3Xd::Zero(3, 1), w));
  EXPECT_EQ(w.col(0), Vec3(2.0, 0.0, -0.1));
  // AND the turbulence axes of a zero mean at t = 0 are the world axes, carried at 1 m/s
  EXPECT_EQ(m->e_u, Vec3::UnitX());
  EXPECT_EQ(m->transport_speed, kMinTransportSpeed);
  // AND an expression that faults later is reported, not returned as NaN
  spec.mean = {"log(2 - t)", "0", "0"};
  const auto bad = make_wind_model(spec, 0.01, Eigen::Matrix3Xd::Zero(3, 1), 1.0, 0, &err);
  ASSERT_TRUE(bad);
  WindState sb(*bad);
  Expression::EvalStatus st;
  int axis = -1;
  EXPECT_FALSE(wind_sample(*bad, sb, 3.0, Eigen::Matrix3Xd::Zero(3, 1), w, &st, &axis));
  EXPECT_EQ(axis, 0);
  EXPECT_EQ(st.fault, Expression::Fault::kLogNonPositive);
  // AND one that does not parse is an error naming its component
  spec.mean = {"0", "sin(", "0"};
  EXPECT_FALSE(make_wind_model(spec, 0.01, Eigen::Matrix3Xd::Zero(3, 1), 1.0, 0, &err));
  EXPECT_EQ(err.key, "mean[1]");
}

TEST(Wind, SameSeedSameFieldOtherSeedOtherField) {
  // GIVEN two models of the same seed and one of another
  const Eigen::Matrix3Xd p = Eigen::Matrix3Xd::Zero(3, 1);
  const WindModel a = direct_model(3, 0.01, Vec3(1, 1, 1), Vec3(50, 50, 20), 11, p);
  const WindModel c = direct_model(3, 0.01, Vec3(1, 1, 1), Vec3(50, 50, 20), 12, p);
  WindState sa(a), sb(a), sc(c);
  double differ = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const Vec3 va = turbulence_at(a, sa, 0.0, k * 0.01);
    // THEN the same seed gives the same field bit for bit; another seed another field
    ASSERT_EQ(va, turbulence_at(a, sb, 0.0, k * 0.01));
    differ = std::max(differ, (va - turbulence_at(c, sc, 0.0, k * 0.01)).norm());
  }
  EXPECT_GT(differ, 0.1);
}

TEST(Wind, SamplingAllocatesNothing) {
  ASSERT_TRUE(testing::allocation_counter_works());
  // GIVEN a turbulent, gusty wind for a team of 5 bodies, set up
  WindSpec spec;
  spec.enabled = true;
  spec.mean = {"3 + 0.1*sin(t)", "1", "0"};
  TurbulenceSpec t;
  t.altitude = 20.0;
  t.wind_speed_6m = kWindSpeed6mModerate;
  spec.turbulence = t;
  GustSpec g;
  g.time = 0.5;
  g.amplitude = 2;
  g.duration = 1;
  spec.gusts.push_back(g);
  Eigen::Matrix3Xd p = Eigen::Matrix3Xd::Random(3, 5) * 3.0;
  SpecError err;
  const auto m = make_wind_model(spec, 0.001, p, 10.0, 5, &err);
  ASSERT_TRUE(m) << err.message;
  WindState s(*m);
  Eigen::Matrix3Xd w(3, 5);
  // WHEN it is sampled over 2000 control periods, the bodies moving
  const long n = testing::count_allocations([&] {
    for (int k = 0; k < 2000; ++k) {
      p.row(0).array() += 0.001;
      wind_sample(*m, s, k * 0.001, p, w);
    }
  });
  // THEN no heap allocation happens
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(w.allFinite());
}

}  // namespace
}  // namespace cotrans
