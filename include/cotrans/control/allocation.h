#pragma once
// The "desired cable tension" allocation of the paper: P of (14) (Assumption 4:
// rank P = 6), the minimum-norm solution (35) [T_d1 e_d1; ...; T_dN e_dN] =
// P^T (P P^T)^{-1} [R_dL^T F_dL; M_dL] of (78), and a null-space basis of P (for the
// internal forces of the balanced formation, docs/paper-notes.md). The stacked vectors T_di e_di
// are payload-frame.
#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace cotrans {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Matrix6Xd = Eigen::Matrix<double, 6, Eigen::Dynamic>;

/// Eq. (14): P = [I_3 ... I_3; S(r_1) ... S(r_N)] (6 x 3N), r_i payload frame.
Matrix6Xd allocation_matrix(const Eigen::Matrix3Xd& r_i);

/// Numerical rank of P (singular values above tol * largest); Assumption 4 needs 6.
int allocation_rank(const Matrix6Xd& P, double tol = 1e-9);

/// P and the factorised P P^T (6 x 6), built once; solving allocates nothing.
struct Allocation {
  Matrix6Xd P;
  Eigen::LLT<Matrix6d> PPt;  ///< Cholesky of P P^T (valid when rank P = 6)
  int rank = 0;
  explicit Allocation(const Eigen::Matrix3Xd& r_i);
};

/// Eq. (35): t = P^T (P P^T)^{-1} w, the minimum-norm solution of P t = w.
/// t must have size 3N. No allocation.
void min_norm_allocation(const Allocation& alloc, const Vector6d& w,
                         Eigen::Ref<Eigen::VectorXd> t);

/// C16 of the corrected design (docs/paper-notes.md, C16): the solution of P t = w that
/// minimises sum_i |t_i . u_i|^2 + beta |t_i - (t_i . u_i) u_i|^2, i.e. the one that asks
/// each cable for as little force across its direction u_i (unit, payload frame; one column
/// per cable) as the wrench allows. With W_i^-1 = u_i u_i^T + (I - u_i u_i^T) / beta:
///   t_i = W_i^-1 P_i^T y,   (sum_i P_i W_i^-1 P_i^T) y = w,   P_i = [I; S(r_i)].
/// beta = 1 is the minimum-norm solution (35); beta > 0. t must have size 3N. No
/// allocation (fixed-size 6 x 6 solve). PPt is P P^T for these r_i (constant: build it once),
/// so that sum_i P_i W_i^-1 P_i^T = P P^T / beta + (1 - 1/beta) sum_i q_i q_i^T, q_i = P_i u_i.
void along_cable_allocation(const Matrix6d& PPt, const Eigen::Matrix3Xd& r_i,
                            const Eigen::Matrix3Xd& u_i, double beta, const Vector6d& w,
                            Eigen::Ref<Eigen::VectorXd> t);

/// The matrix P^T (P P^T)^{-1} (3N x 6) itself, for precomputation.
Eigen::MatrixXd min_norm_pseudo_inverse(const Allocation& alloc);

/// Orthonormal basis of the null space of P (3N x (3N - rank)): the internal cable force
/// directions that change no net wrench (the balanced formation's internal forces). Allocates (call
/// once).
Eigen::MatrixXd null_space_basis(const Matrix6Xd& P, double tol = 1e-9);

}  // namespace cotrans
