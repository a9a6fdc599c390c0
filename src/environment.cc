// The wind field: mean, Dryden turbulence (MIL-F-8785C low-altitude form) frozen in the air
// and carried along the mean wind, and (1 - cos) gusts. See cotrans/environment.h.
#include "cotrans/environment.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace cotrans {

namespace {

constexpr double kFeet = 0.3048;  // m per ft

/// I_k = int_0^d tau^k exp(-b tau) dtau, k = 0, 1, 2, accurate for every b d >= 0: a power
/// series for small b d (where the closed forms cancel), the closed forms otherwise.
void exponential_moments(double b, double d, double I[3]) {
  const double z = b * d;
  if (z < 0.5) {
    // tau^k e^{-b tau} = sum_j (-b)^j tau^{k+j} / j!  =>  I_k = d^{k+1} sum_j (-z)^j / (j! (k+j+1))
    for (int k = 0; k < 3; ++k) {
      double term = 1.0, sum = 0.0;  // term = (-z)^j / j!
      for (int j = 0; j < 40; ++j) {
        sum += term / (k + j + 1);
        term *= -z / (j + 1);
        if (std::abs(term) < 1e-18) break;
      }
      I[k] = std::pow(d, k + 1) * sum;
    }
    return;
  }
  const double e = std::exp(-z);
  I[0] = -std::expm1(-z) / b;
  I[1] = (1.0 - e * (1.0 + z)) / (b * b);
  I[2] = (2.0 - e * (2.0 + 2.0 * z + z * z)) / (b * b * b);
}

Eigen::Matrix2d cholesky2(const Eigen::Matrix2d& M) {
  Eigen::Matrix2d L = Eigen::Matrix2d::Zero();
  L(0, 0) = std::sqrt(M(0, 0));
  L(1, 0) = M(1, 0) / L(0, 0);
  L(1, 1) = std::sqrt(std::max(0.0, M(1, 1) - L(1, 0) * L(1, 0)));
  return L;
}

}  // namespace

DrydenParams dryden_low_altitude(double altitude_m, double wind_speed_6m) {
  const double h = std::max(altitude_m / kFeet, 10.0);  // ft; the form holds from 10 ft
  const double k = 0.177 + 0.000823 * h;
  DrydenParams p;
  const double L_uv = h / std::pow(k, 1.2) * kFeet;
  p.scale_length = Vec3(L_uv, L_uv, h * kFeet);
  const double sigma_w = 0.1 * wind_speed_6m;  // the ratio is unit-free: m/s in, m/s out
  const double sigma_uv = sigma_w / std::pow(k, 0.4);
  p.sigma = Vec3(sigma_uv, sigma_uv, sigma_w);
  return p;
}

std::optional<SpecError> resolve_dryden(const TurbulenceSpec& s, DrydenParams& out) {
  const char* alt_fix = "give altitude [m above ground, 3.048 to 304.8] for the low-altitude "
                        "rules of MIL-F-8785C, or both sigma and scale_length";
  if ((!s.sigma || !s.scale_length) && !s.altitude)
    return SpecError{"altitude", "is needed to derive the turbulence parameters", alt_fix};
  if (s.altitude && (*s.altitude <= 0.0 || *s.altitude > 1000 * kFeet))
    return SpecError{"altitude",
                     fmt::format("must be > 0 and at most 304.8 m (1000 ft, the end of the "
                                 "low-altitude form; got {})", *s.altitude),
                     alt_fix};
  if (!s.sigma && !s.wind_speed_6m)
    return SpecError{"sigma", "turbulence needs intensities",
                     "give sigma: [su, sv, sw] in m/s, or wind_speed_6m (or intensity: light | "
                     "moderate | severe) with altitude"};
  if (s.sigma && s.wind_speed_6m)
    return SpecError{"sigma", "is given together with wind_speed_6m / intensity",
                     "give the intensities one way: sigma, or wind_speed_6m / intensity"};
  DrydenParams rule;
  if (s.altitude) rule = dryden_low_altitude(*s.altitude, s.wind_speed_6m.value_or(0.0));
  out.sigma = s.sigma ? *s.sigma : rule.sigma;
  out.scale_length = s.scale_length ? *s.scale_length : rule.scale_length;
  for (int a = 0; a < 3; ++a) {
    if (!(out.sigma[a] >= 0.0))
      return SpecError{s.sigma ? "sigma" : "wind_speed_6m",
                       fmt::format("must be >= 0 (got {})", out.sigma[a]),
                       "give turbulence intensities in m/s, zero or positive"};
    if (!(out.scale_length[a] > 0.0))
      return SpecError{"scale_length", fmt::format("must be > 0 (got {})", out.scale_length[a]),
                       "give the scale lengths [L_u, L_v, L_w] in m, each > 0"};
  }
  if (s.transport_speed && !(*s.transport_speed > 0.0))
    return SpecError{"transport_speed", fmt::format("must be > 0 (got {})", *s.transport_speed),
                     "give the speed in m/s at which the turbulence passes the team"};
  return std::nullopt;
}

