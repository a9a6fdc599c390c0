// Sweep core: streams, distributions (sample moments against their closed forms, with
// tolerances stated per test), Wilson intervals against published values, quantiles, ranks.
#include "cotrans/sweep.h"

#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

namespace cotrans::sweep {
namespace {

constexpr int kSamples = 40000;

struct Moments {
  double mean = 0, var = 0, lo = INFINITY, hi = -INFINITY;
};
template <class F>
Moments moments(F&& sample) {
  Moments m;
  double s = 0, s2 = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double x = sample();
    s += x;
    s2 += x * x;
    m.lo = std::min(m.lo, x);
    m.hi = std::max(m.hi, x);
  }
  m.mean = s / kSamples;
  m.var = s2 / kSamples - m.mean * m.mean;
  return m;
}
// Five standard errors of a mean: a correct sampler fails this with probability ~6e-7.
double five_se(double variance) { return 5.0 * std::sqrt(variance / kSamples); }

Distribution dist(DistKind k, std::vector<double> p) {
  Distribution d;
  d.kind = k;
  d.params = std::move(p);
  return d;
}

TEST(SweepStreams, GivenSeedMemberAndKey_WhenDrawnTwice_ThenEqual_AndOtherMembersOrKeysDiffer) {
  // GIVEN the same (seed, member, key) WHEN two streams are built THEN they agree
  Stream a(stream_seed(member_seed(7, 3), "payload.mass")), b(stream_seed(member_seed(7, 3), "payload.mass"));
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.uniform(), b.uniform());
  // AND the seeds of neighbouring members, seeds and keys all differ
  std::set<std::uint64_t> seeds;
  for (std::uint64_t s = 0; s < 4; ++s)
    for (std::uint64_t k = 0; k < 1000; ++k) seeds.insert(member_seed(s, k));
  EXPECT_EQ(seeds.size(), 4000u);
  EXPECT_NE(stream_seed(5, "a"), stream_seed(5, "b"));
  EXPECT_NE(stream_seed(member_seed(1, 0), "x"), stream_seed(member_seed(1, 1), "x"));
}

TEST(SweepDistributions, GivenUniform_WhenSampled_ThenMeanAndVarianceMatch) {
  Stream s(1);
  const auto d = dist(DistKind::kUniform, {2, 5});
  const Moments m = moments([&] { return draw(d, s); });
  EXPECT_NEAR(m.mean, 3.5, five_se(0.75));
  EXPECT_NEAR(m.var, 0.75, 0.03);  // 4 % of the variance (its standard error is ~0.5 %)
  EXPECT_GE(m.lo, 2.0);
  EXPECT_LT(m.hi, 5.0);
}

TEST(SweepDistributions, GivenNormal_WhenSampled_ThenMeanAndVarianceMatch) {
  Stream s(2);
  const auto d = dist(DistKind::kNormal, {1.0, 0.3});
  const Moments m = moments([&] { return draw(d, s); });
  EXPECT_NEAR(m.mean, 1.0, five_se(0.09));
  EXPECT_NEAR(m.var, 0.09, 0.09 * 0.05);
}

TEST(SweepDistributions, GivenTruncatedNormal_WhenSampled_ThenInsideAndMeanIsTheTruncatedMean) {
  Stream s(3);
  auto d = dist(DistKind::kNormal, {0.0, 1.0});
  d.truncate = std::array<double, 2>{0.5, 3.0};
  const Moments m = moments([&] { return draw(d, s); });
  EXPECT_GE(m.lo, 0.5);
  EXPECT_LE(m.hi, 3.0);
  // E[X | a < X < b] = (phi(a) - phi(b)) / (Phi(b) - Phi(a)) for the standard normal
  auto phi = [](double x) { return std::exp(-x * x / 2) / std::sqrt(2 * M_PI); };
  const double Z = normal_cdf(3.0) - normal_cdf(0.5);
  const double mean = (phi(0.5) - phi(3.0)) / Z;
  EXPECT_NEAR(m.mean, mean, five_se(0.3));  // variance < 0.3 on this interval
}

