#pragma once
// A first-order dual number for forward-mode automatic differentiation along time:
// x = v + d eps with eps^2 = 0. Seeding positions with their velocities, references with
// their next derivative and Omega with Omega_dot, a law evaluated in Dual gives its value
// and its exact time derivative in one pass (no finite differences). Private to the
// controller (src/control/); usable as an Eigen scalar for fixed-size vectors.
#include <cmath>
#include <limits>

#include <Eigen/Core>

namespace cotrans {

struct Dual {
  double v = 0.0;  ///< value
  double d = 0.0;  ///< time derivative
  constexpr Dual() = default;
  constexpr Dual(double value) : v(value) {}  // NOLINT: implicit, constants are duals
  constexpr Dual(double value, double deriv) : v(value), d(deriv) {}

  constexpr Dual& operator+=(const Dual& o) { v += o.v; d += o.d; return *this; }
  constexpr Dual& operator-=(const Dual& o) { v -= o.v; d -= o.d; return *this; }
  constexpr Dual& operator*=(const Dual& o) { d = d * o.v + v * o.d; v *= o.v; return *this; }
  constexpr Dual& operator/=(const Dual& o) {
    const double q = v / o.v;
    d = (d - q * o.d) / o.v;
    v = q;
    return *this;
  }
};

constexpr Dual operator+(Dual a, const Dual& b) { return a += b; }
constexpr Dual operator-(Dual a, const Dual& b) { return a -= b; }
constexpr Dual operator*(Dual a, const Dual& b) { return a *= b; }
constexpr Dual operator/(Dual a, const Dual& b) { return a /= b; }
constexpr Dual operator-(const Dual& a) { return {-a.v, -a.d}; }
constexpr Dual operator+(const Dual& a) { return a; }
constexpr bool operator<(const Dual& a, const Dual& b) { return a.v < b.v; }
constexpr bool operator>(const Dual& a, const Dual& b) { return a.v > b.v; }
constexpr bool operator<=(const Dual& a, const Dual& b) { return a.v <= b.v; }
constexpr bool operator>=(const Dual& a, const Dual& b) { return a.v >= b.v; }
constexpr bool operator==(const Dual& a, const Dual& b) { return a.v == b.v && a.d == b.d; }
constexpr bool operator!=(const Dual& a, const Dual& b) { return !(a == b); }

/// sqrt with the derivative d / (2 sqrt v); at v = 0 the derivative is taken as 0 (used
/// only where the result multiplies a vanishing factor, e.g. d_eL (p_L - p_dL)).
inline Dual sqrt(const Dual& a) {
  const double s = std::sqrt(a.v);
  return {s, s > 0.0 ? a.d / (2.0 * s) : 0.0};
}
/// 1 / a with its derivative -a' / a^2, one division.
inline Dual reciprocal(const Dual& a) {
  const double r = 1.0 / a.v;
  return {r, -a.d * r * r};
}
/// k a for a constant k (the same as Dual(k) * a for finite a, without the 0 * a.v term).
inline Dual scaled(double k, const Dual& a) { return {k * a.v, k * a.d}; }
inline Dual abs(const Dual& a) { return a.v < 0.0 ? -a : a; }
inline Dual abs2(const Dual& a) { return a * a; }
inline bool isfinite(const Dual& a) { return std::isfinite(a.v) && std::isfinite(a.d); }
inline bool isnan(const Dual& a) { return std::isnan(a.v) || std::isnan(a.d); }
inline bool isinf(const Dual& a) { return std::isinf(a.v) || std::isinf(a.d); }
inline const Dual& conj(const Dual& a) { return a; }
inline const Dual& real(const Dual& a) { return a; }
inline Dual imag(const Dual&) { return Dual(0.0); }

}  // namespace cotrans

namespace Eigen {
template <>
struct NumTraits<cotrans::Dual> : GenericNumTraits<cotrans::Dual> {
  using Real = cotrans::Dual;
  using NonInteger = cotrans::Dual;
  using Nested = cotrans::Dual;
  using Literal = cotrans::Dual;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 0,
    ReadCost = 2,
    AddCost = 2,
    MulCost = 3
  };
  static inline Real epsilon() { return Real(std::numeric_limits<double>::epsilon()); }
  static inline Real dummy_precision() { return Real(1e-12); }
  static inline Real highest() { return Real(std::numeric_limits<double>::max()); }
  static inline Real lowest() { return Real(std::numeric_limits<double>::lowest()); }
  static inline int digits10() { return std::numeric_limits<double>::digits10; }
};
}  // namespace Eigen

namespace cotrans {

using Vec3D = Eigen::Matrix<Dual, 3, 1>;

/// A 3-vector with value `v` and time derivative `d`.
inline Vec3D make_dual(const Eigen::Vector3d& v, const Eigen::Vector3d& d) {
  return {Dual(v.x(), d.x()), Dual(v.y(), d.y()), Dual(v.z(), d.z())};
}
inline Eigen::Vector3d value(const Vec3D& a) { return {a.x().v, a.y().v, a.z().v}; }
inline Eigen::Vector3d deriv(const Vec3D& a) { return {a.x().d, a.y().d, a.z().d}; }
inline double value(double a) { return a; }
inline double value(const Dual& a) { return a.v; }

}  // namespace cotrans

