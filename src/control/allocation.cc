// Allocation of the desired cable tensions: eqs. (14), (35), (78) of the paper.
#include "cotrans/control/allocation.h"

#include <Eigen/SVD>

#include "cotrans/rotation.h"

namespace cotrans {

Matrix6Xd allocation_matrix(const Eigen::Matrix3Xd& r_i) {
  const Eigen::Index N = r_i.cols();
  Matrix6Xd P(6, 3 * N);
  for (Eigen::Index i = 0; i < N; ++i) {
    P.block<3, 3>(0, 3 * i).setIdentity();             // Eq. (14), I_3
    P.block<3, 3>(3, 3 * i) = skew(r_i.col(i));        // Eq. (14), S(r_i)
  }
  return P;
}

int allocation_rank(const Matrix6Xd& P, double tol) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(P);
  const auto& s = svd.singularValues();
  if (s.size() == 0 || s(0) <= 0.0) return 0;
  int rank = 0;
  for (Eigen::Index k = 0; k < s.size(); ++k)
    if (s(k) > tol * s(0)) ++rank;
  return rank;
}

Allocation::Allocation(const Eigen::Matrix3Xd& r_i)
    : P(allocation_matrix(r_i)), PPt(Matrix6d(P * P.transpose())), rank(allocation_rank(P)) {}

void min_norm_allocation(const Allocation& alloc, const Vector6d& w,
                         Eigen::Ref<Eigen::VectorXd> t) {
  const Vector6d y = alloc.PPt.solve(w);     // Eq. (35), (P P^T)^{-1} w (6 x 6, fixed size)
  t.noalias() = alloc.P.transpose() * y;     // Eq. (35), P^T (...)
}

namespace {
/// W_i^-1 = u u^T + (I - u u^T) / beta: the inverse of cable i's weight.
Eigen::Matrix3d inverse_cable_weight(const Eigen::Vector3d& u, double beta) {
  const double inv_beta = 1.0 / beta;
  Eigen::Matrix3d W_inv = (1.0 - inv_beta) * (u * u.transpose());
  W_inv.diagonal().array() += inv_beta;
  return W_inv;
}

/// W_i^-1 P_i^T (3 x 6), P_i = [I; S(r_i)] the block of (14), so P_i^T = [I, S(r_i)^T].
Eigen::Matrix<double, 3, 6> weighted_block_transpose(const Eigen::Matrix3d& W_inv,
                                                     const Eigen::Vector3d& r) {
  Eigen::Matrix<double, 3, 6> B;
  B.leftCols<3>() = W_inv;
  B.rightCols<3>() = W_inv * skew(r).transpose();
  return B;
}
}  // namespace

void along_cable_allocation(const Eigen::Matrix3Xd& r_i, const Eigen::Matrix3Xd& u_i,
                            double beta, const Vector6d& w, Eigen::Ref<Eigen::VectorXd> t) {
  const Eigen::Index N = r_i.cols();
  // C16: A = sum_i P_i W_i^-1 P_i^T (6 x 6, symmetric positive definite when rank P = 6).
  Matrix6d A = Matrix6d::Zero();
  for (Eigen::Index i = 0; i < N; ++i) {
    const Eigen::Matrix<double, 3, 6> B =
        weighted_block_transpose(inverse_cable_weight(u_i.col(i), beta), r_i.col(i));
    A.topRows<3>().noalias() += B;                          // I W^-1 P_i^T
    A.bottomRows<3>().noalias() += skew(r_i.col(i)) * B;    // S(r_i) W^-1 P_i^T
  }
  const Vector6d y = A.llt().solve(w);
  // C16: t_i = W_i^-1 P_i^T y.
  for (Eigen::Index i = 0; i < N; ++i)
    t.segment<3>(3 * i).noalias() =
        weighted_block_transpose(inverse_cable_weight(u_i.col(i), beta), r_i.col(i)) * y;
}

Eigen::MatrixXd min_norm_pseudo_inverse(const Allocation& alloc) {
  // Eq. (35): P^T (P P^T)^{-1} = (solve(P P^T, P))^T since P P^T is symmetric.
  return alloc.PPt.solve(Eigen::MatrixXd(alloc.P)).transpose();
}

Eigen::MatrixXd null_space_basis(const Matrix6Xd& P, double tol) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(P, Eigen::ComputeFullV);
  const auto& s = svd.singularValues();
  int rank = 0;
  for (Eigen::Index k = 0; k < s.size(); ++k)
    if (s(0) > 0.0 && s(k) > tol * s(0)) ++rank;
  const Eigen::Index n = P.cols();
  return svd.matrixV().rightCols(n - rank);
}

}  // namespace cotrans
