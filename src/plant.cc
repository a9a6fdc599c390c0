// The plant of the paper, eqs. (1)-(2): N quadrotors, one rigid payload, N massless cables.
//
// Where the code departs from / extends the paper (see docs/paper-notes.md, "Plant - cable
// model"):
//  - The paper takes T_i as given (taut cables). Here T_i is a constraint force: rigid
//    cables solve an N x N LCP over the taut set each evaluation (Baumgarte-stabilised
//    length constraint); elastic cables use a one-sided spring-damper.
//  - Attitude is a quaternion, q_dot = 1/2 q (x) (0, w), instead of Theta_dot = Gamma w
//    (eq. (1)-(2), second rows): no Euler singularity.
//  - sat() clamps to [0, F_Mi] (the paper's sat only clamps the top; F_i >= 0 is assumed).
//
// Cable constraint, cable i (a_i = p_L + R_WL r_i, d_i = a_i - p_i, L_i = |d_i|, n_i = d_i/L_i):
//   L_i'  = n_i . d_i'
//   L_i'' = n_i . d_i'' + (|d_i'|^2 - L_i'^2) / L_i                            (1*)
//   d_i'' = p_L'' + R_WL (w_L' x r_i) + R_WL (w_L x (w_L x r_i)) - p_i''
// Substituting eqs. (1)-(2) gives L'' = L''_free - A T with the Delassus matrix
//   A_ij = delta_ij / m_i + n_i . n_j / m_L + c_i . J_L^-1 c_j,   c_i = r_i x e_i   (2*)
// (e_i = R_WL^T n_i, the paper's e_i), symmetric positive definite.
#include "cotrans/plant.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "lcp.h"

namespace cotrans {

PlantInput::PlantInput(int num_uavs)
    : thrust(Eigen::VectorXd::Zero(num_uavs)),
      torque(Eigen::Matrix3Xd::Zero(3, num_uavs)),
      rotor_speed(Eigen::Matrix4Xd::Zero(4, num_uavs)),
      wind(Eigen::Matrix3Xd::Zero(3, num_uavs + 1)) {}

PlantOutput::PlantOutput(int num_uavs)
    : x_dot(Eigen::VectorXd::Zero(kBodyStateSize * (num_uavs + 1))),
      tension(Eigen::VectorXd::Zero(num_uavs)),
      thrust_applied(Eigen::VectorXd::Zero(num_uavs)),
      torque_applied(Eigen::Matrix3Xd::Zero(3, num_uavs)) {}

PlantWorkspace::PlantWorkspace(const Model& model) {
  const int N = model.num_uavs();
  A = Eigen::MatrixXd::Zero(N, N);
  b = T = w = Eigen::VectorXd::Zero(N);
  scratch_mat = Eigen::MatrixXd::Zero(N, N);
  scratch_vec = Eigen::VectorXd::Zero(N);
  index = Eigen::VectorXi::Zero(N);
  n = e_L = c_L = u_L = Eigen::Matrix3Xd::Zero(3, N);
  length = length_rate = accel_free = Eigen::VectorXd::Zero(N);
  lcp_free = lcp_members = Eigen::VectorXi::Zero(N);
  lcp_B = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, N);
  lcp_d = lcp_diag = Eigen::VectorXd::Zero(N);
  lcp_S0.setZero();
  lcp_S0.topLeftCorner<3, 3>() = model.payload.mass * Mat3::Identity();
  lcp_S0.bottomRightCorner<3, 3>() = model.payload.inertia;
  inv_mass = Eigen::VectorXd::Zero(N);
  for (int i = 0; i < N; ++i) inv_mass[i] = 1.0 / model.quadrotors[i].mass;
  inertia_inv.resize(N + 1);
  inertia_inv[0] = model.payload.inertia.inverse();
  for (int i = 0; i < N; ++i) inertia_inv[i + 1] = model.quadrotors[i].inertia.inverse();
  lcp_max_pivots = detail::default_lcp_pivot_bound(N);
  drag = model.has_drag();
}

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