TEST(SweepDistributions, GivenLogForms_WhenSampled_ThenTheirLogarithmsMatch) {
  Stream s(4);
  const auto lu = dist(DistKind::kLoguniform, {0.1, 10});
  const Moments m = moments([&] { return std::log(draw(lu, s)); });
  const double w = std::log(100.0);
  EXPECT_NEAR(m.mean, 0.0, five_se(w * w / 12));
  EXPECT_GE(m.lo, std::log(0.1) - 1e-12);
  EXPECT_LE(m.hi, std::log(10.0) + 1e-12);
  const auto ln = dist(DistKind::kLognormal, {0.5, 0.2});
  const Moments n = moments([&] { return std::log(draw(ln, s)); });
  EXPECT_NEAR(n.mean, 0.5, five_se(0.04));
  EXPECT_NEAR(n.var, 0.04, 0.04 * 0.05);
}

TEST(SweepDistributions, GivenInteger_WhenSampled_ThenEveryValueIsEquallyLikely) {
  Stream s(5);
  const auto d = dist(DistKind::kInteger, {3, 16});
  std::map<int, int> count;
  for (int i = 0; i < 14000; ++i) ++count[static_cast<int>(draw(d, s))];
  ASSERT_EQ(count.size(), 14u);
  EXPECT_EQ(count.begin()->first, 3);
  EXPECT_EQ(count.rbegin()->first, 16);
  double chi2 = 0;
  for (const auto& [v, c] : count) chi2 += (c - 1000.0) * (c - 1000.0) / 1000.0;
  EXPECT_LT(chi2, 40.0);  // chi-square, 13 degrees of freedom: P(> 40) ~ 1e-4
}

TEST(SweepDistributions, GivenBall_WhenSampled_ThenInsideAndUniformInVolume) {
  Stream s(6);
  double r2 = 0, x = 0;
  for (int i = 0; i < kSamples; ++i) {
    const auto p = draw_ball(2.0, s);
    const double q = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
    ASSERT_LE(q, 4.0 + 1e-12);
    r2 += q;
    x += p[0];
  }
  // Uniform in the ball of radius R: E|p|^2 = 3 R^2 / 5 = 2.4 (variance of |p|^2 < 1.5), E x = 0
  EXPECT_NEAR(r2 / kSamples, 2.4, five_se(1.5));
  EXPECT_NEAR(x / kSamples, 0.0, five_se(0.8));
}

TEST(SweepDistributions, GivenBadParameters_WhenChecked_ThenTheProblemIsNamed) {
  EXPECT_NE(check(dist(DistKind::kUniform, {2, 1}))->find("a < b"), std::string::npos);
  EXPECT_NE(check(dist(DistKind::kLoguniform, {0, 1}))->find("0 < a"), std::string::npos);
  EXPECT_NE(check(dist(DistKind::kNormal, {0, -1}))->find("sigma > 0"), std::string::npos);
  EXPECT_NE(check(dist(DistKind::kInteger, {1.5, 3}))->find("whole"), std::string::npos);
  EXPECT_NE(check(dist(DistKind::kUniform, {1}))->find("2 parameters"), std::string::npos);
  EXPECT_NE(check(dist(DistKind::kBall, {0}))->find("radius"), std::string::npos);
  auto t = dist(DistKind::kNormal, {0, 1});
  t.truncate = std::array<double, 2>{40, 50};
  EXPECT_NE(check(t)->find("no probability"), std::string::npos);
  EXPECT_FALSE(check(dist(DistKind::kUniform, {1, 2})));
}

TEST(SweepDistributions, GivenTheNormalQuantile_WhenComposedWithTheCdf_ThenIdentity) {
  // (x <= 3: above, 1 - Phi(x) keeps too few digits in a double for the composition to be exact)
  for (double x = -8; x <= 3; x += 0.25) EXPECT_NEAR(normal_quantile(normal_cdf(x)), x, 1e-9 * (1 + std::abs(x)));
  for (double p = 0.01; p < 0.5; p += 0.01) EXPECT_NEAR(normal_quantile(1 - p), -normal_quantile(p), 1e-12);
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-13);
}

