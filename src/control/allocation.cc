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