/// Drag acceleration of one body (docs/paper-notes.md, "Disturbance models"), world frame:
/// (1/m) R f_B with f_B = -1/2 rho |v_rel| diag(C_d A) v_B - k_d (v_B,x, v_B,y, 0) and
/// v_B = R' (v - wind), the air-relative velocity in the body frame.
inline Vec3 drag_acceleration(const Mat3& R_WB, const Vec3& drag_area, double rotor_drag,
                              double rho, double inv_mass, const Vec3& v_W, const Vec3& wind_W) {
  const Vec3 v_rel_W = v_W - wind_W;
  const Vec3 v_B = R_WB.transpose() * v_rel_W;
  Vec3 f_B = (-0.5 * rho * v_rel_W.norm()) * drag_area.cwiseProduct(v_B);
  f_B.x() -= rotor_drag * v_B.x();
  f_B.y() -= rotor_drag * v_B.y();
  return inv_mass * (R_WB * f_B);
}

/// R e_z of the normalised quaternion, without normalising: the third column of
/// R(q / |q|) = (1/|q|^2) (2(xz + wy), 2(yz - wx), w^2 - x^2 - y^2 + z^2).
inline Vec3 body_z_axis(const double* q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double s = 1.0 / (w * w + x * x + y * y + z * z);
  return s * Vec3(2.0 * (x * z + w * y), 2.0 * (y * z - w * x), w * w - x * x - y * y + z * z);
}

/// First pass of the cable geometry, every cable: L_i = |d_i| into ws.length and
/// n_i = d_i / L_i into ws.n (d_i = a_i - p_i). A loop of its own so that the square roots
/// and reciprocals of the cables overlap instead of stalling each cable's arithmetic.
inline void cable_directions(const Model& model, const Eigen::VectorXd& x, const Mat3& R_WL,
                             PlantWorkspace& ws) {
  const int N = model.num_uavs();
  const Eigen::Map<const Vec3> p_W_L(x.data());
  for (int i = 0; i < N; ++i) {
    const Eigen::Map<const Vec3> p_W_i(x.data() + kBodyStateSize * (i + 1));
    const Vec3 d = p_W_L + R_WL * model.quadrotors[i].attachment - p_W_i;  // a_i - p_i
    const double L = d.norm();
    ws.length[i] = L;
    Eigen::Map<Vec3>(ws.n.data() + 3 * i) = L > 0.0 ? Vec3(d * (1.0 / L)) : Vec3::UnitZ();
  }
}

/// Second pass, cable i (after cable_directions): fills ws.e_L, ws.c_L, ws.u_L, ws.length_rate
/// and the centripetal part of L_i'' in ws.accel_free. R_WL and w_W_L are the payload's.
[[gnu::always_inline]] inline void cable_rates(const Model& model, const Eigen::VectorXd& x,
                                               const Mat3& R_WL, const Vec3& w_W_L,
                                               PlantWorkspace& ws, int i) {
  const Eigen::Map<const Vec3> v_W_L(x.data() + 3);
  const Eigen::Map<const Vec3> v_W_i(x.data() + kBodyStateSize * (i + 1) + 3);
  const Vec3& r_i = model.quadrotors[i].attachment;
  const Vec3 s_W = R_WL * r_i;                                 // R_WL r_i
  const Eigen::Map<const Vec3> n_i(ws.n.data() + 3 * i);       // UAV -> attachment
  const double L = ws.length[i];
  const Vec3 d_dot = v_W_L + w_W_L.cross(s_W) - v_W_i;         // a_i' - p_i'
  const Vec3 e_i = R_WL.transpose() * n_i;                     // paper's e_i (payload frame)
  const Vec3 c_i = r_i.cross(e_i);
  const double L_dot = n_i.dot(d_dot);
  Eigen::Map<Vec3>(ws.e_L.data() + 3 * i) = e_i;
  Eigen::Map<Vec3>(ws.c_L.data() + 3 * i) = c_i;
  Eigen::Map<Vec3>(ws.u_L.data() + 3 * i) = ws.inertia_inv[0] * c_i;
  ws.length_rate[i] = L_dot;
  // Centripetal part of L'' (1*): (|d'|^2 - L'^2) / L, kept in accel_free for the caller.
  ws.accel_free[i] = L > 0.0 ? (d_dot.squaredNorm() - L_dot * L_dot) / L : 0.0;
}

