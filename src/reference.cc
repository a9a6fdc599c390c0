// References of time, the formations (Section V's look-ahead rule and the balanced
// rule of docs/paper-notes.md) and the bounds Omega(t).
//
// Paper: Section V (e_di look-ahead rule, p_di = p_dL + R(Theta_dL) r_i - l_i e_di, Omega),
// eq. (3) for R(Theta), eqs. (14), (35) for the balanced rule's allocation, eq. (2) and (66)
// for the moment its attitude reference needs. Every signal is carried as a truncated
// Taylor series in t,
// a[k] = f^(k)(t) / k!, composed with the recurrences of cotrans::taylor, so each derivative
// is exact up to rounding. Departures from the paper are listed in reference.h and in
// docs/paper-notes.md ("References and formation").
#include "cotrans/reference.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include <Eigen/SVD>
#include <fmt/format.h>

#include "cotrans/control/allocation.h"

namespace cotrans {
namespace {

constexpr int kW = kFormationOrder + 1;  // Taylor coefficients carried
using Series = std::array<double, kW>;

Series constant(double v) {
  Series a{};
  a[0] = v;
  return a;
}

// Row `row` of a derivative jet from Taylor coefficients: jet(row, k) = k! a[k].
template <class Jet>
void store(const Series& a, int n, Jet& jet, int row) {
  double f = 1.0;
  for (int k = 0; k <= n; ++k) {
    if (k > 1) f *= k;
    jet(row, k) = a[k] * f;
  }
}

Series add(const Series& a, const Series& b, int n, double sb = 1.0) {
  Series c{};
  for (int k = 0; k <= n; ++k) c[k] = a[k] + sb * b[k];
  return c;
}

Series scale(const Series& a, double s, int n) {
  Series c{};
  for (int k = 0; k <= n; ++k) c[k] = s * a[k];
  return c;
}

Series mul(const Series& a, const Series& b, int n) {
  Series c{};
  taylor::mul(a.data(), b.data(), n, c.data());
  return c;
}

// Series of the time derivative: c[k] = (k + 1) a[k + 1], k = 0..n - 1 (order drops by one).
Series derivative_series(const Series& a, int n) {
  Series c{};
  for (int k = 0; k + 1 <= n; ++k) c[k] = (k + 1) * a[k + 1];
  return c;
}

// Smooth step of the hover fallback: h(x) = 1 for x <= 0, 0 for x >= 1, and
// h(x) = 1 - f(x) / (f(x) + f(1 - x)) with f(x) = exp(-1/x) in between: C-infinity, every
// derivative 0 at both ends. Where f(x) (or f(1 - x)) is below the smallest double
// (x < 1e-3 gives f < e^-1000), its series is exactly 0 and is not formed (the series of
// -1/x would overflow for x -> 0).
Series hover_blend(const Series& x, int n) {
  constexpr double kCut = 1e-3;
  if (x[0] >= 1.0 - kCut) return Series{};
  if (x[0] <= kCut) return constant(1.0);
  const Series one = constant(1.0);
  Series inv_x{}, f{}, inv_1mx{}, g{};
  taylor::div(one.data(), x.data(), n, inv_x.data());  // 1/x, x0 > 0
  const Series u = scale(inv_x, -1.0, n);
  taylor::exp(u.data(), n, f.data());
  const Series one_minus_x = add(one, x, n, -1.0);
  taylor::div(one.data(), one_minus_x.data(), n, inv_1mx.data());  // 1/(1 - x), 1 - x0 > 0
  const Series v = scale(inv_1mx, -1.0, n);
  taylor::exp(v.data(), n, g.data());
  const Series den = add(f, g, n);  // >= e^-2 everywhere on (0, 1)
  Series S{};
  taylor::div(f.data(), den.data(), n, S.data());
  Series h = scale(S, -1.0, n);
  h[0] += 1.0;
  return h;
}

// Section V's look-ahead rule, world frame, with the hover fallback:
//   d = p_dL(t) - p_dL(t + varpi),  s^2 = ||d||^2 + delta^2 h(||d|| / delta),
//   e_1 = phi d_x / s,  e_2 = phi d_y / s,  e_3 = sqrt(1 - e_1^2 - e_2^2).
// For ||d|| >= delta, h = 0 and s = ||d||: exactly Section V's e_di (its e_di3 =
// sqrt(1 - phi^2 + phi^2 d_z^2 / ||d||^2) equals sqrt(1 - e_1^2 - e_2^2) there).
// At d = 0, s = delta and e = (0, 0, 1). h(||d|| / delta) is smooth in t although ||d|| is
// not at d = 0, because h is identically 1 for ||d|| < 1e-3 delta.
// s >= ||d|| keeps e_1^2 + e_2^2 <= phi^2 < 1, so e_3 >= sqrt(1 - phi^2) > 0.
void lookahead_direction(const Series* p_now, const Series* p_ahead, double phi, double delta,
                         int n, Series* e) {
  Series d[3];
  for (int a = 0; a < 3; ++a) d[a] = add(p_now[a], p_ahead[a], n, -1.0);
  Series q{};
  for (int a = 0; a < 3; ++a) q = add(q, mul(d[a], d[a], n), n);  // ||d||^2
  const double delta2 = delta * delta;
  Series h = constant(1.0);  // ||d|| < 1e-3 delta: the blend is flat at 1
  if (q[0] > 1e-6 * delta2) {
    Series norm_d{};
    taylor::sqrt(q.data(), n, norm_d.data());  // q0 > 0
    h = hover_blend(scale(norm_d, 1.0 / delta, n), n);
  }
  const Series s2 = add(q, scale(h, delta2, n), n);  // > 0: delta^2 at d = 0
  Series inv_s{};
  taylor::pow_real(s2.data(), -0.5, n, inv_s.data());
  e[0] = scale(mul(d[0], inv_s, n), phi, n);  // Section V, e_di1
  e[1] = scale(mul(d[1], inv_s, n), phi, n);  // Section V, e_di2
  Series w = add(mul(e[0], e[0], n), mul(e[1], e[1], n), n);
  w = scale(w, -1.0, n);
  w[0] += 1.0;
  taylor::sqrt(w.data(), n, e[2].data());  // Section V, e_di3 (unit-norm form), w0 > 0
}

// R(Theta) of eq. (3) as nine series, from the series of phi, theta, psi.
void rotation_series(const Series* Theta, int n, Series R[3][3]) {
  Series sf{}, cf{}, st{}, ct{}, sp{}, cp{};
  taylor::sincos(Theta[0].data(), n, sf.data(), cf.data());
  taylor::sincos(Theta[1].data(), n, st.data(), ct.data());
  taylor::sincos(Theta[2].data(), n, sp.data(), cp.data());
  const Series stcp = mul(st, cp, n), stsp = mul(st, sp, n);
  R[0][0] = mul(ct, cp, n);                                    // c theta c psi
  R[0][1] = add(mul(sf, stcp, n), mul(cf, sp, n), n, -1.0);    // s phi s theta c psi - c phi s psi
  R[0][2] = add(mul(cf, stcp, n), mul(sf, sp, n), n);          // c phi s theta c psi + s phi s psi
  R[1][0] = mul(ct, sp, n);                                    // c theta s psi
  R[1][1] = add(mul(sf, stsp, n), mul(cf, cp, n), n);          // s phi s theta s psi + c phi c psi
  R[1][2] = add(mul(cf, stsp, n), mul(sf, cp, n), n, -1.0);    // c phi s theta s psi - s phi c psi
  R[2][0] = scale(st, -1.0, n);                                // -s theta
  R[2][1] = mul(sf, ct, n);                                    // s phi c theta
  R[2][2] = mul(cf, ct, n);                                    // c phi c theta
}

bool eval_into(const Expression& e, double t, int n, double* out, ReferenceFault::Signal sig,
               int index, ReferenceFault* fault) {
  const Expression::EvalStatus status = e.eval_taylor(t, n, out);
  if (status.ok()) return true;
  if (fault) {
    fault->signal = sig;
    fault->index = index;
    fault->t = t;
    fault->status = status;
  }
  return false;
}

bool eval_series(const Expression& e, double t, int n, Series& out, ReferenceFault::Signal sig,
                 int index, ReferenceFault* fault) {
  return eval_into(e, t, n, out.data(), sig, index, fault);
}

// p_dL's Taylor coefficients c[a][k] = p_dL,a^(k)(t) / k!, k = 0..n (n <= kPathOrder): from
// the path source when there is one (its derivatives, divided by k!), else from the three
// expressions, axis by axis to the first fault.
bool path_series(const std::vector<Expression>& exprs, const PathSource* src, double t, int n,
                 double* const c[3], ReferenceFault* fault) {
  if (!src) {
    for (int a = 0; a < 3; ++a) {
      if (!eval_into(exprs[static_cast<size_t>(a)], t, n, c[a],
                     ReferenceFault::Signal::kPayloadPosition, a, fault)) {
        return false;
      }
    }
    return true;
  }
  PathJet d;
  if (!src->derivatives(t, n, d) || !d.leftCols(n + 1).allFinite()) {
    if (fault) {
      *fault = ReferenceFault{};
      fault->signal = ReferenceFault::Signal::kPayloadPath;
      fault->t = t;
    }
    return false;
  }
  for (int a = 0; a < 3; ++a) {
    for (int k = 0; k <= n; ++k) c[a][k] = d(a, k);
    taylor::from_derivatives(c[a], n, c[a]);
  }
  return true;
}

// The start blend b(t) = 1 - S(t / T), S(x) = x^5 (126 - 420 x + 540 x^2 - 315 x^3 + 70 x^4)
// (the C^4 smooth step: S(0) = 0, S(1) = 1, derivatives 1..4 zero at both ends), as Taylor
// coefficients at t: b_k = -(1 / T^k) sum_j c_j C(j, k) x^(j - k) for k >= 1. b = 1 before
// 0, 0 from T on.
Series start_blend(double t, double T, int n) {
  Series b{};
  if (!(T > 0.0) || t >= T) return b;
  if (t <= 0.0) {
    b[0] = 1.0;
    return b;
  }
  static constexpr double c[10] = {0, 0, 0, 0, 0, 126, -420, 540, -315, 70};
  const double x = t / T;
  double inv_Tk = 1.0;
  for (int k = 0; k <= n; ++k) {
    double v = 0.0;
    for (int j = std::max(k, 5); j <= 9; ++j) {
      double binom = 1.0;
      for (int q = 0; q < k; ++q) binom = binom * (j - q) / (q + 1);
      v += c[j] * binom * std::pow(x, j - k);
    }
    b[k] = (k == 0 ? 1.0 : 0.0) - v * inv_Tk;
    inv_Tk /= T;
  }
  return b;
}

std::string check_bound(const BoundSpec& b, const std::string& key) {
  if (!std::isfinite(b.start) || !(b.start > 0.0)) {
    return key + ".start: must be > 0 (got " + std::to_string(b.start) + ")";
  }
  if (!std::isfinite(b.end) || !(b.end > 0.0)) {
    return key + ".end: must be > 0 (got " + std::to_string(b.end) + ")";
  }
  if (!std::isfinite(b.rate) || b.rate < 0.0) {
    return key + ".rate: must be >= 0 (got " + std::to_string(b.rate) + ")";
  }
  return {};
}

// The balanced rule's reference wrench [R_dL^T F_ref; M_ref] (payload frame) as Taylor
// series to order n (column k = coefficient k):
//   F_ref = m_L (g e_z - p''_dLf)                         (eq. (2), translation, world)
//   M_ref = -(J_n w'_d + w_d x J_n w_d),  w_d = Psi(Theta_dL) Theta'_dL   (eqs. (2), (66))
// p''_dLf's coefficient k is p_dLf^(k+2) / k!, read from the derivative jet pf; Theta holds
// Theta_dL's series to order n + 2 (w'_d to order n needs Theta_dL's (n + 2)-th derivative).
// The steady load's series at t (FormationLoad): f(t) = f0 + f1 tau + f2 tau^2 / 2 with
// tau = t - t0, so its coefficients are f(t), f'(t) = f1 + f2 tau and f''(t) / 2 = f2 / 2.
void add_load(const FormationLoad* load, double t, int n, Series F[3]) {
  if (!load) return;
  const double tau = t - load->t0;
  for (int a = 0; a < 3; ++a) {
    F[a][0] += load->f0[a] + tau * (load->f1[a] + 0.5 * tau * load->f2[a]);
    if (n >= 1) F[a][1] += load->f1[a] + tau * load->f2[a];
    if (n >= 2) F[a][2] += 0.5 * load->f2[a];
  }
}

void reference_wrench(const FormationJet3& pf, const Series* Theta, const Series R[3][3],
                      double m_L, double g, const Mat3& J_n, bool with_moment, int n,
                      const FormationLoad* load, double t, Eigen::Matrix<double, 6, kW>& W) {
  W.setZero();
  Series F[3];
  for (int a = 0; a < 3; ++a) {
    double inv_fact = 1.0;
    for (int k = 0; k <= n; ++k) {
      if (k > 1) inv_fact /= k;
      F[a][k] = -m_L * pf(a, k + 2) * inv_fact;  // -m_L p''_dLf
    }
  }
  F[2][0] += m_L * g;  // + m_L g e_z
  add_load(load, t, n, F);  // + the steady load (C14)
  for (int a = 0; a < 3; ++a) {
    Series FL{};
    for (int c = 0; c < 3; ++c) FL = add(FL, mul(R[c][a], F[c], n), n);  // R_dL^T F_ref
    for (int k = 0; k <= n; ++k) W(a, k) = FL[k];
  }
  if (!with_moment) return;
  const int n1 = n + 1;  // w_d to order n + 1, so that w'_d reaches order n
  Series dT[3];
  for (int a = 0; a < 3; ++a) dT[a] = derivative_series(Theta[a], n1 + 1);  // Theta'_dL
  Series sf{}, cf{}, st{}, ct{};
  taylor::sincos(Theta[0].data(), n1, sf.data(), cf.data());
  taylor::sincos(Theta[1].data(), n1, st.data(), ct.data());
  // Eq. (66): w = Psi(Theta) Theta', Psi = [1 0 -s_theta; 0 c_phi s_phi c_theta;
  //                                          0 -s_phi c_phi c_theta].
  Series w[3];
  w[0] = add(dT[0], mul(st, dT[2], n1), n1, -1.0);
  w[1] = add(mul(cf, dT[1], n1), mul(mul(sf, ct, n1), dT[2], n1), n1);
  w[2] = add(mul(mul(cf, ct, n1), dT[2], n1), mul(sf, dT[1], n1), n1, -1.0);
  Series dw[3], Jw[3], Jdw[3];
  for (int a = 0; a < 3; ++a) dw[a] = derivative_series(w[a], n1);
  for (int a = 0; a < 3; ++a) {
    Jw[a] = Series{};
    Jdw[a] = Series{};
    for (int c = 0; c < 3; ++c) {
      Jw[a] = add(Jw[a], scale(w[c], J_n(a, c), n), n);
      Jdw[a] = add(Jdw[a], scale(dw[c], J_n(a, c), n), n);
    }
  }
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const Series cross = add(mul(w[b], Jw[c], n), mul(w[c], Jw[b], n), n, -1.0);  // w x J w
    const Series M = scale(add(Jdw[a], cross, n), -1.0, n);  // Eq. (2): J w' + w x J w = -M
    for (int k = 0; k <= n; ++k) W(3 + a, k) = M[k];
  }
}

double binomial(int m, int k) {
  double c = 1.0;
  for (int j = 1; j <= k; ++j) c = c * (m - k + j) / j;
  return c;
}


// ----- sample()'s scratch and the balanced rule's per-cable series, kLanes cables at once -----

constexpr int kNf = kFormationOrder;
constexpr int kNr = kRefOrder;
constexpr int kK = kNr + 1;  // coefficients of p_di, e_di, T_di
constexpr int kLanes = 4;
using Lanes = std::array<double, kLanes>;
using LaneSeries = Lanes[kK];      // [k][lane]
using LaneSeries3 = Lanes[3][kK];  // [axis][k][lane]

// Every series of one sample() (on the stack, nothing allocated).
struct SampleWork {
  Series p[3], Theta[3];  // p_dL, Theta_dL (unless constant)
  Series R[3][3];         // R(Theta_dL) of eq. (3) (unless constant)
  bool blend_on = false;  // inside the start blend
  Series blend;           // b(t)
  Series e[3];            // one cable's e_di
  Eigen::Matrix<double, 6, kW> W;  // balanced: the reference wrench, payload frame
};

// ||t_i||^2, as the sum over axes of the Cauchy squares.
void lane_norm_squared(const LaneSeries3& t_i, LaneSeries& q) {
  for (int k = 0; k < kK; ++k) {
    Lanes qk{};
    for (int a = 0; a < 3; ++a) {
      Lanes sq{};
      for (int j = 0; j <= k; ++j)
        for (int l = 0; l < kLanes; ++l) sq[l] += t_i[a][j][l] * t_i[a][k - j][l];
      for (int l = 0; l < kLanes; ++l) qk[l] += sq[l];
    }
    q[k] = qk;
  }
}

// T_di = ||t_i|| and 1 / ||t_i||: taylor::sqrt's and taylor::div's recurrences with each
// division by 2 T_di,0 or T_di,0 a product with the one reciprocal (equal to rounding).
void lane_norm_and_reciprocal(const LaneSeries& q, LaneSeries& T_di, LaneSeries& inv_T) {
  Lanes half_inv;
  for (int l = 0; l < kLanes; ++l) {
    T_di[0][l] = std::sqrt(q[0][l]);
    inv_T[0][l] = 1.0 / T_di[0][l];
    half_inv[l] = 0.5 * inv_T[0][l];
  }
  for (int k = 1; k < kK; ++k) {
    Lanes sk = q[k];
    for (int j = 1; j < k; ++j)
      for (int l = 0; l < kLanes; ++l) sk[l] -= T_di[j][l] * T_di[k - j][l];
    for (int l = 0; l < kLanes; ++l) T_di[k][l] = sk[l] * half_inv[l];
  }
  for (int k = 1; k < kK; ++k) {
    Lanes sk{};
    for (int j = 1; j <= k; ++j)
      for (int l = 0; l < kLanes; ++l) sk[l] -= T_di[j][l] * inv_T[k - j][l];
    for (int l = 0; l < kLanes; ++l) inv_T[k][l] = sk[l] * inv_T[0][l];
  }
}

// e_di = R_dL t_i / ||t_i||, world; R the series of R(Theta_dL), or nullptr for the
// constant Rc.
void lane_directions(const Mat3& Rc, const Series (*R)[3], const LaneSeries3& t_i,
                     const LaneSeries& inv_T, LaneSeries3& e_l) {
  for (int a = 0; a < 3; ++a) {
    Lanes tw[kK];
    for (int k = 0; k < kK; ++k) {
      if (!R) {
        for (int l = 0; l < kLanes; ++l)
          tw[k][l] = Rc(a, 0) * t_i[0][k][l] + Rc(a, 1) * t_i[1][k][l] + Rc(a, 2) * t_i[2][k][l];
      } else {
        Lanes twk{};
        for (int c = 0; c < 3; ++c) {
          Lanes sq{};
          for (int j = 0; j <= k; ++j)
            for (int l = 0; l < kLanes; ++l) sq[l] += R[a][c][j] * t_i[c][k - j][l];
          for (int l = 0; l < kLanes; ++l) twk[l] += sq[l];  // R_dL t_i
        }
        tw[k] = twk;
      }
    }
    for (int k = 0; k < kK; ++k) {
      Lanes ek{};
      for (int j = 0; j <= k; ++j)
        for (int l = 0; l < kLanes; ++l) ek[l] += tw[j][l] * inv_T[k - j][l];
      e_l[a][k] = ek;
    }
  }
}

}  // namespace

