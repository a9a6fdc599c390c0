#include "cotrans/rotation.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace cotrans {
namespace {

Vec3 random_euler(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.4, 1.4), y(-3.1, 3.1);
  return {u(rng), u(rng), y(rng)};
}

TEST(Rotation, Eq3IsZyxProductAndOrthonormal) {
  // GIVEN random Euler angles WHEN R is built by eq. (3) THEN it equals Rz Ry Rx and is in SO(3).
  std::mt19937 rng(1);
  for (int k = 0; k < 100; ++k) {
    const Vec3 e = random_euler(rng);
    const Mat3 R = rotation_zyx(e);
    const Mat3 ref = (Eigen::AngleAxisd(e.z(), Vec3::UnitZ()) *
                      Eigen::AngleAxisd(e.y(), Vec3::UnitY()) *
                      Eigen::AngleAxisd(e.x(), Vec3::UnitX())).toRotationMatrix();
    EXPECT_LT((R - ref).norm(), 1e-14);
    EXPECT_LT((R.transpose() * R - Mat3::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
    EXPECT_LT((euler_from_rotation(R) - e).norm(), 1e-12);
    EXPECT_LT((quaternion_from_euler(e).toRotationMatrix() - R).norm(), 1e-14);
  }
}

TEST(Rotation, GammaMapsBodyRateToEulerRates) {
  // GIVEN Theta and a body rate w WHEN R is advanced by R S(w) dt THEN the Euler angles
  // change by Gamma(Theta) w dt (eq. (4)), and Psi = Gamma^{-1} (eq. (66)).
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < 50; ++k) {
    const Vec3 e = random_euler(rng);
    const Vec3 w(n(rng), n(rng), n(rng));
    const double h = 1e-6;
    const Mat3 R = rotation_zyx(e);
    const Mat3 Rp = R * Eigen::AngleAxisd(h * w.norm(), w.normalized()).toRotationMatrix();
    const Mat3 Rm = R * Eigen::AngleAxisd(-h * w.norm(), w.normalized()).toRotationMatrix();
    const Vec3 rate = (euler_from_rotation(Rp) - euler_from_rotation(Rm)) / (2 * h);
    EXPECT_LT((rate - gamma_matrix(e) * w).norm(), 1e-6 * (1 + rate.norm()));
    EXPECT_LT((psi_matrix(e) * gamma_matrix(e) - Mat3::Identity()).norm(), 1e-12);
  }
}

TEST(Rotation, PsiDotMatchesFiniteDifference) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < 50; ++k) {
    const Vec3 e = random_euler(rng);
    const Vec3 ed(n(rng), n(rng), n(rng));
    const double h = 1e-6;
    const Mat3 fd = (psi_matrix(e + h * ed) - psi_matrix(e - h * ed)) / (2 * h);
    EXPECT_LT((fd - psi_matrix_dot(e, ed)).norm(), 1e-8);
  }
}

TEST(Rotation, WrapAngleRange) {
  EXPECT_NEAR(wrap_angle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrap_angle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrap_angle(0.5), 0.5, 1e-15);
  EXPECT_NEAR(wrap_angle(-7.0), -7.0 + 2 * M_PI, 1e-12);
}

}  // namespace
}  // namespace cotrans
