#pragma once
// Portable random streams for the disturbance models (wind, sensor noise, sweeps).
//
// Every random quantity of a run comes from one integer key, Scenario::disturbance_seed. A
// component asks for its own stream by (seed, stream id, index): the stream id names the
// component (the constants below), the index tells apart its members (a vehicle, an axis).
// Streams with different (id, index) are statistically independent, and no component's draws
// shift another's, so switching on sensor noise leaves the wind of the same seed unchanged.
//
// Reproducible on every platform and compiler: the engine is std::mt19937_64, whose output
// sequence the C++ standard specifies, and the transforms to uniform and normal variates are
// written here (the std distributions' algorithms are implementation-defined). The stream
// seed is derived by SplitMix64 mixing (Steele, Lea and Flood, "Fast splittable pseudorandom
// number generators", OOPSLA 2014), so nearby keys give unrelated engine states.
//
// Normal variates use the Marsaglia polar method, pairing its two outputs; it uses only
// sqrt and log, whose results IEEE 754 / glibc compute correctly rounded or to within an
// ulp on every common platform (no sin/cos, whose libm results vary more between systems).
#include <cstdint>
#include <random>

namespace cotrans {

/// Stream ids: one per component that draws random numbers. New components take new ids;
/// existing ids never change meaning (that would change every seeded result).
enum class StreamId : std::uint64_t {
  kWindTurbulence = 1,  ///< Dryden turbulence white noise; index = axis (0 u, 1 v, 2 w)
  kSensing = 2,         ///< measurement noise; index chosen by the sensing model
  kSensingBias = 3,     ///< bias initial values and random walks
  kActuators = 4,       ///< actuator disturbances
  kEvents = 5,          ///< randomly timed events
  kSweep = 6,           ///< sweep sampling of scenario parameters
  kUser = 1000,         ///< first id free for user code
};

/// One SplitMix64 output for the state `x` (the finaliser of the SplitMix64 generator).
std::uint64_t splitmix64(std::uint64_t x);

/// The engine seed of stream (id, index) under the key `seed`: SplitMix64 chained over the
/// three numbers, so every bit of each one affects every bit of the result.
std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t id, std::uint64_t index);
std::uint64_t stream_seed(std::uint64_t seed, StreamId id, std::uint64_t index);

/// A random stream: std::mt19937_64 with portable uniform and standard normal transforms.
/// Copyable; a copy continues the same sequence independently. No allocation after
/// construction.
class RandomStream {
 public:
  explicit RandomStream(std::uint64_t engine_seed = 0) { reseed(engine_seed); }
  RandomStream(std::uint64_t seed, StreamId id, std::uint64_t index)
      : RandomStream(stream_seed(seed, id, index)) {}

  /// Restarts the stream as if constructed with this engine seed.
  void reseed(std::uint64_t engine_seed);

  /// The next raw 64-bit engine output.
  std::uint64_t next_u64() { return engine_(); }
  /// Uniform on [0, 1): the top 53 bits of one engine output, times 2^-53 (exact).
  double uniform();
  /// Uniform on (0, 1): never 0, for logarithms.
  double uniform_open();
  /// Standard normal N(0, 1), Marsaglia polar method (one of each generated pair is kept for
  /// the next call).
  double normal();
  /// mean + sigma * normal().
  double normal(double mean, double sigma) { return mean + sigma * normal(); }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace cotrans
