// Sweeps, the file-free part: random streams, distributions, verdicts and statistics
// (include/cotrans/sweep.h; the method in docs/sweep.md).
#include "cotrans/sweep.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>

namespace cotrans::sweep {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

std::uint64_t member_seed(std::uint64_t seed, std::uint64_t k) {
  return cotrans::stream_seed(seed, StreamId::kSweep, k);
}

std::uint64_t stream_seed(std::uint64_t member, std::string_view name) {
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a 64
  for (const char c : name) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return cotrans::stream_seed(member, StreamId::kSweep, h);
}

long uniform_integer(Stream& s, long lo, long hi) {
  const std::uint64_t span = static_cast<std::uint64_t>(hi - lo) + 1;
  if (span == 0) return static_cast<long>(s.next_u64());  // the whole 64-bit range
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                              std::numeric_limits<std::uint64_t>::max() % span;
  std::uint64_t x = s.next_u64();
  while (x >= limit) x = s.next_u64();
  return lo + static_cast<long>(x % span);
}

const char* Distribution::name() const {
  switch (kind) {
    case DistKind::kUniform: return "uniform";
    case DistKind::kNormal: return "normal";
    case DistKind::kLognormal: return "lognormal";
    case DistKind::kLoguniform: return "loguniform";
    case DistKind::kInteger: return "integer";
    case DistKind::kChoice: return "choice";
    case DistKind::kBall: return "ball";
    case DistKind::kGrid: return "grid";
  }
  return "?";
}

std::optional<std::string> check(const Distribution& d) {
  auto all_finite = [&] {
    return std::all_of(d.params.begin(), d.params.end(), [](double v) { return std::isfinite(v); });
  };
  const std::size_t want = d.kind == DistKind::kBall ? 1 : (d.discrete() && d.kind != DistKind::kInteger) ? 0 : 2;
  if (d.params.size() != want)
    return fmt::format("{}: takes {} parameter{} (got {})", d.name(), want, want == 1 ? "" : "s",
                       d.params.size());
  if (!all_finite()) return fmt::format("{}: parameters must be finite numbers", d.name());
  const double a = want >= 1 ? d.params[0] : 0.0, b = want == 2 ? d.params[1] : 0.0;
  switch (d.kind) {
    case DistKind::kUniform:
      if (!(a < b)) return fmt::format("uniform: needs a < b (got [{}, {}])", a, b);
      break;
    case DistKind::kLoguniform:
      if (!(0 < a && a < b)) return fmt::format("loguniform: needs 0 < a < b (got [{}, {}])", a, b);
      break;
    case DistKind::kNormal:
    case DistKind::kLognormal:
      if (!(b > 0)) return fmt::format("{}: needs sigma > 0 (got {})", d.name(), b);
      if (d.truncate) {
        if (d.kind != DistKind::kNormal) return "truncate: only a normal distribution takes it";
        const auto [lo, hi] = *d.truncate;
        if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
          return fmt::format("normal: truncate needs finite lo < hi (got [{}, {}])", lo, hi);
        const double mass = normal_cdf((hi - a) / b) - normal_cdf((lo - a) / b);
        if (!(mass > 1e-12))
          return fmt::format("normal: truncate [{}, {}] holds no probability for N({}, {})", lo, hi, a, b);
      }
      break;
    case DistKind::kInteger:
      if (a != std::floor(a) || b != std::floor(b) || !(a <= b) || std::abs(a) > 1e15 || std::abs(b) > 1e15)
        return fmt::format("integer: needs whole numbers a <= b (got [{}, {}])", a, b);
      break;
    case DistKind::kChoice:
    case DistKind::kGrid:
      if (d.count < 1) return fmt::format("{}: needs at least one value", d.name());
      break;
    case DistKind::kBall:
      if (!(a > 0)) return fmt::format("ball: needs a radius > 0 (got {})", a);
      break;
  }
  return std::nullopt;
}

double draw(const Distribution& d, Stream& s) {
  switch (d.kind) {
    case DistKind::kUniform: return d.params[0] + (d.params[1] - d.params[0]) * s.uniform();
    case DistKind::kLoguniform: {
      const double la = std::log(d.params[0]), lb = std::log(d.params[1]);
      return std::clamp(std::exp(la + (lb - la) * s.uniform()), d.params[0], d.params[1]);
    }
    case DistKind::kNormal: {
      const double mu = d.params[0], sigma = d.params[1];
      if (!d.truncate) return mu + sigma * s.normal();
      // Inverse CDF on [F(lo), F(hi)]: always terminates, exact support.
      const double flo = normal_cdf(((*d.truncate)[0] - mu) / sigma);
      const double fhi = normal_cdf(((*d.truncate)[1] - mu) / sigma);
      const double x = mu + sigma * normal_quantile(flo + (fhi - flo) * s.uniform_open());
      return std::clamp(x, (*d.truncate)[0], (*d.truncate)[1]);
    }
    case DistKind::kLognormal: return std::exp(d.params[0] + d.params[1] * s.normal());
    case DistKind::kInteger:
      return static_cast<double>(uniform_integer(s, static_cast<long>(d.params[0]), static_cast<long>(d.params[1])));
    case DistKind::kChoice: return static_cast<double>(uniform_integer(s, 0, d.count - 1));
    case DistKind::kBall:
    case DistKind::kGrid: return kNaN;
  }
  return kNaN;
}

std::array<double, 3> draw_ball(double r, Stream& s) {
  for (;;) {
    const double x = s.normal(), y = s.normal(), z = s.normal();
    const double n = std::sqrt(x * x + y * y + z * z);
    if (n < 1e-300) continue;
    const double rho = r * std::cbrt(s.uniform());
    return {rho * x / n, rho * y / n, rho * z / n};
  }
}

double central_value(const Distribution& d) {
  switch (d.kind) {
    case DistKind::kUniform: return 0.5 * (d.params[0] + d.params[1]);
    case DistKind::kInteger: return std::floor(0.5 * (d.params[0] + d.params[1]));
    case DistKind::kLoguniform: return std::sqrt(d.params[0] * d.params[1]);
    case DistKind::kNormal:
      if (d.truncate) return std::clamp(d.params[0], (*d.truncate)[0], (*d.truncate)[1]);
      return d.params[0];
    case DistKind::kLognormal: return std::exp(d.params[0]);
    case DistKind::kChoice:
    case DistKind::kGrid: return 0.0;
    case DistKind::kBall: return 0.0;
  }
  return 0.0;
}

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

double normal_quantile(double p) {
  if (!(p > 0.0)) return -std::numeric_limits<double>::infinity();
  if (!(p < 1.0)) return std::numeric_limits<double>::infinity();
  // Acklam's rational approximation (relative error 1.2e-9), then one Halley step on the
  // exact CDF, which brings it to full double precision.
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                                 1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                                 6.680131188771972e+01,  -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                                 -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double e[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                                 3.754408661907416e+00};
  constexpr double plow = 0.02425;
  double x;
  if (p < plow) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((e[0] * q + e[1]) * q + e[2]) * q + e[3]) * q + 1);
  } else if (p <= 1 - plow) {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  } else {
    const double q = std::sqrt(-2 * std::log1p(-p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((e[0] * q + e[1]) * q + e[2]) * q + e[3]) * q + 1);
  }
  const double err = normal_cdf(x) - p;
  const double u = err * std::sqrt(2 * kPi) * std::exp(x * x / 2);
  return x - u / (1 + x * u / 2);
}

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::kHeld: return "held";
    case Verdict::kCrossed: return "crossed";
    case Verdict::kFailed: return "failed";
    case Verdict::kRefused: return "refused";
    case Verdict::kInfeasible: return "infeasible";
  }
  return "?";
}