// Omega(t) = (start - end) exp(-rate t) + end (Section V), derivative k:
// (start - end) (-rate)^k exp(-rate t).
RefJet1 bound_jet(const BoundSpec& spec, double t) {
  RefJet1 j;
  double c = (spec.start - spec.end) * std::exp(-spec.rate * t);
  for (int k = 0; k <= kRefOrder; ++k) {
    j(0, k) = c;
    c *= -spec.rate;
  }
  j(0, 0) += spec.end;
  return j;
}

ReferenceSample::ReferenceSample(int num_uavs)
    : p_dL(RefJet3::Zero()),
      Theta_dL(RefJet3::Zero()),
      psi_di(static_cast<size_t>(num_uavs), RefJet1::Zero()),
      p_di(static_cast<size_t>(num_uavs), RefJet3::Zero()),
      e_di(static_cast<size_t>(num_uavs), RefJet3::Zero()),
      T_ref(static_cast<size_t>(num_uavs), RefJet1::Zero()),
      Omega_dHL(RefJet1::Zero()),
      Omega_dHi(RefJet1::Zero()),
      Omega_Hij(RefJet1::Zero()),
      Omega_Wij(RefJet1::Zero()),
      p_dL_formation(FormationJet3::Zero()),
      Theta_dL_formation(FormationJet3::Zero()) {}