/// Per-cable geometry shared by the derivative and the impulse: fills ws.n, ws.length,
/// ws.length_rate, ws.e_L, ws.c_L, ws.u_L and the centripetal part of ws.accel_free for every
/// cable. R_WL and w_W_L are the payload's.
inline void cable_geometry(const Model& model, const Eigen::VectorXd& x, const Mat3& R_WL,
                           const Vec3& w_W_L, PlantWorkspace& ws) {
  cable_directions(model, x, R_WL, ws);
  for (int i = 0; i < model.num_uavs(); ++i) cable_rates(model, x, R_WL, w_W_L, ws, i);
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
    A[a + a * ld] += ws.inv_mass[i];
  }
}

/// The LCP w = A z + b >= 0, z >= 0, z'w = 0 over the cables ws.index[0..m), A the Delassus
/// matrix (2*) and b = ws.b: dense (ws.A) for small sets, the low-rank form otherwise.
/// Solution in ws.T, w in ws.w.
detail::LcpResult solve_cable_lcp(const Model& model, int m, PlantWorkspace& ws) {
  if (m <= kDenseLcpMaxCables) {
    build_delassus(model, m, ws);
    return detail::solve_lcp_spd(m, ws.A, ws.b, ws.T, ws.w, ws.scratch_mat, ws.scratch_vec,
                                 ws.lcp_free, ws.lcp_members, ws.lcp_max_pivots);
  }
  // (2*): A = diag(1/m_i) + B' blockdiag(I/m_L, J_L^-1) B, column a of B = (n_i; c_i).
  const double inv_m_L = 1.0 / model.payload.mass;
  for (int a = 0; a < m; ++a) {
    const int i = ws.index[a];
    double* B_a = ws.lcp_B.data() + 6 * a;
    const double* n_i = ws.n.data() + 3 * i;
    const double* c_i = ws.c_L.data() + 3 * i;
    for (int k = 0; k < 3; ++k) {
      B_a[k] = n_i[k];
      B_a[3 + k] = c_i[k];
    }
    ws.lcp_d[a] = ws.inv_mass[i];
    const double* u_i = ws.u_L.data() + 3 * i;
    ws.lcp_diag[a] = ws.inv_mass[i] +
                     (n_i[0] * n_i[0] + n_i[1] * n_i[1] + n_i[2] * n_i[2]) * inv_m_L +
                     (c_i[0] * u_i[0] + c_i[1] * u_i[1] + c_i[2] * u_i[2]);  // A_ii of (2*)
  }
  return detail::solve_lcp_spd_low_rank(m, ws.lcp_d.data(), ws.lcp_B.data(), ws.lcp_S0.data(),
                                        ws.lcp_diag.data(), ws.b, ws.T, ws.w, ws.scratch_vec,
                                        ws.lcp_free, ws.lcp_members, ws.lcp_max_pivots);
}

/// The payload's motion before the cable forces: what the vehicles and the tensions read.
struct PayloadFree {
  Mat3 R_WL;
  Vec3 w_W_L;     ///< w_L in world
  Vec3 v_dot_L;   ///< p_L'' without the cables (gravity, drag)
  Vec3 w_dot_L;   ///< w_L' without the cable moments
  Vec3 a_drag_L;  ///< the payload's drag acceleration (zero without drag)
};