std::optional<Verdict> parse_verdict(std::string_view name) {
  for (Verdict v : {Verdict::kHeld, Verdict::kCrossed, Verdict::kFailed, Verdict::kRefused,
                    Verdict::kInfeasible})
    if (name == verdict_name(v)) return v;
  return std::nullopt;
}

MemberOutcome outcome_of(const Summary& summary) {
  MemberOutcome o;
  o.summary = summary;
  if (summary.refused) {
    o.verdict = Verdict::kRefused;
    o.reason = *summary.numerical_failure;
  } else if (!summary.constraints_held) {
    o.verdict = Verdict::kCrossed;
  } else if (summary.numerical_failure) {
    o.verdict = Verdict::kFailed;
    o.reason = fmt::format("numerical failure at t = {:.6g} s: {}", summary.numerical_failure_time,
                           *summary.numerical_failure);
  } else {
    o.verdict = Verdict::kHeld;
  }
  return o;
}

Interval wilson_interval(long successes, long n, double z) {
  if (n <= 0) return {0.0, 1.0};
  const double nn = static_cast<double>(n), p = static_cast<double>(successes) / nn, z2 = z * z;
  const double denom = 1.0 + z2 / nn;
  const double centre = (p + z2 / (2.0 * nn)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / nn + z2 / (4.0 * nn * nn)) / denom;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

double quantile_sorted(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return kNaN;
  const double h = (static_cast<double>(sorted.size()) - 1.0) * std::clamp(p, 0.0, 1.0);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

namespace {
std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<std::size_t> order(v.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]]) ++j;
    const double avg = 0.5 * static_cast<double>(i + j) + 1.0;
    for (std::size_t m = i; m <= j; ++m) r[order[m]] = avg;
    i = j + 1;
  }
  return r;
}
}  // namespace

double spearman(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size() || x.size() < 3) return kNaN;
  const std::vector<double> rx = ranks(x), ry = ranks(y);
  const double n = static_cast<double>(x.size()), mean = (n + 1.0) / 2.0;
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (rx[i] - mean) * (ry[i] - mean);
    sxx += (rx[i] - mean) * (rx[i] - mean);
    syy += (ry[i] - mean) * (ry[i] - mean);
  }
  if (sxx <= 0 || syy <= 0) return kNaN;
  return sxy / std::sqrt(sxx * syy);
}

std::vector<double> bin_edges(double lo, double hi, int count, bool log_axis) {
  if (!(hi > lo) || count < 1) return {lo, hi};
  std::vector<double> e(static_cast<std::size_t>(count) + 1);
  const bool lg = log_axis && lo > 0;
  const double a = lg ? std::log(lo) : lo, b = lg ? std::log(hi) : hi;
  for (int i = 0; i <= count; ++i) {
    const double t = a + (b - a) * i / count;
    e[static_cast<std::size_t>(i)] = lg ? std::exp(t) : t;
  }
  e.front() = lo;
  e.back() = hi;
  return e;
}

int bin_index(const std::vector<double>& edges, double v) {
  const int bins = static_cast<int>(edges.size()) - 1;
  if (bins <= 1) return 0;
  const auto it = std::upper_bound(edges.begin(), edges.end(), v);
  const int i = static_cast<int>(it - edges.begin()) - 1;
  return std::clamp(i, 0, bins - 1);
}

}  // namespace cotrans::sweep