FormationGeometry formation_geometry(const Model& model) {
  FormationGeometry g;
  for (const QuadrotorModel& q : model.quadrotors) {
    g.r_i.push_back(q.attachment);
    g.l_i.push_back(q.cable_length);
  }
  g.m_L = model.payload.mass;
  g.g = model.gravity;
  return g;
}

// ---------------------------------------------------------------------------------------
// ReferenceFilter
// ---------------------------------------------------------------------------------------

ReferenceFilter::ReferenceFilter(std::vector<Expression> p_dL, double lambda, int m,
                                 std::shared_ptr<const PathSource> path)
    : p_dL_(std::move(p_dL)),
      path_(std::move(path)),
      lambda_(lambda),
      m_(std::clamp(m, 1, kMaxFilterOrder)) {
  // (s + lambda)^m = sum_k C(m,k) lambda^(m-k) s^k.
  for (int k = 0; k < m_; ++k) a_[static_cast<size_t>(k)] = binomial(m_, k) * std::pow(lambda_, m_ - k);
  b_ = std::pow(lambda_, m_);
}

bool ReferenceFilter::derivative(double t, const double* x, double* xdot,
                                 ReferenceFault* fault) const {
  double u[3];
  if (!input(t, u, fault)) return false;
  derivative_from_input(u, x, xdot);
  return true;
}