ShapingFilter dryden_filter(int order, double sigma, double L, double step) {
  ShapingFilter f;
  f.order = order;
  const double a = 1.0 / L;
  if (order == 1) {
    // x' = -a x + sigma sqrt(2a) n: Phi_u, stationary variance sigma^2.
    const double rho = std::exp(-a * step);
    f.Phi(0, 0) = rho;
    f.chol_Q(0, 0) = sigma * std::sqrt(-std::expm1(-2.0 * a * step));
    f.chol_P(0, 0) = sigma;
    f.c = Eigen::Vector2d(1.0, 0.0);
    return f;
  }
  // x1' = -a x1 + n, x2' = -a x2 + x1 (unit white noise n), y = g (c1 x1 + c2 x2) with
  // c1 = sqrt(3) a, c2 = (1 - sqrt(3)) a^2, g = sigma sqrt(L): the transfer function
  // g a (sqrt(3) s + a) / (s + a)^2, whose one-sided spectrum |H|^2 / pi is Phi_v (Phi_w).
  // Phi = e^{A step} = e^{-a step} [[1, 0], [step, 1]];
  // Q = int_0^step e^{A tau} B B' e^{A' tau} dtau with e^{A tau} B = e^{-a tau} (1, tau).
  const double e = std::exp(-a * step);
  f.Phi << e, 0.0, step * e, e;
  double I[3];
  exponential_moments(2.0 * a, step, I);
  Eigen::Matrix2d Q;
  Q << I[0], I[1], I[1], I[2];
  f.chol_Q = cholesky2(Q);
  const double b = 2.0 * a;  // stationary covariance: P = [[1/b, 1/b^2], [1/b^2, 2/b^3]]
  Eigen::Matrix2d P;
  P << 1.0 / b, 1.0 / (b * b), 1.0 / (b * b), 2.0 / (b * b * b);
  f.chol_P = cholesky2(P);
  const double g = sigma * std::sqrt(L);
  f.c = g * Eigen::Vector2d(std::sqrt(3.0) * a, (1.0 - std::sqrt(3.0)) * a * a);
  return f;
}

std::optional<WindModel> make_wind_model(const WindSpec& spec, double sample_period,
                                         const Eigen::Matrix3Xd& p0_W, double reach,
                                         std::uint64_t seed, SpecError* error) {
  auto fail = [&](SpecError e) -> std::optional<WindModel> {
    if (error) *error = std::move(e);
    return std::nullopt;
  };
  WindModel m;
  m.seed = seed;
  m.sample_period = sample_period;
  for (int k = 0; k < 3; ++k) {
    std::string err;
    auto e = Expression::parse(spec.mean[k], &err);
    const std::string key = fmt::format("mean[{}]", k);
    if (!e) return fail({key, fmt::format("does not parse: {}", err),
                         "write an expression of t such as \"3\" or \"2 + 0.5*sin(t)\""});
    double v = 0.0;
    const auto st = e->eval(0.0, 0, &v);
    if (!st.ok()) return fail({key, e->describe(st), "write an expression defined at t >= 0"});
    m.mean0[k] = v;
    m.mean_constant = m.mean_constant && e->is_constant();
    m.mean.push_back(std::move(*e));
  }
  // Turbulence axes from the horizontal mean wind at t = 0.
  const Eigen::Vector2d h0(m.mean0.x(), m.mean0.y());
  if (h0.norm() > 1e-9) m.e_u = Vec3(h0.x(), h0.y(), 0.0) / h0.norm();
  m.e_v = Vec3::UnitZ().cross(m.e_u);
  m.e_w = Vec3::UnitZ();
  m.transport_speed = std::max(h0.norm(), kMinTransportSpeed);
  if (spec.turbulence) {
    if (auto e = resolve_dryden(*spec.turbulence, m.dryden)) {
      e->key = "turbulence." + e->key;
      return fail(*e);
    }
    if (spec.turbulence->transport_speed) m.transport_speed = *spec.turbulence->transport_speed;
    m.turbulent = true;
  }
  m.step = m.transport_speed * sample_period;
  for (int a = 0; a < 3; ++a)
    m.filter[a] = dryden_filter(a == 0 ? 1 : 2, m.dryden.sigma[a], m.dryden.scale_length[a], m.step);
  // The kept window of eta: the team's initial along-wind extent plus `reach` either side.
  double lo = 0.0, hi = 0.0;
  for (int c = 0; c < p0_W.cols(); ++c) {
    const double xi = m.e_u.dot(p0_W.col(c));
    lo = c == 0 ? xi : std::min(lo, xi);
    hi = c == 0 ? xi : std::max(hi, xi);
  }
  m.eta_reference = p0_W.cols() > 0 ? m.e_u.dot(p0_W.col(0)) : 0.0;
  m.eta_start = hi + reach;
  m.capacity = m.turbulent ? static_cast<int>(std::ceil((hi - lo + 2.0 * reach) / m.step)) + 4 : 0;
  for (std::size_t k = 0; k < spec.gusts.size(); ++k) {
    const GustSpec& g = spec.gusts[k];
    const std::string key = fmt::format("gusts[{}]", k);
    double T = g.duration.value_or(0.0);
    if (g.length) T = *g.length / m.transport_speed;
    if (g.duration && g.length)
      return fail({key, "gives both duration and length", "give one: duration [s] or length [m]"});
    if (!(T > 0.0))
      return fail({key + (g.length ? ".length" : ".duration"), "must be > 0",
                   "give the gust's duration T [s] or length [m] (length = V_T T)"});
    Vec3 d = g.direction.value_or(m.e_u);
    if (!(d.norm() > 0.0))
      return fail({key + ".direction", "must not be zero", "give a world direction [x, y, z]"});
    m.gusts.push_back({g.time, g.amplitude, T, d.normalized()});
  }
  return m;
}

