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
// M_FF z_F = -q_F by a Cholesky factorisation of the free set F.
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

/// Default pivot bound for an n x n problem.
inline int default_lcp_pivot_bound(int n) { return 50 + 20 * n; }

}  // namespace cotrans::detail