bool ReferenceFilter::input(double t, double* u, ReferenceFault* fault) const {
  double* const c[3] = {u, u + 1, u + 2};
  return path_series(p_dL_, path_.get(), t, 0, c, fault);
}

// derivative()'s arithmetic, on the given input.
void ReferenceFilter::derivative_from_input(const double* u, const double* x,
                                            double* xdot) const {
  for (int a = 0; a < 3; ++a) {
    const double* xa = x + m_ * a;
    double* da = xdot + m_ * a;
    for (int k = 0; k + 1 < m_; ++k) da[k] = xa[k + 1];
    double y_m = b_ * u[a];
    for (int k = 0; k < m_; ++k) y_m -= a_[static_cast<size_t>(k)] * xa[k];
    da[m_ - 1] = y_m;
  }
}

// output()'s arithmetic, on the given input series.
void ReferenceFilter::output_from_input(const double* const* u, const double* x,
                                        FormationJet3& y) const {
  const int nu = kFormationOrder - m_;  // input derivatives needed (none if negative)
  Series d[3]{};
  for (int a = 0; a < 3; ++a) {
    if (nu >= 0) taylor::to_derivatives(u[a], nu, d[a].data());
  }
  // output()'s operations, the three axes side by side (their recurrences overlap).
  for (int j = 0; j <= kFormationOrder; ++j) {
    for (int a = 0; a < 3; ++a) {
      if (j < m_) {
        y(a, j) = x[m_ * a + j];
        continue;
      }
      // Differentiate the filter ODE j - m times.
      double v = b_ * d[a][static_cast<size_t>(j - m_)];
      for (int k = 0; k < m_; ++k) v -= a_[static_cast<size_t>(k)] * y(a, k + j - m_);
      y(a, j) = v;
    }
  }
}

bool ReferenceFilter::output(double t, const double* x, FormationJet3& y,
                             ReferenceFault* fault) const {
  const int nu = kFormationOrder - m_;  // input derivatives needed (none if negative)
  Series ua[3]{};
  double* const c[3] = {ua[0].data(), ua[1].data(), ua[2].data()};
  if (nu >= 0 && !path_series(p_dL_, path_.get(), t, nu, c, fault)) return false;
  for (int a = 0; a < 3; ++a) {
    Series& u = ua[a];
    if (nu >= 0) taylor::to_derivatives(u.data(), nu, u.data());
    const double* xa = x + m_ * a;
    for (int j = 0; j <= kFormationOrder; ++j) {
      if (j < m_) {
        y(a, j) = xa[j];
        continue;
      }
      // Differentiate the filter ODE j - m times.
      double v = b_ * u[static_cast<size_t>(j - m_)];
      for (int k = 0; k < m_; ++k) v -= a_[static_cast<size_t>(k)] * y(a, k + j - m_);
      y(a, j) = v;
    }
  }
  return true;
}

ReferenceFilter::Start ReferenceFilter::initial_state(double t0, double* x,
                                                      ReferenceFault* fault) const {
  const int ns = state_size();
  // Warm start: begin on the reference's derivatives at t0 - T and integrate to t0.
  const double T = 40.0 / lambda_;
  long steps = static_cast<long>(std::ceil(T / std::min(1e-3, T / 2000.0)));
  steps = std::min(steps, 400000L);
  const double h = T / static_cast<double>(steps);
  bool ok = true;
  {
    const double ts = t0 - T;
    {
      // Derivatives 0..m-1: up to kMaxFilterOrder coefficients, more than a Series holds.
      std::array<double, std::max(kW, kMaxFilterOrder)> d[3]{};
      double* const c[3] = {d[0].data(), d[1].data(), d[2].data()};
      ok = path_series(p_dL_, path_.get(), ts, m_ - 1, c, nullptr);
      for (int a = 0; a < 3 && ok; ++a) {
        taylor::to_derivatives(c[a], m_ - 1, c[a]);
        for (int k = 0; k < m_; ++k) x[m_ * a + k] = c[a][k];
      }
    }
    std::array<double, 3 * kMaxFilterOrder> k1{}, k2{}, k3{}, k4{}, tmp{};
    // derivative() split at its input (bit for bit the same): the input at t + h/2 serves
    // both mid-point stages, the one at t + h is the next step's first.
    std::array<double, 3> u0{}, um{}, u1{};
    ok = ok && input(ts, u0.data(), nullptr);
    for (long s = 0; s < steps && ok; ++s) {
      const double t = ts + static_cast<double>(s) * h;
      if (s > 0 && t != ts + static_cast<double>(s - 1) * h + h) ok = input(t, u0.data(), nullptr);
      ok = ok && input(t + 0.5 * h, um.data(), nullptr) && input(t + h, u1.data(), nullptr);
      if (!ok) break;
      derivative_from_input(u0.data(), x, k1.data());
      for (int i = 0; i < ns; ++i) tmp[static_cast<size_t>(i)] = x[i] + 0.5 * h * k1[static_cast<size_t>(i)];
      derivative_from_input(um.data(), tmp.data(), k2.data());
      for (int i = 0; i < ns; ++i) tmp[static_cast<size_t>(i)] = x[i] + 0.5 * h * k2[static_cast<size_t>(i)];
      derivative_from_input(um.data(), tmp.data(), k3.data());
      for (int i = 0; i < ns; ++i) tmp[static_cast<size_t>(i)] = x[i] + h * k3[static_cast<size_t>(i)];
      derivative_from_input(u1.data(), tmp.data(), k4.data());
      u0 = u1;
      for (int i = 0; i < ns && ok; ++i) {
        const size_t u = static_cast<size_t>(i);
        x[i] += h / 6.0 * (k1[u] + 2.0 * k2[u] + 2.0 * k3[u] + k4[u]);
      }
    }
  }
  if (ok) return Start::kSteadyState;
  // Fallback: on the reference at t0 in value and velocity.
  std::fill(x, x + ns, 0.0);
  Series d[3]{};
  double* const c[3] = {d[0].data(), d[1].data(), d[2].data()};
  const int n = std::min(1, m_ - 1);
  if (!path_series(p_dL_, path_.get(), t0, n, c, fault)) return Start::kFailed;
  for (int a = 0; a < 3; ++a) {
    taylor::to_derivatives(c[a], n, c[a]);
    for (int k = 0; k <= n; ++k) x[m_ * a + k] = c[a][k];
  }
  return Start::kMatched;
}

// The orthogonal projection of u (3N, cable by cable) onto the internal forces with no
// vertical component: the null space of P stacked with the rows that read each cable's z
// (an SVD's right singular vectors beyond its rank span it).
static Eigen::VectorXd horizontal_internal_projection(const Eigen::MatrixXd& P,
                                                      const Eigen::VectorXd& u) {
  const Eigen::Index n = P.cols(), N = n / 3;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(P.rows() + N, n);
  A.topRows(P.rows()) = P;
  for (Eigen::Index i = 0; i < N; ++i) A(P.rows() + i, 3 * i + 2) = 1.0;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  svd.setThreshold(1e-10);
  const Eigen::Index rank = svd.rank();
  const auto V_null = svd.matrixV().rightCols(n - rank);
  return V_null * (V_null.transpose() * u);
}

// ---------------------------------------------------------------------------------------
// ReferenceGenerator
// ---------------------------------------------------------------------------------------

