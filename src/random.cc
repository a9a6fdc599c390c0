#include "cotrans/random.h"

#include <cmath>

namespace cotrans {

std::uint64_t splitmix64(std::uint64_t x) {
  std::uint64_t z = x + 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t id, std::uint64_t index) {
  return splitmix64(splitmix64(splitmix64(seed) ^ id) ^ index);
}

std::uint64_t stream_seed(std::uint64_t seed, StreamId id, std::uint64_t index) {
  return stream_seed(seed, static_cast<std::uint64_t>(id), index);
}

void RandomStream::reseed(std::uint64_t engine_seed) {
  engine_.seed(engine_seed);  // the standard's seeding algorithm for mersenne_twister_engine
  spare_ = 0.0;
  has_spare_ = false;
}

double RandomStream::uniform() {
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

double RandomStream::uniform_open() {
  // (k + 1/2) 2^-53 for k in [0, 2^53): symmetric about 1/2, never 0 or 1.
  return (static_cast<double>(engine_() >> 11) + 0.5) * 0x1.0p-53;
}

double RandomStream::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u = 0.0, v = 0.0, s = 0.0;
  do {  // a point uniform in the unit disc (accepted with probability pi/4)
    u = 2.0 * uniform() - 1.0;
    v = 2.0 * uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double f = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = v * f;
  has_spare_ = true;
  return u * f;
}

}  // namespace cotrans
