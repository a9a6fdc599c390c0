#include "lcp.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cotrans::detail {

namespace {

void fail(int n, Eigen::VectorXd& z, Eigen::VectorXd& w) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < n; ++i) z[i] = w[i] = nan;
}

/// Cholesky factorisation C = L L' in place (lower triangle, packed nf x nf column-major) and
/// the solve L L' y = rhs in place (Y holds rhs on entry). K > 0 fixes nf at compile time (unrolled small cases).
template <int K>
bool factor_solve(int nf_runtime, double* C, double* Y) {
  const int nf = K > 0 ? K : nf_runtime;
  for (int j = 0; j < nf; ++j) {
    double* Cj = C + j * nf;  // column j
    double d = Cj[j];
    for (int k = 0; k < j; ++k) d -= C[j + k * nf] * C[j + k * nf];
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    const double l_jj = std::sqrt(d);
    const double inv_l = 1.0 / l_jj;
    Cj[j] = l_jj;
    for (int i = j + 1; i < nf; ++i) {
      double s = Cj[i];
      for (int k = 0; k < j; ++k) s -= C[i + k * nf] * C[j + k * nf];
      Cj[i] = s * inv_l;
    }
  }
  for (int i = 0; i < nf; ++i) {  // forward: L y = rhs
    double s = Y[i];
    for (int k = 0; k < i; ++k) s -= C[i + k * nf] * Y[k];
    Y[i] = s / C[i + i * nf];
  }
  for (int i = nf - 1; i >= 0; --i) {  // backward: L' z_F = y
    const double* Ci = C + i * nf;
    double s = Y[i];
    for (int k = i + 1; k < nf; ++k) s -= Ci[k] * Y[k];
    Y[i] = s / Ci[i];
  }
  return true;
}

bool factor_solve_dispatch(int nf, double* C, double* Y) {
  switch (nf) {
    case 1: return factor_solve<1>(nf, C, Y);
    case 2: return factor_solve<2>(nf, C, Y);
    case 3: return factor_solve<3>(nf, C, Y);
    case 4: return factor_solve<4>(nf, C, Y);
    case 5: return factor_solve<5>(nf, C, Y);
    case 6: return factor_solve<6>(nf, C, Y);
    default: return factor_solve<0>(nf, C, Y);
  }
}

}  // namespace

LcpResult solve_lcp_spd(int n, const Eigen::MatrixXd& M, const Eigen::VectorXd& q,
                        Eigen::VectorXd& z, Eigen::VectorXd& w, Eigen::MatrixXd& chol,
                        Eigen::VectorXd& y, Eigen::VectorXi& in_free,
                        Eigen::VectorXi& members, int max_pivots) {
  LcpResult res;
  if (n <= 0) {
    res.ok = true;
    return res;
  }
  // Scales for the feasibility tolerances: w has the units of q, z those of q / M.
  double q_max = 0.0, diag_max = 0.0;
  // (A NaN in q or M needs no check here: it reaches z, or fails the Cholesky pivot test, and
  // the final finiteness check reports it.)
  for (int i = 0; i < n; ++i) {
    q_max = std::max(q_max, std::abs(q[i]));
    diag_max = std::max(diag_max, M(i, i));
  }
  if (!(diag_max > 0.0) || !std::isfinite(q_max + diag_max)) {
    fail(n, z, w);
    return res;
  }
  const double tol_w = 1e-11 * q_max;
  const double tol_z = tol_w / diag_max;

  // Start from "every index free" (z_i > 0): the common case of all cables pulling.
  for (int i = 0; i < n; ++i) in_free[i] = 1;  // (F below)
  int best_infeasible = n + 1;
  int backups = 3;  // block exchanges allowed without progress before Murty's rule

  const double* Md = M.data();
  const Eigen::Index ldM = M.rows();
  double* C = chol.data();  // nf x nf, column-major, leading dimension nf
  double* Y = y.data();
  double* Z = z.data();
  double* W = w.data();
  int* F = in_free.data();
  int* S = members.data();
  for (;;) {
    // Free set F and the principal subsystem M_FF z_F = -q_F, by Cholesky (M_FF is PD).
    int nf = 0;
    for (int i = 0; i < n; ++i)
      if (F[i]) S[nf++] = i;
    for (int c = 0; c < nf; ++c) {
      const double* Mc = Md + S[c] * ldM;
      for (int r = c; r < nf; ++r) C[r + c * nf] = Mc[S[r]];
    }
    for (int i = 0; i < nf; ++i) Y[i] = -q[S[i]];
    if (!factor_solve_dispatch(nf, C, Y)) {
      fail(n, z, w);
      return res;
    }
    for (int i = 0; i < n; ++i) Z[i] = 0.0;
    for (int a = 0; a < nf; ++a) Z[S[a]] = Y[a];
    // w_F = 0 by construction; w_G = q_G + M_GF z_F.
    for (int i = 0; i < n; ++i) {
      if (F[i]) {
        W[i] = 0.0;
        continue;
      }
      double s = q[i];
      for (int a = 0; a < nf; ++a) s += Md[i + S[a] * ldM] * Y[a];
      W[i] = s;
    }
    // Infeasible indices: z_i < 0 in F, w_i < 0 outside F.
    int infeasible = 0, largest = -1;
    for (int i = 0; i < n; ++i) {
      const bool bad = F[i] ? (Z[i] < -tol_z) : (W[i] < -tol_w);
      if (bad) {
        ++infeasible;
        largest = i;
      }
    }
    if (infeasible == 0) {
      for (int i = 0; i < n; ++i) {
        Z[i] = std::max(Z[i], 0.0);  // within tolerance of zero
        W[i] = std::max(W[i], 0.0);
        if (!std::isfinite(Z[i]) || !std::isfinite(W[i])) {
          fail(n, z, w);
          return res;
        }
      }
      res.ok = true;
      return res;
    }
    if (res.pivots >= max_pivots) {
      fail(n, z, w);
      return res;
    }
    ++res.pivots;
    if (infeasible < best_infeasible) {  // progress: exchange the whole infeasible block
      best_infeasible = infeasible;
      backups = 3;
    } else if (backups > 0) {
      --backups;
    } else {  // Murty's rule: exchange only the largest infeasible index (finite for P)
      F[largest] = !F[largest];
      continue;
    }
    for (int i = 0; i < n; ++i) {
      const bool bad = F[i] ? (Z[i] < -tol_z) : (W[i] < -tol_w);
      if (bad) F[i] = !F[i];
    }
  }
}

}  // namespace cotrans::detail