// Balanced rule, built once: the allocation (35) with P of (14) (constant: the r_i are
// payload-frame constants), and the internal force t_int in null(P).
std::string ReferenceGenerator::prepare_balanced() {
  const FormationGeometry& geo = geometry_;
  const FormationSpec& f = spec_.formation;
  const int N = geo.num_uavs();
  if (!std::isfinite(geo.m_L) || !(geo.m_L > 0.0)) {
    return fmt::format("payload.mass: the balanced formation needs m_L > 0 (got {})", geo.m_L);
  }
  if (!std::isfinite(geo.g) || geo.g < 0.0) {
    return fmt::format("gravity: the balanced formation needs g >= 0 (got {})", geo.g);
  }
  if (!std::isfinite(f.spread) || f.spread < 0.0) {
    return fmt::format("reference.formation.spread: must be >= 0 (got {})", f.spread);
  }
  const Mat3& J = f.nominal_inertia;
  if (!J.allFinite() || (J - J.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + J.norm())) {
    return "reference.formation.nominal_inertia: must be a finite symmetric matrix [kg m^2]";
  }
  Eigen::Matrix3Xd r(3, N);
  for (int i = 0; i < N; ++i) r.col(i) = geo.r_i[static_cast<size_t>(i)];
  const Allocation alloc(r);  // Eq. (14)
  if (alloc.rank < 6) {
    return fmt::format(
        "reference.formation.rule: the balanced formation needs rank(P) = 6 (Assumption 4); "
        "the {} attachment points give rank {} (they lie on one line, or N < 3)",
        N, alloc.rank);
  }
  const Eigen::MatrixXd pinv = min_norm_pseudo_inverse(alloc);  // Eq. (35), P^T (P P^T)^-1
  pinv_i_.resize(static_cast<size_t>(N));
  for (int i = 0; i < N; ++i) pinv_i_[static_cast<size_t>(i)] = pinv.middleRows<3>(3 * i);

  // Internal force: every cable pushed along the inward horizontal direction of its
  // attachment point (the UAV then sits outward), projected onto null(P), or with
  // internal_force: horizontal onto its part with no vertical component (docs/paper-notes.md,
  // "The formation's internal force"), which moves no weight between the cables.
  const Vec3 centroid = r.rowwise().mean();
  Eigen::VectorXd u = Eigen::VectorXd::Zero(3 * N);
  for (int i = 0; i < N; ++i) {
    Vec3 h = r.col(i) - centroid;
    h.z() = 0.0;
    if (h.norm() > 1e-9) u.segment<3>(3 * i) = -h.normalized();
  }
  const bool horizontal = f.internal_force == FormationSpec::InternalForce::kHorizontal;
  const Eigen::VectorXd Pi_u = horizontal ? horizontal_internal_projection(alloc.P, u)
                                          : Eigen::VectorXd(u - pinv * (alloc.P * u));  // (I - P^+ P) u
  t_int_ = Eigen::VectorXd::Zero(3 * N);
  if (f.spread > 0.0) {
    const double norm = Pi_u.norm();
    if (!(norm > 1e-6 * std::sqrt(static_cast<double>(N)))) {
      return horizontal
                 ? "reference.formation.internal_force: the attachment points leave no outward "
                   "horizontal internal force in the null space of P; use internal_force: "
                   "projected or set spread: 0"
                 : "reference.formation.spread: the attachment points leave no outward internal "
                   "force in the null space of P; set spread: 0";
    }
    // RMS per cable = spread m_L g / N.
    t_int_ = (f.spread * geo.m_L * geo.g / N * std::sqrt(static_cast<double>(N)) / norm) * Pi_u;
  }
  return {};
}

// create()'s and sample()'s named steps (a friend of ReferenceGenerator: they read and,
// in create(), fill its members).
struct ReferenceSteps {
  using G = ReferenceGenerator;
  using Signal = ReferenceFault::Signal;

  // ----- create() -----

  // The team geometry the formation is built from: N >= 1, one cable length per attachment
  // point, l_i > 0, r_i finite.
  static std::string check_geometry(const FormationGeometry& geometry) {
    const int N = geometry.num_uavs();
    if (N < 1) return "formation: the team has no vehicles";
    if (static_cast<int>(geometry.l_i.size()) != N) {
      return "formation: " + std::to_string(geometry.l_i.size()) + " cable lengths for " +
             std::to_string(N) + " attachment points";
    }
    for (int i = 0; i < N; ++i) {
      const double l = geometry.l_i[static_cast<size_t>(i)];
      if (!std::isfinite(l) || !(l > 0.0)) {
        return "quadrotors[" + std::to_string(i) + "].cable_length: must be > 0 (got " +
               std::to_string(l) + ")";
      }
      if (!geometry.r_i[static_cast<size_t>(i)].allFinite()) {
        return "quadrotors[" + std::to_string(i) + "].attachment: must be finite";
      }
    }
    return {};
  }

  // Parses p_dL (unless a path source replaces it), Theta_dL and psi_di.
  static std::string parse_references(G& g) {
    const ReferenceSpec& spec = g.spec_;
    std::string msg;
    auto parse_list = [&](const auto& texts, const char* key, std::vector<Expression>& out) {
      for (size_t k = 0; k < texts.size(); ++k) {
        auto e = Expression::parse(texts[k], &msg);
        if (!e) {
          msg = std::string(key) + "[" + std::to_string(k) + "]: " + msg;
          return false;
        }
        out.push_back(std::move(*e));
      }
      return true;
    };
    if ((!spec.payload_path &&
         !parse_list(spec.payload_position, "reference.payload_position", g.p_dL_)) ||
        !parse_list(spec.payload_euler, "reference.payload_euler", g.Theta_dL_)) {
      return msg;
    }
    const size_t ny = spec.uav_yaw.size();
    const int N = g.num_uavs();
    if (ny != 1 && ny != static_cast<size_t>(N)) {
      return "reference.uav_yaw: give one expression for all vehicles or one per vehicle (" +
             std::to_string(N) + "), got " + std::to_string(ny);
    }
    if (!parse_list(spec.uav_yaw, "reference.uav_yaw", g.psi_di_)) return msg;
    return {};
  }

  // Section V's varphi_i, varpi_dL,i, the hover fallback and the filter's parameters; makes
  // the filter.
  static std::string check_formation(G& g) {
    const FormationSpec& f = g.spec_.formation;
    if (!std::isfinite(f.phi) || f.phi < 0.0 || f.phi >= 1.0) {
      return "reference.formation.phi: must be in [0, 1) so that e_di3 > 0 (got " +
             std::to_string(f.phi) + ")";
    }
    if (!std::isfinite(f.lookahead) || !(f.lookahead > 0.0)) {
      return "reference.formation.lookahead: must be > 0 s (got " +
             std::to_string(f.lookahead) + ")";
    }
    if (!std::isfinite(f.hover_distance) || !(f.hover_distance > 0.0)) {
      return "reference.formation.hover_distance: must be > 0 m (got " +
             std::to_string(f.hover_distance) + ")";
    }
    if (!std::isfinite(f.filter_bandwidth) || f.filter_bandwidth < 0.0) {
      return "reference.formation.filter_bandwidth: must be >= 0 rad/s (got " +
             std::to_string(f.filter_bandwidth) + ")";
    }
    if (f.filter_bandwidth > 0.0) {
      if (f.filter_order < 1 || f.filter_order > kMaxFilterOrder) {
        return "reference.formation.filter_order: must be in 1.." +
               std::to_string(kMaxFilterOrder) + " (got " + std::to_string(f.filter_order) + ")";
      }
      if (f.rule == FormationRule::kLookahead) {
        return "reference.formation.filter_bandwidth: the lookahead rule takes no filter "
               "(it uses p_dL(t + lookahead) directly); set it to 0";
      }
      g.filter_.emplace(g.p_dL_, f.filter_bandwidth, f.filter_order, g.spec_.payload_path);
    }
    return {};
  }

