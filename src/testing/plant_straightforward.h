#pragma once
// Test-only: the straightforward plant derivative, frozen as it was before the
// optimisations of docs/benchmarks.md (src/plant.cc, src/lcp.cc of that time): every derivative
// builds the dense N x N Delassus matrix and solves the tension LCP by dense Cholesky pivots. The
// optimised plant_derivative() is compared with it to 1e-12 (src/plant_fast_test.cc). Do not
// optimise.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "cotrans/plant.h"

namespace cotrans::testing {

namespace frozen_lcp {

struct LcpResult {
  int pivots = 0;
  bool ok = false;
};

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

inline LcpResult solve_lcp_spd(int n, const Eigen::MatrixXd& M, const Eigen::VectorXd& q,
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


}  // namespace frozen_lcp

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// sat(F) of eq. (1) on [0, F_M]; a non-finite command is reported, not clamped.
inline double sat_thrust(double F, double F_M) {
  if (!std::isfinite(F)) return kNaN;
  return std::clamp(F, 0.0, F_M);
}

inline double clamp_speed(double omega, double max_speed) {
  if (!std::isfinite(omega)) return kNaN;
  return std::clamp(omega, 0.0, max_speed);
}

/// Applied thrust and body torque of quadrotor i.
inline void actuation(const Model& model, const PlantInput& input, bool rotor_level, int i,
                      double& F_applied, Vec3& tau_applied) {
  const QuadrotorModel& quad = model.quadrotors[i];
  if (rotor_level) {
    const RotorModel& rot = *quad.rotor;
    double u[4];  // omega_k^2 with omega_k clamped to [0, max_speed]
    for (int k = 0; k < 4; ++k) {
      const double om = clamp_speed(input.rotor_speed(k, i), rot.max_speed);
      u[k] = om * om;
    }
    const double v = rot.thrust_factor, l = rot.arm_length, d = rot.drag_factor;
    // Remark 8 (rotors front, right, rear, left), drag factor in the yaw row (paper-notes).
    const double F = v * (u[0] + u[1] + u[2] + u[3]);
    tau_applied = Vec3(l * v * (u[3] - u[1]), l * v * (u[2] - u[0]),
                       d * (u[0] - u[1] + u[2] - u[3]));
    F_applied = sat_thrust(F, quad.max_thrust);
  } else {
    F_applied = sat_thrust(input.thrust[i], quad.max_thrust);
    tau_applied = input.torque.col(i);
  }
}

/// q_dot = 1/2 q (x) (0, w), q = (w, x, y, z) stored at q[0..3], w in the body frame.
/// (Everything is loaded before the first store: q_dot may alias nothing, but the compiler
/// cannot know that.)
inline void quaternion_rate(const double* q, const Vec3& w, double* q_dot) {
  const double qw = q[0], qx = q[1], qy = q[2], qz = q[3];
  const double wx = w[0], wy = w[1], wz = w[2];
  const double d0 = -0.5 * (qx * wx + qy * wy + qz * wz);
  const double d1 = 0.5 * (qw * wx + qy * wz - qz * wy);
  const double d2 = 0.5 * (qw * wy + qz * wx - qx * wz);
  const double d3 = 0.5 * (qw * wz + qx * wy - qy * wx);
  q_dot[0] = d0;
  q_dot[1] = d1;
  q_dot[2] = d2;
  q_dot[3] = d3;
}

/// Rotation matrix of the normalised quaternion q = (w, x, y, z).
inline Mat3 rotation_of(const double* q) {
  return Quat(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
}

/// R e_z of the normalised quaternion, without normalising: the third column of
/// R(q / |q|) = (1/|q|^2) (2(xz + wy), 2(yz - wx), w^2 - x^2 - y^2 + z^2).
inline Vec3 body_z_axis(const double* q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double s = 1.0 / (w * w + x * x + y * y + z * z);
  return s * Vec3(2.0 * (x * z + w * y), 2.0 * (y * z - w * x), w * w - x * x - y * y + z * z);
}

/// Per-cable geometry shared by the derivative and the impulse: fills ws.n, ws.length,
/// ws.length_rate, ws.c_L, ws.u_L for every cable. R_WL and w_W_L are the payload's.
inline void cable_geometry(const Model& model, const Eigen::VectorXd& x, const Mat3& R_WL,
                           const Vec3& w_W_L, PlantWorkspace& ws, int i) {
  const Eigen::Map<const Vec3> p_W_L(x.data()), v_W_L(x.data() + 3);
  const double* xi = x.data() + kBodyStateSize * (i + 1);
  const Eigen::Map<const Vec3> p_W_i(xi), v_W_i(xi + 3);
  const Vec3& r_i = model.quadrotors[i].attachment;
  const Vec3 s_W = R_WL * r_i;                                 // R_WL r_i
  const Vec3 d = p_W_L + s_W - p_W_i;                          // a_i - p_i
  const double L = d.norm();
  const Vec3 n_i = L > 0.0 ? Vec3(d / L) : Vec3::UnitZ();      // UAV -> attachment
  const Vec3 d_dot = v_W_L + w_W_L.cross(s_W) - v_W_i;         // a_i' - p_i'
  const Vec3 e_i = R_WL.transpose() * n_i;                     // paper's e_i (payload frame)
  const Vec3 c_i = r_i.cross(e_i);
  const double L_dot = n_i.dot(d_dot);
  Eigen::Map<Vec3>(ws.n.data() + 3 * i) = n_i;
  Eigen::Map<Vec3>(ws.e_L.data() + 3 * i) = e_i;
  Eigen::Map<Vec3>(ws.c_L.data() + 3 * i) = c_i;
  Eigen::Map<Vec3>(ws.u_L.data() + 3 * i) = ws.inertia_inv[0] * c_i;
  ws.length[i] = L;
  ws.length_rate[i] = L_dot;
  // Centripetal part of L'' (1*): (|d'|^2 - L'^2) / L, kept in accel_free for the caller.
  ws.accel_free[i] = L > 0.0 ? (d_dot.squaredNorm() - L_dot * L_dot) / L : 0.0;
}

/// Delassus matrix (2*) of the cables ws.index[0..m) into the leading m x m block of ws.A.
inline void build_delassus(const Model& model, int m, PlantWorkspace& ws) {
  const double inv_m_L = 1.0 / model.payload.mass;
  const double* n = ws.n.data();
  const double* c = ws.c_L.data();
  const double* u = ws.u_L.data();
  const int* idx = ws.index.data();
  double* A = ws.A.data();
  const Eigen::Index ld = ws.A.rows();
  for (int a = 0; a < m; ++a) {
    const int i = idx[a];
    const double* n_i = n + 3 * i;
    const double* c_i = c + 3 * i;
    for (int b = a; b < m; ++b) {
      const int j = idx[b];
      const double* n_j = n + 3 * j;
      const double* u_j = u + 3 * j;
      const double A_ij = (n_i[0] * n_j[0] + n_i[1] * n_j[1] + n_i[2] * n_j[2]) * inv_m_L +
                          (c_i[0] * u_j[0] + c_i[1] * u_j[1] + c_i[2] * u_j[2]);
      A[a + b * ld] = A_ij;
      A[b + a * ld] = A_ij;
    }
    A[a + a * ld] += 1.0 / model.quadrotors[i].mass;
  }
}

}  // namespace

inline void plant_derivative_straightforward(const Model& model, const State& state,
                                             const PlantInput& input,
                      PlantWorkspace& ws, PlantOutput& out) {
  const int N = model.num_uavs();
  const Eigen::VectorXd& x = state.x;
  assert(x.size() == kBodyStateSize * (N + 1) && state.num_uavs() == N);
  assert(out.x_dot.size() == x.size() && out.tension.size() == N && ws.n.cols() == N);
  double* xd = out.x_dot.data();
  const Vec3 g_W(0.0, 0.0, model.gravity);  // +g e_z, z down

  // ---- Payload, eq. (2) without cable forces.
  const double* xL = x.data();
  const Eigen::Map<const Vec3> v_W_L(xL + 3), w_L_L(xL + 10);
  const Mat3& J_L = model.payload.inertia;
  const Mat3 R_WL = rotation_of(xL + 6);
  const Vec3 w_W_L = R_WL * w_L_L;
  // Eq. (2), J_L w_L' + S(w_L) J_L w_L = (cable moments, added below).
  Vec3 w_dot_L = ws.inertia_inv[0] * (-w_L_L.cross(J_L * w_L_L));
  Vec3 v_dot_L = g_W;  // Eq. (2), m_L p_L'' = m_L g e_z - sum T_i n_i (added below)

  // ---- Quadrotors, eq. (1) without the cable force, and the cable geometry.
  const bool rotor_level = model.rotor_level();
  for (int i = 0; i < N; ++i) {
    const QuadrotorModel& quad = model.quadrotors[i];
    const int o = kBodyStateSize * (i + 1);
    const double* xi = x.data() + o;
    const Eigen::Map<const Vec3> v_W_i(xi + 3), w_B_i(xi + 10);
    double F_sat;
    Vec3 tau;
    actuation(model, input, rotor_level, i, F_sat, tau);
    out.thrust_applied[i] = F_sat;
    out.torque_applied.col(i) = tau;
    const Vec3 thrust_accel = (F_sat / quad.mass) * body_z_axis(xi + 6);  // sat(F) R_i e_z / m_i
    const Vec3 a_free = g_W - thrust_accel;  // Eq. (1), first row without T_i
    // Eq. (1), J_i w_i' + S(w_i) J_i w_i = tau_i.
    const Vec3 w_dot_i = ws.inertia_inv[i + 1] * (tau - w_B_i.cross(quad.inertia * w_B_i));
    Eigen::Map<Vec3>(xd + o) = v_W_i;
    Eigen::Map<Vec3>(xd + o + 3) = a_free;
    quaternion_rate(xi + 6, w_B_i, xd + o + 6);
    Eigen::Map<Vec3>(xd + o + 10) = w_dot_i;

    cable_geometry(model, x, R_WL, w_W_L, ws, i);
    // L_i'' with T = 0, (1*): n.(g e_z - a_free) + c_i.w_L'(T=0) + e_i.(w_L x (w_L x r_i))
    // + (|d'|^2 - L'^2)/L (the last term is already in accel_free from cable_geometry).
    const Eigen::Map<const Vec3> n_i(ws.n.data() + 3 * i), e_i(ws.e_L.data() + 3 * i),
        c_i(ws.c_L.data() + 3 * i);
    ws.accel_free[i] += n_i.dot(thrust_accel) + c_i.dot(w_dot_L) +
                        e_i.dot(w_L_L.cross(w_L_L.cross(quad.attachment)));
  }

  // ---- Cable tensions.
  out.lcp_pivots = 0;
  out.lcp_ok = true;
  if (model.cables.kind == CableKind::kRigid) {
    const double beta = model.cables.baumgarte_rate;
    int m = 0;
    for (int i = 0; i < N; ++i) {
      out.tension[i] = 0.0;
      if (state.taut[i]) ws.index[m++] = i;
    }
    if (m > 0) {
      build_delassus(model, m, ws);
      for (int a = 0; a < m; ++a) {
        const int i = ws.index[a];
        const double g_i = ws.length[i] - model.quadrotors[i].cable_length;
        // w = -(g'' + 2 beta g' + beta^2 g) = A T + b  (Baumgarte-stabilised constraint)
        ws.b[a] = -(ws.accel_free[i] + 2.0 * beta * ws.length_rate[i] + beta * beta * g_i);
      }
      const frozen_lcp::LcpResult r =
          frozen_lcp::solve_lcp_spd(m, ws.A, ws.b, ws.T, ws.w, ws.scratch_mat, ws.scratch_vec,
                                ws.lcp_free, ws.lcp_members, ws.lcp_max_pivots);
      out.lcp_pivots = r.pivots;
      out.lcp_ok = r.ok;  // on failure ws.T is NaN and so is x_dot
      for (int a = 0; a < m; ++a) out.tension[ws.index[a]] = ws.T[a];
    }
  } else {
    const double k = model.cables.stiffness, c = model.cables.damping;
    for (int i = 0; i < N; ++i) {
      const double stretch = ws.length[i] - model.quadrotors[i].cable_length;
      out.tension[i] = stretch > 0.0 ? std::max(0.0, k * stretch + c * ws.length_rate[i]) : 0.0;
    }
  }

  // ---- Apply the tensions: +T_i n_i on UAV i (eq. (1)), -T_i n_i on the payload (eq. (2)),
  // and the payload moment sum S(r_i)(-T_i e_i) (eq. (2)).
  const double inv_m_L = 1.0 / model.payload.mass;
  for (int i = 0; i < N; ++i) {
    const double T_i = out.tension[i];
    if (T_i == 0.0) continue;
    const Eigen::Map<const Vec3> n_i(ws.n.data() + 3 * i);
    Eigen::Map<Vec3>(xd + kBodyStateSize * (i + 1) + 3) += (T_i / model.quadrotors[i].mass) * n_i;
    v_dot_L -= (T_i * inv_m_L) * n_i;
    w_dot_L -= T_i * Eigen::Map<const Vec3>(ws.u_L.data() + 3 * i);
  }
  Eigen::Map<Vec3>(xd + 0) = v_W_L;
  Eigen::Map<Vec3>(xd + 3) = v_dot_L;
  quaternion_rate(xL + 6, w_L_L, xd + 6);
  Eigen::Map<Vec3>(xd + 10) = w_dot_L;
}


inline int resolve_cable_impulses_straightforward(const Model& model, State& state,
                                                 PlantWorkspace& ws) {
  const int N = model.num_uavs();
  Eigen::VectorXd& x = state.x;
  const Mat3 R_WL = rotation_of(x.data() + 6);
  const Vec3 w_W_L = R_WL * Eigen::Map<const Vec3>(x.data() + 10);
  const double thr = model.cables.slack_threshold;
  int m = 0;
  for (int i = 0; i < N; ++i) {
    cable_geometry(model, x, R_WL, w_W_L, ws, i);
    const double g_i = ws.length[i] - model.quadrotors[i].cable_length;
    if (g_i >= -thr && (state.taut[i] || ws.length_rate[i] > 0.0)) ws.index[m++] = i;
  }
  if (m == 0) return 0;
  // Velocity-level LCP: g'+ = g'- - A Lambda; w = -g'+ = A Lambda + b, b = -g'-.
  build_delassus(model, m, ws);
  for (int a = 0; a < m; ++a) ws.b[a] = -ws.length_rate[ws.index[a]];
  const frozen_lcp::LcpResult r =
      frozen_lcp::solve_lcp_spd(m, ws.A, ws.b, ws.T, ws.w, ws.scratch_mat, ws.scratch_vec,
                            ws.lcp_free, ws.lcp_members, ws.lcp_max_pivots);
  if (!r.ok) return -1;
  const double inv_m_L = 1.0 / model.payload.mass;
  Eigen::Map<Vec3> v_W_L(x.data() + 3), w_L_L(x.data() + 10);
  int count = 0;
  for (int a = 0; a < m; ++a) {
    const int i = ws.index[a];
    state.taut[i] = 1;
    const double Lambda = ws.T[a];
    if (!(Lambda > 0.0)) continue;
    ++count;
    const Vec3 n_i = ws.n.col(i);
    // Impulse +Lambda n_i on UAV i, -Lambda n_i at a_i on the payload (eqs. (1)-(2) integrated
    // over the impact instant).
    Eigen::Map<Vec3>(x.data() + kBodyStateSize * (i + 1) + 3) +=
        (Lambda / model.quadrotors[i].mass) * n_i;
    v_W_L -= (Lambda * inv_m_L) * n_i;
    w_L_L -= Lambda * ws.u_L.col(i);
  }
  return count;
}

}  // namespace cotrans::testing
