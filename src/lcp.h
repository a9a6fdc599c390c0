#pragma once
// Internal: an exact finite solver for small linear complementarity problems with a
// symmetric positive-definite matrix (the cable Delassus matrix of the plant).
//
//   find z, w in R^n:   w = M z + q,   z >= 0,   w >= 0,   z' w = 0.
//
// Method: block principal pivoting (Judice & Pires 1994, "A block principal pivoting
// algorithm for large-scale strictly monotone LCPs"), which exchanges every infeasible index
// at once, falling back to Murty's single-index principal pivot (always the largest
// infeasible index, a fixed priority order) when the number of infeasibilities stops
// decreasing; Murty's rule is finite for any P-matrix, so the method terminates. Each pivot solves the principal subsystem
// M_FF z_F = -q_F by a factorisation of the free set F (L D L' up to 6 indices, else Cholesky).
// Not from the paper: the paper assumes taut cables and gives no tension solver.
//
// No allocation: every buffer is passed in, sized >= n (matrices >= n x n).
#include <Eigen/Core>

namespace cotrans::detail {

struct LcpResult {
  int pivots = 0;     ///< principal pivots (set exchanges) taken
  bool ok = false;    ///< false: non-finite data, non-PD pivot, or pivot bound reached
};

/// Solves the LCP (M, q) restricted to the leading n x n block of M and the first n entries
/// of q. Writes z (n) and w (n); on failure z and w are set to NaN.
///   chol     : scratch, >= n * n entries (used as a packed n x n)   y : scratch, >= n
///   in_free  : scratch, >= n         members : scratch, >= n
///   max_pivots: bound on set exchanges (the fallback iteration bound).
LcpResult solve_lcp_spd(int n, const Eigen::MatrixXd& M, const Eigen::VectorXd& q,
                        Eigen::VectorXd& z, Eigen::VectorXd& w, Eigen::MatrixXd& chol,
                        Eigen::VectorXd& y, Eigen::VectorXi& in_free,
                        Eigen::VectorXi& members, int max_pivots);

/// The same LCP for a matrix of the Delassus structure M = diag(d) + B' W B (d > 0, B 6 x n,
/// W 6 x 6 SPD), given by d, B, S0 = W^-1 and diag(M); M is never formed. Same pivoting rule,
/// same tolerances and the same results as solve_lcp_spd() on the dense M (to rounding). Each
/// pivot solves M_FF z_F = -q_F by the Woodbury identity (a 6 x 6 Cholesky of
/// S = S0 + sum_F b_i b_i' / d_i), and w_G = q_G + b_G' u with u = S^-1 B_F D_F^-1 (-q_F)
/// (= W B_F z_F), so a pivot is O(n) instead of O(n^3).
///   d : n diagonal entries   B : 6 x n, column-major (column j = b_j)
///   S0 : 6 x 6, column-major (lower triangle read)   m_diag : diag(M), n entries (it only
///   scales the tolerances, as in solve_lcp_spd)   y : scratch >= n   z, w, in_free, members
///   as above.
LcpResult solve_lcp_spd_low_rank(int n, const double* d, const double* B, const double* S0,
                                 const double* m_diag, const Eigen::VectorXd& q,
                                 Eigen::VectorXd& z, Eigen::VectorXd& w, Eigen::VectorXd& y,
                                 Eigen::VectorXi& in_free, Eigen::VectorXi& members,
                                 int max_pivots);

/// Default pivot bound for an n x n problem.
inline int default_lcp_pivot_bound(int n) { return 50 + 20 * n; }

}  // namespace cotrans::detail