TEST(SweepStatistics, GivenPublishedCases_WhenWilson_ThenTheKnownIntervals) {
  // Wilson (1927) score interval, z = 1.96; values as tabulated by Newcombe (1998), Table I.
  const Interval a = wilson_interval(81, 263);
  EXPECT_NEAR(a.lo, 0.2553, 5e-5);
  EXPECT_NEAR(a.hi, 0.3662, 5e-5);
  const Interval b = wilson_interval(15, 148);
  EXPECT_NEAR(b.lo, 0.0624, 5e-5);
  EXPECT_NEAR(b.hi, 0.1605, 5e-5);
  const Interval c = wilson_interval(0, 20);
  EXPECT_EQ(c.lo, 0.0);
  EXPECT_NEAR(c.hi, 0.1611, 5e-5);
  const Interval d = wilson_interval(1, 29);
  EXPECT_NEAR(d.lo, 0.0061, 5e-5);
  EXPECT_NEAR(d.hi, 0.1718, 5e-5);
  const Interval e = wilson_interval(0, 0);
  EXPECT_EQ(e.lo, 0.0);
  EXPECT_EQ(e.hi, 1.0);
}

TEST(SweepStatistics, GivenSortedValues_WhenQuantile_ThenNumpysLinearRule) {
  const std::vector<double> v = {1, 2, 3, 4, 10};
  EXPECT_DOUBLE_EQ(quantile_sorted(v, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(quantile_sorted(v, 0.95), 8.8);  // numpy.quantile([1,2,3,4,10], 0.95)
  EXPECT_DOUBLE_EQ(quantile_sorted(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(quantile_sorted(v, 1.0), 10.0);
  EXPECT_TRUE(std::isnan(quantile_sorted({}, 0.5)));
}

TEST(SweepStatistics, GivenMonotoneAndTiedData_WhenSpearman_ThenPlusMinusOneAndNaNWhenConstant) {
  const std::vector<double> x = {1, 2, 3, 4, 5}, y = {1, 4, 9, 16, 1e300}, z = {5, 4, 3, 2, 1};
  EXPECT_NEAR(spearman(x, y), 1.0, 1e-15);
  EXPECT_NEAR(spearman(x, z), -1.0, 1e-15);
  EXPECT_TRUE(std::isnan(spearman(x, {2, 2, 2, 2, 2})));
  // ties get average ranks: x = 1 2 2 3 vs y = 1 2 3 4 -> rho = 0.9487 (scipy.stats.spearmanr)
  EXPECT_NEAR(spearman({1, 2, 2, 3}, {1, 2, 3, 4}), 0.9486832980505138, 1e-12);
}

TEST(SweepStatistics, GivenARange_WhenBinned_ThenTenBinsCoverItAndLogBinsAreGeometric) {
  const auto e = bin_edges(0, 10, 10, false);
  ASSERT_EQ(e.size(), 11u);
  EXPECT_EQ(bin_index(e, 0.0), 0);
  EXPECT_EQ(bin_index(e, 10.0), 9);  // the last bin is closed
  EXPECT_EQ(bin_index(e, 5.5), 5);
  const auto g = bin_edges(0.1, 10, 2, true);
  EXPECT_NEAR(g[1], 1.0, 1e-12);
}

TEST(SweepVerdicts, GivenSummaries_WhenJudged_ThenHeldCrossedFailedRefused) {
  Summary s;
  s.completed = true;
  EXPECT_EQ(outcome_of(s).verdict, Verdict::kHeld);
  s.constraints_held = false;
  EXPECT_EQ(outcome_of(s).verdict, Verdict::kCrossed);
  s.constraints_held = true;
  s.numerical_failure = "non-finite state";
  EXPECT_EQ(outcome_of(s).verdict, Verdict::kFailed);
  EXPECT_NE(outcome_of(s).reason.find("non-finite state"), std::string::npos);
  s.numerical_failure = "cannot start: rank(P) < 6";
  EXPECT_EQ(outcome_of(s).verdict, Verdict::kFailed);  // the flag decides, not the text
  s.refused = true;
  EXPECT_EQ(outcome_of(s).verdict, Verdict::kRefused);
  for (Verdict v : {Verdict::kHeld, Verdict::kCrossed, Verdict::kFailed, Verdict::kRefused, Verdict::kInfeasible})
    EXPECT_EQ(parse_verdict(verdict_name(v)), v);
}

}  // namespace
}  // namespace cotrans::sweep
