// Tests of P (14), Assumption 4's rank, and the minimum-norm allocation (35).
#include "cotrans/control/allocation.h"

#include <random>

#include <gtest/gtest.h>

#include "cotrans/rotation.h"
#include "testing/section_v.h"

namespace cotrans {
namespace {

TEST(Allocation, MatrixIsStackedIdentitiesAndSkews) {
  // GIVEN Section V's attachment points
  const Eigen::Matrix3Xd r = testing::section_v_r_i();
  // WHEN P of (14) is built
  const Matrix6Xd P = allocation_matrix(r);
  // THEN each 6x3 block is [I; S(r_i)], so P t is the net force and moment of forces t_i
  ASSERT_EQ(P.cols(), 12);
  Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(12, -1.0, 2.0);
  Vec3 F = Vec3::Zero(), M = Vec3::Zero();
  for (int i = 0; i < 4; ++i) {
    F += t.segment<3>(3 * i);
    M += r.col(i).cross(t.segment<3>(3 * i));
  }
  const Vector6d w = P * t;
  EXPECT_LT((w.head<3>() - F).norm(), 1e-14);
  EXPECT_LT((w.tail<3>() - M).norm(), 1e-14);
}

TEST(Allocation, RankIsSixForSectionVAndLessForCollinearPoints) {
  // GIVEN Section V's points, and points all on one line through the centre of mass
  const Matrix6Xd P = allocation_matrix(testing::section_v_r_i());
  Eigen::Matrix3Xd line(3, 4);
  line << 0.1, 0.2, -0.3, 0.5,
          0.0, 0.0, 0.0, 0.0,
          0.0, 0.0, 0.0, 0.0;
  // WHEN the rank is computed
  // THEN Assumption 4 holds for Section V and fails for the line (no moment about it)
  EXPECT_EQ(allocation_rank(P), 6);
  EXPECT_EQ(Allocation(testing::section_v_r_i()).rank, 6);
  EXPECT_EQ(allocation_rank(allocation_matrix(line)), 5);
}

TEST(Allocation, MinimumNormSolutionSolvesAndIsShortest) {
  std::mt19937 rng(5);
  std::normal_distribution<double> G(0.0, 1.0);
  for (int N : {3, 4, 7}) {
    // GIVEN random attachment points and random wrenches
    Eigen::Matrix3Xd r(3, N);
    for (int k = 0; k < r.size(); ++k) r.data()[k] = 0.5 * G(rng);
    const Allocation alloc(r);
    ASSERT_EQ(alloc.rank, 6);
    const Eigen::MatrixXd B = null_space_basis(alloc.P);
    ASSERT_EQ(B.cols(), 3 * N - 6);
    EXPECT_LT((alloc.P * B).norm(), 1e-12);  // null space of P
    EXPECT_LT((B.transpose() * B - Eigen::MatrixXd::Identity(B.cols(), B.cols())).norm(), 1e-12);
    const Eigen::MatrixXd Ppinv = min_norm_pseudo_inverse(alloc);
    for (int trial = 0; trial < 20; ++trial) {
      Vector6d w;
      for (int k = 0; k < 6; ++k) w[k] = 10.0 * G(rng);
      // WHEN (35) is evaluated
      Eigen::VectorXd t(3 * N);
      min_norm_allocation(alloc, w, t);
      // THEN P t = w, the precomputed pseudo-inverse gives the same t,
      EXPECT_LT((alloc.P * t - w).norm(), 1e-10 * (1 + w.norm()));
      EXPECT_LT((Ppinv * w - t).norm(), 1e-10 * (1 + t.norm()));
      // AND any other solution t + B c is longer (t is orthogonal to the null space)
      EXPECT_LT((B.transpose() * t).norm(), 1e-10 * (1 + t.norm()));
      Eigen::VectorXd c(B.cols());
      for (int k = 0; k < c.size(); ++k) c[k] = G(rng);
      const Eigen::VectorXd other = t + B * c;
      EXPECT_LT((alloc.P * other - w).norm(), 1e-10 * (1 + w.norm()));
      EXPECT_GT(other.norm(), t.norm());
    }
  }
}

/// sum_i |t_i . u_i|^2 + beta |t_i - (t_i . u_i) u_i|^2, C16's cost.
double along_cable_cost(const Eigen::VectorXd& t, const Eigen::Matrix3Xd& u, double beta) {
  double cost = 0.0;
  for (Eigen::Index i = 0; i < u.cols(); ++i) {
    const Vec3 t_i = t.segment<3>(3 * i);
    const double along = t_i.dot(u.col(i));
    cost += along * along + beta * (t_i - along * u.col(i)).squaredNorm();
  }
  return cost;
}

/// The force across each cable, summed over the cables.
double across_cable_norm(const Eigen::VectorXd& t, const Eigen::Matrix3Xd& u) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < u.cols(); ++i) {
    const Vec3 t_i = t.segment<3>(3 * i);
    sum += (t_i - t_i.dot(u.col(i)) * u.col(i)).squaredNorm();
  }
  return std::sqrt(sum);
}