WindState::WindState(const WindModel& m) : field(Eigen::Matrix3Xd::Zero(3, m.capacity)) {
  for (int a = 0; a < 3; ++a) {
    rng[a].reseed(stream_seed(m.seed, StreamId::kWindTurbulence, static_cast<std::uint64_t>(a)));
    Eigen::Vector2d n(0.0, 0.0);  // draws in a fixed order (argument order is unspecified)
    n[0] = rng[a].normal();
    if (m.filter[a].order == 2) n[1] = rng[a].normal();
    x[a] = m.filter[a].chol_P * n;  // the stationary distribution: no start-up transient
  }
}

namespace {

/// Generates field samples up to index j (each one filter step on every axis).
void generate_to(const WindModel& m, WindState& s, long j) {
  while (s.newest < j) {
    ++s.newest;
    const long col = s.newest % m.capacity;
    for (int a = 0; a < 3; ++a) {
      const ShapingFilter& f = m.filter[a];
      if (s.newest > 0) {
        if (f.order == 1) {
          s.x[a][0] = f.Phi(0, 0) * s.x[a][0] + f.chol_Q(0, 0) * s.rng[a].normal();
        } else {
          Eigen::Vector2d n;
          n[0] = s.rng[a].normal();
          n[1] = s.rng[a].normal();
          s.x[a] = f.Phi * s.x[a] + f.chol_Q * n;
        }
      }
      s.field(a, col) = f.c.dot(s.x[a]);
    }
  }
}

/// Fractional sample index of along-wind coordinate xi at time t.
double field_index(const WindModel& m, double xi, double t) {
  const double eta = xi - m.transport_speed * t;
  return (m.eta_start - eta) / m.step;
}

Vec3 interpolate(const WindModel& m, WindState& s, double f) {
  long j = static_cast<long>(std::floor(f));
  double w = f - static_cast<double>(j);
  const long oldest = std::max(0L, s.newest - m.capacity + 1);
  if (j < oldest) {  // further downwind than the window keeps
    ++s.clamped;
    j = oldest;
    w = 0.0;
  }
  generate_to(m, s, j + 1);
  return (1.0 - w) * s.field.col(j % m.capacity) + w * s.field.col((j + 1) % m.capacity);
}

}  // namespace

Vec3 turbulence_at(const WindModel& m, WindState& s, double xi, double t) {
  if (!m.turbulent) return Vec3::Zero();
  return interpolate(m, s, field_index(m, xi, t));
}

Vec3 gust_at(const WindModel& m, double xi, double t) {
  Vec3 v = Vec3::Zero();
  const double delay = (xi - m.eta_reference) / m.transport_speed;
  for (const auto& g : m.gusts) {
    const double tau = t - delay - g.time;
    if (tau <= 0.0 || tau >= g.duration) continue;
    v += (0.5 * g.amplitude * (1.0 - std::cos(2.0 * M_PI * tau / g.duration))) * g.direction;
  }
  return v;
}

bool wind_sample(const WindModel& m, WindState& s, double t, const Eigen::Matrix3Xd& p_W,
                 Eigen::Matrix3Xd& wind_W, Expression::EvalStatus* status, int* fault_axis) {
  Vec3 mean = m.mean0;
  if (!m.mean_constant) {
    for (int k = 0; k < 3; ++k) {
      const auto st = m.mean[k].eval(t, 0, &mean[k]);
      if (!st.ok()) {
        if (status) *status = st;
        if (fault_axis) *fault_axis = k;
        return false;
      }
    }
  }
  if (m.turbulent) {  // the most upwind body needs the newest sample: generate it first
    double f_max = 0.0;
    for (int c = 0; c < p_W.cols(); ++c)
      f_max = std::max(f_max, field_index(m, m.e_u.dot(p_W.col(c)), t));
    generate_to(m, s, static_cast<long>(std::floor(f_max)) + 1);
  }
  for (int c = 0; c < p_W.cols(); ++c) {
    const double xi = m.e_u.dot(p_W.col(c));
    Vec3 w = mean + gust_at(m, xi, t);
    if (m.turbulent) {
      const Vec3 uvw = turbulence_at(m, s, xi, t);
      w += uvw[0] * m.e_u + uvw[1] * m.e_v + uvw[2] * m.e_w;
    }
    wind_W.col(c) = w;
  }
  return true;
}

}  // namespace cotrans
