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

void along_cable_allocation(const Matrix6d& PPt, const Eigen::Matrix3Xd& r_i,
                            const Eigen::Matrix3Xd& u_i, double beta, const Vector6d& w,
                            Eigen::Ref<Eigen::VectorXd> t) {
  const Eigen::Index N = r_i.cols();
  const double inv_beta = 1.0 / beta;
  // C16: A = sum_i P_i W_i^-1 P_i^T with W_i^-1 = u u^T + (I - u u^T) / beta, i.e.
  // A = P P^T / beta + (1 - 1/beta) sum_i q_i q_i^T, q_i = P_i u_i = (u_i, r_i x u_i) the
  // wrench of a unit tension along cable i (P_i = [I; S(r_i)], the block of (14)).
  Matrix6d A = inv_beta * PPt;
  for (Eigen::Index i = 0; i < N; ++i) {
    Vector6d q_i;
    q_i.head<3>() = u_i.col(i);
    q_i.tail<3>() = r_i.col(i).cross(u_i.col(i));             // Eq. (14), S(r_i) u_i
    A.noalias() += (1.0 - inv_beta) * (q_i * q_i.transpose());
  }
  const Vector6d y = A.llt().solve(w);
  // C16: t_i = W_i^-1 P_i^T y, with P_i^T y = y_F + S(r_i)^T y_M = y_F + y_M x r_i.
  for (Eigen::Index i = 0; i < N; ++i) {
    const Eigen::Vector3d u = u_i.col(i);
    const Eigen::Vector3d v = y.head<3>() + y.tail<3>().cross(r_i.col(i));
    t.segment<3>(3 * i) = inv_beta * v + (1.0 - inv_beta) * u.dot(v) * u;
  }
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
