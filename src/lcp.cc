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

/// Factorisation of the SPD C (lower triangle, packed nf x nf column-major) in place and the
/// solve C y = rhs in place (Y holds rhs on entry). K > 0 fixes nf at compile time (unrolled
/// small cases) and uses C = L D L' (unit L): one reciprocal per column and no square root on
/// the critical path. K = 0: Cholesky C = L L', the diagonal receiving 1 / l_jj (the solves
/// multiply by it). Either way a pivot d_j <= 0 (or non-finite) reports "not PD".
template <int K>
bool factor_solve(int nf_runtime, double* C, double* Y) {
  if constexpr (K > 0) {
    double D[K], inv_D[K];
    for (int j = 0; j < K; ++j) {
      double d = C[j + j * K];
      for (int k = 0; k < j; ++k) d -= C[j + k * K] * C[j + k * K] * D[k];
      if (!(d > 0.0) || !std::isfinite(d)) return false;
      D[j] = d;
      inv_D[j] = 1.0 / d;
      for (int i = j + 1; i < K; ++i) {
        double s = C[i + j * K];
        for (int k = 0; k < j; ++k) s -= C[i + k * K] * C[j + k * K] * D[k];
        C[i + j * K] = s * inv_D[j];
      }
    }
    for (int i = 0; i < K; ++i) {  // forward: L y = rhs
      double s = Y[i];
      for (int k = 0; k < i; ++k) s -= C[i + k * K] * Y[k];
      Y[i] = s;
    }
    for (int i = 0; i < K; ++i) Y[i] *= inv_D[i];  // D
    for (int i = K - 1; i >= 0; --i) {  // backward: L' z_F = y
      double s = Y[i];
      for (int k = i + 1; k < K; ++k) s -= C[k + i * K] * Y[k];
      Y[i] = s;
    }
    return true;
  } else {
    const int nf = nf_runtime;
    for (int j = 0; j < nf; ++j) {
      double* Cj = C + j * nf;  // column j
      double d = Cj[j];
      for (int k = 0; k < j; ++k) d -= C[j + k * nf] * C[j + k * nf];
      if (!(d > 0.0) || !std::isfinite(d)) return false;
      const double inv_l = 1.0 / std::sqrt(d);
      Cj[j] = inv_l;
      for (int i = j + 1; i < nf; ++i) {
        double s = Cj[i];
        for (int k = 0; k < j; ++k) s -= C[i + k * nf] * C[j + k * nf];
        Cj[i] = s * inv_l;
      }
    }
    for (int i = 0; i < nf; ++i) {  // forward: L y = rhs
      double s = Y[i];
      for (int k = 0; k < i; ++k) s -= C[i + k * nf] * Y[k];
      Y[i] = s * C[i + i * nf];
    }
    for (int i = nf - 1; i >= 0; --i) {  // backward: L' z_F = y
      const double* Ci = C + i * nf;
      double s = Y[i];
      for (int k = i + 1; k < nf; ++k) s -= Ci[k] * Y[k];
      Y[i] = s * Ci[i];
    }
    return true;
  }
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

/// Dense M: the principal subsystem by Cholesky of M_FF, w_G = q_G + M_GF z_F.
struct DenseSystem {
  const double* Md;
  Eigen::Index ldM;
  double* C;  // nf x nf, column-major, leading dimension nf
  double diag(int i) const { return Md[i + i * ldM]; }
  /// z_F of M_FF z_F = -q_F into Y[0..nf), S = the free indices.
  bool solve(int nf, const int* S, const double* q, double* Y) {
    for (int c = 0; c < nf; ++c) {
      const double* Mc = Md + S[c] * ldM;
      for (int r = c; r < nf; ++r) C[r + c * nf] = Mc[S[r]];
    }
    for (int i = 0; i < nf; ++i) Y[i] = -q[S[i]];
    return factor_solve_dispatch(nf, C, Y);
  }
  double w_outside(int i, int nf, const int* S, const double* q, const double* Y) const {
    double s = q[i];
    for (int a = 0; a < nf; ++a) s += Md[i + S[a] * ldM] * Y[a];
    return s;
  }
};

/// M = diag(d) + B' W B, S0 = W^-1: the subsystem by the Woodbury identity,
///   z_F = D^-1 (r - B_F' u),  (S0 + B_F D^-1 B_F') u = B_F D^-1 r,  r = -q_F,
/// and w_G = q_G + M_GF z_F = q_G + B_G' W B_F z_F = q_G + B_G' u (B_F z_F = S0 u).
struct LowRankSystem {
  const double* d;
  const double* B;
  const double* S0;
  const double* m_diag;
  double u[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  double diag(int i) const { return m_diag[i]; }
  bool solve(int nf, const int* S, const double* q, double* Y) {
    double C[36];  // lower triangle of S0 + sum_F b b' / d, column-major
    for (int c = 0; c < 6; ++c)
      for (int r = c; r < 6; ++r) C[r + 6 * c] = S0[r + 6 * c];
    for (int k = 0; k < 6; ++k) u[k] = 0.0;
    for (int a = 0; a < nf; ++a) {
      const int i = S[a];
      if (!(d[i] > 0.0)) return false;
      const double* b = B + 6 * i;
      const double inv_d = 1.0 / d[i];
      const double r = -q[i];
      for (int c = 0; c < 6; ++c) {
        const double bc = inv_d * b[c];
        for (int rr = c; rr < 6; ++rr) C[rr + 6 * c] += bc * b[rr];
        u[c] += bc * r;
      }
      Y[a] = r;
    }
    if (!factor_solve<6>(6, C, u)) return false;
    for (int a = 0; a < nf; ++a) {
      const int i = S[a];
      const double* b = B + 6 * i;
      const double bu = b[0] * u[0] + b[1] * u[1] + b[2] * u[2] + b[3] * u[3] + b[4] * u[4] +
                        b[5] * u[5];
      Y[a] = (Y[a] - bu) / d[i];
    }
    return true;
  }
  double w_outside(int i, int /*nf*/, const int* /*S*/, const double* q,
                   const double* /*Y*/) const {
    const double* b = B + 6 * i;
    return q[i] + (b[0] * u[0] + b[1] * u[1] + b[2] * u[2] + b[3] * u[3] + b[4] * u[4] +
                   b[5] * u[5]);
  }
};

/// Block principal pivoting (lcp.h) over a subsystem solver `sys`.
template <class System>
LcpResult pivot(int n, System& sys, const Eigen::VectorXd& q, Eigen::VectorXd& z,
                Eigen::VectorXd& w, double* Y, Eigen::VectorXi& in_free,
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
    diag_max = std::max(diag_max, sys.diag(i));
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

  const double* qd = q.data();
  double* Z = z.data();
  double* W = w.data();
  int* F = in_free.data();
  int* S = members.data();
  for (;;) {
    // Free set F and the principal subsystem M_FF z_F = -q_F (M_FF is PD).
    int nf = 0;
    for (int i = 0; i < n; ++i)
      if (F[i]) S[nf++] = i;
    if (!sys.solve(nf, S, qd, Y)) {
      fail(n, z, w);
      return res;
    }
    for (int i = 0; i < n; ++i) Z[i] = 0.0;
    for (int a = 0; a < nf; ++a) Z[S[a]] = Y[a];
    // w_F = 0 by construction; w_G = q_G + M_GF z_F.
    for (int i = 0; i < n; ++i) W[i] = F[i] ? 0.0 : sys.w_outside(i, nf, S, qd, Y);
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

}  // namespace

LcpResult solve_lcp_spd(int n, const Eigen::MatrixXd& M, const Eigen::VectorXd& q,
                        Eigen::VectorXd& z, Eigen::VectorXd& w, Eigen::MatrixXd& chol,
                        Eigen::VectorXd& y, Eigen::VectorXi& in_free,
                        Eigen::VectorXi& members, int max_pivots) {
  DenseSystem sys{M.data(), M.rows(), chol.data()};
  return pivot(n, sys, q, z, w, y.data(), in_free, members, max_pivots);
}

LcpResult solve_lcp_spd_low_rank(int n, const double* d, const double* B, const double* S0,
                                 const double* m_diag, const Eigen::VectorXd& q,
                                 Eigen::VectorXd& z, Eigen::VectorXd& w, Eigen::VectorXd& y,
                                 Eigen::VectorXi& in_free, Eigen::VectorXi& members,
                                 int max_pivots) {
  LowRankSystem sys{d, B, S0, m_diag};
  return pivot(n, sys, q, z, w, y.data(), in_free, members, max_pivots);
}

}  // namespace cotrans::detail