/// Eq. (2) without the cable forces: m_L p_L'' = m_L g e_z (+ drag),
/// J_L w_L' + S(w_L) J_L w_L = 0 (the cable moments are added by apply_tensions).
PayloadFree payload_free_dynamics(const Model& model, const Eigen::VectorXd& x,
                                  const PlantInput& input, const PlantWorkspace& ws) {
  const double* xL = x.data();
  const Eigen::Map<const Vec3> v_W_L(xL + 3), w_L_L(xL + 10);
  const Mat3& J_L = model.payload.inertia;
  PayloadFree p;
  p.R_WL = rotation_of(xL + 6);
  p.w_W_L = p.R_WL * w_L_L;
  // Eq. (2), J_L w_L' + S(w_L) J_L w_L = (cable moments, added below).
  p.w_dot_L = ws.inertia_inv[0] * (-w_L_L.cross(J_L * w_L_L));
  p.v_dot_L = Vec3(0.0, 0.0, model.gravity);  // Eq. (2), m_L p_L'' = m_L g e_z - sum T_i n_i
  // Drag (an extension of the paper): skipped entirely without drag, so that still-air
  // models evaluate exactly the arithmetic of eqs. (1)-(2).
  p.a_drag_L = Vec3::Zero();
  if (ws.drag) {
    p.a_drag_L = drag_acceleration(p.R_WL, model.payload.drag_area, 0.0, model.air_density,
                                   1.0 / model.payload.mass, v_W_L, input.wind.col(0));
    p.v_dot_L += p.a_drag_L;
  }
  return p;
}

/// Quadrotor i, eq. (1) without the cable force, into its rows of out.x_dot (and the applied
/// thrust and torque); then its cable's rates and L_i'' with T = 0 (1*) into ws.accel_free[i].
/// cable_directions must have filled ws for this state.
void vehicle_free_dynamics(const Model& model, const Eigen::VectorXd& x, const PlantInput& input,
                           const PayloadFree& L, int i, PlantWorkspace& ws, PlantOutput& out) {
  const QuadrotorModel& quad = model.quadrotors[i];
  const Vec3 g_W(0.0, 0.0, model.gravity);  // +g e_z, z down
  const int o = kBodyStateSize * (i + 1);
  const double* xi = x.data() + o;
  double* xd = out.x_dot.data();
  const Eigen::Map<const Vec3> v_W_i(xi + 3), w_B_i(xi + 10), w_L_L(x.data() + 10);
  double F_sat;
  Vec3 tau;
  actuation(model, input, model.rotor_level(), i, F_sat, tau);
  out.thrust_applied[i] = F_sat;
  out.torque_applied.col(i) = tau;
  const Vec3 thrust_accel = (F_sat * ws.inv_mass[i]) * body_z_axis(xi + 6);  // sat(F) R_i e_z / m_i
  Vec3 a_free = g_W - thrust_accel;  // Eq. (1), first row without T_i
  Vec3 a_drag_rel = Vec3::Zero();    // payload minus vehicle drag acceleration
  if (ws.drag) {
    const Vec3 a_drag_i = drag_acceleration(rotation_of(xi + 6), quad.drag_area, quad.rotor_drag,
                                            model.air_density, ws.inv_mass[i], v_W_i,
                                            input.wind.col(i + 1));
    a_free += a_drag_i;
    a_drag_rel = L.a_drag_L - a_drag_i;
  }
  // Eq. (1), J_i w_i' + S(w_i) J_i w_i = tau_i.
  const Vec3 w_dot_i = ws.inertia_inv[i + 1] * (tau - w_B_i.cross(quad.inertia * w_B_i));
  Eigen::Map<Vec3>(xd + o) = v_W_i;
  Eigen::Map<Vec3>(xd + o + 3) = a_free;
  quaternion_rate(xi + 6, w_B_i, xd + o + 6);
  Eigen::Map<Vec3>(xd + o + 10) = w_dot_i;

  cable_rates(model, x, L.R_WL, L.w_W_L, ws, i);
  // L_i'' with T = 0, (1*): n.(g e_z - a_free) + c_i.w_L'(T=0) + e_i.(w_L x (w_L x r_i))
  // + (|d'|^2 - L'^2)/L (the last term is already in accel_free from cable_rates).
  const Eigen::Map<const Vec3> n_i(ws.n.data() + 3 * i), e_i(ws.e_L.data() + 3 * i),
      c_i(ws.c_L.data() + 3 * i);
  ws.accel_free[i] += n_i.dot(thrust_accel) + c_i.dot(L.w_dot_L) +
                      e_i.dot(w_L_L.cross(w_L_L.cross(quad.attachment)));
  if (ws.drag) ws.accel_free[i] += n_i.dot(a_drag_rel);  // n.(drag_L - drag_i) in (1*)
}