  // The constants sample() takes instead of evaluating (docs/benchmarks.md): a constant
  // attitude's R(Theta_dL) of eq. (3) and jet, constant yaws' jets, equal bounds.
  static void fold_constants(G& g) {
    g.attitude_constant_ = std::all_of(g.Theta_dL_.begin(), g.Theta_dL_.end(),
                                       [](const Expression& e) { return e.is_constant(); });
    if (g.attitude_constant_) {
      // R(Theta_dL) once, from the same series code at order 0.
      Series Theta0[3];
      for (int a = 0; a < 3; ++a) {
        if (!g.Theta_dL_[static_cast<size_t>(a)].eval_taylor(0.0, 0, Theta0[a].data()).ok()) {
          g.attitude_constant_ = false;  // (a constant cannot fault; keep the general path)
        }
      }
      Series R0[3][3];
      rotation_series(Theta0, 0, R0);
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c) g.R_dL_const_(a, c) = R0[a][c][0];
    }
    if (g.attitude_constant_) {
      for (int a = 0; a < 3; ++a) {
        Series Th{};
        if (!eval_series(g.Theta_dL_[static_cast<size_t>(a)], 0.0, kFormationOrder, Th,
                         Signal::kPayloadEuler, a, nullptr)) {
          g.attitude_constant_ = false;
        }
        store(Th, kFormationOrder, g.Theta_dL_const_, a);
      }
    }
    g.psi_is_const_.assign(g.psi_di_.size(), 0);
    g.psi_const_.assign(g.psi_di_.size(), RefJet1::Zero());
    for (size_t k = 0; k < g.psi_di_.size(); ++k) {
      Series y{};
      if (g.psi_di_[k].is_constant() &&
          eval_series(g.psi_di_[k], 0.0, kRefOrder, y, Signal::kUavYaw, static_cast<int>(k),
                      nullptr)) {
        g.psi_is_const_[k] = 1;
        store(y, kRefOrder, g.psi_const_[k], 0);
      }
    }
    const BoundSpec& u = g.constraints_.uav;
    const BoundSpec& p = g.constraints_.payload;
    g.uav_bound_is_payload_ = u.start == p.start && u.end == p.end && u.rate == p.rate;
  }

  // Omega of (11)-(13): every family's start, end > 0, rate >= 0.
  static std::string check_bounds(const ConstraintSpec& constraints) {
    const std::pair<const BoundSpec*, const char*> bounds[] = {
        {&constraints.payload, "constraints.payload"},
        {&constraints.uav, "constraints.uav"},
        {&constraints.separation_upper, "constraints.separation_upper"},
        {&constraints.separation_lower, "constraints.separation_lower"},
    };
    for (const auto& [b, key] : bounds) {
      std::string msg = check_bound(*b, key);
      if (!msg.empty()) return msg;
    }
    return {};
  }

  // ----- sample() -----

  // The sample was made for this team.
  static bool check_size(const G& g, double t, const ReferenceSample& out, ReferenceFault* fault) {
    const int N = g.num_uavs();
    if (static_cast<int>(out.p_di.size()) == N && static_cast<int>(out.e_di.size()) == N &&
        static_cast<int>(out.psi_di.size()) == N && static_cast<int>(out.T_ref.size()) == N) {
      return true;
    }
    if (fault) {
      *fault = ReferenceFault{};
      fault->signal = Signal::kSampleSize;
      fault->index = static_cast<int>(out.p_di.size());
      fault->t = t;
    }
    return false;
  }

  // The payload's references: p_dL to kFormationOrder, or with the filter to what p_di and
  // the filter's output need (the filter makes p_dL_formation from it); Theta_dL to
  // kFormationOrder, or its constant jet.
  static bool payload(const G& g, double t, ReferenceSample& out, SampleWork& w,
                      const double* filter_state, ReferenceFault* fault) {
    const int np = g.filter_ ? std::max(kNr, kNf - g.filter_->order()) : kNf;
    const bool path_source = g.spec_.payload_path != nullptr;
    double* const pc[3] = {w.p[0].data(), w.p[1].data(), w.p[2].data()};
    if (path_source && !path_series(g.p_dL_, g.spec_.payload_path.get(), t, np, pc, fault)) {
      return false;
    }
    for (int a = 0; a < 3; ++a) {
      if (!path_source && !eval_series(g.p_dL_[static_cast<size_t>(a)], t, np, w.p[a],
                                       Signal::kPayloadPosition, a, fault)) {
        return false;
      }
      if (!g.attitude_constant_ &&
          !eval_series(g.Theta_dL_[static_cast<size_t>(a)], t, kNf, w.Theta[a],
                       Signal::kPayloadEuler, a, fault)) {
        return false;
      }
      store(w.p[a], kNr, out.p_dL, a);
      if (!g.attitude_constant_) {
        store(w.Theta[a], kNr, out.Theta_dL, a);
        store(w.Theta[a], kNf, out.Theta_dL_formation, a);
      }
      if (!g.filter_) store(w.p[a], kNf, out.p_dL_formation, a);
    }
    if (g.attitude_constant_) {
      out.Theta_dL = g.Theta_dL_const_.leftCols<kNr + 1>();
      out.Theta_dL_formation = g.Theta_dL_const_;
    }
    if (!g.filter_) return true;
    if (!filter_state) {
      if (fault) {
        *fault = ReferenceFault{};
        fault->signal = Signal::kFilterState;
        fault->t = t;
      }
      return false;
    }
    const double* const u[3] = {w.p[0].data(), w.p[1].data(), w.p[2].data()};
    g.filter_->output_from_input(u, filter_state, out.p_dL_formation);  // the filter's p_dLf
    return true;
  }

  // psi_di: one for all, or one per vehicle; constants from create().
  static bool uav_yaw(const G& g, double t, ReferenceSample& out, ReferenceFault* fault) {
    for (size_t k = 0; k < g.psi_di_.size(); ++k) {
      if (g.psi_is_const_[k]) {
        out.psi_di[k] = g.psi_const_[k];
        continue;
      }
      Series y{};
      if (!eval_series(g.psi_di_[k], t, kNr, y, Signal::kUavYaw, static_cast<int>(k), fault)) {
        return false;
      }
      store(y, kNr, out.psi_di[k], 0);
    }
    if (g.psi_di_.size() == 1) {
      for (int i = 1; i < g.num_uavs(); ++i) out.psi_di[static_cast<size_t>(i)] = out.psi_di[0];
    }
    return true;
  }

  // The balanced rule's reference wrench W = [R_dL^T F_ref; M_ref] (payload frame), from
  // p_dL_formation: F_ref = m_L (g e_z - p''_dLf) (eq. (2)) plus the steady load (C14).
  // Constant attitude: R_dL constant and M_ref = 0 exactly (w_d = 0).
  static void wrench(const G& g, double t, const ReferenceSample& out, const FormationLoad* load,
                     SampleWork& w) {
    const FormationGeometry& geo = g.geometry_;
    const Mat3& J_n = g.spec_.formation.nominal_inertia;
    if (!g.attitude_constant_) {
      const bool with_moment = J_n.cwiseAbs().maxCoeff() > 0.0;
      reference_wrench(out.p_dL_formation, w.Theta, w.R, geo.m_L, geo.g, J_n, with_moment, kNr,
                       load, t, w.W);
      return;
    }
    w.W.setZero();
    Series F[3];
    for (int a = 0; a < 3; ++a) {
      double inv_fact = 1.0;
      for (int k = 0; k <= kNr; ++k) {
        if (k > 1) inv_fact /= k;
        F[a][k] = -geo.m_L * out.p_dL_formation(a, k + 2) * inv_fact;
      }
    }
    F[2][0] += geo.m_L * geo.g;
    add_load(load, t, kNr, F);  // + the steady load (C14)
    const Mat3& Rc = g.R_dL_const_;
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k <= kNr; ++k) {
        double v = 0.0;
        for (int c = 0; c < 3; ++c) v += Rc(c, a) * F[c][k];
        w.W(a, k) = v;
      }
  }

  // Section V's look-ahead e_di (the same for every vehicle: one phi and one varpi), from
  // p_dL(t) and p_dL(t + varpi).
  static bool lookahead(const G& g, double t, SampleWork& w, ReferenceFault* fault) {
    const FormationSpec& f = g.spec_.formation;
    Series p_ahead[3];
    double* const c[3] = {p_ahead[0].data(), p_ahead[1].data(), p_ahead[2].data()};
    if (!path_series(g.p_dL_, g.spec_.payload_path.get(), t + f.lookahead, kNr, c, fault)) {
      return false;
    }
    lookahead_direction(w.p, p_ahead, f.phi, f.hover_distance, kNr, w.e);
    return true;
  }

  // p_di = p_dL + R(Theta_dL) r_i - l_i e_di (Section V; R by eq. (3)) and e_di of vehicle i,
  // from its cable direction e_i; inside the start blend + b(t) (R(Theta_L(0)) -
  // R(Theta_dL(0))) r_i.
  static void store_vehicle(const G& g, int i, const SampleWork& w, const Series* e_i,
                            ReferenceSample& out) {
    const size_t ui = static_cast<size_t>(i);
    const Vec3& r = g.geometry_.r_i[ui];
    const double l = g.geometry_.l_i[ui];
    const Mat3& Rc = g.R_dL_const_;
    for (int a = 0; a < 3; ++a) {
      Series pi = w.p[a];
      if (g.attitude_constant_) {
        for (int c = 0; c < 3; ++c) pi[0] += Rc(a, c) * r[c];  // + R r_i (constant)
      } else {
        for (int c = 0; c < 3; ++c)
          for (int k = 0; k < kK; ++k) pi[k] += w.R[a][c][k] * r[c];  // + R r_i
      }
      for (int k = 0; k < kK; ++k) pi[k] -= l * e_i[a][k];  // - l_i e_di
      if (w.blend_on)
        for (int k = 0; k < kK; ++k) pi[k] += w.blend[k] * g.blend_dp_[3 * i + a];
      store(pi, kNr, out.p_di[ui], a);
      store(e_i[a], kNr, out.e_di[ui], a);
    }
  }

  // Eq. (35) (plus t_int) for cables i0 .. i0 + kLanes - 1 (lanes past the team repeat its
  // last cable): t_i = [P^T (P P^T)^-1]_i W + t_int,i, coefficient by coefficient (the map
  // is linear and constant), plus inside the start blend b(t) (t_i(0) on the initial cable
  // - t_i,bal(0)).
  static void lane_forces(const G& g, int i0, int nl, const SampleWork& w, LaneSeries3& t_i) {
    for (int l = 0; l < kLanes; ++l) {
      const int i = i0 + std::min(l, nl - 1);
      Eigen::Matrix<double, 3, kK> T_i = g.pinv_i_[static_cast<size_t>(i)] * w.W.leftCols<kK>();
      T_i.col(0) += g.t_int_.segment<3>(3 * i);
      if (w.blend_on)
        for (int k = 0; k < kK; ++k) T_i.col(k) += w.blend[k] * g.blend_dt_.segment<3>(3 * i);
      for (int a = 0; a < 3; ++a)
        for (int k = 0; k < kK; ++k) t_i[a][k][static_cast<size_t>(l)] = T_i(a, k);
    }
  }

  // The balanced rule's cables, kLanes at a time side by side (each lane the same operations
  // in the same order as one cable alone, so the recurrences' dependency chains of different
  // cables overlap): T_di = ||t_i||, e_di = R_dL t_i / ||t_i||, with the guard that every
  // cable pulls, hanging below its UAV (e_di z > 0, z down).
  static bool balanced_cables(const G& g, double t, SampleWork& w, ReferenceSample& out,
                              ReferenceFault* fault) {
    const double tension_floor = 1e-9 * (1.0 + g.geometry_.m_L * g.geometry_.g);
    const Series(*R)[3] = g.attitude_constant_ ? nullptr : w.R;
    for (int i0 = 0; i0 < g.num_uavs(); i0 += kLanes) {
      const int nl = std::min(kLanes, g.num_uavs() - i0);
      LaneSeries3 t_i, e_l;
      LaneSeries q, T_di, inv_T;
      lane_forces(g, i0, nl, w, t_i);
      lane_norm_squared(t_i, q);
      lane_norm_and_reciprocal(q, T_di, inv_T);
      lane_directions(g.R_dL_const_, R, t_i, inv_T, e_l);
      for (int l = 0; l < nl; ++l) {
        const int i = i0 + l;
        const size_t ul = static_cast<size_t>(l);
        const bool has_tension = q[0][ul] > tension_floor * tension_floor;
        if (!has_tension || !(e_l[2][0][ul] > 0.0)) {
          if (fault) {
            *fault = ReferenceFault{};
            fault->signal = Signal::kFormationCable;
            fault->index = i;
            fault->t = t;
            fault->cable_e_z = has_tension ? e_l[2][0][ul] : 0.0;
            fault->cable_tension = std::sqrt(std::max(q[0][ul], 0.0));
          }
          return false;
        }
        Series T{};
        for (int k = 0; k < kK; ++k) {
          T[k] = T_di[k][ul];
          for (int a = 0; a < 3; ++a) w.e[a][k] = e_l[a][k][ul];
        }
        store(T, kNr, out.T_ref[static_cast<size_t>(i)], 0);
        store_vehicle(g, i, w, w.e, out);
      }
    }
    return true;
  }

  // Omega(t) of (11)-(13); equal bounds are one exp.
  static void bounds(const G& g, double t, ReferenceSample& out) {
    const ConstraintSpec& c = g.constraints_;
    out.Omega_dHL = bound_jet(c.payload, t);
    out.Omega_dHi = g.uav_bound_is_payload_ ? out.Omega_dHL : bound_jet(c.uav, t);
    out.Omega_Hij = bound_jet(c.separation_upper, t);
    out.Omega_Wij = bound_jet(c.separation_lower, t);
  }
};

