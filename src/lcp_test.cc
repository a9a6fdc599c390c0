#include "lcp.h"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

namespace cotrans::detail {
namespace {

struct Lcp {
  Eigen::MatrixXd M, chol;
  Eigen::VectorXd q, z, w, y;
  Eigen::VectorXi free, members;
  explicit Lcp(int n)
      : M(n, n), chol(n, n), q(n), z(n), w(n), y(n), free(n), members(n) {}
  LcpResult solve(int max_pivots) {
    return solve_lcp_spd(static_cast<int>(q.size()), M, q, z, w, chol, y, free, members,
                         max_pivots);
  }
};

/// Random SPD matrix with condition number up to ~1e3, like a Delassus matrix.
Eigen::MatrixXd random_spd(int n, std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd B(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) B(i, j) = g(rng);
  std::uniform_real_distribution<double> u(-3.0, 0.0);
  Eigen::MatrixXd M = B * B.transpose() / n;
  for (int i = 0; i < n; ++i) M(i, i) += std::pow(10.0, u(rng));
  return M;
}

/// The LCP solution by enumerating every candidate free set (unique for a P-matrix).
Eigen::VectorXd brute_force(const Eigen::MatrixXd& M, const Eigen::VectorXd& q) {
  const int n = static_cast<int>(q.size());
  for (int mask = 0; mask < (1 << n); ++mask) {
    std::vector<int> F;
    for (int i = 0; i < n; ++i)
      if (mask & (1 << i)) F.push_back(i);
    const int k = static_cast<int>(F.size());
    Eigen::MatrixXd MF(k, k);
    Eigen::VectorXd qF(k);
    for (int a = 0; a < k; ++a) {
      qF[a] = q[F[a]];
      for (int b = 0; b < k; ++b) MF(a, b) = M(F[a], F[b]);
    }
    Eigen::VectorXd z = Eigen::VectorXd::Zero(n);
    if (k > 0) {
      const Eigen::VectorXd zF = MF.llt().solve(-qF);
      for (int a = 0; a < k; ++a) z[F[a]] = zF[a];
    }
    const Eigen::VectorXd w = M * z + q;
    if (z.minCoeff() >= -1e-12 && w.minCoeff() >= -1e-10) return z;
  }
  return Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
}

TEST(Lcp, MatchesEnumerationOnRandomSpdProblems) {
  // GIVEN random SPD problems of size 1..9 with q of mixed signs
  // WHEN solved by block principal pivoting
  // THEN z >= 0, w = M z + q >= 0, z'w = 0, and z equals the enumerated solution (1e-9).
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  int total_pivots = 0, problems = 0;
  for (int n = 1; n <= 9; ++n) {
    for (int trial = 0; trial < 40; ++trial) {
      Lcp p(n);
      p.M = random_spd(n, rng);
      for (int i = 0; i < n; ++i) p.q[i] = g(rng);
      const LcpResult r = p.solve(default_lcp_pivot_bound(n));
      ASSERT_TRUE(r.ok) << "n " << n << " trial " << trial;
      const Eigen::VectorXd w = p.M * p.z + p.q;
      EXPECT_GE(p.z.minCoeff(), 0.0);
      EXPECT_GE(w.minCoeff(), -1e-9);
      EXPECT_LT(std::abs(p.z.dot(w)), 1e-9 * (1.0 + p.z.norm()));
      EXPECT_LT((w - p.w).norm(), 1e-9 * (1.0 + w.norm()));
      const Eigen::VectorXd ref = brute_force(p.M, p.q);
      EXPECT_LT((p.z - ref).norm(), 1e-9 * (1.0 + ref.norm())) << "n " << n << " trial " << trial;
      total_pivots += r.pivots;
      ++problems;
    }
  }
  // Block pivoting is fast on these: a few exchanges per problem on average.
  EXPECT_LT(total_pivots, 4 * problems);
  EXPECT_GT(total_pivots, 0);  // some problems did need pivots
}

TEST(Lcp, LargeProblemsTerminateWithinTheBound) {
  // GIVEN random SPD problems of size 16 and 32 with mostly negative q
  // WHEN solved
  // THEN the solution is complementary and feasible, within the default pivot bound.
  std::mt19937 rng(2);
  std::normal_distribution<double> g(-0.2, 1.0);
  for (int n : {16, 32}) {
    for (int trial = 0; trial < 20; ++trial) {
      Lcp p(n);
      p.M = random_spd(n, rng);
      for (int i = 0; i < n; ++i) p.q[i] = g(rng);
      const LcpResult r = p.solve(default_lcp_pivot_bound(n));
      ASSERT_TRUE(r.ok);
      const Eigen::VectorXd w = p.M * p.z + p.q;
      EXPECT_GE(w.minCoeff(), -1e-9);
      EXPECT_LT(std::abs(p.z.dot(w)), 1e-9 * (1.0 + p.z.norm()));
    }
  }
}

TEST(Lcp, TrivialAndDegenerateCases) {
  // GIVEN q >= 0 (nothing pulls), q = 0, and q < 0 everywhere
  // WHEN solved
  // THEN z = 0 without pivots; z = 0; z = -M^-1 q > 0 without pivots.
  std::mt19937 rng(3);
  Lcp p(5);
  p.M = random_spd(5, rng);
  p.q << 1.0, 2.0, 0.5, 0.0, 3.0;
  LcpResult r = p.solve(100);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(p.z.norm(), 0.0);
  p.q.setZero();
  r = p.solve(100);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(p.z.norm(), 0.0);
  EXPECT_EQ(r.pivots, 0);
  p.M = Eigen::MatrixXd::Identity(5, 5) * 2.0;
  p.q = -Eigen::VectorXd::LinSpaced(5, 1.0, 5.0);
  r = p.solve(100);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.pivots, 0);
  EXPECT_LT((p.z - Eigen::VectorXd::LinSpaced(5, 0.5, 2.5)).norm(), 1e-15);
  r = solve_lcp_spd(0, p.M, p.q, p.z, p.w, p.chol, p.y, p.free, p.members, 10);
  EXPECT_TRUE(r.ok);  // an empty problem is solved
}

TEST(Lcp, FailuresAreDetectable) {
  // GIVEN a problem that needs pivots but a bound of 0, a NaN in q, and a non-PD matrix
  // WHEN solved
  // THEN ok is false and z is NaN (so a caller propagating it sees a non-finite result).
  Lcp p(4);
  p.M = Eigen::MatrixXd::Identity(4, 4);
  p.q << -1.0, 1.0, -1.0, 1.0;  // the all-free start gives z_2, z_4 < 0: one block pivot
  LcpResult r = p.solve(0);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(std::isnan(p.z[0]));
  r = p.solve(10);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.pivots, 1);
  p.q[1] = std::numeric_limits<double>::quiet_NaN();
  r = p.solve(10);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(std::isnan(p.z[2]));
  p.q << -1.0, -1.0, -1.0, -1.0;
  p.M(2, 2) = -1.0;
  r = p.solve(10);
  EXPECT_FALSE(r.ok);
}

}  // namespace
}  // namespace cotrans::detail