/// The cable tensions T_i into out.tension: rigid cables, the LCP (2*) over the taut set
/// with the Baumgarte-stabilised length constraint; elastic cables, a one-sided
/// spring-damper.
void cable_tensions(const Model& model, const State& state, PlantWorkspace& ws, PlantOutput& out) {
  const int N = model.num_uavs();
  out.lcp_pivots = 0;
  out.lcp_ok = true;
  if (model.cables.kind != CableKind::kRigid) {
    const double k = model.cables.stiffness, c = model.cables.damping;
    for (int i = 0; i < N; ++i) {
      const double stretch = ws.length[i] - model.quadrotors[i].cable_length;
      out.tension[i] = stretch > 0.0 ? std::max(0.0, k * stretch + c * ws.length_rate[i]) : 0.0;
    }
    return;
  }
  const double beta = model.cables.baumgarte_rate;
  int m = 0;
  for (int i = 0; i < N; ++i) {
    out.tension[i] = 0.0;
    if (state.taut[i]) ws.index[m++] = i;
  }
  if (m == 0) return;
  for (int a = 0; a < m; ++a) {
    const int i = ws.index[a];
    const double g_i = ws.length[i] - model.quadrotors[i].cable_length;
    // w = -(g'' + 2 beta g' + beta^2 g) = A T + b  (Baumgarte-stabilised constraint)
    ws.b[a] = -(ws.accel_free[i] + 2.0 * beta * ws.length_rate[i] + beta * beta * g_i);
  }
  const detail::LcpResult r = solve_cable_lcp(model, m, ws);
  out.lcp_pivots = r.pivots;
  out.lcp_ok = r.ok;  // on failure ws.T is NaN and so is x_dot
  for (int a = 0; a < m; ++a) out.tension[ws.index[a]] = ws.T[a];
}

/// Applies the tensions: +T_i n_i on UAV i (eq. (1)), -T_i n_i on the payload (eq. (2)), and
/// the payload moment sum S(r_i)(-T_i e_i) (eq. (2)); then the payload's rows of out.x_dot.
void apply_tensions(const Model& model, const Eigen::VectorXd& x, const PlantWorkspace& ws,
                    PayloadFree& L, PlantOutput& out) {
  double* xd = out.x_dot.data();
  const double inv_m_L = 1.0 / model.payload.mass;
  for (int i = 0; i < model.num_uavs(); ++i) {
    const double T_i = out.tension[i];
    if (T_i == 0.0) continue;
    const Eigen::Map<const Vec3> n_i(ws.n.data() + 3 * i);
    Eigen::Map<Vec3>(xd + kBodyStateSize * (i + 1) + 3) += (T_i * ws.inv_mass[i]) * n_i;
    L.v_dot_L -= (T_i * inv_m_L) * n_i;
    L.w_dot_L -= T_i * Eigen::Map<const Vec3>(ws.u_L.data() + 3 * i);
  }
  const double* xL = x.data();
  Eigen::Map<Vec3>(xd + 0) = Eigen::Map<const Vec3>(xL + 3);  // p_L' = v_L
  Eigen::Map<Vec3>(xd + 3) = L.v_dot_L;
  quaternion_rate(xL + 6, Eigen::Map<const Vec3>(xL + 10), xd + 6);
  Eigen::Map<Vec3>(xd + 10) = L.w_dot_L;
}

}  // namespace

