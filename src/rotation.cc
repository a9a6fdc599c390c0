#include "cotrans/rotation.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cotrans {

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0.0, -v.z(), v.y(),
       v.z(), 0.0, -v.x(),
       -v.y(), v.x(), 0.0;
  return S;
}

// Eq. (3).
// The angles are read into locals first: std::sin may write errno, so the compiler would
// reload euler.x() after it and could not merge sin and cos of one angle into one sincos.
Mat3 rotation_zyx(const Vec3& euler) {
  const double phi = euler.x(), theta = euler.y(), psi = euler.z();
  const double cf = std::cos(phi), sf = std::sin(phi);
  const double ct = std::cos(theta), st = std::sin(theta);
  const double cp = std::cos(psi), sp = std::sin(psi);
  Mat3 R;
  R << ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp,
       ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp,
       -st,     sf * ct,                cf * ct;
  return R;
}

// Eq. (4).
Mat3 gamma_matrix(const Vec3& euler) {
  const double cf = std::cos(euler.x()), sf = std::sin(euler.x());
  const double ct = std::cos(euler.y()), tt = std::tan(euler.y());
  Mat3 G;
  G << 1.0, sf * tt, cf * tt,
       0.0, cf, -sf,
       0.0, sf / ct, cf / ct;
  return G;
}

// Eq. (66), Psi = Gamma^{-1}, in closed form.
Mat3 psi_matrix(const Vec3& euler) {
  const double cf = std::cos(euler.x()), sf = std::sin(euler.x());
  const double ct = std::cos(euler.y()), st = std::sin(euler.y());
  Mat3 P;
  P << 1.0, 0.0, -st,
       0.0, cf, sf * ct,
       0.0, -sf, cf * ct;
  return P;
}

Mat3 psi_matrix_dot(const Vec3& euler, const Vec3& euler_dot) {
  const double cf = std::cos(euler.x()), sf = std::sin(euler.x());
  const double ct = std::cos(euler.y()), st = std::sin(euler.y());
  const double fd = euler_dot.x(), td = euler_dot.y();
  Mat3 P;
  P << 0.0, 0.0, -ct * td,
       0.0, -sf * fd, cf * ct * fd - sf * st * td,
       0.0, -cf * fd, -sf * ct * fd - cf * st * td;
  return P;
}

Vec3 euler_from_rotation(const Mat3& R) {
  const double s = std::clamp(-R(2, 0), -1.0, 1.0);
  const double theta = std::asin(s);
  const double phi = std::atan2(R(2, 1), R(2, 2));
  const double psi = std::atan2(R(1, 0), R(0, 0));
  return {phi, theta, psi};
}

Quat quaternion_from_euler(const Vec3& euler) {
  Quat q(Eigen::AngleAxisd(euler.z(), Vec3::UnitZ()) *
         Eigen::AngleAxisd(euler.y(), Vec3::UnitY()) *
         Eigen::AngleAxisd(euler.x(), Vec3::UnitX()));
  q.normalize();
  return q;
}

double wrap_angle(double a) {
  constexpr double pi = std::numbers::pi;
  constexpr double two_pi = 2.0 * pi;
  double b = a + pi;
  // fmod(b, 2 pi) without the call where |b| < 4 pi, bit for bit: it is b itself for
  // |b| < 2 pi, and b -+ 2 pi (exact by Sterbenz' lemma) for 2 pi <= |b| < 4 pi.
  if (b >= two_pi && b < 2.0 * two_pi) {
    b -= two_pi;
  } else if (b <= -two_pi && b > -2.0 * two_pi) {
    b += two_pi;
  } else if (!(b > -two_pi && b < two_pi)) {
    b = std::fmod(b, two_pi);
  }
  if (b <= 0.0) b += two_pi;
  return b - pi;
}

}  // namespace cotrans