std::optional<ReferenceGenerator> ReferenceGenerator::create(const ReferenceSpec& spec,
                                                             const FormationGeometry& geometry,
                                                             const ConstraintSpec& constraints,
                                                             std::string* error) {
  using S = ReferenceSteps;
  const FormationSpec& f = spec.formation;
  ReferenceGenerator g;
  g.spec_ = spec;
  g.geometry_ = geometry;
  g.constraints_ = constraints;
  std::string msg = S::check_geometry(geometry);
  if (msg.empty()) msg = S::parse_references(g);
  if (msg.empty()) msg = S::check_formation(g);
  if (msg.empty() && f.rule == FormationRule::kBalanced) msg = g.prepare_balanced();
  if (msg.empty()) {
    S::fold_constants(g);
    msg = S::check_bounds(constraints);
  }
  if (msg.empty() && f.rule == FormationRule::kBalanced &&
      f.start == FormationSpec::Start::kInitial && !f.start_cable_direction.empty()) {
    msg = g.prepare_start_blend();
  }
  if (msg.empty()) return g;
  if (error) *error = msg;
  return std::nullopt;
}

// The start blend's offsets from the balanced formation at t = 0 (sampled without a blend):
// the cable force t_i(0) turned onto the initial cable direction (same magnitude), and the
// rest of the initial configuration, (R(Theta_L(0)) - R(Theta_dL(0))) r_i, on p_di.
std::string ReferenceGenerator::prepare_start_blend() {
  const FormationSpec& f = spec_.formation;
  const int N = num_uavs();
  if (static_cast<int>(f.start_cable_direction.size()) != N)
    return "reference.formation.start: " + std::to_string(f.start_cable_direction.size()) +
           " initial cable directions for " + std::to_string(N) + " vehicles";
  ReferenceSample s = make_sample();
  std::vector<double> x(filter_ ? static_cast<size_t>(filter_->state_size()) : 0);
  ReferenceFault fault;
  if (filter_ && filter_->initial_state(0.0, x.data(), &fault) == ReferenceFilter::Start::kFailed)
    return describe(fault);
  if (!sample(0.0, s, &fault, filter_ ? x.data() : nullptr)) return describe(fault);
  const Mat3 R_d = rotation_zyx(s.Theta_dL.col(0));
  const Mat3 R_0 = rotation_zyx(f.start_payload_euler);
  blend_dt_ = Eigen::VectorXd::Zero(3 * N);
  blend_dp_ = Eigen::VectorXd::Zero(3 * N);
  double D = 0.0, l_max = 0.0;
  for (int i = 0; i < N; ++i) {
    const size_t ui = static_cast<size_t>(i);
    const Vec3 n0 = f.start_cable_direction[ui].normalized();
    const Vec3 e0 = s.e_di[ui].col(0);
    const double T0 = s.T_ref[ui](0);
    blend_dt_.segment<3>(3 * i) = T0 * (R_d.transpose() * (n0 - e0));
    const Vec3 dr = (R_0 - R_d) * geometry_.r_i[ui];
    blend_dp_.segment<3>(3 * i) = dr;
    D = std::max(D, (dr - geometry_.l_i[ui] * (n0 - e0)).norm());
    l_max = std::max(l_max, geometry_.l_i[ui]);
  }
  if (D < 1e-9) {  // already balanced: no blend
    blend_dt_.setZero();
    blend_dp_.setZero();
    return "";
  }
  const double g = geometry_.g > 0.0 ? geometry_.g : 9.81;
  blend_T_ = f.start_blend_time > 0.0
                 ? f.start_blend_time
                 : std::max(2.0 * std::numbers::pi * std::sqrt(l_max / g), 2.46 * D / 0.5);
  return "";
}

