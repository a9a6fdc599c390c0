// Tests of the sensing component: the noise's statistics, the delay, the hold, the bias walk,
// reproducibility and no allocation per call.
#include "cotrans/sensing.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "cotrans/rotation.h"
#include "testing/alloc_guard.h"

namespace cotrans {
namespace {

constexpr double kRate = 1000.0;  // control rate of every test [Hz]

// Three vehicles 2 m above a payload at the origin, at rest.
Model three_vehicles() {
  Model m;
  for (int i = 0; i < 3; ++i) {
    QuadrotorModel q;
    q.cable_length = 2.0;
    q.attachment = Vec3(0.5 * std::cos(2.1 * i), 0.5 * std::sin(2.1 * i), 0.0);
    m.quadrotors.push_back(q);
  }
  return m;
}

State rest_state(const Model& m) {
  State s(m.num_uavs());
  s.x.setZero();
  set_body(s.x, 0, Vec3::Zero(), Vec3::Zero(), Quat::Identity(), Vec3::Zero());
  for (int i = 0; i < m.num_uavs(); ++i)
    set_body(s.x, i + 1, m.quadrotors[i].attachment - Vec3(0, 0, 2), Vec3::Zero(),
             Quat::Identity(), Vec3::Zero());
  return s;
}

struct Moments {
  double mean = 0.0, sd = 0.0;
};
Moments moments(const std::vector<double>& v) {
  Moments m;
  for (double x : v) m.mean += x;
  m.mean /= static_cast<double>(v.size());
  for (double x : v) m.sd += (x - m.mean) * (x - m.mean);
  m.sd = std::sqrt(m.sd / static_cast<double>(v.size() - 1));
  return m;
}

TEST(Sensing, NoiseAndBiasHaveTheConfiguredMoments) {
  // GIVEN white noise and a constant bias on four quantities, payload and vehicles apart
  const Model model = three_vehicles();
  SensingSpec spec;
  spec.payload.position = {0.02, Vec3(0.01, -0.005, 0.0), 0.0};
  spec.payload.attitude = {0.01, Vec3(0.0, 0.002, 0.0), 0.0};
  spec.vehicles.velocity = {0.05, Vec3(0.0, 0.0, 0.03), 0.0};
  spec.vehicles.angular_rate = {0.02, Vec3::Zero(), 0.0};
  SensingData data(spec, model, kRate, 7);
  State st = rest_state(model);
  // WHEN n = 20000 control instants of a body at rest are measured
  const int n = 20000;
  std::vector<double> px, py, th, vz2, wx3, vx1;
  for (int k = 0; k < n; ++k) {
    st.t = k / kRate;
    const Measurement& m = measure(spec, data, model, st);
    px.push_back(m.p_L.x());
    py.push_back(m.p_L.y());
    th.push_back(m.Theta_L.y());
    vz2.push_back(m.v_i(2, 1));
    wx3.push_back(m.w_i(0, 2));
    vx1.push_back(m.p_i(0, 0) - st.x[13 + 0]);  // vehicle position: no noise configured
  }
  // THEN measured - true has the configured mean and sigma: the mean within 5 standard
  // errors (sigma / sqrt(n)), the sample sigma within 5% (its relative standard error is
  // 1 / sqrt(2 n) = 0.5%, so 5% is ten of them).
  auto expect = [&](const std::vector<double>& v, double bias, double sigma, const char* what) {
    const Moments m = moments(v);
    EXPECT_NEAR(m.mean, bias, 5.0 * sigma / std::sqrt(n)) << what;
    EXPECT_NEAR(m.sd, sigma, 0.05 * sigma) << what;
  };
  expect(px, 0.01, 0.02, "payload x");
  expect(py, -0.005, 0.02, "payload y");
  expect(th, 0.002, 0.01, "payload pitch");
  expect(vz2, 0.03, 0.05, "vehicle 2 vz");
  expect(wx3, 0.0, 0.02, "vehicle 3 wx");
  EXPECT_EQ(moments(vx1).sd, 0.0) << "a quantity without noise is exact";
  // and the axes and quantities are uncorrelated (|r| < 5 / sqrt(n))
  double cxy = 0.0;
  const Moments mx = moments(px), my = moments(py);
  for (int k = 0; k < n; ++k) cxy += (px[k] - mx.mean) * (py[k] - my.mean);
  EXPECT_LT(std::abs(cxy / (n - 1) / (mx.sd * my.sd)), 5.0 / std::sqrt(n));
}

TEST(Sensing, BiasWalkIncrementsHaveSigmaTimesRootDt) {
  // GIVEN a bias random walk of 0.1 m/sqrt(s) on the payload position, sampled at 100 Hz
  const Model model = three_vehicles();
  SensingSpec spec;
  spec.payload.position.bias_walk = 0.1;
  spec.rate = 100.0;
  SensingData data(spec, model, kRate, 11);
  State st = rest_state(model);
  std::vector<double> inc;
  double last = 0.0;
  // WHEN 200 s are measured
  for (int k = 0; k < 200000; ++k) {
    st.t = k / kRate;
    const double z = measure(spec, data, model, st).p_L.z();
    if (k % 10 == 0) {
      if (k > 0) inc.push_back(z - last);
      last = z;
    }
  }
  // THEN the increments over a sample period dt = 10 ms have sd 0.1 sqrt(dt) (5%, n = 20000)
  const Moments m = moments(inc);
  EXPECT_NEAR(m.sd, 0.1 * std::sqrt(0.01), 0.05 * 0.1 * std::sqrt(0.01));
  EXPECT_NEAR(m.mean, 0.0, 5.0 * m.sd / std::sqrt(static_cast<double>(inc.size())));
}

TEST(Sensing, DelayShowsAsExactlyItsLagInTheCrossCorrelation) {
  // GIVEN a payload x that is a fresh random value at every control instant (at rest, so the
  // Hermite interpolation has nothing to add) and a delay of 7 ms
  const Model model = three_vehicles();
  SensingSpec spec;
  spec.delay = 0.007;
  SensingData data(spec, model, kRate, 3);
  State st = rest_state(model);
  const int n = 4000;
  std::vector<double> truth(n), seen(n);
  unsigned u = 12345;
  for (int k = 0; k < n; ++k) {
    u = u * 1664525u + 1013904223u;
    truth[k] = static_cast<double>(u >> 8) / 16777216.0 - 0.5;
    st.t = k / kRate;
    st.x[0] = truth[k];
    seen[k] = measure(spec, data, model, st).p_L.x();
  }
  // WHEN the cross-correlation of measured and true x is taken over lags 0..20
  int best = -1;
  double best_c = -1e300;
  for (int lag = 0; lag <= 20; ++lag) {
    double c = 0.0;
    for (int k = 100; k < n; ++k) c += seen[k] * truth[k - lag];
    if (c > best_c) { best_c = c; best = lag; }
  }
  // THEN it peaks at exactly 7 samples, and the measurement is the state 7 instants back
  EXPECT_EQ(best, 7);
  for (int k = 7; k < n; ++k) ASSERT_EQ(seen[k], truth[k - 7]) << k;
  // and before t = d the history is the initial state
  EXPECT_EQ(seen[3], truth[0]);
}

TEST(Sensing, DelayBetweenInstantsInterpolatesPositionAndAttitude) {
  // GIVEN a payload moving on x = sin(t) and turning about z at 2 rad/s, delay 2.5 ms (not a
  // multiple of the 1 ms period)
  const Model model = three_vehicles();
  SensingSpec spec;
  spec.delay = 0.0025;
  SensingData data(spec, model, kRate, 3);
  State st = rest_state(model);
  double worst_p = 0.0, worst_yaw = 0.0, worst_v = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const double t = k / kRate;
    st.t = t;
    const Quat q(Eigen::AngleAxisd(2.0 * t, Vec3::UnitZ()));
    set_body(st.x, 0, Vec3(std::sin(t), 0, 0), Vec3(std::cos(t), 0, 0), q, Vec3(0, 0, 2.0));
    // WHEN it is measured
    const Measurement& m = measure(spec, data, model, st);
    if (t < 0.01) continue;
    // THEN the measurement is the state at t - d: Hermite positions to O(h^4), linear
    // velocities to O(h^2), slerp attitude exactly for a constant rate
    const double td = t - 0.0025;
    worst_p = std::max(worst_p, std::abs(m.p_L.x() - std::sin(td)));
    worst_v = std::max(worst_v, std::abs(m.v_L.x() - std::cos(td)));
    worst_yaw = std::max(worst_yaw, std::abs(wrap_angle(m.Theta_L.z() - 2.0 * td)));
  }
  EXPECT_LT(worst_p, 1e-12);
  EXPECT_LT(worst_v, 2e-7);   // h^2 / 8 max|x'''| = 1.25e-7
  EXPECT_LT(worst_yaw, 1e-12);
}

TEST(Sensing, HoldRateShowsAsSteps) {
  // GIVEN a 100 Hz sensor read by a 1 kHz controller, payload x = t (moving)
  const Model model = three_vehicles();
  SensingSpec spec;
  spec.rate = 100.0;
  SensingData data(spec, model, kRate, 3);
  State st = rest_state(model);
  std::vector<double> seen;
  for (int k = 0; k < 1000; ++k) {
    st.t = k / kRate;
    st.x[0] = st.t;
    seen.push_back(measure(spec, data, model, st).p_L.x());
  }
  // THEN the measurement is constant over each 10 ms and steps at the sample instants, to
  // the true value there
  int steps = 0;
  for (int k = 1; k < 1000; ++k) {
    if (seen[k] != seen[k - 1]) {
      ++steps;
      EXPECT_EQ(k % 10, 0) << k;
      EXPECT_NEAR(seen[k], k / kRate, 1e-12);
    }
  }
  EXPECT_EQ(steps, 99);
}

TEST(Sensing, SameSeedSameMeasurementsOtherSeedOthers) {
  const Model model = three_vehicles();
  SensingSpec spec;
  spec.vehicles.position.sigma = 0.02;
  spec.cable_direction.sigma = 0.01;
  auto run = [&](std::uint64_t seed) {
    SensingData data(spec, model, kRate, seed);
    State st = rest_state(model);
    std::vector<double> out;
    for (int k = 0; k < 50; ++k) {
      st.t = k / kRate;
      const Measurement& m = measure(spec, data, model, st);
      out.push_back(m.p_i(1, 2));
      out.push_back(m.n_i(0, 1));
      EXPECT_NEAR(m.n_i.col(1).norm(), 1.0, 1e-14);
    }
    return out;
  };
  EXPECT_EQ(run(5), run(5));
  EXPECT_NE(run(5), run(6));
}

TEST(Sensing, MeasureAllocatesNothing) {
  ASSERT_TRUE(testing::allocation_counter_works());
  const Model model = three_vehicles();
  SensingSpec spec;
  spec.payload.position = {0.02, Vec3(0.01, 0, 0), 0.1};
  spec.vehicles.attitude.sigma = 0.01;
  spec.cable_direction.sigma = 0.01;
  spec.delay = 0.0123;
  spec.rate = 250.0;
  SensingData data(spec, model, kRate, 1);
  State st = rest_state(model);
  long allocations = 0;
  for (int k = 0; k < 100; ++k) {
    st.t = k / kRate;
    allocations += testing::count_allocations([&] { measure(spec, data, model, st); });
  }
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace cotrans
