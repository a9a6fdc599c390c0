// Tests of the portable random streams: the engine and the mixing are the published
// algorithms (reference outputs), uniform and normal variates have the right distribution,
// streams are reproducible and independent, and the sequence is pinned across platforms.
#include "cotrans/random.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

namespace cotrans {
namespace {

TEST(Random, EngineIsTheStandardsMt19937_64) {
  // GIVEN the engine behind RandomStream, default-seeded as the standard's reference
  std::mt19937_64 e;  // seed 5489
  // WHEN it is advanced 10000 times
  e.discard(9999);
  // THEN the 10000th output is the value the C++ standard specifies ([rand.predef])
  EXPECT_EQ(e(), 9981545732273789042ULL);
  // AND RandomStream with engine seed 5489 draws the same sequence
  RandomStream r(5489);
  std::mt19937_64 ref;
  for (int k = 0; k < 100; ++k) ASSERT_EQ(r.next_u64(), ref());
}

TEST(Random, SplitMix64MatchesTheReferenceGenerator) {
  // GIVEN the SplitMix64 generator of Steele, Lea and Flood started at state 0, whose first
  // outputs are published (e.g. the reference code of Vigna's xoshiro seeding)
  // WHEN the finaliser is applied to the states 0, gamma, 2 gamma
  const std::uint64_t gamma = 0x9E3779B97F4A7C15ULL;
  // THEN it yields those outputs
  EXPECT_EQ(splitmix64(0), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(splitmix64(gamma), 0x6E789E6AA1B965F4ULL);
  EXPECT_EQ(splitmix64(2 * gamma), 0x06C45D188009454FULL);
}

TEST(Random, StreamSeedsDifferForEveryPartOfTheKey) {
  // GIVEN keys that differ in one of seed, id or index by one
  std::vector<std::uint64_t> seeds;
  for (std::uint64_t s = 0; s < 8; ++s)
    for (std::uint64_t id = 0; id < 8; ++id)
      for (std::uint64_t i = 0; i < 8; ++i) seeds.push_back(stream_seed(s, id, i));
  // THEN all 512 engine seeds are distinct
  std::sort(seeds.begin(), seeds.end());
  EXPECT_EQ(std::adjacent_find(seeds.begin(), seeds.end()), seeds.end());
  // AND a one-bit change of the key flips about half the bits (avalanche), on average
  double flipped = 0.0;
  int n = 0;
  for (std::uint64_t s = 0; s < 64; ++s)
    for (int b = 0; b < 64; ++b, ++n)
      flipped += std::popcount(stream_seed(s, 1, 0) ^ stream_seed(s ^ (1ULL << b), 1, 0));
  EXPECT_NEAR(flipped / n, 32.0, 0.5);
  // AND the StreamId overload is the integer one
  EXPECT_EQ(stream_seed(7, StreamId::kWindTurbulence, 2), stream_seed(7, 1, 2));
}

TEST(Random, UniformIsOnTheHalfOpenUnitIntervalWithTheRightMoments) {
  // GIVEN one million uniform draws
  RandomStream r(stream_seed(1, StreamId::kUser, 0));
  const int n = 1'000'000;
  double sum = 0.0, sum2 = 0.0, lo = 1.0, hi = 0.0;
  std::vector<int> bins(10, 0);
  for (int k = 0; k < n; ++k) {
    const double u = r.uniform();
    sum += u;
    sum2 += u * u;
    lo = std::min(lo, u);
    hi = std::max(hi, u);
    ++bins[static_cast<int>(u * 10)];
  }
  // THEN they lie in [0, 1), mean 1/2 and variance 1/12 within 5 standard errors
  EXPECT_GE(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.5, 5 * std::sqrt(1.0 / 12 / n));
  EXPECT_NEAR(var, 1.0 / 12, 5 * std::sqrt(1.0 / 180 / n));
  // AND the decile counts pass a chi-square test (9 dof; 27.9 is the 0.1 % point)
  double chi2 = 0.0;
  for (int b : bins) chi2 += (b - n / 10.0) * (b - n / 10.0) / (n / 10.0);
  EXPECT_LT(chi2, 27.9);
  // AND uniform_open never returns 0 or 1
  for (int k = 0; k < 1000; ++k) {
    const double u = r.uniform_open();
    ASSERT_GT(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
}

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

TEST(Random, NormalHasTheStandardNormalDistribution) {
  // GIVEN 400000 normal draws
  RandomStream r(stream_seed(2, StreamId::kUser, 0));
  const int n = 400'000;
  std::vector<double> x(n);
  for (double& v : x) v = r.normal();
  double m1 = 0, m2 = 0, m4 = 0;
  for (double v : x) { m1 += v; m2 += v * v; m4 += v * v * v * v; }
  m1 /= n; m2 /= n; m4 /= n;
  // THEN mean 0, variance 1 and fourth moment 3 within 5 standard errors
  EXPECT_NEAR(m1, 0.0, 5 / std::sqrt(n));
  EXPECT_NEAR(m2, 1.0, 5 * std::sqrt(2.0 / n));
  EXPECT_NEAR(m4, 3.0, 5 * std::sqrt(96.0 / n));
  // AND the Kolmogorov-Smirnov distance to Phi is below the 0.1 % critical value 1.95/sqrt(n)
  std::sort(x.begin(), x.end());
  double d = 0.0;
  for (int k = 0; k < n; ++k) {
    const double F = normal_cdf(x[k]);
    d = std::max({d, F - static_cast<double>(k) / n, static_cast<double>(k + 1) / n - F});
  }
  EXPECT_LT(d, 1.95 / std::sqrt(n));
  // AND a scaled draw is mean + sigma * normal
  RandomStream a(9), b(9);
  EXPECT_EQ(a.normal(3.0, 0.5), 3.0 + 0.5 * b.normal());
}

TEST(Random, StreamsAreReproducibleAndIndependent) {
  // GIVEN two streams of the same key and a third of the next index
  RandomStream a(42, StreamId::kWindTurbulence, 0), b(42, StreamId::kWindTurbulence, 0);
  RandomStream c(42, StreamId::kWindTurbulence, 1);
  const int n = 200'000;
  double cross = 0.0, lag1 = 0.0, prev = 0.0;
  for (int k = 0; k < n; ++k) {
    const double x = a.normal();
    // THEN the same key gives the same sequence, bit for bit
    ASSERT_EQ(x, b.normal());
    cross += x * c.normal();
    lag1 += x * prev;
    prev = x;
  }
  // AND the other index and the next draw are uncorrelated (5 standard errors)
  EXPECT_NEAR(cross / n, 0.0, 5 / std::sqrt(n));
  EXPECT_NEAR(lag1 / n, 0.0, 5 / std::sqrt(n));
  // AND a copy continues the sequence on its own; reseed restarts it
  RandomStream d = a;
  const double next = a.normal();
  EXPECT_EQ(d.normal(), next);
  a.reseed(stream_seed(42, StreamId::kWindTurbulence, 0));
  b.reseed(stream_seed(42, StreamId::kWindTurbulence, 0));
  EXPECT_EQ(a.normal(), b.normal());
}

TEST(Random, SequenceIsPinnedAcrossPlatforms) {
  // GIVEN the stream of key (2024, wind, 0)
  RandomStream r(2024, StreamId::kWindTurbulence, 0);
  // WHEN draws are taken
  // THEN they are these values, bit for bit, on every platform: the engine is specified by
  // the standard and the transforms use only +, *, sqrt and log (first recorded on
  // x86-64 Linux, GCC 12, glibc 2.36). A different result means seeded outputs would differ
  // from those on record.
  const double u = r.uniform();
  const double z1 = r.normal(), z2 = r.normal();
  EXPECT_EQ(u, 0x1.70863f0595344p-2);
  EXPECT_EQ(z1, -0x1.c3355eb4db675p-2);
  EXPECT_EQ(z2, 0x1.22d962fa3c197p-1);
}

}  // namespace
}  // namespace cotrans