// sample() evaluates the equations of Section V and of the balanced rule
// (docs/paper-notes.md) in these steps, with the optimisations of docs/benchmarks.md:
//  - a constant attitude reference (Section V's Theta_dL = 0, the generator's default) uses
//    the constant R(Theta_dL) of create(): no rotation series, R r_i a constant, R t_i a
//    3 x 3 matrix times the coefficients, and the reference moment M_ref = 0 exactly
//    (w_d = 0);
//  - the balanced rule's allocation (35) multiplies only the kRefOrder + 1 coefficients
//    that are used, and 1/||t_i|| is the reciprocal series of ||t_i|| (one recurrence)
//    instead of the power series of ||t_i||^2 to -1/2 (equal to rounding), both with
//    products by 1/||t_i||_0 in place of divisions;
//  - the per-vehicle series arithmetic runs at compile-time order, four cables side by side;
//  - constant references (Theta_dL, psi_di) are their jets of create(); with the filter,
//    p_dL is evaluated once, to the order p_di and the filter's output need (the filter takes
//    its input from it), and equal bounds (Omega_dHL, Omega_dHi) are one exp.
bool ReferenceGenerator::sample(double t, ReferenceSample& out, ReferenceFault* fault,
                                const double* filter_state, const FormationLoad* load) const {
  using S = ReferenceSteps;
  if (!S::check_size(*this, t, out, fault)) return false;
  out.t = t;
  SampleWork w;
  if (!S::payload(*this, t, out, w, filter_state, fault) || !S::uav_yaw(*this, t, out, fault)) {
    return false;
  }
  if (!attitude_constant_) rotation_series(w.Theta, kNr, w.R);  // R(Theta_dL), eq. (3)
  const bool balanced = spec_.formation.rule == FormationRule::kBalanced;
  w.blend_on = balanced && blend_T_ > 0.0 && t < blend_T_;
  w.blend = w.blend_on ? start_blend(t, blend_T_, kNr) : Series{};
  if (balanced) {
    S::wrench(*this, t, out, load, w);  // Eqs. (2), (66)
    if (!S::balanced_cables(*this, t, w, out, fault)) return false;  // Eq. (35)
  } else {
    if (!S::lookahead(*this, t, w, fault)) return false;  // Section V's e_di
    for (int i = 0; i < num_uavs(); ++i) {
      out.T_ref[static_cast<size_t>(i)].setZero();
      S::store_vehicle(*this, i, w, w.e, out);
    }
  }
  S::bounds(*this, t, out);
  return true;
}

std::string ReferenceGenerator::describe(const ReferenceFault& fault) const {
  using Signal = ReferenceFault::Signal;
  const std::string at = ", at t = " + std::to_string(fault.t) + " s";
  const auto expr = [&](const char* key, const std::vector<Expression>& list) {
    const size_t k = static_cast<size_t>(fault.index);
    const std::string what =
        k < list.size() ? list[k].describe(fault.status) : std::string(fault_name(fault.status.fault));
    return std::string(key) + "[" + std::to_string(fault.index) + "]: " + what + at;
  };
  switch (fault.signal) {
    case Signal::kNone: return "no fault";
    case Signal::kPayloadPosition: return expr("reference.payload_position", p_dL_);
    case Signal::kPayloadPath:
      return "reference.payload_path: the path source gives no finite p_dL and derivatives" + at;
    case Signal::kPayloadEuler: return expr("reference.payload_euler", Theta_dL_);
    case Signal::kUavYaw: return expr("reference.uav_yaw", psi_di_);
    case Signal::kSampleSize:
      return "the reference sample is sized for " + std::to_string(fault.index) +
             " vehicles, the team has " + std::to_string(num_uavs());
    case Signal::kFilterState:
      return "reference.formation.filter_bandwidth is set but no filter state was passed" + at;
    case Signal::kFormationCable:
      return fmt::format(
          "reference.formation: the balanced allocation asks cable {} (quadrotors[{}]) for "
          "T_d{} = {:.4g} N along a direction whose z component is {:.4g} (it must hang below "
          "its UAV, z > 0){}: taut cables cannot give the reference wrench m_L (g e_z - "
          "p''_dL) plus the steady load it leans into (the path accelerates downwards faster "
          "than g or sideways too hard for the attachment geometry, or, with the corrected "
          "design's C14, the estimated steady force on the payload, such as a strong wind's "
          "drag, tilts a cable past the horizontal); make its accelerations gentler or smooth "
          "them with reference.formation.filter_bandwidth, or give the payload less drag",
          fault.index + 1, fault.index, fault.index + 1, fault.cable_tension, fault.cable_e_z,
          at);
  }
  return "unknown reference fault";
}

}  // namespace cotrans