TEST(Allocation, AlongCableSolutionSolvesAndIsTheCheapestInItsWeights) {
  std::mt19937 rng(11);
  std::normal_distribution<double> G(0.0, 1.0);
  for (int N : {3, 4, 7}) {
    // GIVEN random attachment points, random cable directions (mostly downward, as hanging
    // cables are) and random wrenches
    Eigen::Matrix3Xd r(3, N), u(3, N);
    for (int k = 0; k < r.size(); ++k) r.data()[k] = 0.5 * G(rng);
    for (int i = 0; i < N; ++i) u.col(i) = Vec3(0.4 * G(rng), 0.4 * G(rng), 1.0).normalized();
    const Allocation alloc(r);
    ASSERT_EQ(alloc.rank, 6);
    const Matrix6d PPt = alloc.P * alloc.P.transpose();
    const Eigen::MatrixXd B = null_space_basis(alloc.P);
    for (int trial = 0; trial < 20; ++trial) {
      Vector6d w;
      for (int k = 0; k < 6; ++k) w[k] = 10.0 * G(rng);
      // WHEN it is allocated with beta = 1, 30 and 1000
      Eigen::VectorXd t_min(3 * N), t_1(3 * N), t_30(3 * N), t_1000(3 * N);
      min_norm_allocation(alloc, w, t_min);
      along_cable_allocation(PPt, r, u, 1.0, w, t_1);
      along_cable_allocation(PPt, r, u, 30.0, w, t_30);
      along_cable_allocation(PPt, r, u, 1000.0, w, t_1000);
      // THEN beta = 1 is the minimum-norm solution (35),
      EXPECT_LT((t_1 - t_min).norm(), 1e-10 * (1 + t_min.norm()));
      // every solution has the wrench w,
      for (const Eigen::VectorXd* t : {&t_30, &t_1000})
        EXPECT_LT((alloc.P * *t - w).norm(), 1e-9 * (1 + w.norm()));
      // no other solution t + B c costs less in the weights (the optimum),
      for (int k = 0; k < 5; ++k) {
        Eigen::VectorXd c(B.cols());
        for (Eigen::Index j = 0; j < c.size(); ++j) c[j] = 0.1 * G(rng);
        EXPECT_GT(along_cable_cost(t_30 + B * c, u, 30.0), along_cable_cost(t_30, u, 30.0));
      }
      // AND a heavier weight asks the cables for less force across themselves
      const double across_min = across_cable_norm(t_min, u);
      const double across_30 = across_cable_norm(t_30, u);
      EXPECT_LT(across_30, across_min + 1e-12);
      EXPECT_LT(across_cable_norm(t_1000, u), across_30 + 1e-12);
    }
  }
}

}  // namespace
}  // namespace cotrans
