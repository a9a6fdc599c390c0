#pragma once
// Payload paths p_dL(t) from data or from code, beside the expression strings of
// ReferenceSpec::payload_position (docs/embedding.md, "References from data").
//
// A PathSource gives p_dL and its time derivatives at t; the ReferenceGenerator builds the
// formation (Section V's p_di = p_dL + R(Theta_dL) r_i - l_i e_di, or the balanced rule) and
// the formation filter from it exactly as from expressions. Both sources below are immutable
// after construction and evaluate without allocation, so sample() stays allocation-free and
// thread-safe.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace cotrans {

/// Highest derivative a PathSource is asked for: the formation needs p_dL to
/// kFormationOrder (6), the filter's warm start to its order m - 1 (at most 7).
inline constexpr int kPathOrder = 7;
using PathJet = Eigen::Matrix<double, 3, kPathOrder + 1>;  ///< column k = k-th derivative

/// p_dL(t) [m], world frame (z down), with its derivatives.
class PathSource {
 public:
  virtual ~PathSource() = default;
  /// Fills d.col(k) = d^k p_dL / dt^k at t for k = 0..order (order <= kPathOrder; the other
  /// columns are not read). Returns false where the path is not defined (the generator then
  /// reports a fault at t). Must be const-thread-safe and must not allocate.
  virtual bool derivatives(double t, int order, PathJet& d) const = 0;
};

/// A user's planner as a path: `f(t, order, d)` with PathSource::derivatives' contract.
/// The std::function is called as is (no copy, no allocation per call).
class FunctionPath final : public PathSource {
 public:
  using Function = std::function<bool(double t, int order, PathJet& d)>;
  explicit FunctionPath(Function f) : f_(std::move(f)) {}
  bool derivatives(double t, int order, PathJet& d) const override { return f_(t, order, d); }

 private:
  Function f_;
};

/// Sampled waypoints (t_j, p_j), j = 0..n-1, interpolated per axis by the natural cubic
/// spline: C2, through every waypoint, zero second derivative at both ends. Every returned
/// derivative is the exact derivative of the piecewise cubic: the jerk is constant on each
/// interval (it jumps at the waypoints) and the 4th and higher derivatives are zero. The
/// balanced formation uses the path's acceleration, so its cable directions are C0 with
/// kinked rates at the waypoints unless the formation filter (filter_bandwidth > 0, order
/// m >= 2) smooths them: its output is then C(m + 2). Outside [t_0, t_{n-1}] the path
/// continues on the end tangents (C2 there as well: the natural ends have no curvature).
/// The coefficients are solved once by create(); derivatives() finds the interval by
/// bisection.
class WaypointPath final : public PathSource {
 public:
  /// times strictly increasing (n >= 2), positions one per time, all finite. On failure
  /// returns nothing and sets *error (a message naming the offending entry).
  static std::optional<WaypointPath> create(const std::vector<double>& times,
                                            const std::vector<Eigen::Vector3d>& positions,
                                            std::string* error);
  bool derivatives(double t, int order, PathJet& d) const override;

  const std::vector<double>& times() const { return t_; }

 private:
  WaypointPath() = default;
  std::vector<double> t_;                 ///< knots t_j
  std::vector<Eigen::Vector3d> p_, m_;    ///< values p_j and second derivatives M_j
};

}  // namespace cotrans
