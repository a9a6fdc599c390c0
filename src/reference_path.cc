// Payload paths from waypoints: the natural cubic spline (de Boor, "A Practical Guide to
// Splines", ch. IV; the second-derivative form with M_j = S''(t_j)).
#include "cotrans/reference_path.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace cotrans {

std::optional<WaypointPath> WaypointPath::create(const std::vector<double>& times,
                                                 const std::vector<Eigen::Vector3d>& positions,
                                                 std::string* error) {
  auto fail = [&](const std::string& msg) {
    if (error) *error = msg;
    return std::optional<WaypointPath>();
  };
  const size_t n = times.size();
  if (n < 2) return fail(fmt::format("waypoints: need at least 2 times, got {}", n));
  if (positions.size() != n) {
    return fail(fmt::format("waypoints: {} positions for {} times", positions.size(), n));
  }
  for (size_t j = 0; j < n; ++j) {
    if (!std::isfinite(times[j])) return fail(fmt::format("waypoints.t[{}]: must be finite", j));
    if (!positions[j].allFinite()) return fail(fmt::format("waypoints.p[{}]: must be finite", j));
    if (j > 0 && !(times[j] > times[j - 1])) {
      return fail(fmt::format("waypoints.t[{}]: times must increase strictly ({} after {})", j,
                              times[j], times[j - 1]));
    }
  }
  WaypointPath w;
  w.t_ = times;
  w.p_ = positions;
  w.m_.assign(n, Eigen::Vector3d::Zero());  // natural ends: M_0 = M_{n-1} = 0
  // Continuity of S' at the inner knots, j = 1..n-2:
  //   h_{j-1} M_{j-1} + 2 (h_{j-1} + h_j) M_j + h_j M_{j+1} = 6 (s_j - s_{j-1}),
  // s_j = (p_{j+1} - p_j) / h_j; tridiagonal, diagonally dominant: the Thomas algorithm.
  std::vector<double> c(n, 0.0);
  std::vector<Eigen::Vector3d> r(n, Eigen::Vector3d::Zero());
  for (size_t j = 1; j + 1 < n; ++j) {
    const double h0 = times[j] - times[j - 1], h1 = times[j + 1] - times[j];
    const Eigen::Vector3d rhs =
        6.0 * ((positions[j + 1] - positions[j]) / h1 - (positions[j] - positions[j - 1]) / h0);
    const double den = 2.0 * (h0 + h1) - h0 * c[j - 1];
    c[j] = h1 / den;
    r[j] = (rhs - h0 * r[j - 1]) / den;
  }
  for (size_t j = n - 2; j >= 1; --j) w.m_[j] = r[j] - c[j] * w.m_[j + 1];
  return w;
}

// On [t_j, t_{j+1}], h = t_{j+1} - t_j, A = (t_{j+1} - t) / h, B = 1 - A:
//   S   = A p_j + B p_{j+1} + ((A^3 - A) M_j + (B^3 - B) M_{j+1}) h^2 / 6
//   S'  = (p_{j+1} - p_j) / h - (3 A^2 - 1) h M_j / 6 + (3 B^2 - 1) h M_{j+1} / 6
//   S'' = A M_j + B M_{j+1},   S''' = (M_{j+1} - M_j) / h,   S^(k) = 0 for k >= 4.
// Before t_0 and after t_{n-1}: the end tangent line (M = 0 at both ends).
namespace {

// The cubic of interval [t0, t1] at t (inside or on its ends), derivatives 0..min(order, 3).
void cubic(double t0, double t1, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
           const Eigen::Vector3d& M0, const Eigen::Vector3d& M1, double t, int order, PathJet& d) {
  const double h = t1 - t0;
  const double A = (t1 - t) / h, B = 1.0 - A;
  d.col(0) = A * p0 + B * p1 + ((A * A * A - A) * M0 + (B * B * B - B) * M1) * (h * h / 6.0);
  if (order >= 1)
    d.col(1) = (p1 - p0) / h - (3.0 * A * A - 1.0) * h / 6.0 * M0 + (3.0 * B * B - 1.0) * h / 6.0 * M1;
  if (order >= 2) d.col(2) = A * M0 + B * M1;
  if (order >= 3) d.col(3) = (M1 - M0) / h;
}

}  // namespace

bool WaypointPath::derivatives(double t, int order, PathJet& d) const {
  if (!std::isfinite(t)) return false;
  d.leftCols(std::min(order, kPathOrder) + 1).setZero();
  const size_t n = t_.size();
  if (t < t_.front() || t > t_.back()) {
    // The end tangent line: value and velocity of the end cubic at its end, no curvature.
    const size_t j = t < t_.front() ? 0 : n - 2;
    const double te = t < t_.front() ? t_.front() : t_.back();
    PathJet e;
    cubic(t_[j], t_[j + 1], p_[j], p_[j + 1], m_[j], m_[j + 1], te, 1, e);
    d.col(0) = e.col(0) + (t - te) * e.col(1);
    if (order >= 1) d.col(1) = e.col(1);
    return true;
  }
  // The interval [t_j, t_{j+1}] holding t (the last one for t = t_{n-1}).
  const size_t above = static_cast<size_t>(std::upper_bound(t_.begin(), t_.end(), t) - t_.begin());
  const size_t j = std::min(above, n - 1) - 1;
  cubic(t_[j], t_[j + 1], p_[j], p_[j + 1], m_[j], m_[j + 1], t, order, d);
  return true;
}

}  // namespace cotrans
