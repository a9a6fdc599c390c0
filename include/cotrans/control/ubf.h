#pragma once
// Universal barrier functions, Section III of the paper, eqs. (15)-(16), their partial
// derivatives, the removable 0/0 forms the laws of Section IV need, and Lemma 1.
//
// Templates on the scalar (double, or the controller's dual number for exact time
// derivatives); only + - * / are used. Valid inside the constraint set:
//   one-sided  (11), (12): 0 <= d < Omega
//   two-sided  (13):       -Omega_W < x < Omega_H   (x = d_eij)
// Outside it the formulas are evaluated as written (the barrier is undefined there; the
// caller checks the constraint, see ubf_inside_*).
#include <cmath>

namespace cotrans::ubf {

/// One-sided transform of (15), eta = Omega d / (Omega - d), with its partials.
template <class T>
struct Upper {
  T eta;            ///< (15)
  T deta_dd;        ///< d eta / d d     = Omega^2 / (Omega - d)^2  (printed under (18))
  T deta_dOmega;    ///< d eta / d Omega = -d^2 / (Omega - d)^2
  T d2eta_dd2;      ///< 2 Omega^2 / (Omega - d)^3
  T d2eta_dddOmega; ///< -2 Omega d / (Omega - d)^3
  T d2eta_dOmega2;  ///< 2 d^2 / (Omega - d)^3
};

template <class T>
Upper<T> upper(const T& d, const T& Omega) {
  const T gap = Omega - d;
  const T gap2 = gap * gap;
  const T gap3 = gap2 * gap;
  return {Omega * d / gap,            // Eq. (15), eta_eL / eta_ei
          Omega * Omega / gap2,       // Eq. (18), d eta / d d
          -(d * d) / gap2,            // d eta / d Omega, from (15)
          2.0 * Omega * Omega / gap3,
          -2.0 * Omega * d / gap3,
          2.0 * d * d / gap3};
}

/// Two-sided transform of (15), eta = Omega_H Omega_W x / ((Omega_H - x)(Omega_W + x)).
template <class T>
struct TwoSided {
  T eta;             ///< (15), eta_eij
  T deta_dx;         ///< Omega_H Omega_W (Omega_H Omega_W + x^2) / D^2, D = (OH - x)(OW + x)
  T deta_dOmegaH;    ///< -Omega_W x^2 / ((Omega_H - x)^2 (Omega_W + x))
  T deta_dOmegaW;    ///<  Omega_H x^2 / ((Omega_H - x) (Omega_W + x)^2)
};

template <class T>
TwoSided<T> two_sided(const T& x, const T& Omega_H, const T& Omega_W) {
  const T a = Omega_H - x;
  const T b = Omega_W + x;
  const T D = a * b;
  const T HW = Omega_H * Omega_W;
  return {HW * x / D,                        // Eq. (15), eta_eij
          HW * (HW + x * x) / (D * D),       // d eta_eij / d d_eij
          -Omega_W * x * x / (a * a * b),    // d eta_eij / d Omega_Hij
          Omega_H * x * x / (a * b * b)};    // d eta_eij / d Omega_Wij
}

// --- Removable 0/0 forms of the one-sided transform (simplified analytically). ---------
// With e = p - p_d and d = ||e||, E = e / d is undefined at d = 0 but every product the
// laws form with it is smooth in e:

/// eta (d eta / d d) / d = Omega^3 / (Omega - d)^3: the factor in
/// eta_eL (d eta_eL / d d_eL) E_L = Omega^3 e / (Omega - d)^3 of (21) and of E_i in (37).
template <class T>
T eta_deta_dd_over_d(const T& d, const T& Omega) {
  const T r = Omega / (Omega - d);
  return r * r * r;
}

/// (-(d eta / d Omega) Omega_dot - K eta) / ((d eta / d d) d)
///   = d Omega_dot / Omega^2 - K (Omega - d) / Omega,
/// so that (18) reads alpha_pL - p_dot_dL = e * alpha_gain(...).
template <class T>
T alpha_gain(const T& d, const T& Omega, const T& Omega_dot, double K) {
  return d * Omega_dot / (Omega * Omega) - K * (Omega - d) / Omega;
}

/// eta (d eta / d Omega) = -Omega d^3 / (Omega - d)^3 (the Omega_dot part of eta_ei zeta_i).
template <class T>
T eta_deta_dOmega(const T& d, const T& Omega) {
  const T gap = Omega - d;
  return -Omega * d * d * d / (gap * gap * gap);
}

// --- Lemma 1 ---------------------------------------------------------------------------

/// z^2 / sqrt(z^2 + eps^2) from z^2 (a smooth under-estimate of |z|, Lemma 1:
/// 0 <= |z| - z^2 / sqrt(z^2 + eps^2) < eps). Takes the squared norm for vectors.
template <class T>
T lemma1(const T& z_sq, double eps) {
  using std::sqrt;
  return z_sq / sqrt(z_sq + eps * eps);
}

/// The constraint sets of (11)-(13).
inline bool inside_upper(double d, double Omega) { return d < Omega; }
inline bool inside_two_sided(double x, double Omega_H, double Omega_W) {
  return -Omega_W < x && x < Omega_H;
}

}  // namespace cotrans::ubf