// (model, state (x, taut), input) => out (x_dot, tensions, applied thrust and torque), in
// the named steps of eqs. (1)-(2): the payload and the vehicles without the cables, the
// cable tensions, then the tensions applied.
void plant_derivative(const Model& model, const State& state, const PlantInput& input,
                      PlantWorkspace& ws, PlantOutput& out) {
  const int N = model.num_uavs();
  const Eigen::VectorXd& x = state.x;
  assert(x.size() == kBodyStateSize * (N + 1) && state.num_uavs() == N);
  assert(out.x_dot.size() == x.size() && out.tension.size() == N && ws.n.cols() == N);
  PayloadFree L = payload_free_dynamics(model, x, input, ws);
  cable_directions(model, x, L.R_WL, ws);
  for (int i = 0; i < N; ++i) vehicle_free_dynamics(model, x, input, L, i, ws, out);
  cable_tensions(model, state, ws, out);
  apply_tensions(model, x, ws, L, out);
}

void cable_kinematics(const Model& model, const Eigen::VectorXd& x, Eigen::VectorXd& g,
                      Eigen::VectorXd& g_dot) {
  const int N = model.num_uavs();
  if (g.size() != N) g.resize(N);
  if (g_dot.size() != N) g_dot.resize(N);
  const Eigen::Map<const Vec3> p_W_L(x.data()), v_W_L(x.data() + 3), w_L_L(x.data() + 10);
  const Mat3 R_WL = rotation_of(x.data() + 6);
  const Vec3 w_W_L = R_WL * w_L_L;
  for (int i = 0; i < N; ++i) {
    const double* xi = x.data() + kBodyStateSize * (i + 1);
    const Eigen::Map<const Vec3> p_W_i(xi), v_W_i(xi + 3);
    const Vec3 s_W = R_WL * model.quadrotors[i].attachment;
    const Vec3 d = p_W_L + s_W - p_W_i;
    const double L = d.norm();
    const Vec3 n_i = L > 0.0 ? Vec3(d / L) : Vec3::UnitZ();
    g[i] = L - model.quadrotors[i].cable_length;
    g_dot[i] = n_i.dot(v_W_L + w_W_L.cross(s_W) - v_W_i);
  }
}

int resolve_cable_impulses(const Model& model, State& state, PlantWorkspace& ws) {
  const int N = model.num_uavs();
  Eigen::VectorXd& x = state.x;
  const Mat3 R_WL = rotation_of(x.data() + 6);
  const Vec3 w_W_L = R_WL * Eigen::Map<const Vec3>(x.data() + 10);
  const double thr = model.cables.slack_threshold;
  int m = 0;
  cable_geometry(model, x, R_WL, w_W_L, ws);
  for (int i = 0; i < N; ++i) {
    const double g_i = ws.length[i] - model.quadrotors[i].cable_length;
    if (g_i >= -thr && (state.taut[i] || ws.length_rate[i] > 0.0)) ws.index[m++] = i;
  }
  if (m == 0) return 0;
  // Velocity-level LCP: g'+ = g'- - A Lambda; w = -g'+ = A Lambda + b, b = -g'-.
  for (int a = 0; a < m; ++a) ws.b[a] = -ws.length_rate[ws.index[a]];
  const detail::LcpResult r = solve_cable_lcp(model, m, ws);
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

SystemInvariants system_invariants(const Model& model, const Eigen::VectorXd& x) {
  SystemInvariants s;
  const int N = model.num_uavs();
  for (int k = 0; k <= N; ++k) {
    const double m = k == 0 ? model.payload.mass : model.quadrotors[k - 1].mass;
    const Mat3& J = k == 0 ? model.payload.inertia : model.quadrotors[k - 1].inertia;
    const double* xb = x.data() + kBodyStateSize * k;
    const Eigen::Map<const Vec3> p(xb), v(xb + 3), w(xb + 10);
    const Mat3 R = rotation_of(xb + 6);
    s.linear_momentum += m * v;
    s.angular_momentum += m * p.cross(v) + R * (J * w);
    s.kinetic_energy += 0.5 * m * v.squaredNorm() + 0.5 * w.dot(J * w);
    s.potential_energy -= m * model.gravity * p.z();
  }
  return s;
}

}  // namespace cotrans
