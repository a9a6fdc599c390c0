#pragma once
// Helpers of the Google Benchmark suite: a cache of generated teams (building one runs the
// formation generator's survey), and the heap-allocation counter (bench/main.cc wraps malloc
// with src/testing/alloc_guard.h).
#include <map>
#include <memory>
#include <utility>

#include <benchmark/benchmark.h>

#include "perf/fixture.h"

namespace cotrans::bench {

/// Heap allocations since the program started (bench/main.cc).
long heap_allocations();

/// The team of N with the given formation, built once per process.
inline const Team& cached_team(int N, FormationKind kind = FormationKind::kBalanced) {
  static std::map<std::pair<int, FormationKind>, std::unique_ptr<Team>> cache;
  auto& slot = cache[{N, kind}];
  if (!slot) slot = std::make_unique<Team>(make_team(N, kind));
  return *slot;
}

/// Counts the heap allocations of a benchmark's timed loop: construct it just before the
/// loop, call finish() just after; reports "allocs/iter" (0 for an allocation-free step).
class AllocationCounter {
 public:
  explicit AllocationCounter(benchmark::State& state) : state_(state), start_(heap_allocations()) {}
  void finish() {
    const long n = heap_allocations() - start_;
    state_.counters["allocs/iter"] =
        benchmark::Counter(static_cast<double>(n) / static_cast<double>(state_.iterations()));
  }

 private:
  benchmark::State& state_;
  long start_;
};

/// Registers `fn` once per team size of the sweep, as "name/N".
template <class Fn>
void register_sweep(const std::string& name, Fn fn) {
  for (int N : team_sizes()) benchmark::RegisterBenchmark(name.c_str(), fn)->Arg(N);
}

}  // namespace cotrans::bench
