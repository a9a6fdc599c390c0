#pragma once
// Sweeps (seeded Monte-Carlo and grid studies over many flights): the parts that know no
// files. Random streams, factor distributions, the verdict of one member's flight, and the
// statistics of a finished sweep (Wilson intervals, quantiles, bins, rank correlation).
//
// Reproducibility: member k of a sweep with master seed s draws factor `key` from its own
// stream (include/cotrans/random.h, std::mt19937_64 with portable transforms) seeded with
//     stream_seed(member_seed(s, k), key),
// so a draw depends only on (s, k, key): not on the number of threads, the order members
// finish in, an interruption, or the other factors of the file. The transforms from uniform
// and normal variates to each distribution are written here (std distributions are not
// portable). The file format of a sweep and the member runner live in src/io/sweep_file.h.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cotrans/random.h"
#include "cotrans/simulate.h"

namespace cotrans::sweep {

/// The seed of member k: cotrans::stream_seed(seed, StreamId::kSweep, k) (random.h).
std::uint64_t member_seed(std::uint64_t seed, std::uint64_t k);
/// The engine seed of one named stream of a member (a factor's key):
/// cotrans::stream_seed(member, StreamId::kSweep, FNV-1a-64(name)).
std::uint64_t stream_seed(std::uint64_t member, std::string_view name);

/// A factor's random stream (include/cotrans/random.h: std::mt19937_64, portable transforms).
using Stream = RandomStream;
/// Uniform integer in [lo, hi] (inclusive) from raw engine outputs, by rejection (no modulo
/// bias).
long uniform_integer(Stream& s, long lo, long hi);

/// The distribution of one factor.
///   kUniform    params {a, b}, a < b              uniform on [a, b)
///   kNormal     params {mu, sigma}, sigma > 0     optionally truncated to [lo, hi] (inverse CDF)
///   kLognormal  params {mu, sigma}, sigma > 0     exp(mu + sigma Z)
///   kLoguniform params {a, b}, 0 < a < b          exp(uniform(log a, log b))
///   kInteger    params {a, b}, integers, a <= b   uniform integer in [a, b]
///   kChoice     count = number of values          uniform index in [0, count)
///   kBall       params {r}, r > 0                 uniform in the 3-D ball of radius r (a vector)
///   kGrid       count = number of values          index taken from the grid, not drawn
enum class DistKind { kUniform, kNormal, kLognormal, kLoguniform, kInteger, kChoice, kBall, kGrid };

struct Distribution {
  DistKind kind = DistKind::kUniform;
  std::vector<double> params;
  std::optional<std::array<double, 2>> truncate;  ///< kNormal only
  int count = 0;                                  ///< kChoice, kGrid: number of values

  /// Name as written in a sweep file ("uniform", "normal", ...).
  const char* name() const;
  /// Values spread over orders of magnitude (loguniform, lognormal): binned on a log axis.
  bool log_scale() const { return kind == DistKind::kLoguniform || kind == DistKind::kLognormal; }
  /// Takes a finite set of values (choice, grid, integer): one bin per value.
  bool discrete() const {
    return kind == DistKind::kChoice || kind == DistKind::kGrid || kind == DistKind::kInteger;
  }
};

/// Checks the parameters; returns what is wrong ("uniform: needs a < b (got [2, 1])").
std::optional<std::string> check(const Distribution& d);

/// One scalar draw (kChoice: the index as a double; kGrid, kBall: not scalar, returns NaN).
double draw(const Distribution& d, Stream& s);
/// One point uniform in the ball of radius r: direction from three normals, radius r u^(1/3).
std::array<double, 3> draw_ball(double r, Stream& s);
/// The value a typical member takes (midpoint, mean, median, geometric mean), for checking a
/// factor against the base before a sweep runs. kChoice / kGrid: index 0.
double central_value(const Distribution& d);

/// Standard normal CDF and its inverse (|error| < 1e-15 relative in the body).
double normal_cdf(double x);
double normal_quantile(double p);

// ---- one member's outcome ----

/// held: flew the whole duration inside every constraint; crossed: a constraint was
/// crossed; failed: numerical failure; refused: the start was refused (preflight, e.g. an
/// initial state outside a funnel); infeasible: no valid scenario could be built from the
/// draw (e.g. a drawn mass <= 0, a generated formation with two vehicles too close).
enum class Verdict { kHeld, kCrossed, kFailed, kRefused, kInfeasible };
const char* verdict_name(Verdict v);
std::optional<Verdict> parse_verdict(std::string_view name);

/// The figures of one member's flight that go into its row.
struct MemberOutcome {
  Verdict verdict = Verdict::kHeld;
  std::string reason;  ///< failure, refusal or infeasibility text; empty when held / crossed
  std::optional<Summary> summary;  ///< the flight's summary (held, crossed, failed)
};

/// The verdict of a finished flight: crossed if a constraint was crossed, else failed on a
/// numerical failure (Summary::refused: a refusal), else held.
MemberOutcome outcome_of(const Summary& summary);

// ---- statistics ----

struct Interval {
  double lo = 0.0, hi = 1.0;
};
/// Wilson score interval for `successes` of `n` (z = 1.96: 95 %); n = 0 gives [0, 1].
Interval wilson_interval(long successes, long n, double z = 1.959963984540054);

/// Quantile p in [0, 1] of values sorted ascending, linear interpolation between order
/// statistics (Hyndman-Fan type 7, numpy's default). Empty input: NaN.
double quantile_sorted(const std::vector<double>& sorted, double p);

/// Spearman rank correlation (average ranks for ties); NaN when fewer than 3 pairs or a
/// constant sample.
double spearman(const std::vector<double>& x, const std::vector<double>& y);

/// Bin edges for values in [lo, hi]: `count` equal bins, on a log axis when `log_axis` and
/// lo > 0. Returns count + 1 edges (a single edge pair [lo, hi] when lo == hi).
std::vector<double> bin_edges(double lo, double hi, int count, bool log_axis);
/// The bin of value v for edges from bin_edges (the last bin is closed on the right).
int bin_index(const std::vector<double>& edges, double v);

}  // namespace cotrans::sweep
